"""A Verlet list of the self-contact pairs near contact, built from a cell list: bead pairs
|i - j| >= Model.chain_gap closer than d + skin (the paper's beads), or segment pairs
j - i >= Model.segment_gap (capsules: segment i joins beads i, i + 1) whose midpoints are
closer than d + (b_i + b_j) / 2 + skin, d = 2 sigma the contact diameter.

Each rod's points (beads, or segment midpoints) are binned into cubic cells of the side of the
longest cut-off, hashed into 2^k >= 2N buckets (the domain is unbounded, the grid is sparse);
a pair within the cut-off then lies in neighbouring cells, so a build visits the 3^D cells
around each point: O(N). The list stays exact while no bead has moved more than skin / 2 since
the build (two beads approach by at most skin), skin / 4 for segments (two midpoints approach
and two bonds lengthen by at most skin in all), so each step only checks that (O(N)) and
rebuilds when it fails. Everything runs serially
inside one rod (the integrators' per-rod loop): fields are indexed by the rod r.

Why a Verlet list rather than rebinning every step: with dt ~ 1e-7 a bead moves ~1e-7 [2 b0]
per step, so a skin of 0.2 sigma lasts ~1e5 steps; a step then costs the O(N) displacement
check plus one evaluation per listed pair. Measured (benchmarks/bench_contact_scaling.py, 3D,
a stack of touching turns): self-contact adds ~25% to a step at every N from 100 to 10,000,
and a rebuild costs about two steps.
"""
import numpy as np
import taichi as ti

SKIN = 0.2
"""The Verlet skin of bead pairs, in units of sigma."""

SEGMENT_SKIN = 0.25
"""The Verlet skin of segment pairs, in units of b0: a slender string (d << b0) moves by a
fair part of d in one incremental step, and a skin in sigma would rebuild at every one."""

PAIRS_PER_BEAD = 16
"""Capacity of the list per bead (pairs counted once). Touching spheres have at most 12
neighbours (6 pairs per bead); more than 16 pairs per bead within the cut-off means beads
overlapping far beyond any physical pile (a diverged run), reported by :func:`check_overflow`."""

_PRIMES = (73856093, 19349663, 83492791)


@ti.data_oriented
class NeighbourList:
    """The pair list of one State (``State.neighbours``), shared by every force build on it
    and by the implicit solvers' contact Jacobian. ``segments``: pairs of bonds (capsules),
    else pairs of beads; ``pair_i``, ``pair_j`` hold the first bead of each."""

    def __init__(self, state, segments: bool = False):
        model = state.model
        R, N, D = model.R, model.N, model.dim
        self.state, self.segments = state, segments
        self.N, self.D = N, D
        d = 2.0 * model.sigma
        skin = SEGMENT_SKIN * model.b0 if segments else SKIN * model.sigma
        self.margin = skin                                  # the cut-off beyond d (and the bonds)
        self.allowance = 0.25 * skin if segments else 0.5 * skin   # a bead's move that rebuilds
        self.gap = model.segment_gap if segments else model.chain_gap
        self.cutoff = d + self.margin                      # beads: the cut-off, also the cell side
        self.n_buckets = 1 << max(4, int(np.ceil(np.log2(2 * N))))
        self.capacity = PAIRS_PER_BEAD * N
        ivec = ti.types.vector(D, ti.i32)
        self.cell = ti.field(ivec, shape=(R, N))                  # cell of each point at the build
        self.head = ti.field(ti.i32, shape=(R, self.n_buckets))   # first point of each bucket
        self.next = ti.field(ti.i32, shape=(R, N))                # next point in the same bucket
        self.x_ref = ti.field(ti.types.vector(D, ti.f64), shape=(R, N))  # positions at the build
        self.x_ref.fill(1e150)                                    # forces a first build
        self.side = ti.field(ti.f64, shape=R)                     # the cell side of the build
        self.lo = ti.field(ti.i32, shape=R)                       # the first moving element at the build
        self.pair_i = ti.field(ti.i32, shape=(R, self.capacity))
        self.pair_j = ti.field(ti.i32, shape=(R, self.capacity))
        self.n_pairs = ti.field(ti.i32, shape=R)
        self.overflow = ti.field(ti.i32, shape=R)                 # pairs that did not fit
        self.builds = ti.field(ti.i32, shape=R)                   # number of builds (diagnostics)
        self.update = self._make_update()

    def _make_update(self):
        """update(r): the list of rod r, rebuilt where it is stale (a ti.func)."""
        x, x_ref, first, extent = self.state.x, self.x_ref, self.state.first, self.state.extent
        lo_f, hs2 = self.lo, self.allowance**2
        moving = self._make_geometry()[3]
        build = self._make_build()

        @ti.func
        def update(r):
            """Rebuild the list of rod r if a bead moved more than its allowance since the last
            build, or beads at rest then move now."""
            stale = moving(r) < lo_f[r]
            for i in range(first(r), extent(r)):
                if (x[r, i] - x_ref[r, i]).norm_sqr() > hs2:
                    stale = True
                    break
            if stale:
                build(r)

        return update

    def _make_geometry(self):
        """The ti.funcs bucket(c), point(r, i), bond(r, i) and moving(r) of the list's elements."""
        x, D, mask, first, segments = self.state.x, self.D, self.n_buckets - 1, self.state.first, self.segments

        @ti.func
        def bucket(c):
            h = ti.cast(0, ti.i64)
            for a in ti.static(range(D)):
                h ^= ti.cast(c[a], ti.i64) * _PRIMES[a]
            return ti.cast(h & mask, ti.i32)

        @ti.func
        def point(r, i):
            """The binned point of element i: bead i, or the midpoint of bond i."""
            p = x[r, i]
            if ti.static(segments):
                p = 0.5 * (x[r, i] + x[r, i + 1])
            return p

        @ti.func
        def bond(r, i) -> ti.f64:
            b = 0.0
            if ti.static(segments):
                b = (x[r, i + 1] - x[r, i]).norm()
            return b

        @ti.func
        def moving(r):
            """The first element with a moving bead: pairs of two resting ones are not listed."""
            lo = first(r)
            if ti.static(segments):
                lo = ti.max(0, lo - 1)
            return lo

        return bucket, point, bond, moving

    def _make_build(self):
        """build(r): the list of rod r from a cell list of its elements (a ti.func)."""
        x, cell, head, nxt, x_ref = self.state.x, self.cell, self.head, self.next, self.x_ref
        pair_i, pair_j, n_pairs, overflow, builds = (self.pair_i, self.pair_j, self.n_pairs,
                                                     self.overflow, self.builds)
        D, cap, extent = self.D, self.capacity, self.state.extent
        gap, segments, side_f, lo_f = self.gap, self.segments, self.side, self.lo
        cut = self.state.model.post_bond if segments else -1   # no bond to a post
        d, margin = self.cutoff - self.margin, self.margin
        bucket, point, bond, moving = self._make_geometry()

        @ti.func
        def build(r):
            n_in = extent(r)
            n_el = n_in - 1 if ti.static(segments) else n_in
            lo = moving(r)
            lo_f[r] = lo
            longest = 0.0
            for i in range(n_el):
                longest = ti.max(longest, bond(r, i))
            side = d + longest + margin
            side_f[r] = side
            for i in range(n_in):
                x_ref[r, i] = x[r, i]
            for i in range(n_el):
                c = ti.cast(ti.floor(point(r, i) / side), ti.i32)
                cell[r, i] = c
                head[r, bucket(c)] = -1
            for i in range(n_el):
                h = bucket(cell[r, i])
                nxt[r, i] = head[r, h]
                head[r, h] = i
            n = 0
            for i in range(lo, n_el):                             # from each moving element
                for k in range(3**D):                             # the 3^D cells around point i
                    c = cell[r, i]
                    q = k
                    for a in ti.static(range(D)):
                        c[a] += q % 3 - 1
                        q //= 3
                    j = head[r, bucket(c)]
                    while j >= 0:                                 # each pair once: j after i, or
                        if (j >= i + gap or j <= i - gap and j < lo) and (cell[r, j] == c).all() \
                                and i != cut and j != cut:
                            reach = d + margin + 0.5 * (bond(r, i) + bond(r, j))   # at rest
                            if (point(r, i) - point(r, j)).norm_sqr() < reach * reach:
                                if n < cap:
                                    pair_i[r, n] = ti.min(i, j)
                                    pair_j[r, n] = ti.max(i, j)
                                n += 1
                        j = nxt[r, j]
            n_pairs[r] = ti.min(n, cap)
            overflow[r] = ti.max(overflow[r], n - cap)
            builds[r] += 1

        return build

    @ti.kernel
    def _refresh(self):
        for r in range(self.n_pairs.shape[0]):
            self.update(r)

    def pairs(self, r: int = 0) -> set:
        """The listed pairs (i, j), j >= i + gap, of rod r at the current positions (tests)."""
        self._refresh()
        n = int(self.n_pairs.to_numpy()[r])
        pi, pj = self.pair_i.to_numpy()[r, :n], self.pair_j.to_numpy()[r, :n]
        return set(zip(pi.tolist(), pj.tolist()))


def check_overflow(state) -> str:
    """'' while the list of ``state`` (if it has one) held every pair, else why not."""
    lost = int(state.neighbours.overflow.to_numpy().max()) if state.has_neighbours else 0
    if lost == 0:
        return ""
    return (f"self-contact: {lost} pairs beyond the list's {PAIRS_PER_BEAD} per bead; the "
            f"string overlaps far beyond a physical pile (is k_ex too soft, or dt too large?)")
