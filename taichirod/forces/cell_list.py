"""A Verlet list of the bead pairs |i - j| >= chain_gap (2 for the paper's beads) closer than
2 sigma + skin, built from a cell list.

Each rod's beads are binned into cubic cells of side 2 sigma + skin, hashed into
2^k >= 2N buckets (the domain is unbounded, the grid is sparse); a pair within the
cut-off then lies in neighbouring cells, so a build visits the 3^D cells around each
bead: O(N). The list stays exact while no bead has moved more than skin / 2 since the
build (two beads then approach by at most skin), so each step only checks that
(O(N)) and rebuilds when it fails. Everything runs serially inside one rod (the
integrators' per-rod loop): fields are indexed by the rod r.

Why a Verlet list rather than rebinning every step: with dt ~ 1e-7 a bead moves
~1e-7 [2 b0] per step, so a skin of 0.2 sigma lasts ~1e5 steps; a step then costs
the O(N) displacement check plus one evaluation per listed pair, instead of a walk
over 3^D cells per bead. Measured (benchmarks/bench_contact_scaling.py, 3D, a stack of
touching turns): self-contact adds ~25% to a step at every N from 100 to 10,000, and a
rebuild costs about two steps.
"""
import numpy as np
import taichi as ti

SKIN = 0.2
"""The Verlet skin in units of sigma."""

PAIRS_PER_BEAD = 16
"""Capacity of the list per bead (pairs counted once). Touching spheres have at most 12
neighbours (6 pairs per bead); more than 16 pairs per bead within 2.2 sigma means beads
overlapping far beyond any physical pile (a diverged run), reported by :func:`check_overflow`."""

_PRIMES = (73856093, 19349663, 83492791)


@ti.data_oriented
class NeighbourList:
    """The pair list of one State (``State.neighbours``), shared by every force build on it
    and by the implicit solvers' contact Jacobian."""

    def __init__(self, state):
        model = state.model
        R, N, D = model.R, model.N, model.dim
        self.state = state
        self.N, self.D = N, D
        self.cutoff = (2.0 + SKIN) * model.sigma        # also the cell side
        self.half_skin = 0.5 * SKIN * model.sigma
        self.n_buckets = 1 << max(4, int(np.ceil(np.log2(2 * N))))
        self.capacity = PAIRS_PER_BEAD * N
        ivec = ti.types.vector(D, ti.i32)
        self.cell = ti.field(ivec, shape=(R, N))                  # cell of each bead at the build
        self.head = ti.field(ti.i32, shape=(R, self.n_buckets))   # first bead of each bucket
        self.next = ti.field(ti.i32, shape=(R, N))                # next bead in the same bucket
        self.x_ref = ti.field(ti.types.vector(D, ti.f64), shape=(R, N))  # positions at the build
        self.x_ref.fill(1e150)                                    # forces a first build
        self.pair_i = ti.field(ti.i32, shape=(R, self.capacity))
        self.pair_j = ti.field(ti.i32, shape=(R, self.capacity))
        self.n_pairs = ti.field(ti.i32, shape=R)
        self.overflow = ti.field(ti.i32, shape=R)                 # pairs that did not fit
        self.builds = ti.field(ti.i32, shape=R)                   # number of builds (diagnostics)
        self.update = self._make_update()

    def _make_update(self):
        x, cell, head, nxt, x_ref = self.state.x, self.cell, self.head, self.next, self.x_ref
        pair_i, pair_j, n_pairs, overflow, builds = (self.pair_i, self.pair_j, self.n_pairs,
                                                     self.overflow, self.builds)
        D, cap, mask, extent = self.D, self.capacity, self.n_buckets - 1, self.state.extent
        gap = self.state.model.chain_gap
        side, cut2, hs2 = self.cutoff, self.cutoff**2, self.half_skin**2

        @ti.func
        def bucket(c):
            h = ti.cast(0, ti.i64)
            for a in ti.static(range(D)):
                h ^= ti.cast(c[a], ti.i64) * _PRIMES[a]
            return ti.cast(h & mask, ti.i32)

        @ti.func
        def build(r):
            n_in = extent(r)
            for i in range(n_in):
                c = ti.cast(ti.floor(x[r, i] / side), ti.i32)
                cell[r, i] = c
                head[r, bucket(c)] = -1
                x_ref[r, i] = x[r, i]
            for i in range(n_in):
                h = bucket(cell[r, i])
                nxt[r, i] = head[r, h]
                head[r, h] = i
            n = 0
            for i in range(n_in):
                for k in range(3**D):                             # the 3^D cells around bead i
                    c = cell[r, i]
                    q = k
                    for a in ti.static(range(D)):
                        c[a] += q % 3 - 1
                        q //= 3
                    j = head[r, bucket(c)]
                    while j >= 0:
                        if j >= i + gap and (cell[r, j] == c).all():
                            if (x[r, i] - x[r, j]).norm_sqr() < cut2:
                                if n < cap:
                                    pair_i[r, n] = i
                                    pair_j[r, n] = j
                                n += 1
                        j = nxt[r, j]
            n_pairs[r] = ti.min(n, cap)
            overflow[r] = ti.max(overflow[r], n - cap)
            builds[r] += 1

        @ti.func
        def update(r):
            """Rebuild the list of rod r if a bead moved more than skin / 2 since the last build."""
            stale = False
            for i in range(extent(r)):
                if (x[r, i] - x_ref[r, i]).norm_sqr() > hs2:
                    stale = True
                    break
            if stale:
                build(r)

        return update

    @ti.kernel
    def _refresh(self):
        for r in range(self.n_pairs.shape[0]):
            self.update(r)

    def pairs(self, r: int = 0) -> set:
        """The listed pairs (i, j), i < j - 1, of rod r at the current positions (tests)."""
        self._refresh()
        n = int(self.n_pairs.to_numpy()[r])
        pi, pj = self.pair_i.to_numpy()[r, :n], self.pair_j.to_numpy()[r, :n]
        return set(zip(pi.tolist(), pj.tolist()))



def check_overflow(state) -> str:
    """'' while the list of ``state`` (if it has one) held every pair, else why not."""
    lost = int(state.neighbours.overflow.to_numpy().max()) if state.has_neighbours else 0
    if lost == 0:
        return ""
    return (f"self-contact: {lost} bead pairs beyond the list's {PAIRS_PER_BEAD} per bead; the "
            f"beads overlap far beyond a physical pile (is k_ex too soft, or dt too large?)")
