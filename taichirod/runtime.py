"""The one place where Taichi is initialised: CPU backend, float64.

advanced_optimization is off: it made the implicit integrator's kernel compile 10x slower
(150 s against 13 s, measured) for no measurable gain in speed of these serial per-rod loops.
"""
import taichi as ti

_ready = False


def init() -> None:
    """Initialise Taichi once per process (CPU, x64, float64)."""
    global _ready
    if not _ready:
        ti.init(arch=ti.cpu, default_fp=ti.f64, default_ip=ti.i32, log_level=ti.WARN,
                advanced_optimization=False)
        _ready = True


def reset() -> None:
    """Free every Taichi field and compiled kernel; the next init() starts afresh. Taichi never
    frees a field on its own, and its CPU backend holds a bounded number of field trees: a long
    process that builds many simulations (a test session) resets between them."""
    global _ready
    if _ready:
        ti.reset()
        _ready = False
