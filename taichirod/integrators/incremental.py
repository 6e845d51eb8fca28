"""Incremental energy minimisation: each step of dt (a feed increment u dt) is the minimum

    x_{n+1} = argmin Phi,   Phi(x) = U(x) + drag gamma |x - x_n|^2 / (2 dt)
                                     + sum_i c_i (sqrt(|x_i - x_i^n|_t^2 + eps^2) - eps),

U the energy of stretch, bend, excluded volume, gravity and the LJ wall (SM Eqs. 2-8), |.|_t the
in-plane part, c_i = mu_i N_i: Coulomb-Amontons friction (SM Eq. 9) as its rate-independent
dissipation potential, eps a creep length that smooths its kink at rest; with self_contact.mu,
the same dissipation on the relative slip of each self-contact pair (pair_friction.py), with its
own creep length eps_self.
grad Phi = 0 is gamma drag (x - x_n) / dt = F(x) + friction: drag = 1 is backward Euler of
SM Eq. 1, drag = 0 the quasi-static limit Q = m g / (gamma u) -> inf (every step an energy
minimum), drag = q sets Q / q. A bead at rest feels up to mu N (it holds while |T~| <= mu N);
one sliding, mu_k N against its motion, which is along T~. SM Eq. 9 picks mu_i at the step's end
(_update_friction): mu_k once a bead breaks loose under mu, back to mu once it slides slower
than (mu - mu_k) N / (drag gamma) (then |T~| <= mu N), and then mu for the rest of the step: the
explicit rule would chatter there, the bead slides on the threshold mu N. N_i and mu_i come
from the step's start; ``passes`` > 1 re-solves a step while they change.
Newton on the banded Hessian plus the contact pairs (implicit.py, contact_jacobian.py; the band
factored as L D L^T from its lower triangle, ``symmetric``), with a Levenberg-Marquardt shift where the Hessian is indefinite and a step down the unstable mode at
a saddle (a buckling column: Phi is descended past it, not solved onto it), and an Armijo line
search on Phi. A step whose minimisation fails is halved. The Hessian's factors are kept from
iteration to iteration and from step to step (modified Newton) while each Newton step is less
than RATE of the one before and the line search takes it whole; with kept factors a minimum is
accepted once two successive steps show that rate, so what is left is below the last step,
the test of full Newton. No bead moves by more than MAX_MOVE of the contact diameter in one
Newton step (nor in the first guess), so a slender string cannot step through another. The coil
laid long ago rests out of the Newton system (settle.py).
"""
import math

import taichi as ti

from ..forces import build_terms, compose
from ..forces.substrate import lj_normal
from ..friction import FREE, SLIP, STICK
from . import CREEP_LENGTH, SELF_CREEP_LENGTH, threads
from .implicit import BackwardEuler, Count, Step
from .pair_friction import PairFriction
from .settle import CREEP, Settling

SLID = 1e-3          # a bead slid when its friction reached (1 - SLID) c_i: |u_t| > ~22 eps
MAX_NEWTON = 60      # Newton iterations per step before it is halved
STEP_TOL = 1e-7      # Newton stops when no bead moves more than this [b0] (1e-9: no closer, 3x the iterations)
SHIFT_FLOOR = 1e-8   # smallest Levenberg-Marquardt shift, relative to the largest diagonal
INCREMENT = 0.025    # default step: u dt = INCREMENT b0 (benchmarks/bench_coiling.py)
RELAG = 0.1          # a change of c_i that asks for another pass, relative to c_i
ESCAPE = 1e-2        # the largest move off a saddle, down its unstable mode [b0]
RATE = 0.5           # kept factors are refreshed once a Newton step is not RATE of the last
MAX_MOVE = 0.25      # the largest move of a bead in one Newton step, of the contact diameter 2 sigma
SLIP_LENGTH = (1.0 - SLID) / math.sqrt(1.0 - (1.0 - SLID) ** 2)   # |u| / eps where friction reaches (1 - SLID) c


@ti.data_oriented
class IncrementalMinimisation(BackwardEuler):
    name = "incremental"
    pair_friction = True
    symmetric = True        # the Hessian of Phi
    restarts = False        # its increments are not error-controlled: nothing to restart

    def __init__(self, model, state, dt: float | None = None, drag: float = 1.0, eps: float = CREEP_LENGTH,
                 eps_self: float = SELF_CREEP_LENGTH, passes: int = 1, settle: bool = True,
                 horizon: float | None = None):
        """dt: the step [2 b0 / u] (default u dt = INCREMENT b0); drag: the factor on gamma
        (0: quasi-static); eps: the creep length on the substrate, eps_self between string and
        string, fractions of b0; passes: minimisations per step while the friction coefficients
        change (1: they follow SM Eq. 9 one step late); settle: beads at rest leave the Newton
        system (settle.py); horizon: the coil laid more than this [L_g] before the touchdown
        rests for good (settle.py; None: none does)."""
        if model.terms.v_th:
            raise ValueError("substrate.v_th: the incremental integrator has no velocity threshold "
                             "(its friction is rate-independent); use implicit or ab2")
        if not (drag >= 0.0 and math.isfinite(drag)):
            raise ValueError(f"integrator.drag: must be a finite number >= 0, got {drag}")
        for key, value in (("eps", eps), ("eps_self", eps_self)):
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"integrator.{key}: must be a finite number > 0, got {value}")
        if horizon is not None and not (horizon > 0.0 and math.isfinite(horizon)):
            raise ValueError(f"integrator.horizon: must be a finite number > 0 [L_g], got {horizon}")
        if horizon is not None and not settle:
            raise ValueError("integrator.horizon: buries the settled coil, so it needs integrator.settle = true")
        if not (isinstance(passes, int) and passes >= 1):
            raise ValueError(f"integrator.passes: must be an integer >= 1, got {passes}")
        super().__init__(model, state)
        self.passes = passes
        R, N, D = model.R, model.N, model.dim
        self.drag, self.eps, self.eps_self = float(drag), float(eps) * model.b0, float(eps_self) * model.b0
        self.increment = INCREMENT * model.b0 / model.u if dt is None else float(dt)
        terms = build_terms(model, state).values()
        _, self._internal_energy = compose(model, state, [t for t in terms if t.kind in ("elastic", "field")])
        _, self._wall_energy = compose(model, state, [t for t in terms if t.kind == "wall"])
        self.c = ti.field(ti.f64, shape=(R, N))            # c_i = mu_i N_i^n
        self.kinetic = ti.field(ti.i32, shape=(R, N))       # 1: mu_k (sliding), 0: mu (stuck)
        self.held = ti.field(ti.i32, shape=(R, N))          # 1: back to mu in this step, kept there
        self.g = ti.field(ti.f64, shape=(R, N * D))         # -grad Phi at the iterate
        self.xo = ti.field(ti.types.vector(D, ti.f64), shape=(R, N))  # the iterate before the line search
        self.shift = ti.field(ti.f64, shape=R)              # Levenberg-Marquardt shift
        self.top = ti.field(ti.f64, shape=R)                # largest diagonal of the last Hessian
        self.stale = ti.field(ti.i32, shape=R)              # 1: the factors held must be refreshed
        self.factored_dt = ti.field(ti.f64, shape=R)        # the step they were factored for
        self.factored_n = ti.field(ti.i32, shape=R)         # and the free beads
        self.factored_lo = ti.field(ti.i32, shape=R)        # and the first moving one
        self.stale.fill(1)
        self.h.fill(self.increment)
        self.settle = settle
        self.settling = Settling(model, state, self._slipped, self._touchdown, horizon)
        self.creep = CREEP * self.eps                          # settle.py's slip per step,
        self.creep_self = CREEP * self.eps_self                # and between strings
        self.max_move = MAX_MOVE * 2.0 * model.sigma if model.terms.self_contact else math.inf
        self.has_pair_friction = model.terms.self_friction and model.terms.self_contact
        self.pairs = (PairFriction(model, state, self.contact, self.xn, self.eps_self, SLIP_LENGTH * self.eps_self)
                      if self.has_pair_friction else None)

    def default_dt(self) -> float:
        return self.increment

    def stats(self) -> dict:
        """BackwardEuler.stats() and, per rod, the settled coil (``audits``: steps solved for the
        whole string, ``woken``: resting beads they woke, ``slept``: bead-steps asleep,
        ``resting``: the beads 0 .. n_rest - 1 at rest now, ``buried``: those of them beyond the
        horizon) and
        ``friction_pairs_dropped`` (pairs beyond the capacity of the friction between string
        and string)."""
        out = super().stats()
        out["audits"] = self.settling.audits.to_numpy().tolist()
        out["woken"] = self.settling.woken.to_numpy().tolist()
        out["slept"] = self.settling.slept.to_numpy().tolist()
        out["resting"] = self.state.n_rest.to_numpy().tolist()
        out["buried"] = self.settling.buried.to_numpy().tolist()
        out["friction_pairs_dropped"] = (self.pairs.dropped.to_numpy().tolist()
                                         if self.has_pair_friction else [0] * self.model.R)
        return out

    @property
    def step_floor(self) -> float:
        """A step halved below this has collapsed: the run stops (1e-9 of the increment)."""
        return 1e-9 * self.increment

    # ------------------------------------------------------------------ kernels
    @ti.func
    def _phi(self, r, dt) -> ti.f64:
        """Phi at the current positions; 1e300 with a free bead in the wall (or NaN)."""
        x, n_free = ti.static(self.state.x, self.state.n_free)
        floor = ti.static(0.2 * self.model.sigma if self.model.terms.substrate else -1e300)
        e = self._internal_energy(r) + self._wall_energy(r)
        if ti.static(self.has_pair_friction):
            e += self.pairs.energy(r)
        k = 0.5 * self.drag * self.model.gamma / dt
        bad = 0
        for i in range(self.state.first(r), n_free[r]):
            d = x[r, i] - self.xn[r, i]
            e += k * d.norm_sqr()
            d[1] = 0.0
            e += self.c[r, i] * (ti.sqrt(d.norm_sqr() + self.eps ** 2) - self.eps)
            if not (x[r, i][1] > floor):
                bad = 1
        if bad:
            e = 1e300
        return e

    @ti.func
    def _gradient(self, r, dt):
        """g = b = -grad Phi (the prescribed beads' rows 0)."""
        x, n_free = ti.static(self.state.x, self.state.n_free)
        D, y_c = ti.static(self.model.dim, self.model.y_c)
        eps, sig = ti.static(self.model.eps_LJ, self.model.sigma)
        k = self.drag * self.model.gamma / dt
        self._save_internal(r)
        for i in range(self.state.start(r), self.state.extent(r)):
            d = x[r, i] - self.xn[r, i]
            fi = self.f_int[r, i] - k * d
            if self._moves(r, i):
                if ti.static(self.model.terms.substrate):
                    if x[r, i][1] < y_c:
                        fi[1] += lj_normal(x[r, i][1], eps, sig)
                d[1] = 0.0
                fi -= self.c[r, i] / ti.sqrt(d.norm_sqr() + self.eps ** 2) * d
            for a in ti.static(range(D)):
                self.b[r, i * D + a] = 0.0
                if self._moves(r, i):
                    self.b[r, i * D + a] = fi[a]
        if ti.static(self.has_pair_friction):
            self.pairs.gradient(r, self.b)
        for row in range(self.state.start(r) * D, self.state.extent(r) * D):
            self.g[r, row] = self.b[r, row]

    @ti.func
    def _hessian(self, r, dt):
        """A = the Hessian of Phi (+ the shift), factored; the contact pairs by Woodbury."""
        x, n_free = ti.static(self.state.x, self.state.n_free)
        D, W = ti.static(self.model.dim, self.W)
        self._band(r, self.drag * self.model.gamma / dt + self.shift[r])
        for i in range(self.state.first(r), n_free[r]):
            if self.c[r, i] > 0.0:                         # the friction's curvature
                d = x[r, i] - self.xn[r, i]
                d[1] = 0.0
                s2 = d.norm_sqr() + self.eps ** 2
                cs = self.c[r, i] / ti.sqrt(s2)
                for a in ti.static(self.tangential):
                    for bb in ti.static(self.tangential):
                        self.A[r, i * D + a, bb - a + W] += cs * ((1.0 if a == bb else 0.0) - d[a] * d[bb] / s2)
        top = 0.0
        for k in range(self.state.first(r) * D, self.state.extent(r) * D):
            top = ti.max(top, self.A[r, k, W])
        self.top[r] = top
        self._factor_all(r)

    @ti.func
    def _asleep(self, r, i) -> ti.i32:
        asleep = 0
        if ti.static(self.settle):
            asleep = self.settling.asleep(r, i)
        return asleep

    @ti.func
    def _friction_terms(self, r):
        """The Hessian of the friction between string and string, as pair terms."""
        if ti.static(self.has_pair_friction):
            pf = self.pairs
            for p in range(pf.m[r]):
                along, k_along, across, k_across = pf.curvature(r, p)
                i, j, s, t = pf.p_i[r, p], pf.p_j[r, p], pf.p_s[r, p], pf.p_t[r, p]
                self._pair_term(r, i, j, self.contact.column(i, j, s, t, along), k_along)
                if ti.static(self.model.dim == 3):
                    self._pair_term(r, i, j, self.contact.column(i, j, s, t, across), k_across)

    @ti.func
    def _fresh(self, r, dt) -> ti.i32:
        """Factor the Hessian afresh where the kept factors are stale, made for another step,
        other moving beads, or other contacts, or shifted; returns 1 if it did."""
        n_free = ti.static(self.state.n_free)
        fresh = ti.cast(self.stale[r] or self.shift[r] > 0.0 or self.factored_dt[r] != dt
                        or self.factored_n[r] != n_free[r] or self.factored_lo[r] != self.state.first(r),
                        ti.i32)
        if fresh == 0:                                     # (the pairs are collected afresh anyway)
            fresh = self._contacts_changed(r)
        if fresh:
            self.counts[r, Count.HESSIANS] += 1
            again = 1
            while again:
                self._hessian(r, dt)                       # (its contact columns use b)
                again = self.negative[r]
                if again:                                  # indefinite: shift until it is not
                    self.counts[r, Count.SHIFTED] += 1
                    self.shift[r] = ti.max(10.0 * self.shift[r], SHIFT_FLOOR * self.top[r])
            self.stale[r] = 0
            self.factored_dt[r] = dt
            self.factored_n[r] = n_free[r]
            self.factored_lo[r] = self.state.first(r)
        return fresh

    @ti.func
    def _move(self, r, alpha):
        """x = xo + alpha b on the moving beads."""
        x, D = ti.static(self.state.x, self.model.dim)
        for i in range(self.state.first(r), self.state.n_free[r]):
            if self._moves(r, i):
                for a in ti.static(range(D)):
                    x[r, i][a] = self.xo[r, i][a] + alpha * self.b[r, i * D + a]

    @ti.func
    def _line_search(self, r, dt, phi, slope, alpha):
        """Armijo on Phi along b from xo, from alpha down: (found, alpha, Phi there)."""
        found = 0
        while found == 0 and alpha > 1e-12:
            self._move(r, alpha)
            trial = self._phi(r, dt)
            if trial <= phi + 1e-4 * alpha * ti.min(slope, 0.0):
                found = 1
                phi = trial
            else:
                alpha *= 0.5
        if found == 0:
            self._restore(r)
        return found, alpha, phi

    @ti.func
    def _restore(self, r):
        """x = xo on the moving beads."""
        for i in range(self.state.first(r), self.state.n_free[r]):
            self.state.x[r, i] = self.xo[r, i]

    @ti.func
    def _minimise(self, r, dt) -> ti.i32:
        """Newton from the predictor to a minimum of Phi; returns 1 once it has one."""
        x, n_free = ti.static(self.state.x, self.state.n_free)
        D, b0 = ti.static(self.model.dim, self.model.b0)
        lo = self.state.first(r)
        self.shift[r] = 0.0
        phi = self._phi(r, dt)
        done, it, last = 0, 0, 0.0
        while it < MAX_NEWTON and done == 0:
            it += 1
            fresh = self._fresh(r, dt)
            self._gradient(r, dt)
            self._solve(r)                                 # b = the Newton direction
            slope, step = 0.0, 0.0
            for k in range(lo * D, n_free[r] * D):
                slope -= self.g[r, k] * self.b[r, k]       # grad Phi . direction
                step = ti.max(step, ti.abs(self.b[r, k]))
            for i in range(lo, n_free[r]):
                self.xo[r, i] = x[r, i]
            if step <= STEP_TOL * b0 and self.shift[r] == 0.0:
                self._move(r, 1.0)                         # small: take it as it is
                if fresh or (last > 0.0 and step <= RATE * last):
                    done = 1                               # converged (kept factors: what is left
                elif last > 0.0:                           # is below step RATE / (1 - RATE))
                    self.stale[r] = 1                      # slow: refresh
                last = step
            elif self.shift[r] > 0.0 and step <= 1e3 * STEP_TOL * b0:   # a saddle (a straight column):
                self.counts[r, Count.ESCAPED] += 1         # leave it down its unstable mode
                if self._escape(r, dt, phi) == 0:
                    it = MAX_NEWTON
                phi = self._phi(r, dt)
            else:
                found, alpha, phi = self._line_search(r, dt, phi, slope, ti.min(1.0, self.max_move / step))
                if found == 0:
                    if fresh == 0:
                        self.stale[r] = 1                  # kept factors gave no descent: refresh
                    elif step <= 1e3 * STEP_TOL * b0:
                        done = 1                           # Phi's round-off: at the minimum
                    else:
                        it = MAX_NEWTON                    # no descent: the step is halved
                elif alpha < 1.0 or (fresh == 0 and last > 0.0 and step > RATE * last):
                    self.stale[r] = 1                      # converging slowly: refresh
                last = step
                self.shift[r] *= 0.1
                if self.shift[r] < SHIFT_FLOOR * self.top[r]:
                    self.shift[r] = 0.0
        self.counts[r, Count.NEWTON] += it
        return done

    @ti.func
    def _escape(self, r, dt, phi) -> ti.i32:
        """Step down the most negative mode of the Hessian, found by inverse iteration with the
        shifted factors (positive definite: their lowest mode is it); returns 1 if Phi fell."""
        x, n_free = ti.static(self.state.x, self.state.n_free)
        D, b0 = ti.static(self.model.dim, self.model.b0)
        lo, n, rows = self.state.first(r) * D, n_free[r] * D, self.state.extent(r) * D
        for k in range(lo, rows):                          # a fixed start with every component
            self.b[r, k] = ((k * 7919) % 13 - 6.0) / 6.0 + 1.0 / (k + 1.0)
        for _ in range(4):
            self._mask(r)
            self._solve(r)
            top = 0.0
            for k in range(lo, n):
                top = ti.max(top, ti.abs(self.b[r, k]))
            for k in range(lo, rows):
                self.b[r, k] = self.b[r, k] / top if k < n else 0.0
        along = 0.0
        for k in range(lo, n):
            along += self.g[r, k] * self.b[r, k]
        size = ESCAPE * b0 if along >= 0.0 else -ESCAPE * b0   # down the force, if it has a say
        for i in range(self.state.first(r), n_free[r]):
            self.xo[r, i] = x[r, i]
        fell = 0
        alpha = 1.0
        while fell == 0 and alpha > 1e-6:
            self._move(r, alpha * size)
            if self._phi(r, dt) < phi:
                fell = 1
            else:
                alpha *= 0.5
        if fell == 0:
            self._restore(r)
        return fell

    @ti.func
    def _lag(self, r):
        """c_i = mu_i N_i^n at the step's start (mu_k for the beads that slid)."""
        for i in range(self.state.start(r), self.state.extent(r)):
            self.c[r, i] = 0.0
            if self.state.first(r) <= i < self.state.n_free[r]:
                self.c[r, i] = self._coefficient(r, self.xn[r, i][1], self.kinetic[r, i])

    @ti.func
    def _normal(self, y) -> ti.f64:
        """The LJ wall's normal force N on a bead at height y (0 above y_c, or no substrate)."""
        n = 0.0
        if ti.static(self.model.terms.substrate):
            if y < self.model.y_c:
                n = lj_normal(y, self.model.eps_LJ, self.model.sigma)
        return n

    @ti.func
    def _coefficient(self, r, y, kinetic) -> ti.f64:
        """c = mu N(y), mu_k N(y) for a sliding bead (kinetic = 1)."""
        mu = self.state.mu[r]
        if kinetic:
            mu = self.state.mu_k[r]
        c = 0.0
        n = self._normal(y)
        if n > 0.0:
            c = mu * n
        return c

    @ti.func
    def _update_friction(self, r, dt) -> ti.i32:
        """SM Eq. 9 at the step's end: c_i = mu_i N_i(x_{n+1}), mu_i = mu_k for a bead that
        slides (|T~| > mu N: it broke loose under mu, or it slides under mu_k faster than
        (mu - mu_k) N / (drag gamma)), mu for one at rest. Returns how many beads changed
        their mode, landed, or whose c_i moved by more than RELAG of itself."""
        x = ti.static(self.state.x)
        gamma = self.drag * self.model.gamma
        mu, mu_k = self.state.mu[r], self.state.mu_k[r]
        changed = 0
        for i in range(self.state.first(r), self.state.n_free[r]):
            n_i = self._normal(x[r, i][1])
            kinetic = 0
            if n_i > 0.0 and self.c[r, i] > 0.0:
                sliding = self._friction(r, i).norm() > (1.0 - SLID) * self.c[r, i]
                if self.kinetic[r, i] == 0:
                    kinetic = ti.cast(sliding and self.held[r, i] == 0, ti.i32)
                else:
                    d = x[r, i] - self.xn[r, i]
                    d[1] = 0.0
                    kinetic = ti.cast(sliding and gamma * d.norm() / dt > (mu - mu_k) * n_i, ti.i32)
                    self.held[r, i] = 1 - kinetic          # for the rest of the step: the explicit
                                                           # rule would chatter, it slides on mu N
            c = self._coefficient(r, x[r, i][1], kinetic)
            if kinetic != self.kinetic[r, i] or ti.abs(c - self.c[r, i]) > RELAG * c:
                changed += 1
            self.kinetic[r, i] = kinetic
            self.c[r, i] = c
        return changed

    @ti.func
    def _slipped(self, r, i) -> ti.i32:
        """1 if bead i moved by more than CREEP eps in the step from xn on the substrate (slid:
        its friction above c / sqrt(1 + 1 / CREEP^2); or lifted, its normal force falling), or
        slipped by more than CREEP eps_self against another string (settle.py)."""
        d = self.state.x[r, i] - self.xn[r, i]
        slipped = ti.cast(self.c[r, i] > 0.0 and d.norm() > self.creep, ti.i32)
        if ti.static(self.has_pair_friction):
            slipped |= self.pairs.slipped[r, i]
        return slipped

    @ti.func
    def _touchdown(self, r) -> ti.i32:
        """The newest free bead on the substrate (below y_c) or touching the string (-1: none)."""
        newest = -1
        if ti.static(self.model.terms.substrate):
            i = self.state.n_free[r] - 1                   # from the feed point down the chain
            while i >= self.state.first(r) and newest < 0:
                if self.state.x[r, i][1] < self.model.y_c:
                    newest = i
                i -= 1
        if ti.static(self.has_contact):
            newest = self.contact.newest(r, newest)
        return newest

    @ti.func
    def _friction(self, r, i):
        """The friction force of bead i in the last step, -c u / sqrt(|u|^2 + eps^2)."""
        d = self.state.x[r, i] - self.xn[r, i]
        d[1] = 0.0
        return -self.c[r, i] / ti.sqrt(d.norm_sqr() + self.eps ** 2) * d

    @ti.func
    def _publish(self, r):
        """f_s = (the friction of the last step, N); modes: SLIP for the beads that slid."""
        x, f = ti.static(self.state.x, self.state.f)
        eps, sig, y_c = ti.static(self.model.eps_LJ, self.model.sigma, self.model.y_c)
        self._save_internal(r)
        for i in range(self.state.extent(r)):
            fs = ti.Vector.zero(ti.f64, self.model.dim)
            m = FREE
            y = x[r, i][1]
            if ti.static(self.model.terms.substrate):
                if i < self.state.n_free[r] and y < y_c:
                    fs = self._friction(r, i)
                    fs[1] = lj_normal(y, eps, sig)
                    m = STICK
                    if self.kinetic[r, i]:
                        m = SLIP
            self.state.f_s[r, i] = fs
            f[r, i] = self.f_int[r, i] + fs
            self.state.friction[r, i] = m

    @ti.func
    def _predict(self, r, dt, clamp_v):
        """The step's start and first guess x_n + dt v (no bead in the wall, none moved by
        more than max_move: a slender string is not guessed through another)."""
        x, n_free = ti.static(self.state.x, self.state.n_free)
        sig = ti.static(self.model.sigma)
        self._start_step(r, dt, clamp_v)
        longest = 0.0
        for i in range(self.state.first(r), n_free[r]):
            self.held[r, i] = 0
            if self._asleep(r, i):                         # held: no first guess, no velocity
                x[r, i] = self.xn[r, i]
                self.state.v[r, i] = ti.Vector.zero(ti.f64, self.model.dim)
            if ti.static(self.model.terms.substrate):
                if x[r, i][1] < 0.9 * sig:                 # no first guess in the wall
                    x[r, i][1] = self.xn[r, i][1]
            longest = ti.max(longest, (x[r, i] - self.xn[r, i]).norm())
        if longest > self.max_move:
            for i in range(self.state.first(r), n_free[r]):
                x[r, i] = self.xn[r, i] + self.max_move / longest * (x[r, i] - self.xn[r, i])

    @ti.func
    def _solve_step(self, r, dt) -> ti.i32:
        """Minimise Phi, with up to ``passes`` minimisations while the friction coefficients
        change; returns the Step."""
        # One call site of _minimise: Taichi inlines every call, and two sites made the kernel's
        # preparation 1.4x as long. _update_friction runs after every minimisation and once more
        # after the chatter verdict, as it did as the right operand of this loop's `and`, which
        # Taichi does not short-circuit.
        ok, passes, again, going = Step.FAILED, 0, 1, 1
        while going:
            if again:
                ok = self._minimise(r, dt)                  # Step.SOLVED (1) or FAILED (0)
                passes += 1
                again = 0
            changed = self._update_friction(r, dt)
            if ok == Step.SOLVED and changed > 0:
                if passes == self.passes:                   # taken as it is
                    if ti.static(self.passes > 1):
                        self.counts[r, Count.CHATTER] += 1
                    ok = Step.CHATTER
                else:
                    again = 1
            else:
                going = 0
        self.counts[r, Count.PASSES] += passes
        return ok

    @ti.func
    def _accept(self, r, dt, clamp_v):
        x, v = ti.static(self.state.x, self.state.v)
        for i in range(self.state.first(r), self.state.n_free[r]):
            v[r, i] = (x[r, i] - self.xn[r, i]) / dt
        if ti.static(self.settle):
            if ti.static(self.has_pair_friction):
                self.pairs.mark(r, self.creep_self)
            self.settling.after(r, self.xn)
        self.state.release(r, clamp_v)
        self.longest[r] = ti.max(self.longest[r], dt)
        if dt < self.h[r]:
            self.counts[r, Count.TRUNCATED] += 1
        self.h[r] = ti.min(self.increment, 2.0 * ti.max(self.h[r], dt))
        self.counts[r, Count.ACCEPTED] += 1

    @ti.func
    def _reject(self, r, dt) -> ti.i32:
        """Back to the step's start with half the step; returns 1 if it collapsed."""
        self.counts[r, Count.REJECTED_NEWTON] += 1
        self.cause[r] = Count.REJECTED_NEWTON
        self.culprit[r] = -1
        for i in range(self.state.first(r), self.model.N):
            self.state.x[r, i] = self.xn[r, i]
        if ti.static(self.settle):
            self.settling.failed(r)
        self.h[r] = 0.5 * dt
        collapsed = 0
        if self.h[r] < self.step_floor:                     # the step size collapsed
            self.stalled[r] = 1
            collapsed = 1
        return collapsed

    @ti.kernel
    def _advance(self, duration: ti.f64, clamp_v: ti.f64, attempts: ti.i32) -> ti.i32:
        unfinished = 0
        for k in range(ti.static(threads.iterations(self.state.x.shape[0]))):
            if threads.holds(k):
                r = k // threads.SPREAD
                t = self.elapsed[r]
                tried = 0
                while t < duration * (1.0 - 1e-12) and tried < attempts:
                    tried += 1
                    dt = ti.min(self.h[r], duration - t)
                    if ti.static(self.settle):
                        self.settling.before(r)
                    if ti.static(self.has_pair_friction):
                        self.pairs.lag(r, dt)                   # at x_n, before the first guess
                    self._predict(r, dt, clamp_v)
                    self._lag(r)
                    if self._solve_step(r, dt) != Step.FAILED:
                        t += dt
                        self._accept(r, dt, clamp_v)
                    elif self._reject(r, dt):
                        t = duration
                self.elapsed[r] = t
                if t < duration * (1.0 - 1e-12):
                    unfinished += 1
        return unfinished
