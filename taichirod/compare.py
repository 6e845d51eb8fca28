"""A simulated pinned strip against the exact clamped-pinned elastica (taichirod.theory).

The chain stretches under load, so the comparison is made at the strain it really has,
eps = 1 - (y_clamp - y_tip) / S, with S the arc length from the tip (bead 0) to the
clamp (bead N-2), and f = F S^2 / EI: the exact inextensible strip of length S.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import theory


@dataclass(frozen=True)
class PinnedComparison:
    eps_real: float        # strain of the simulated chain
    fx: float              # |F_x| S^2 / EI of the simulation
    fy: float              # F_y S^2 / EI of the simulation
    exact: theory.PinnedElastica
    shape_error: float     # largest distance of a bead from the exact curve, / S

    @property
    def fy_error(self) -> float:
        return abs(self.fy / self.exact.fy - 1.0)

    @property
    def mu_error(self) -> float:
        """Relative error of f_x / f_y, the friction the pinned tip needs."""
        return abs((self.fx / self.fy) / self.exact.mu_c - 1.0)


def compare_pinned(x: np.ndarray, F: np.ndarray, EI: float) -> PinnedComparison:
    """x: [N, D] beads of one rod (tip first, clamp beads last); F: [D] substrate force."""
    strip = np.asarray(x)[:-1, :2]                       # tip .. bead N-2, in the x-y plane
    S = np.linalg.norm(np.diff(strip, axis=0), axis=1).sum()
    eps = 1.0 - (strip[-1, 1] - strip[0, 1]) / S
    exact = theory.solve_pinned(eps)
    pts = (strip - strip[0]) / S
    if pts[len(pts) // 2, 0] < 0:                        # the exact branch buckles to +x
        pts[:, 0] *= -1
    curve = np.column_stack(exact.shape(4001))
    d = theory.distance_to_curve(pts, curve).max()
    return PinnedComparison(eps, abs(F[0]) * S**2 / EI, F[1] * S**2 / EI, exact, d)
