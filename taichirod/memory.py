"""The memory and the disk a simulation (or a render) will take, estimated before its fields are
allocated and before it writes, so that a chain, a number of frames or an image size that would
not fit is refused in one line instead of swapping for minutes, filling the disk half way or
aborting inside VTK.

BYTES_PER_BEAD was measured here (Taichi 1.7, CPU, float64): the growth of the resident memory
from N = 2e3 to 2e5 beads, after compiling, less the implicit solvers' Woodbury store of the
self-contact pairs and the band they widen (integrators/contact_jacobian.store_bytes, counted on
its own: it dominates where self-contact is on); the incremental solver shares the implicit one's fields (within 1%).
The estimate adds MARGIN and the fixed cost of the compiled kernels; observables and VTK frames
are streamed to disk, not held.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

from .integrators.contact_jacobian import store_bytes

BYTES_PER_BEAD = {                  # (integrator, dim, self-contact) -> bytes per bead
    ("ab2", 2, False): 140, ("ab2", 2, True): 300, ("ab2", 3, False): 210, ("ab2", 3, True): 360,
    ("implicit", 2, False): 410 + 176, ("implicit", 2, True): 600 + 176,
    ("implicit", 3, False): 750 + 408, ("implicit", 3, True): 1_000 + 408,
}                                   # (+ the kept band, implicit.J: (2 w + 1) D 8 bytes, counted)
MARGIN = 1.25
FIXED = 150e6                       # the runtime and the compiled kernels [bytes]
FRAME_BYTES = (2000, 100)           # a VTK frame: fixed + per bead (all point fields, measured 4 kB
                                    # at N = 30, 24 kB at N = 162) [bytes]
ROW_BYTES = 300                     # a row of observables.csv (with the coiling columns) [bytes]
PIXEL_BYTES = 70                    # rendering one pixel (check_image) [bytes]


def estimate(model, integrator: str) -> float:
    """Bytes that a Simulation of ``model`` on ``integrator`` will hold."""
    family = "ab2" if integrator == "ab2" else "implicit"
    per_bead = BYTES_PER_BEAD[(family, model.dim, model.terms.self_contact)]
    store = store_bytes(model.N, model.dim) if family == "implicit" and model.terms.self_contact else 0
    return FIXED + MARGIN * (per_bead * model.N + store) * model.R


def available() -> float:
    """Bytes this machine can still give (MemAvailable; the physical memory where unknown)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return 1024.0 * int(line.split()[1])
    except OSError:
        pass
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def check(model, integrator: str, flag: str = "rod.N", detail: str = "") -> None:
    """Refuse, in one line naming flag (the key or flag that sets N; detail: how, in its own
    terms), a simulation that would not fit in memory."""
    need, have = estimate(model, integrator), available()
    if need > have:
        raise ValueError(f"{flag}: {model.N} beads{detail} x {model.R} rod{'s' * (model.R > 1)} on "
                         f"{integrator} need ~{need / 1e9:.3g} GB, more than the {have / 1e9:.3g} GB available")


def check_disk(out: Path, model, frames: int, records: int, flag: str = "output.every",
               remedy: str = "write fewer frames, or output.vtk = false") -> None:
    """Refuse, in one line naming flag, a run whose files would not fit on out's disk."""
    per_frame = FRAME_BYTES[0] + FRAME_BYTES[1] * model.N
    need = model.R * (frames * per_frame + records * ROW_BYTES)
    free = shutil.disk_usage(out).free
    if need > free:
        raise ValueError(f"{flag}: {frames} VTK frames x {model.R} rod{'s' * (model.R > 1)} "
                         f"of {model.N} beads need ~{need / 1e9:.3g} GB, more than the "
                         f"{free / 1e9:.3g} GB free in {out}; {remedy}")


def check_image(width: int, height: int, gif_frames: int = 0) -> None:
    """Refuse, in one line naming --size, a render whose images would not fit in memory: VTK's
    off-screen buffers and the screenshot take ~PIXEL_BYTES per pixel (measured: 16384 x 16384
    grew the render's resident memory by 9.3 GB, 4096 x 4096 by 1.1 GB), a GIF keeps every
    frame (1 byte per pixel)."""
    need = width * height * (PIXEL_BYTES + gif_frames)
    have = available()
    if need > have:
        raise ValueError(f"--size: {width}x{height} pixels{f' x {gif_frames} GIF frames' if gif_frames else ''} "
                         f"need ~{need / 1e9:.3g} GB to render, more than the {have / 1e9:.3g} GB available")
