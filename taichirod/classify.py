"""The P / PS / CS rule of the SM ("Systematic procedure to distinguish slip states").

P if the tip has not moved, |x_1| <= delta_x; otherwise PS if some bead
i = 2..N-2 (1-based) has |x_{i+1} - x_1| - |x_i - x_1| < 0 (an inflection), else CS.
Horizontal distances are used, so the rule reads the same in 3D.
"""
from __future__ import annotations

import numpy as np

STATES = ("P", "PS", "CS")


def classify(x: np.ndarray, delta_x: float) -> list[str]:
    """States of a batch: x is [R, N, D] (axis 1 vertical), delta_x the noise amplitude."""
    x = np.asarray(x)
    horizontal = np.delete(x, 1, axis=-1)                      # [R, N, D-1]
    dist = np.linalg.norm(horizontal - horizontal[:, :1], axis=-1)   # |x_i - x_1|
    tip = np.linalg.norm(horizontal[:, 0], axis=-1)            # |x_1|
    N = x.shape[1]
    # 1-based i = 2..N-2 -> 0-based j = 1..N-3, comparing beads j+1 and j
    inflection = np.any(np.diff(dist[:, 1 : N - 1], axis=1) < 0.0, axis=1)
    return ["P" if t <= delta_x else ("PS" if inf else "CS") for t, inf in zip(tip, inflection)]
