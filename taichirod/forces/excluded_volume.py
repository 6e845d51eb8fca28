"""Excluded volume, SM Eq. (4): U_ex = k_ex/2 sum_pairs (g - 2 sigma)^2 Theta(2 sigma - g), with
g the distance of the pair: of beads |i - j| >= Model.chain_gap (the paper's; g = r_ij,
F_i = -k_ex (r_ij - 2 sigma) n_ij), or of segments j - i >= Model.segment_gap (capsules around
the bonds, g their regularised closest distance, forces/capsules.py; each pair's force acts at
its closest points, shared between a bond's two beads by the segment parameter).

Pairs come from the Verlet list of forces/cell_list.py, O(N); bead pairs of N <= ALL_PAIRS_MAX_N
are searched by all pairs, O(N^2) (also the reference in tests).
"""
import taichi as ti

from .capsules import closest, reg_squared
from .term import Term

ALL_PAIRS_MAX_N = 12
"""Largest N searched by all pairs. Measured on a 3D coil (contact force alone, per step):
all pairs 0.044 / 0.26 / 0.63 / 2.5 us at N = 8 / 16 / 24 / 64, the Verlet list 0.007 /
0.05 / 0.12 / 0.26 us (it rebuilds only every ~1e5 steps), so the list wins at every N;
below N = 12 both cost < 3% of a step of the other terms, and all pairs needs no fields."""

METHODS = ("all_pairs", "cell_list")


def default_method(N: int) -> str:
    return "all_pairs" if N <= ALL_PAIRS_MAX_N else "cell_list"


def pair_geometry(model, state):
    """ti.func (g, delta, s, t) of the elements i < j of rod r: their contact distance g and
    delta = p - q between their contact points p = (1 - s) x_i + s x_{i+1} and
    q = (1 - t) x_j + t x_{j+1} (beads: s = t = 0, g = |x_i - x_j|); the energy's gradient
    on bead i is -k_ex (2 sigma - g) (1 - s) delta / g."""
    x, segments = state.x, model.segments
    l2 = reg_squared(model.sigma)

    @ti.func
    def geometry(r, i, j):
        s, t = 0.0, 0.0
        delta = x[r, i] - x[r, j]
        g2 = delta.norm_sqr()
        if ti.static(segments):
            s, t, delta, g2 = closest(x[r, i], x[r, i + 1], x[r, j], x[r, j + 1], l2)
        return ti.sqrt(g2), delta, s, t

    return geometry


def pair_members(model):
    """(members, member): the number of beads of a pair and the ti.func member(i, j, s, t, q),
    (bead, weight) of its q-th bead: i, j with weights 1 - s, -(1 - t), then for segments i + 1,
    j + 1 with s, -t; so the pair's delta = sum of weight x bead, and its force on each bead is
    weight x the pair's force."""
    segments = model.segments

    @ti.func
    def member(i, j, s, t, q):
        bead, weight = i, 1.0 - s
        if q == 1:
            bead, weight = j, t - 1.0
        elif q == 2:
            bead, weight = i + 1, s
        elif q == 3:
            bead, weight = j + 1, -t
        return bead, weight

    return (4 if segments else 2), member


def build(model, state, method: str | None = None):
    f = state.f
    N, k_ex, d0 = model.N, model.k_ex, 2.0 * model.sigma
    segments, gap = model.segments, model.chain_gap
    method = "cell_list" if segments else default_method(N) if method is None else method
    if method not in METHODS:
        raise ValueError(f"excluded volume: unknown pair search {method!r} (choose from {METHODS})")
    geometry = pair_geometry(model, state)
    members, member = pair_members(model)

    @ti.func
    def pair(r, i, j, with_force: ti.template()) -> ti.f64:
        """U_ex of the pair (i, j); adds -dU/dx to its beads."""
        g, delta, s, t = geometry(r, i, j)
        e = 0.0
        if g < d0:
            e = 0.5 * k_ex * (g - d0) ** 2
            if ti.static(with_force):
                p = k_ex * (d0 - g) / g * delta
                for q in ti.static(range(members)):
                    bead, weight = member(i, j, s, t, q)
                    f[r, bead] += weight * p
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

    return Term(force, energy, kind="elastic", jacobian="pairs", pairs=lambda: state.neighbours,
                geometry=geometry)
