"""Self-contact (SM Eq. 4) and its friction in the Newton matrix of the implicit solvers.

A pair in contact (beads i, j, or segments i, j: forces/excluded_volume.py) at distance
g < 2 sigma adds k_ex c c^T, c = grad g = v (x) delta / g, v = (1 - s) e_i + s e_{i+1}
- (1 - t) e_j - t e_{j+1} its weights on its beads (s = t = 0 for beads), to dG/dx. A segment
pair adds the main part of the closest points' share of k_ex (g - 2 sigma) grad^2 g too (one
more such term, ``curvature``), which is not small between nearly parallel capsules:
their closest points s, t slide ~1000x the beads' motion, and without it Newton 2-cycled
(benchmarks/results/coil_solver_levers.md section 9). The rest of the geometric part, of the
size of the overlap, is left to the modified Newton iteration. The incremental solver's
friction between string and string adds such rank-one terms too (integrators/pair_friction.py).
A term whose moving beads lie within NEAR beads of each other along the chain (one side of the
pair at rest or prescribed, or a pair close along the chain: the loops below in a coil) goes into
the band, which is stored that wide where the model has self-contact and factored within its
envelope (BackwardEuler._pair_term, _factor); the others are kept here, u_p v_p^T with u_p = k P v_p (v_p stored bead by bead: ``column``), P
keeping the rows that carry forces, and solved with the band's LU by the Woodbury identity:

    (A + U V^T)^-1 b = y - Z (I + V^T Z)^-1 V^T y,   y = A^-1 b,  Z = A^-1 U,

m banded solves and one dense m x m LU (partial pivoting) per Jacobian, m the terms kept. Terms
beyond the capacity are left out of the matrix (counted in ``dropped``); the residual keeps
them, so a converged Newton iteration still solves the same step.
"""
import taichi as ti

from ..forces.capsules import closest_curvature, reg_squared
from ..forces.excluded_volume import pair_members

PAIRS_PER_BEAD = 3
"""Capacity per bead: a bead of a coil touches ~2 others, of a dense pile up to 6 (3 pairs)."""

MAX_PAIRS = 1500
"""Cap of the dense m x m system (its LU costs m^3 / 3: ~1e9 flops at the cap). Only the steps that
solve a whole pile (settling's audits) come near it: 600 overflowed at 66 L_g of a thin string's
100 L_g feed, and its Newton iterations then failed (benchmarks/results/coil_solver_levers.md)."""


NEAR = 640
"""Beads along the chain within which a pair's term goes into the band (implicit._pair_term): a
chain of up to NEAR + 1 beads has every pair there (no Woodbury term, no store: ``capacity``), a longer one keeps the
farther ones in the Woodbury store. A coil's pairs are its loops' contacts with the loops below
(40-50 beads a loop in the coiling study): in the band, each row's envelope reaches its farthest
pair and the LU costs ~ that reach times the moving rows between, while each Woodbury term is a
banded solve through every row. The thin string's 100 L_g feed (N = 602): 312 s of stepping at
640, 611 s at 128, 1,110 s at 64 (benchmarks/results/coil_solver_levers.md sections 12-13).
The band then costs 8 D (2 D NEAR + 1) bytes a bead: 92 kB in 3D."""


def near(N: int) -> int:
    """The band's reach for self-contact pairs in a chain of N beads."""
    return min(NEAR, N - 1)


BLOCK = 16
"""Pivots per panel of the blocked LU of S (factor). On an m = 550 LU here (Taichi's advanced
optimisation off, as runtime.init sets it): 8 took 1.4x less time than one pivot at a time, 16
1.5-2.1x, 32 1.65x; at m = 1200 16 took 2.65x less, 32 2.3x (benchmarks/results/
coil_solver_levers.md section 11)."""

CURVATURE_MIN = 0.1
"""A segment pair's closest-point term enters the Newton matrix once it is this fraction of the
pair's normal term k_ex: between parallel segments it is ~2 / REG^2 = 800 k_ex times the overlap
over d (h2 ~ 1 / (2 l^2), |w|^2 ~ 4 d^2), between crossing ones ~ the overlap over d."""


def capacity(N: int) -> int:
    """The Woodbury terms a chain of N beads can keep: none where every pair is a band term
    (N - 1 <= NEAR; one slot, a field cannot be empty)."""
    return min(PAIRS_PER_BEAD * N, MAX_PAIRS) if N - 1 > near(N) else 1


def store_bytes(N: int, dim: int) -> int:
    """The bytes of one rod's Woodbury store, Z (m x N dim) and the LU S (m x m), and of the band
    widened to NEAR beads (its envelope's bounds included), float64."""
    M = capacity(N)
    return 8 * M * (N * dim + M) + 8 * N * dim * (2 * dim * near(N) + 1)


@ti.data_oriented
class ContactJacobian:
    def __init__(self, model, state, term, moves):
        """term: the excluded-volume Term (its pair list, term.pairs(), and term.geometry);
        moves: the solver's ti.func (r, bead) -> 1 if it moves the bead."""
        R, N, D = model.R, model.N, model.dim
        self.model, self.state = model, state
        self.nl = term.pairs()
        self.geometry = term.geometry
        self.members, self.member = pair_members(model)
        self.l2 = reg_squared(model.sigma)
        self.moves = moves
        self.capacity = capacity(N)
        M = self.capacity
        self.p_i = ti.field(ti.i32, shape=(R, M))
        self.p_j = ti.field(ti.i32, shape=(R, M))
        self.col = ti.field(ti.types.vector(D, ti.f64), shape=(R, M, self.members))   # v_p on each bead
        self.k = ti.field(ti.f64, shape=(R, M))                        # its stiffness
        self.m = ti.field(ti.i32, shape=R)                             # terms in the matrix
        self.wanted = ti.field(ti.i32, shape=R)                        # terms offered to it
        self.sig = ti.field(ti.i64, shape=R)                           # checksum of the pairs in contact
        self.dropped = ti.field(ti.i32, shape=R)                       # most terms left out
        self.Z = ti.field(ti.f64, shape=(R, M, N * D))                 # A^-1 u_p
        self.S = ti.field(ti.f64, shape=(R, M, M))                     # LU of I + V^T Z
        self.piv = ti.field(ti.i32, shape=(R, M))
        self.w = ti.field(ti.f64, shape=(R, M))
        self.y = ti.field(ti.f64, shape=(R, 1, N * D))                 # a copy of b, for V^T b

    @ti.func
    def bead(self, i, j, q):
        """The q-th bead of the pair (i, j) (pair_members' order; it does not depend on s, t)."""
        bead, _ = self.member(i, j, 0.0, 0.0, q)
        return bead

    @ti.func
    def moving(self, r, i, j) -> ti.i32:
        """1 if a bead of the pair (i, j) moves."""
        hit = 0
        for q in range(self.members):
            if self.moves(r, self.bead(i, j, q)):
                hit = 1
        return hit

    @ti.func
    def touching(self, r, k):
        """(in contact with a moving bead, g, delta, s, t) of listed pair k."""
        i, j = self.nl.pair_i[r, k], self.nl.pair_j[r, k]
        g, delta, s, t = self.geometry(r, i, j)
        hit = ti.cast(g < 2.0 * self.model.sigma, ti.i32) * self.moving(r, i, j)
        return hit, g, delta, s, t

    @ti.func
    def newest(self, r, since) -> ti.i32:
        """The newest bead of a listed pair in contact with a moving bead, or bead ``since`` if it
        is newer (the geometry only of the pairs that reach beyond it)."""
        newest = since
        for k in range(self.nl.n_pairs[r]):
            i, j = self.nl.pair_i[r, k], self.nl.pair_j[r, k]
            last = i
            for q in range(self.members):
                last = ti.max(last, self.bead(i, j, q))
            if last > newest:
                hit, _g, _d, _s, _t = self.touching(r, k)
                if hit:
                    newest = last
        return newest

    @ti.func
    def _pair_hash(self, i, j) -> ti.i64:
        """A term of the checksum of a set of pairs (a sum over them: order-free)."""
        h = ti.cast(1 + i * self.model.N + j, ti.i64)
        return h * h * ti.i64(2654435761) + h

    @ti.func
    def changed(self, r) -> ti.i32:
        """1 if the pairs in contact are no longer those of the last Jacobian (their checksum)."""
        nl = self.nl
        nl.update(r)
        sig = ti.cast(0, ti.i64)
        for k in range(nl.n_pairs[r]):
            hit, _g, _d, _s, _t = self.touching(r, k)
            if hit:
                sig += self._pair_hash(nl.pair_i[r, k], nl.pair_j[r, k])
        return ti.cast(sig != self.sig[r], ti.i32)

    @ti.func
    def begin(self, r):
        """A new Jacobian: the pair list brought up to date, no terms kept yet; its checksum is
        summed by enter as the caller goes through the pairs."""
        self.nl.update(r)
        self.m[r] = 0
        self.wanted[r] = 0
        self.sig[r] = 0

    @ti.func
    def enter(self, r, k):
        """touching(r, k) in a new Jacobian's pass over the listed pairs: a pair in contact
        counts in the checksum it is made for."""
        hit, g, delta, s, t = self.touching(r, k)
        if hit:
            self.sig[r] += self._pair_hash(self.nl.pair_i[r, k], self.nl.pair_j[r, k])
        return hit, g, delta, s, t

    @ti.func
    def column(self, i, j, s, t, c):
        """v (x) c of the pair (i, j) with parameters s, t: members x D, row q on member q."""
        out = ti.Matrix.zero(ti.f64, self.members, self.model.dim)
        for q in ti.static(range(self.members)):
            _, weight = self.member(i, j, s, t, q)
            for a in ti.static(range(self.model.dim)):
                out[q, a] = weight * c[a]
        return out

    @ti.func
    def curvature(self, r, i, j, g, delta, s, t):
        """(w, k): the Newton term k w w^T of a segment pair in contact for its closest points'
        slide, k = k_ex (2 sigma - g) / g h2 (the h2 w2 w2^T of forces/capsules.closest_curvature,
        both parameters inside (0, 1)), or k = 0 where that is below CURVATURE_MIN of the pair's
        normal term k_ex c c^T (crossing segments): the other parts, of the size of the
        overlap, are left to the modified Newton iteration."""
        x = ti.static(self.state.x)
        _w1, _h1, w, h = closest_curvature(x[r, i], x[r, i + 1], x[r, j], x[r, j + 1], s, t, delta, self.l2)
        k = self.model.k_ex * (2.0 * self.model.sigma - g) / g * h
        size = 0.0
        for q in ti.static(range(self.members)):
            size += w[q, :].norm_sqr()
        if k * size < CURVATURE_MIN * self.model.k_ex:
            k = 0.0
        return w, k

    @ti.func
    def keep(self, r, i, j, col, k):
        """Keep the term k col col^T of the pair (i, j) (col: members x D, as ``column``)."""
        m = self.m[r]
        if m < self.capacity:
            self.p_i[r, m], self.p_j[r, m], self.k[r, m] = i, j, k
            for q in range(self.members):
                self.col[r, m, q] = col[q, :]
            self.m[r] = m + 1
        self.wanted[r] += 1
        self.dropped[r] = ti.max(self.dropped[r], self.wanted[r] - self.capacity)

    @ti.func
    def load_column(self, r, p, b: ti.template()):
        """b <- k_p v_p (the caller applies P: zeroes the rows that carry no force); returns the
        beads lo .. hi - 1 that hold its nonzero rows."""
        D = ti.static(self.model.dim)
        for k in range(self.state.start(r) * D, self.state.extent(r) * D):
            b[r, k] = 0.0
        i, j = self.p_i[r, p], self.p_j[r, p]
        lo, hi = self.model.N, 0
        for q in ti.static(range(self.members)):
            bead = self.bead(i, j, q)
            lo, hi = ti.min(lo, bead), ti.max(hi, bead + 1)
            for a in ti.static(range(D)):
                b[r, bead * D + a] += self.k[r, p] * self.col[r, p, q][a]
        return lo, hi

    @ti.func
    def store_column(self, r, p, b: ti.template()):
        for k in range(self.state.start(r) * self.model.dim, self.state.extent(r) * self.model.dim):
            self.Z[r, p, k] = b[r, k]

    @ti.func
    def _v_dot(self, r, p, y: ti.template(), q) -> ti.f64:
        """v_p . (row q of y)."""
        D = ti.static(self.model.dim)
        i, j = self.p_i[r, p], self.p_j[r, p]
        out = 0.0
        for e in ti.static(range(self.members)):
            bead = self.bead(i, j, e)
            for a in ti.static(range(D)):
                out += self.col[r, p, e][a] * y[r, q, bead * D + a]
        return out

    @ti.func
    def factor(self, r):
        """S = I + V^T Z and its LU factors with partial pivoting, in place, BLOCK pivots at a
        time (the same pivots and factors as one at a time, to rounding): the panel's columns
        first, then its rows of U, then one rank-BLOCK update of the rest (_update)."""
        m = self.m[r]
        for p in range(m):
            for q in range(m):
                self.S[r, p, q] = self._v_dot(r, p, self.Z, q) + (1.0 if p == q else 0.0)
        for kb in range((m + BLOCK - 1) // BLOCK):
            k0 = kb * BLOCK
            k1 = ti.min(k0 + BLOCK, m)
            for k in range(k0, k1):
                self._pivot(r, k, m)
                for i in range(k + 1, m):
                    l = self.S[r, i, k] / self.S[r, k, k]
                    self.S[r, i, k] = l
                    for j in range(k + 1, k1):
                        self.S[r, i, j] -= l * self.S[r, k, j]
            for k in range(k0 + 1, k1):
                for e in range(k0, k):
                    l = self.S[r, k, e]
                    for j in range(k1, m):
                        self.S[r, k, j] -= l * self.S[r, e, j]
            for i in range(k1, m):                          # none after the last (short) panel
                self._update(r, i, k0, m)

    @ti.func
    def _pivot(self, r, k, m):
        """Partial pivoting: swap row k with the row below it of the largest |S[., k]|."""
        best, piv = ti.abs(self.S[r, k, k]), k
        for i in range(k + 1, m):
            if ti.abs(self.S[r, i, k]) > best:
                best, piv = ti.abs(self.S[r, i, k]), i
        self.piv[r, k] = piv
        if piv != k:
            for j in range(m):
                self.S[r, k, j], self.S[r, piv, j] = self.S[r, piv, j], self.S[r, k, j]

    @ti.func
    def _update(self, r, i, k0, m):
        """Row i of S -= its multipliers l_e (columns k0 + e) times rows k0 + e of U, e < BLOCK, on
        the columns after the panel: four at a time, each S entry loaded and stored once for
        4 BLOCK multiply-adds."""
        k1 = k0 + BLOCK
        ls = ti.Vector([self.S[r, i, k0 + e] for e in ti.static(range(BLOCK))])
        quads = (m - k1) // 4
        for q in range(quads):
            j = k1 + 4 * q
            a = ti.Vector([self.S[r, i, j + c] for c in ti.static(range(4))])
            for e in ti.static(range(BLOCK)):
                for c in ti.static(range(4)):
                    a[c] -= ls[e] * self.S[r, k0 + e, j + c]
            for c in ti.static(range(4)):
                self.S[r, i, j + c] = a[c]
        for j in range(k1 + 4 * quads, m):
            s = self.S[r, i, j]
            for e in ti.static(range(BLOCK)):
                s -= ls[e] * self.S[r, k0 + e, j]
            self.S[r, i, j] = s

    @ti.func
    def correct(self, r, b: ti.template()):
        """b <- b - Z S^-1 V^T b, for b = A^-1 (the residual): the solve with the contacts."""
        D = ti.static(self.model.dim)
        m = self.m[r]
        for k in range(self.state.start(r) * D, self.state.extent(r) * D):
            self.y[r, 0, k] = b[r, k]
        for p in range(m):
            self.w[r, p] = self._v_dot(r, p, self.y, 0)
        for k in range(m):                                  # every row swap, then L, then U
            q = self.piv[r, k]
            if q != k:
                self.w[r, k], self.w[r, q] = self.w[r, q], self.w[r, k]
        for k in range(m):
            for i in range(k + 1, m):
                self.w[r, i] -= self.S[r, i, k] * self.w[r, k]
        for kk in range(m):
            k = m - 1 - kk
            s = self.w[r, k]
            for j in range(k + 1, m):
                s -= self.S[r, k, j] * self.w[r, j]
            self.w[r, k] = s / self.S[r, k, k]
        for p in range(m):
            for k in range(self.state.start(r) * D, self.state.extent(r) * D):
                b[r, k] -= self.Z[r, p, k] * self.w[r, p]
