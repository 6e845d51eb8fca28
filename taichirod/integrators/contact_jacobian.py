"""Self-contact (SM Eq. 4) in the Newton matrix of the implicit integrator, by the Woodbury identity.

A pair (i, j) in contact, r = |r_i - r_j| < 2 sigma, n = (r_i - r_j) / r, adds k_ex n n^T to
the blocks ii and jj of dG/dx and -k_ex n n^T to ij and ji (the geometric part
k_ex (r - 2 sigma) / r (I - n n^T), small while the overlaps are, is left to the modified
Newton iteration). Each pair is one rank-one term u_p v_p^T, v_p = (e_i - e_j) (x) n and
u_p = k_ex P v_p, P keeping the rows that carry forces (not the stuck in-plane rows, not the
prescribed beads), far off the chain's band. With A the banded part (its LU in place):

    (A + U V^T)^-1 b = y - Z (I + V^T Z)^-1 V^T y,   y = A^-1 b,  Z = A^-1 U,

m banded solves and one dense m x m LU (partial pivoting) per Jacobian, m the pairs in
contact. Pairs beyond the capacity are left out of the matrix (counted in ``dropped``); the
residual keeps them, so a converged Newton iteration still solves the same step.
"""
import taichi as ti

PAIRS_PER_BEAD = 3
"""Capacity per bead: a bead of a coil touches ~2 others, of a dense pile up to 6 (3 pairs)."""

MAX_PAIRS = 600
"""Cap of the dense m x m system (its LU costs m^3 / 3: ~7e7 flops at the cap)."""


@ti.data_oriented
class ContactJacobian:
    def __init__(self, model, state, pairs):
        """pairs: the NeighbourList of the excluded-volume term (its Term.pairs())."""
        R, N, D = model.R, model.N, model.dim
        self.model, self.state = model, state
        self.nl = pairs
        self.capacity = min(PAIRS_PER_BEAD * N, MAX_PAIRS)
        M = self.capacity
        self.p_i = ti.field(ti.i32, shape=(R, M))
        self.p_j = ti.field(ti.i32, shape=(R, M))
        self.n = ti.field(ti.types.vector(D, ti.f64), shape=(R, M))   # contact normals
        self.m = ti.field(ti.i32, shape=R)                             # pairs in the matrix
        self.sig = ti.field(ti.i64, shape=R)                           # checksum of the pairs at the collect
        self.dropped = ti.field(ti.i32, shape=R)                       # most pairs left out
        self.Z = ti.field(ti.f64, shape=(R, M, N * D))                 # A^-1 u_p
        self.S = ti.field(ti.f64, shape=(R, M, M))                     # LU of I + V^T Z
        self.piv = ti.field(ti.i32, shape=(R, M))
        self.w = ti.field(ti.f64, shape=(R, M))

    @ti.func
    def _touching(self, r, nf, k) -> ti.i32:
        """1 if listed pair k is in contact and has a free bead."""
        x, d0 = ti.static(self.state.x, 2.0 * self.model.sigma)
        i, j = self.nl.pair_i[r, k], self.nl.pair_j[r, k]
        return ti.cast((i < nf or j < nf) and (x[r, i] - x[r, j]).norm_sqr() < d0 * d0, ti.i32)

    @ti.func
    def _pair_hash(self, i, j) -> ti.i64:
        """A term of the checksum of a set of pairs (a sum over them: order-free)."""
        h = ti.cast(1 + i * self.model.N + j, ti.i64)
        return h * h * ti.i64(2654435761) + h

    @ti.func
    def changed(self, r, nf) -> ti.i32:
        """1 if the pairs in contact are no longer those of the last collect."""
        nl = self.nl
        nl.update(r)
        sig = ti.cast(0, ti.i64)
        for k in range(nl.n_pairs[r]):
            if self._touching(r, nf, k):
                sig += self._pair_hash(nl.pair_i[r, k], nl.pair_j[r, k])
        return ti.cast(sig != self.sig[r], ti.i32)

    @ti.func
    def collect(self, r, nf) -> ti.i32:
        """The pairs in contact with at least one free bead; returns their number m."""
        x = ti.static(self.state.x)
        nl = self.nl
        nl.update(r)
        sig = ti.cast(0, ti.i64)
        m = 0
        for k in range(nl.n_pairs[r]):
            if self._touching(r, nf, k):
                i, j = nl.pair_i[r, k], nl.pair_j[r, k]
                sig += self._pair_hash(i, j)
                d = x[r, i] - x[r, j]
                if m < self.capacity:
                    self.p_i[r, m], self.p_j[r, m] = i, j
                    self.n[r, m] = d / d.norm()
                m += 1
        self.sig[r] = sig
        self.dropped[r] = ti.max(self.dropped[r], m - self.capacity)
        self.m[r] = ti.min(m, self.capacity)
        return self.m[r]

    @ti.func
    def load_column(self, r, p, b: ti.template()):
        """b <- k_ex v_p (the caller applies P: zeroes the rows that carry no force)."""
        D, k_ex = ti.static(self.model.dim, self.model.k_ex)
        for k in range(self.state.extent(r) * D):
            b[r, k] = 0.0
        i, j = self.p_i[r, p], self.p_j[r, p]
        for a in ti.static(range(D)):
            b[r, i * D + a] = k_ex * self.n[r, p][a]
            b[r, j * D + a] = -k_ex * self.n[r, p][a]

    @ti.func
    def store_column(self, r, p, b: ti.template()):
        for k in range(self.state.extent(r) * self.model.dim):
            self.Z[r, p, k] = b[r, k]

    @ti.func
    def _v_dot(self, r, p, y: ti.template(), q) -> ti.f64:
        """v_p . (row q of y): n_p . (y_i - y_j)."""
        D = ti.static(self.model.dim)
        i, j = self.p_i[r, p], self.p_j[r, p]
        s = 0.0
        for a in ti.static(range(D)):
            s += self.n[r, p][a] * (y[r, q, i * D + a] - y[r, q, j * D + a])
        return s

    @ti.func
    def factor(self, r):
        """S = I + V^T Z and its LU factors with partial pivoting, in place."""
        m = self.m[r]
        for p in range(m):
            for q in range(m):
                self.S[r, p, q] = self._v_dot(r, p, self.Z, q) + (1.0 if p == q else 0.0)
        for k in range(m):
            best, piv = ti.abs(self.S[r, k, k]), k
            for i in range(k + 1, m):
                if ti.abs(self.S[r, i, k]) > best:
                    best, piv = ti.abs(self.S[r, i, k]), i
            self.piv[r, k] = piv
            if piv != k:
                for j in range(m):
                    self.S[r, k, j], self.S[r, piv, j] = self.S[r, piv, j], self.S[r, k, j]
            for i in range(k + 1, m):
                l = self.S[r, i, k] / self.S[r, k, k]
                self.S[r, i, k] = l
                for j in range(k + 1, m):
                    self.S[r, i, j] -= l * self.S[r, k, j]

    @ti.func
    def correct(self, r, b: ti.template()):
        """b <- b - Z S^-1 V^T b, for b = A^-1 (the residual): the solve with the contacts."""
        D = ti.static(self.model.dim)
        m = self.m[r]
        for p in range(m):
            i, j = self.p_i[r, p], self.p_j[r, p]
            s = 0.0
            for a in ti.static(range(D)):
                s += self.n[r, p][a] * (b[r, i * D + a] - b[r, j * D + a])
            self.w[r, p] = s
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
        n = self.state.extent(r) * D
        for p in range(m):
            for k in range(n):
                b[r, k] -= self.Z[r, p, k] * self.w[r, p]
