"""Excluded volume, SM Eq. (4): U_ex = k_ex/2 sum_{|i-j|>=2} (r_ij - 2 sigma)^2 Theta(2 sigma - r_ij),
(|i-j| >= Model.chain_gap for beads thicker than b0),
F_i = -dU_ex/dr_i = -k_ex sum_j (r_ij - 2 sigma) Theta(2 sigma - r_ij) n_ij.

Two searches for the pairs, chosen by N: all pairs, O(N^2) per step, for N <= ALL_PAIRS_MAX_N
(and as the reference in tests); above it the Verlet list of forces/cell_list.py, O(N).
"""
import taichi as ti

from .term import Term

ALL_PAIRS_MAX_N = 12
"""Largest N searched by all pairs. Measured on a 3D coil (contact force alone, per step):
all pairs 0.044 / 0.26 / 0.63 / 2.5 us at N = 8 / 16 / 24 / 64, the Verlet list 0.007 /
0.05 / 0.12 / 0.26 us (it rebuilds only every ~1e5 steps), so the list wins at every N;
below N = 12 both cost < 3% of a step of the other terms, and all pairs needs no fields."""

METHODS = ("all_pairs", "cell_list")


def default_method(N: int) -> str:
    return "all_pairs" if N <= ALL_PAIRS_MAX_N else "cell_list"


def build(model, state, method: str | None = None):
    x, f = state.x, state.f
    N, k_ex, d0, gap = model.N, model.k_ex, 2.0 * model.sigma, model.chain_gap
    method = default_method(N) if method is None else method
    if method not in METHODS:
        raise ValueError(f"excluded volume: unknown pair search {method!r} (choose from {METHODS})")

    @ti.func
    def pair(r, i, j, with_force: ti.template()) -> ti.f64:
        """U_ex of the pair (i, j); adds -dU/dr_i to bead i and its opposite to bead j."""
        d = x[r, i] - x[r, j]
        r2 = d.norm_sqr()
        e = 0.0
        if r2 < d0 * d0:
            rij = ti.sqrt(r2)
            e = 0.5 * k_ex * (rij - d0) ** 2
            if ti.static(with_force):
                p = -k_ex * (rij - d0) / rij * d
                f[r, i] += p
                f[r, j] -= p
        return e

    if method == "all_pairs":
        @ti.func
        def each_pair(r, with_force: ti.template()) -> ti.f64:
            e = 0.0
            n = state.extent(r)
            for i in range(n):
                for j in range(i + gap, n):
                    e += pair(r, i, j, with_force)
            return e
    else:
        nl = state.neighbours
        pair_i, pair_j, n_pairs = nl.pair_i, nl.pair_j, nl.n_pairs

        @ti.func
        def each_pair(r, with_force: ti.template()) -> ti.f64:
            nl.update(r)
            e = 0.0
            for k in range(n_pairs[r]):
                e += pair(r, pair_i[r, k], pair_j[r, k], with_force)
            return e

    @ti.func
    def force(r):
        each_pair(r, True)

    @ti.func
    def energy(r) -> ti.f64:
        return each_pair(r, False)

    return Term(force, energy, kind="elastic", jacobian="pairs", pairs=lambda: state.neighbours)
