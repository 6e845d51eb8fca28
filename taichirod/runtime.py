"""The one place where Taichi is initialised: CPU backend, float64."""
from __future__ import annotations


import taichi as ti

_ready = False


def init() -> None:
    """Initialise Taichi once per process (CPU, x64, float64)."""
    global _ready
    if not _ready:
        ti.init(arch=ti.cpu, default_fp=ti.f64, default_ip=ti.i32, log_level=ti.WARN)
        _ready = True
