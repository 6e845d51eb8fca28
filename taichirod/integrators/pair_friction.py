"""Friction between string and string in the incremental potential: IPC's lagged friction
(Li et al. 2020, "Incremental Potential Contact", Sec. 5). Each self-contact pair in contact at
the step's start, with its weights w_k (forces/excluded_volume.py), unit normal n and normal
force N = k_ex (2 sigma - g) taken there, adds the dissipation

    D_p = c_p (sqrt(|u_p|^2 + eps^2) - eps),   u_p = (1 - n n^T) sum_k w_k (x_k - x_k^n),

u_p the relative slip of its contact points over the step, c_p = mu N (mu_k for a pair whose
contact points slid in the last step, |u| > slid), eps the solver's creep length: Coulomb-
Amontons friction, SM Eq. (9), on the relative motion, rate-independent as the substrate's.
grad D_p = c_p u_p / s on bead k times w_k (s = sqrt(|u_p|^2 + eps^2)); its Hessian
c_p / s (P - u u^T / s^2), P = 1 - n n^T, enters the Newton matrix as rank-one terms along u
(c eps^2 / s^3) and, in 3D, along n x u (c / s).
"""
import taichi as ti

from .contact_jacobian import PAIRS_PER_BEAD


@ti.data_oriented
class PairFriction:
    def __init__(self, model, state, contact, xn, eps: float, slid: float):
        """contact: the ContactJacobian (the pair list, geometry and weights); xn: the solver's
        positions at the step's start; eps: the creep length; slid: the slip over a step beyond
        which a pair slides (kinetic friction in the next step) [2 b0]."""
        R, N, D = model.R, model.N, model.dim
        self.model, self.state, self.contact, self.xn = model, state, contact, xn
        self.eps, self.slid = eps, slid
        self.capacity = PAIRS_PER_BEAD * N
        M = self.capacity
        self.p_i = ti.field(ti.i32, shape=(R, M))
        self.p_j = ti.field(ti.i32, shape=(R, M))
        self.p_s = ti.field(ti.f64, shape=(R, M))
        self.p_t = ti.field(ti.f64, shape=(R, M))
        self.n = ti.field(ti.types.vector(D, ti.f64), shape=(R, M))   # unit normal, lagged
        self.c = ti.field(ti.f64, shape=(R, M))                        # mu N, lagged
        self.m = ti.field(ti.i32, shape=R)                             # pairs with friction
        self.dropped = ti.field(ti.i32, shape=R)                       # most pairs beyond capacity
        self.slipped = ti.field(ti.i32, shape=(R, N))                  # 1: a pair of the bead slipped (mark)

    @ti.func
    def _relative(self, r, i, j, s, t, y: ti.template(), yn: ti.template()):
        """sum_k w_k (y_k - yn_k) over the pair's beads."""
        out = ti.Vector.zero(ti.f64, self.model.dim)
        for q in range(self.contact.members):
            bead, weight = self.contact.member(i, j, s, t, q)
            out += weight * (y[r, bead] - yn[r, bead])
        return out

    @ti.func
    def lag(self, r, dt):
        """The pairs in contact at the step's start (positions x = x_n) with a moving bead, and
        their c = mu N (mu_k if their contact points slid in the last step, velocities v)."""
        x, v = ti.static(self.state.x, self.state.v)
        k_ex, d0 = ti.static(self.model.k_ex, 2.0 * self.model.sigma)
        nl = self.contact.nl
        nl.update(r)
        m, wanted = 0, 0
        for k in range(nl.n_pairs[r]):
            hit, g, delta, s, t = self.contact.touching(r, k)
            if hit:
                wanted += 1
                if m < self.capacity:
                    i, j = nl.pair_i[r, k], nl.pair_j[r, k]
                    n = delta.normalized()
                    w = ti.Vector.zero(ti.f64, self.model.dim)
                    for q in range(self.contact.members):
                        bead, weight = self.contact.member(i, j, s, t, q)
                        w += weight * v[r, bead]
                    w -= w.dot(n) * n
                    mu = self.state.mu_self[r]
                    if w.norm() * dt > self.slid:
                        mu = self.state.mu_k_self[r]
                    self.p_i[r, m], self.p_j[r, m] = i, j
                    self.p_s[r, m], self.p_t[r, m] = s, t
                    self.n[r, m] = n
                    self.c[r, m] = mu * k_ex * (d0 - g)
                    m += 1
        self.m[r] = m
        self.dropped[r] = ti.max(self.dropped[r], wanted - self.capacity)

    @ti.func
    def slip(self, r, p):
        """u_p: the tangential slip of pair p's contact points over the step so far."""
        x = ti.static(self.state.x)
        u = self._relative(r, self.p_i[r, p], self.p_j[r, p], self.p_s[r, p], self.p_t[r, p],
                           x, self.xn)
        n = self.n[r, p]
        return u - u.dot(n) * n

    @ti.func
    def mark(self, r, creep):
        """slipped = 1 on the beads of the pairs whose contact points slipped by more than creep
        in the step, 0 on the others."""
        for i in range(self.model.N):
            self.slipped[r, i] = 0
        for p in range(self.m[r]):
            if self.slip(r, p).norm() > creep:
                for q in range(self.contact.members):
                    bead, weight = self.contact.member(self.p_i[r, p], self.p_j[r, p], self.p_s[r, p],
                                                       self.p_t[r, p], q)
                    if weight != 0.0:
                        self.slipped[r, bead] = 1

    @ti.func
    def energy(self, r) -> ti.f64:
        e = 0.0
        for p in range(self.m[r]):
            u = self.slip(r, p)
            e += self.c[r, p] * (ti.sqrt(u.norm_sqr() + self.eps ** 2) - self.eps)
        return e

    @ti.func
    def gradient(self, r, b: ti.template()):
        """b -= grad D on the rows of moving beads (b = -grad Phi)."""
        D = ti.static(self.model.dim)
        for p in range(self.m[r]):
            u = self.slip(r, p)
            g = self.c[r, p] / ti.sqrt(u.norm_sqr() + self.eps ** 2) * u
            i, j, s, t = self.p_i[r, p], self.p_j[r, p], self.p_s[r, p], self.p_t[r, p]
            for q in range(self.contact.members):
                bead, weight = self.contact.member(i, j, s, t, q)
                if self.contact.moves(r, bead):
                    for a in ti.static(range(D)):
                        b[r, bead * D + a] -= weight * g[a]

    @ti.func
    def curvature(self, r, p):
        """The Hessian of D_p as two rank-one terms (direction, stiffness) x 2: along the slip
        (c eps^2 / s^3) and across it in the tangent plane (c / s; none in 2D)."""
        D = ti.static(self.model.dim)
        n, c = self.n[r, p], self.c[r, p]
        u = self.slip(r, p)
        s = ti.sqrt(u.norm_sqr() + self.eps ** 2)
        along = ti.Vector.zero(ti.f64, D)
        across = ti.Vector.zero(ti.f64, D)
        if ti.static(D == 2):
            along = ti.Vector([-n[1], n[0]])
        else:
            if u.norm() > 0.0:
                along = u.normalized()
            else:                                           # at rest: any tangent basis
                e = ti.Vector([1.0, 0.0, 0.0])
                if ti.abs(n[0]) > 0.9:
                    e = ti.Vector([0.0, 1.0, 0.0])
                along = n.cross(e).normalized()
            across = n.cross(along)
        return along, c * self.eps ** 2 / s ** 3, across, c / s
