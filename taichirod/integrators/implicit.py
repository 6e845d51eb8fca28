"""Adaptive backward Euler for gamma dr/dt = F(r) (SM Eq. 1), not bound by the explicit step.

gamma (r_{n+1} - r_n) / dt = F(r_{n+1}), solved by (modified) Newton on the banded Jacobian:
stretch and bend enter it by coloured finite differences (a bead's force depends on beads
i-2..i+2, so beads five apart are perturbed together), the LJ wall analytically, the
self-contact pairs within contact_jacobian.NEAR beads along the chain into the band too (stored
that wide where the model has self-contact, and factored within its envelope: each row from its
first nonzero, where the LU's fill stays, George & Liu 1981, ch. 4, over the moving beads' rows
only, a bead at rest coupling to none), the pairs farther apart as
rank-one terms by the Woodbury identity (contact_jacobian.py). The chain's band is kept between
solves (KEEP, _reform: CVODE's simplified Newton), the rest of the matrix is formed anew at each. Friction (SM Eq. 9) is an active set at the new state: a
stuck bead keeps its in-plane position while |T~| <= mu N, a slipping one feels
-mu_k N T~/|T~| while |T~| > mu N (its direction T~/|T~| taken at the end of the step
before: in 3D one step late); the step is re-solved until the set is consistent. With a
velocity threshold (substrate.v_th, SM "On the modeling of kinetic friction") a touching or
slipping bead may stick only while its in-plane speed over the step is below v_th (AB2's rule,
the last step's speed, in the limit dt -> 0); a bead sliding on the threshold (below) stays
there, as AB2's chatter does while its slipping steps, at (mu - mu_k) N / gamma, are slower
than v_th (faster, AB2 chatters in wider stick-slip cycles, which this does not model). Where
neither holds (stuck, |T~| > mu N; slipping, |T~| <= mu N: the explicit rule chatters), the
bead slides on the threshold, |T~| = mu N, the limit of that chatter (a Filippov sliding mode,
along the direction of T~ where it entered it), for the rest of the step (after a rejected
step those beads restart by the explicit rule). A set still inconsistent after 8 passes is
taken as it is once dt <= CHATTER dt_cap (8.5e-5 for the paper's chain, ~400 AB2 steps): the
explicit rule chatters on that scale too.
Step size: the local error e = (I - dt J)^-1 (r_{n+1} - r_n - dt v_n) / 2 (v_n the last
step's velocity; the stiff filter, see _error) is held below tol L; a step whose Newton matrix
has a non-positive pivot (an unstable mode faster than 1/dt, which backward Euler would damp)
is rejected, and dt <= dt_cap keeps the slower buckling modes growing. ``stats()`` counts every
outcome by its ``Count`` name.
"""
import math
from enum import IntEnum

import taichi as ti

from ..errors import SimulationError
from ..forces import build_terms, compose
from ..forces.substrate import coulomb, lj_normal, lj_stiffness, tangential
from ..friction import FREE, SLIP, STICK, THRESHOLD
from . import threads
from . import contact_jacobian
from .contact_jacobian import ContactJacobian
from .friction_events import NONE, FrictionEvents

CHATTER = 1e-2   # an inconsistent friction set is taken at dt <= CHATTER dt_cap
NEWTON_TOL = 1e-8  # Newton stops when no bead moves more than this [b0]
SET_TOL = 1e-9     # slack of the friction-set checks: relative on mu N, absolute on v [u]
QUANTUM = 1e-5   # the time unit in which the simulation loop hands out durations [2 b0 / u]
MAX_PASSES = 8   # friction-set passes per attempt
REFRESH = 4      # modified Newton: the Jacobian is refreshed every REFRESH iterations
KEEP = 16        # the chain's finite-difference band is kept for up to KEEP solves (_reform),
SLOW = 0.25      # and refreshed once a Newton step with it is not SLOW of the one before
ENTERED = 1 << 8  # visited[r, i]: bits 0-3 the modes tried this step, this bit: entered THRESHOLD
TRIED = ENTERED - 1
FLOOR = 1e-7     # the step floor, a fraction of the fastest time scale (step_floor)
LAUNCH_WORK = 1_000_000  # sweeps x beads per kernel launch (~0.1 s: Ctrl-C is seen soon): a sweep
#                          is a Newton iteration or a stage of the Jacobian (_newton_iteration)
NO_REFRESH, REFRESHED, REFORM = -1, -2, -3   # refresh[r], besides the next stage of the refresh
IDLE, SOLVING, CHATTERING, SOLVED, CHATTERED, ENDING = range(6)
"""stage[r], where a rod is in its attempt: between attempts; in a Newton solve of a pass of the
friction set, or in the solve after the set changed; one of those solves has ended (its set is
checked next); the attempt has ended (its step is accepted or rejected next)."""


class Step(IntEnum):
    """The outcome of one attempt at a step (_after_solve; the incremental solver's too)."""
    FAILED = 0                # Newton failed, or the friction set did not settle
    SOLVED = 1                # solved with a consistent friction set
    CHATTER = 2               # solved with the last, unsettled set (dt <= CHATTER dt_cap)


class Count(IntEnum):
    """What the step control did, per rod (``BackwardEuler.stats()``, by these names)."""
    ACCEPTED = 0
    REJECTED_ERROR = 1        # the local error estimate was above tol L
    REJECTED_NEWTON = 2       # Newton did not converge (or put a bead into the wall)
    REJECTED_FRICTION = 3     # the friction set did not settle in MAX_PASSES passes
    REJECTED_UNSTABLE = 4     # dt > 1 / (the growth rate of an unstable mode): see _advance
    NEWTON = 5                # Newton iterations, all attempts
    PASSES = 6                # friction-set passes, all attempts
    CHATTER = 7               # accepted with an unsettled set at dt <= CHATTER dt_cap
    TRUNCATED = 8             # accepted steps cut short by the end of an advance window
    ERROR_AT_SUBSTRATE = 9    # REJECTED_ERROR whose worst bead touches the substrate
    ERROR_AT_FEED = 10        # REJECTED_ERROR whose worst bead is one of the 3 newest free
    SHIFTED = 11              # incremental.py: Hessians shifted (Levenberg-Marquardt), indefinite
    ESCAPED = 12              # incremental.py: moves off a saddle down its unstable mode
    HESSIANS = 13             # incremental.py: Hessians factored (modified Newton keeps them)
    REJECTED_EVENT = 14       # a bead switched between sticking and sliding beyond event_tol into the step
    EVENTS = 15               # accepted steps holding such switches (within event_tol of their start)
    EVENT_STEPS = 16          # attempts spent on them: REJECTED_EVENT, the approaches, EVENTS
    BANDS = 17                # the chain's band by finite differences (a refresh)
    REFORMED = 18             # Newton matrices formed from the kept band instead (_reform)


@ti.data_oriented
class BackwardEuler:
    name = "implicit"
    restarts = True         # the step restarts from dt_init where the clamp's speed jumps (advance)
    launch_work = 30_000    # incremental.py: step attempts x beads per kernel launch (~0.1 s)
    pair_friction = False   # friction between string and string: the incremental solver's only
    symmetric = False       # a symmetric Newton matrix (a Hessian): factored as L D L^T (_crout)

    def __init__(self, model, state, tol: float = 1e-5, dt_init: float | None = None,
                 dt_cap: float | None = None, max_newton: int = 12, event_tol: float = 0.0):
        if model.terms.self_friction and not self.pair_friction:
            raise ValueError(f"self_contact.mu: the {self.name} integrator has no friction between "
                             f"string and string; use incremental or ab2, or self_contact.mu = 0")
        self.model, self.state = model, state
        R, N, D = model.R, model.N, model.dim
        # the substrate's reach (a bead below it touches) and the height below which a Newton
        # iterate is in its wall; without the substrate no bead touches, none is in a wall
        self.y_c = model.y_c if model.terms.substrate else -math.inf
        self.in_wall = 0.2 * model.sigma if model.terms.substrate else -math.inf
        terms = build_terms(model, state)
        internal = [t for t in terms.values() if t.kind in ("elastic", "field")]
        local = [t for t in internal if t.jacobian == "fd"]
        self.reach = max(t.reach for t in local)            # a bead's force: beads i +- reach
        self.w = D * (self.reach + 1) - 1                   # the chain's half bandwidth in DOFs
        self._analytic = [t.jacobian for t in terms.values() if callable(t.jacobian)]
        pairs = [t for t in terms.values() if t.jacobian == "pairs"]
        self.near = max(self.reach, contact_jacobian.near(N)) if pairs else self.reach   # _pair_term
        self.W = D * (self.near + 1) - 1                    # the band's stored half width
        self.tangential = tuple(a for a in range(D) if a != 1)
        vec = ti.types.vector(D, ti.f64)
        self.A = ti.field(ti.f64, shape=(R, N * D, 2 * self.W + 1))   # banded Jacobian, A[r, k, j - k + W]
        self.env_lo = ti.field(ti.i32, shape=(R, N * D))    # row k's first stored column (_factor)
        self.env_hi = ti.field(ti.i32, shape=(R, N * D))    # and its last, fill included
        self.order = ti.field(ti.i32, shape=(R, 2, N * D))     # the rows factored, by group (_order)
        self.rank = ti.field(ti.i32, shape=(R, 2, N * D + 1))  # a group's rows before row k
        self.n_rows = ti.field(ti.i32, shape=(R, 2))           # how many
        self.b = ti.field(ti.f64, shape=(R, N * D))                    # -residual, then the update
        self.xn = ti.field(vec, shape=(R, N))               # positions at the step's start
        self.xs = ti.field(vec, shape=(R, N))               # the iterate, saved around perturbations
        self.f_int = ti.field(vec, shape=(R, N))            # internal + gravity force at the iterate
        self.f_loc = ti.field(vec, shape=(R, N))            # stretch + bend at the iterate
        self.slip_dir = ti.field(vec, shape=(R, N))         # T~ / |T~| of a slipping bead
        self.mode = ti.field(ti.i32, shape=(R, N))          # FREE / STICK / SLIP / THRESHOLD
        self.visited = ti.field(ti.i32, shape=(R, N))       # bit mask of the modes tried this step
        self.stalled = ti.field(ti.i32, shape=R)            # 1: the step size collapsed
        self.elapsed = ti.field(ti.f64, shape=R)            # time advanced in the current window
        self.cause = ti.field(ti.i32, shape=R)              # the Count of the last rejection
        self.culprit = ti.field(ti.i32, shape=R)            # its worst bead (error), else -1
        self.negative = ti.field(ti.i32, shape=R)           # non-positive pivots of the last band LU
        self.longest = ti.field(ti.f64, shape=R)            # the longest step accepted
        self.cut = ti.field(ti.i32, shape=R)                # 1: the last attempt was rejected
        self.h = ti.field(ti.f64, shape=R)                  # the next step size per rod
        self.counts = ti.field(ti.i64, shape=(R, len(Count)))  # by Count
        self.stage = ti.field(ti.i32, shape=R)              # IDLE, SOLVING, ..., ENDING
        self.solved = ti.field(ti.i32, shape=R)             # the solve's end: 0 failed, 1 converged
        self.verdict = ti.field(ti.i32, shape=R)            # the attempt's Step, once it ended
        self.failure = ti.field(ti.i32, shape=R)            # and its Count if it FAILED
        self.trial = ti.field(ti.f64, shape=R)              # the step of the attempt in progress
        self.iters = ti.field(ti.i32, shape=R)              # Newton iterations of the solve in progress
        self.passes = ti.field(ti.i32, shape=R)             # friction-set passes of the attempt
        self.refresh = ti.field(ti.i32, shape=R)            # the Jacobian's next stage, NO_REFRESH, REFRESHED
        self.refresh.fill(NO_REFRESH)
        self.J = ti.field(ti.f64, shape=(R, N * D, 2 * self.w + 1))   # the band kept (_reform)
        self.kept_dt = ti.field(ti.f64, shape=R)            # its diagonal's dt
        self.kept_for = ti.field(ti.i32, shape=(R, 2))      # its (first, n_free); first -1: none
        self.age = ti.field(ti.i32, shape=R)                # solves since it was computed
        self.last_step = ti.field(ti.f64, shape=R)          # the last Newton step's largest move
        self.kept_for.fill(-1)
        self.jacobian_stages = (2 * self.reach + 1) * D + 2  # _jacobian_stage
        self._internal, _ = compose(model, state, internal)
        self._local, _ = compose(model, state, local)
        self.has_contact = bool(pairs)
        self.contact = ContactJacobian(model, state, pairs[0], self._moves) if pairs else None
        tau_b = (model.gamma / model.b0) * model.L**4 / model.EI   # bending time of the strip
        self.tol = tol
        self.dt_cap = tau_b / 400.0 if dt_cap is None else dt_cap
        self.dt_init = self.dt_cap * 1e-3 if dt_init is None else dt_init
        self.h.fill(self.dt_init)
        self.drive = ti.field(ti.f64, shape=())             # the clamp's speed in the last window
        self.drive[None] = math.nan
        self.max_newton = max_newton
        self.events = FrictionEvents(R, N, event_tol)       # > 0: switches located [2 b0 / u]

    def dt_max(self) -> float:
        return math.inf                                     # no stability bound

    @property
    def step_floor(self) -> float:
        """A step below this has collapsed: the run stops [2 b0 / u]. FLOOR of the fastest time
        scale, the explicit bound 1 / rate_max (or of dt_cap, if shorter): dt_cap grows as L^4,
        and 1e-12 of it was above the whole window at N = 1e5."""
        return FLOOR * min(self.dt_cap, 1.0 / self.model.rate_max)

    def default_dt(self) -> float:
        return QUANTUM

    @property
    def max_step(self) -> float:
        """The longest time step accepted so far, over the rods [2 b0 / u]."""
        return float(self.longest.to_numpy().max())

    def stats(self) -> dict:
        """Per rod: every Count by its lower-case name, ``rejected`` (the REJECTED_ ones' sum),
        ``contact_pairs_dropped`` and, with event_tol > 0, ``last_event_t``."""
        c = self.counts.to_numpy()
        out = {k.name.lower(): c[:, k].tolist() for k in Count}
        out["rejected"] = sum(c[:, k] for k in Count if k.name.startswith("REJECTED_")).tolist()
        if self.events.tol > 0.0:                           # the last switch located (NaN: none)
            out["last_event_t"] = self.events.at.to_numpy().tolist()
        out["contact_pairs_dropped"] = (self.contact.dropped.to_numpy().tolist()
                                        if self.has_contact else [0] * self.model.R)
        return out

    # ------------------------------------------------------------------ kernels
    @ti.func
    def _save_internal(self, r):
        self._internal(r)
        for i in range(self.state.extent(r)):
            self.f_int[r, i] = self.state.f[r, i]

    @ti.func
    def _residual(self, r, dt):
        """b = -G(x) for G = gamma (x - x_n)/dt - F(x), with the active set."""
        x, n_free, mode = ti.static(self.state.x, self.state.n_free, self.mode)
        D, gamma = ti.static(self.model.dim, self.model.gamma)
        eps, sig, y_c = ti.static(self.model.eps_LJ, self.model.sigma, self.y_c)
        self._save_internal(r)
        for i in range(self.state.extent(r)):
            for a in ti.static(range(D)):
                self.b[r, i * D + a] = 0.0                 # prescribed: no update
                if i < n_free[r]:
                    self.b[r, i * D + a] = self.f_int[r, i][a] - gamma / dt * (x[r, i][a] - self.xn[r, i][a])
            y = x[r, i][1]
            if i < n_free[r] and y < y_c:                  # the substrate and the active set
                n_i = lj_normal(y, eps, sig)
                self.b[r, i * D + 1] += n_i
                for a in ti.static(self.tangential):
                    k = i * D + a
                    e_a = self.slip_dir[r, i][a]
                    if mode[r, i] == STICK:                # keep the in-plane position
                        self.b[r, k] = -gamma / dt * (x[r, i][a] - self.xn[r, i][a])
                    elif mode[r, i] == SLIP:               # kinetic friction -mu_k N e
                        self.b[r, k] -= self.state.mu_k[r] * n_i * e_a
                    elif mode[r, i] == THRESHOLD:          # T~_a = mu N e_a
                        self.b[r, k] = self.f_int[r, i][a] - self.state.mu[r] * n_i * e_a

    @ti.func
    def _jacobian_stage(self, r, dt, k):
        """Stage k of A = dG/dx, of JACOBIAN_STAGES in all, so that a kernel launch may end
        between two: 0, the band at the iterate (_band_start); 1 .. colours D, one colour of its
        finite differences each; the last, the analytic terms, the active set's rows and the LU
        factors in place."""
        gamma = ti.static(self.model.gamma)
        if k == 0:
            self._band_start(r, gamma / dt)
        elif k < self.jacobian_stages - 1:
            self._band_colour(r, k - 1)
            if k == self.jacobian_stages - 2:
                self._keep(r, dt)
        else:
            self._band_end(r)
            self._active_rows(r, dt)
            self._factor_all(r)

    @ti.func
    def _keep(self, r, dt):
        """Keep the chain's finite-difference band, diag I - dF/dx at dt, for _reform."""
        w, W = ti.static(self.w, self.W)
        for k in range(self.state.start(r) * self.model.dim, self.state.extent(r) * self.model.dim):
            for m in range(2 * w + 1):
                self.J[r, k, m] = self.A[r, k, m - w + W]
        self.kept_dt[r] = dt
        self.kept_for[r, 0], self.kept_for[r, 1] = self.state.first(r), self.state.n_free[r]
        self.age[r] = 0
        self.counts[r, Count.BANDS] += 1

    @ti.func
    def _reformable(self, r) -> ti.i32:
        """1 if the kept band was computed for the same moving beads, fewer than KEEP solves ago."""
        same = self.kept_for[r, 0] == self.state.first(r) and self.kept_for[r, 1] == self.state.n_free[r]
        return ti.cast(same and self.age[r] < KEEP, ti.i32)

    @ti.func
    def _reform(self, r, dt):
        """The chain's band from the kept one instead of its coloured finite differences (a
        simplified Newton, as in CVODE: the chain's stiffness changes slowly between steps), its
        diagonal moved to gamma / dt; the refresh's last stage follows (the analytic terms, the
        active set's rows, the contact pairs and the factors at the iterate)."""
        gamma, D, w, W = ti.static(self.model.gamma, self.model.dim, self.w, self.W)
        shift = gamma / dt - gamma / self.kept_dt[r]
        for i in range(self.state.start(r), self.state.extent(r)):
            for a in ti.static(range(D)):
                k = i * D + a
                self._clear_row(r, k)
                for m in range(2 * w + 1):
                    self.A[r, k, m - w + W] = self.J[r, k, m]
                if self._moves(r, i):
                    self.A[r, k, W] += shift
        self.age[r] += 1
        self.counts[r, Count.REFORMED] += 1

    @ti.func
    def _active_rows(self, r, dt):
        """The rows of the beads on the substrate by their friction mode."""
        x, mode = ti.static(self.state.x, self.mode)
        D, w, W, gamma = ti.static(self.model.dim, self.w, self.W, self.model.gamma)
        eps, sig, y_c = ti.static(self.model.eps_LJ, self.model.sigma, self.y_c)
        for i in range(self.state.n_free[r]):
            y = x[r, i][1]
            if y < y_c:
                ky = i * D + 1
                k_i = lj_stiffness(y, eps, sig)
                for a in ti.static(self.tangential):
                    k = i * D + a
                    e_a = self.slip_dir[r, i][a]
                    if mode[r, i] == STICK:                # (the band holds the chain's terms yet)
                        for m in range(2 * w + 1):
                            self.A[r, k, m - w + W] = 0.0
                        self.A[r, k, W] = gamma / dt
                    elif mode[r, i] == SLIP:
                        self.A[r, k, ky - k + W] -= self.state.mu_k[r] * k_i * e_a
                    elif mode[r, i] == THRESHOLD:
                        self.A[r, k, W] -= gamma / dt
                        self.A[r, k, ky - k + W] -= self.state.mu[r] * k_i * e_a

    @ti.func
    def _band(self, r, diag):
        """A = diag I - dF/dx of the terms: coloured finite differences for those of Jacobian
        "fd" (a bead's force depends on beads i - reach .. i + reach, so beads 2 reach + 1
        apart are perturbed together), then the analytic ones (the LJ wall, on y); the
        prescribed beads' rows are the identity. The contact pairs come after (_factor_all)."""
        self._band_start(r, diag)
        for ca in range(self.jacobian_stages - 2):
            self._band_colour(r, ca)
        self._band_end(r)

    @ti.func
    def _band_start(self, r, diag):
        """The band's diagonal, the forces at the iterate (f_loc) and the iterate (xs)."""
        x, f = ti.static(self.state.x, self.state.f)
        D, W = ti.static(self.model.dim, self.W)
        self._local(r)
        for i in range(self.state.start(r), self.state.extent(r)):
            self.f_loc[r, i] = f[r, i]
            self.xs[r, i] = x[r, i]
            for a in ti.static(range(D)):
                k = i * D + a
                self._clear_row(r, k)
                self.A[r, k, W] = diag if self._moves(r, i) else 1.0

    @ti.func
    def _clear_row(self, r, k):
        """Zero row k where the last factors stored it and over the chain's band; its envelope
        is then the chain's (_pair_term widens it, _factor completes it)."""
        w, W, n = ti.static(self.w, self.W, self.model.N * self.model.dim)
        lo = ti.max(ti.min(self.env_lo[r, k], k - w), k - W, 0)
        hi = ti.min(ti.max(self.env_hi[r, k], k + w), k + W, n - 1)
        for j in range(lo, hi + 1):
            self.A[r, k, j - k + W] = 0.0
        self.env_lo[r, k] = k - w
        self.env_hi[r, k] = k

    @ti.func
    def _band_colour(self, r, ca):
        """The finite differences of colour c = ca // D along axis a = ca % D: the moving beads
        among lo + c, lo + c + colours, ... (lo = first(r)) moved together."""
        x, f, n_free = ti.static(self.state.x, self.state.f, self.state.n_free)
        D, W, reach = ti.static(self.model.dim, self.W, self.reach)
        colours = ti.static(2 * reach + 1)
        nf, lo = n_free[r], self.state.first(r)
        h_fd = 1e-7 * self.model.b0
        c, a = ca // D, ca % D
        n_c = (nf - lo - c + colours - 1) // colours        # beads lo + c, lo + c + colours, ... < nf
        for q in range(n_c):
            if self._moves(r, lo + c + colours * q):
                x[r, lo + c + colours * q][a] = self.xs[r, lo + c + colours * q][a] + h_fd
        self._local(r)
        for q in range(n_c):
            i = lo + c + colours * q
            if self._moves(r, i):
                x[r, i][a] = self.xs[r, i][a]
                for j in range(ti.max(lo, i - reach), ti.min(nf, i + reach + 1)):
                    if self._moves(r, j):
                        for bb in ti.static(range(D)):
                            self.A[r, j * D + bb, i * D + a - (j * D + bb) + W] -= \
                                (f[r, j][bb] - self.f_loc[r, j][bb]) / h_fd

    @ti.func
    def _band_end(self, r):
        """The analytic terms' Jacobians (the LJ wall)."""
        for k in ti.static(range(len(self._analytic))):
            self._analytic[k](r, self.A, self.W)

    @ti.func
    def _factor_all(self, r):
        """The contact pairs' terms (and the incremental solver's friction between them) into the
        band or the Woodbury store, the band's LU factors, then the Woodbury factors
        (contact_jacobian.py)."""
        if ti.static(self.has_contact):
            self.contact.begin(r)
            nl = self.contact.nl
            for k in range(nl.n_pairs[r]):
                hit, g, delta, s, t = self.contact.enter(r, k)
                if hit:
                    i, j = nl.pair_i[r, k], nl.pair_j[r, k]
                    self._pair_term(r, i, j, self.contact.column(i, j, s, t, delta / g), self.model.k_ex)
                    if ti.static(self.model.segments):
                        w, k_w = self.contact.curvature(r, i, j, g, delta, s, t)
                        if k_w > 0.0:
                            self._pair_term(r, i, j, w, k_w)
            self._friction_terms(r)
        self._factor_matrix(r)

    @ti.func
    def _factor_matrix(self, r):
        """The band's LU factors, then the Woodbury factors of the terms kept (contact_jacobian.py)."""
        self._factor(r)
        if ti.static(self.has_contact):
            for p in range(self.contact.m[r]):              # its beads' rows, the rest 0: the
                lo, hi = self.contact.load_column(r, p, self.b)   # mask and the forward sweep
                self._mask_rows(r, lo, hi)                  # start there
                self._solve_band(r, ti.max(lo, self.state.first(r)) * self.model.dim)
                self.contact.store_column(r, p, self.b)
            self.contact.factor(r)

    @ti.func
    def _friction_terms(self, r):
        """The Newton terms of friction between string and string: none here (incremental.py)."""
        pass

    @ti.func
    def _pair_term(self, r, i, j, col, k):
        """Add k col col^T of the pair (i, j) (col: members x D, contact_jacobian.column) to the
        Newton matrix, on the rows that carry forces: into the band where its moving beads lie
        within contact_jacobian.NEAR beads of each other (the lower of each entry's row and column
        widens the envelope of the higher, so that the envelope's structure is symmetric), else
        as a Woodbury term."""
        D, W, near, members = ti.static(self.model.dim, self.W, self.near, self.contact.members)
        lo, hi = self.model.N, -1
        for q in range(members):
            bead = self.contact.bead(i, j, q)
            if col[q, :].norm_sqr() != 0.0 and self._moves(r, bead):
                lo, hi = ti.min(lo, bead), ti.max(hi, bead)
        if hi - lo > near:
            self.contact.keep(r, i, j, col, k)
        elif hi >= 0:
            for q in range(members):
                row = self.contact.bead(i, j, q)
                for e in range(members):
                    c = self.contact.bead(i, j, e)
                    if (self._moves(r, row) and self._moves(r, c) and col[q, :].norm_sqr() != 0.0
                            and col[e, :].norm_sqr() != 0.0):   # (within lo .. hi)
                        for a in ti.static(range(D)):
                            if self._free_row(r, row, a):
                                for bb in ti.static(range(D)):
                                    ka, kb = row * D + a, c * D + bb
                                    self.A[r, ka, kb - ka + W] += k * col[q, a] * col[e, bb]
                                    top = ti.max(ka, kb)
                                    self.env_lo[r, top] = ti.min(self.env_lo[r, top], ti.min(ka, kb))

    @ti.func
    def _contacts_changed(self, r) -> ti.i32:
        """1 if the pairs in contact differ from those in the last Jacobian: their set is not
        smooth (a pair that separates keeps its stiffness in a frozen matrix, one that closes is
        missing), so Newton refreshes the matrix then."""
        changed = 0
        if ti.static(self.has_contact):
            changed = self.contact.changed(r)
        return changed

    @ti.func
    def _asleep(self, r, i) -> ti.i32:
        """1 if bead i rests though beads before it move: none here (incremental.py, settle.py)."""
        return 0

    @ti.func
    def _moves(self, r, i) -> ti.i32:
        """1 if the solver moves bead i: first(r) <= i < n_free, and not asleep."""
        return ti.cast(self.state.first(r) <= i < self.state.n_free[r] and not self._asleep(r, i), ti.i32)

    @ti.func
    def _free_row(self, r, i, a) -> ti.i32:
        """1 if row (bead i, axis a) carries a force: bead i moves and, in the plane, does not
        stick on the substrate."""
        x, mode = ti.static(self.state.x, self.mode)
        return ti.cast(self._moves(r, i) and not (a != 1 and mode[r, i] == STICK
                                                  and x[r, i][1] < self.y_c), ti.i32)

    @ti.func
    def _mask(self, r):
        """Zero the rows of b that carry no force: prescribed and resting beads (those a contact
        term can reach, from start(r)), stuck in-plane DOFs."""
        self._mask_rows(r, self.state.start(r), self.state.extent(r))

    @ti.func
    def _mask_rows(self, r, lo, hi):
        """_mask on the rows of beads lo .. hi - 1."""
        D = ti.static(self.model.dim)
        for i in range(lo, hi):
            for a in ti.static(range(D)):
                if not self._free_row(r, i, a):
                    self.b[r, i * D + a] = 0.0

    @ti.func
    def _factor(self, r):
        """LU without pivoting, in place (the multipliers below the diagonal), within the
        envelope (Crout's order): row k's L from its first nonzero f_k, column k's U from row f_k
        (the structure is symmetric), where the fill stays; each entry an inner product over the
        rows (columns) that both envelopes share, so a pair far apart along the chain costs
        ~ its distance times the chain's band, not the square of its distance. A bead at rest or
        prescribed couples to no other bead: the rows of the moving beads are factored as one
        matrix, and those of each other bead as its own (_order, _crout)."""
        lo, n = self.state.first(r) * self.model.dim, self.state.extent(r) * self.model.dim
        self._envelope(r, lo, n)
        self._order(r, lo, n)
        self.negative[r] = 0
        self._crout(r, 0)
        self._crout(r, 1)

    @ti.func
    def _order(self, r, lo, n):
        """The rows lo .. n - 1 in two groups, each in order: g = 0 the moving beads', g = 1 the
        others'. order[r, g, 0 .. n_rows[r, g] - 1] lists group g; rank[r, g, k] is how many of
        its rows come before row k (lo <= k <= n)."""
        D = ti.static(self.model.dim)
        q0, q1 = 0, 0
        for k in range(lo, n):
            self.rank[r, 0, k], self.rank[r, 1, k] = q0, q1
            if self._moves(r, k // D):
                self.order[r, 0, q0] = k
                q0 += 1
            else:
                self.order[r, 1, q1] = k
                q1 += 1
        self.rank[r, 0, n], self.rank[r, 1, n] = q0, q1
        self.n_rows[r, 0], self.n_rows[r, 1] = q0, q1

    @ti.func
    def _first(self, r, g: ti.template(), k):
        """Row k's first stored column f_k within group g: a bead that does not move (g = 1)
        reaches its own rows only."""
        f = self.env_lo[r, k]
        if ti.static(g == 1):
            f = ti.max(f, k // self.model.dim * self.model.dim)
        return f

    @ti.func
    def _last(self, r, g: ti.template(), k):
        """The last row whose envelope reaches row k, within group g (its own bead for g = 1)."""
        hi = self.env_hi[r, k]
        if ti.static(g == 1):
            hi = ti.min(hi, k // self.model.dim * self.model.dim + self.model.dim - 1)
        return hi

    @ti.func
    def _crout(self, r, g: ti.template()):
        """_factor on the rows of group g (_order), the inner products over that group's rows
        (the others' entries in them are 0). A symmetric matrix has U[k, i] = d_k L[i, k]: only
        L's inner products are taken, from the lower triangle (L D L^T, half the work)."""
        W = ti.static(self.W)
        for q in range(self.n_rows[r, g]):
            k = self.order[r, g, q]
            f_k = self._first(r, g, k)
            piv = self.A[r, k, W]
            for qp in range(self.rank[r, g, f_k], q):
                p = self.order[r, g, qp]
                piv -= self.A[r, k, p - k + W] * self.A[r, p, k - p + W]
            self.A[r, k, W] = piv
            if piv <= 0.0:
                self.negative[r] += 1
            for qi in range(q + 1, self.rank[r, g, self._last(r, g, k) + 1]):
                i = self.order[r, g, qi]
                f_i = self._first(r, g, i)
                if f_i <= k:                                # U[k, i] and L[i, k]
                    u, l = self.A[r, k, i - k + W], self.A[r, i, k - i + W]
                    for qp in range(self.rank[r, g, ti.max(f_i, f_k)], q):
                        p = self.order[r, g, qp]
                        if ti.static(not self.symmetric):
                            u -= self.A[r, k, p - k + W] * self.A[r, p, i - p + W]
                        l -= self.A[r, i, p - i + W] * self.A[r, p, k - p + W]
                    if ti.static(self.symmetric):
                        u = l
                    self.A[r, k, i - k + W] = u
                    self.A[r, i, k - i + W] = l / piv

    @ti.func
    def _envelope(self, r, lo, n):
        """env_lo[k] = f_k (clipped to the moving rows, from lo), env_hi[k] = u_k: the largest j
        with f_j <= k (at least k), a running maximum over k (f_j <= k <=> f_j in lo .. k)."""
        for k in range(lo, n):
            self.env_lo[r, k] = ti.max(self.env_lo[r, k], lo)
            self.env_hi[r, k] = k
        for j in range(lo, n):
            f = self.env_lo[r, j]
            self.env_hi[r, f] = ti.max(self.env_hi[r, f], j)
        for k in range(lo + 1, n):
            self.env_hi[r, k] = ti.max(self.env_hi[r, k], self.env_hi[r, k - 1])

    @ti.func
    def _solve(self, r):
        """b <- J^-1 b: the band's LU factors, then the contacts' correction."""
        self._solve_band(r, self.state.first(r) * self.model.dim)
        if ti.static(self.has_contact):
            self.contact.correct(r, self.b)

    @ti.func
    def _solve_band(self, r, lo):
        """b <- A^-1 b with the LU factors of _factor, b's rows before lo (>= first(r) D) 0: the
        forward sweep starts there; both sweeps within the envelope (L by rows, U by columns),
        each group of rows on its own (_order)."""
        self._sweep(r, 0, lo)
        self._sweep(r, 1, lo)

    @ti.func
    def _sweep(self, r, g: ti.template(), lo):
        """_solve_band on the rows of group g."""
        W = ti.static(self.W)
        m = self.n_rows[r, g]
        for q in range(self.rank[r, g, lo], m):
            k = self.order[r, g, q]
            s = self.b[r, k]
            for qp in range(self.rank[r, g, ti.max(self._first(r, g, k), lo)], q):
                p = self.order[r, g, qp]
                s -= self.A[r, k, p - k + W] * self.b[r, p]
            self.b[r, k] = s
        for qq in range(m):
            q = m - 1 - qq
            k = self.order[r, g, q]
            x = self.b[r, k] / self.A[r, k, W]
            self.b[r, k] = x
            for qp in range(self.rank[r, g, self._first(r, g, k)], q):
                p = self.order[r, g, qp]
                self.b[r, p] -= self.A[r, p, k - p + W] * x

    @ti.func
    def _newton_iteration(self, r, dt) -> ti.i32:
        """One unit of work, about one sweep over the beads, of the (modified) Newton solve in
        progress, iters[r] iterations into it: a stage of the Jacobian's refresh, if one is due
        (refresh[r]: the next stage), else the iteration. Returns the solve's state: -1 going on,
        0 failed (max_newton iterations, or an iterate in the wall or not finite), 1 converged;
        counts the solve's iterations once it has ended."""
        it = self.iters[r]
        solved = -1
        if self.refresh[r] == NO_REFRESH:                  # modified Newton: refresh every
            changed = self._contacts_changed(r)            # REFRESH, and when the contact pairs
            if it == 0 and self._reformable(r) and not changed:   # change; a new solve starts
                self.refresh[r] = REFORM                   # from the kept band
            elif it % REFRESH == 0 or changed:
                self.refresh[r] = 0
            else:
                self.refresh[r] = REFRESHED
        if self.refresh[r] == REFORM:
            self._reform(r, dt)
            self.refresh[r] = self.jacobian_stages - 1     # then the refresh's last stage
        elif self.refresh[r] != REFRESHED:                 # a stage of the Jacobian's refresh
            self._jacobian_stage(r, dt, self.refresh[r])
            self.refresh[r] += 1
            if self.refresh[r] == self.jacobian_stages:
                self.refresh[r] = REFRESHED
        else:
            solved = self._newton_step(r, dt)
        return solved

    @ti.func
    def _newton_step(self, r, dt) -> ti.i32:
        """The iteration proper, once the Jacobian is there (_newton_iteration)."""
        x, n_free = ti.static(self.state.x, self.state.n_free)
        D, b0, floor = ti.static(self.model.dim, self.model.b0, self.in_wall)
        it = self.iters[r]
        self.refresh[r] = NO_REFRESH
        self._residual(r, dt)
        self._solve(r)
        step = 0.0
        sane = 1
        for i in range(n_free[r]):
            for a in ti.static(range(D)):
                d = self.b[r, i * D + a]
                x[r, i][a] += d
                step = ti.max(step, ti.abs(d))
            if not (x[r, i][1] > floor):                   # into the wall, or NaN
                sane = 0
        it += 1
        solved = -1
        if sane == 0:
            it = self.max_newton                           # give up: the step is rejected
            solved = 0
        elif step <= NEWTON_TOL * b0:
            solved = 1
        elif it >= self.max_newton:
            solved = 0
        elif it >= 2 and self.age[r] > 0 and step > SLOW * self.last_step[r]:
            self.kept_for[r, 0] = -1                       # the kept band converges slowly:
            self.refresh[r] = 0                            # refresh it at the next iteration
        self.last_step[r] = step
        self.iters[r] = it
        if solved >= 0:
            self.counts[r, Count.NEWTON] += it
            self.iters[r] = 0
        return solved

    @ti.func
    def _update_set(self, r, dt) -> ti.i32:
        """Check the friction modes at the new positions and switch the violated ones;
        returns how many changed (0: the solution is consistent)."""
        x, mode, n_free = ti.static(self.state.x, self.mode, self.state.n_free)
        eps, sig, y_c, gamma = ti.static(self.model.eps_LJ, self.model.sigma, self.y_c,
                                          self.model.gamma)
        use_v_th, v_th = ti.static(self.model.terms.v_th, self.model.v_th)
        self._save_internal(r)
        changed = 0
        for i in range(n_free[r]):
            t = tangential(self.f_int[r, i])               # T~
            t_mag = t.norm()
            y = x[r, i][1]
            old = mode[r, i]
            new = FREE
            if ti.static(self.events.tol > 0.0):
                if y < y_c:
                    self._switching(r, i, old, t_mag, dt)
            if y < y_c and old == THRESHOLD and self.visited[r, i] & ENTERED:
                new = THRESHOLD                            # entered this step: it stays
            elif y < y_c:
                v = tangential(x[r, i] - self.xn[r, i]) / dt   # in-plane speed over the step
                slow = True                                # it may stick
                if ti.static(use_v_th):
                    slow = v.norm() < v_th
                mu_n = self.state.mu[r] * lj_normal(y, eps, sig)
                slack = SET_TOL * mu_n                     # no flips on round-off at mu N
                new = old
                if old == FREE:
                    new = STICK
                    if t_mag > mu_n or not slow:
                        new = SLIP
                elif old == STICK and t_mag > mu_n + slack:
                    new = SLIP
                elif old == SLIP and t_mag <= mu_n - slack and slow:
                    new = STICK
                elif old == THRESHOLD:
                    fr = gamma * v - t                     # the friction force it needed
                    if v.dot(self.slip_dir[r, i]) < -SET_TOL:
                        new = STICK                        # it would move backwards
                    elif fr.norm() < self.state.mu_k[r] * lj_normal(y, eps, sig):
                        new = SLIP                         # kinetic friction is enough
                if new == SLIP or (new == THRESHOLD and new != old):   # SLIP: T~ of now, and
                    self.slip_dir[r, i] = t / ti.max(t_mag, 1e-300)      # so a step late in 3D
                if (new == STICK or new == SLIP) and new != old and (self.visited[r, i] >> new) & 1:
                    new = THRESHOLD                        # it cycles: slide on mu N
                    self.visited[r, i] |= ENTERED
                    self.slip_dir[r, i] = t / ti.max(t_mag, 1e-300)
            if new != old:
                changed += 1
                mode[r, i] = new
                self.visited[r, i] |= 1 << new
        return changed

    @ti.func
    def _switching(self, r, i, mode, t_mag, dt):
        """Record bead i's switching function (friction_events) at the iterate, solved with it
        in ``mode``: |T~| - mu N, or on the threshold its speed along its direction."""
        x, eps, sig = ti.static(self.state.x, self.model.eps_LJ, self.model.sigma)
        g = t_mag - self.state.mu[r] * lj_normal(x[r, i][1], eps, sig)
        if mode == THRESHOLD:
            g = (tangential(x[r, i] - self.xn[r, i]) / dt).dot(self.slip_dir[r, i])
        self.events.record(r, i, mode, g)

    @ti.func
    def _error(self, r, dt):
        """The local error of the step and its worst bead: e = (I - dt J)^-1 (x - x_n - dt v_n) / 2
        with the Newton matrix's factors, the stiff-filtered estimate of backward Euler
        (Hairer & Wanner, Solving ODEs II, IV.8): the fast relaxations, damped by 1 / (1 + dt
        lambda), are solved, not truncated. Beads whose friction mode changed are left out: a
        stick-slip switch or a touchdown is an event (a kink), not a truncation error."""
        x, v, n_free = ti.static(self.state.x, self.state.v, self.state.n_free)
        D, gamma = ti.static(self.model.dim, self.model.gamma)
        for i in range(self.state.extent(r)):
            for a in ti.static(range(D)):
                self.b[r, i * D + a] = 0.5 * gamma / dt * (x[r, i][a] - self.xn[r, i][a] - dt * v[r, i][a])
                if a != 1 and self.mode[r, i] == THRESHOLD and x[r, i][1] < self.y_c:
                    self.b[r, i * D + a] = 0.0             # a constraint row: no rate
        self._mask(r)
        self._solve(r)
        err, worst = 0.0, 0
        for i in range(n_free[r]):
            tried = self.visited[r, i] & TRIED
            e_i = 0.0
            if tried & (tried - 1) == 0:
                for a in ti.static(range(D)):
                    e_i += self.b[r, i * D + a] ** 2
            if e_i > err * err:
                err, worst = ti.sqrt(e_i), i
        return err, worst

    @ti.func
    def _leave_threshold(self, r):
        """After a rejected step: the beads sliding on the threshold restart by the explicit
        rule at the step's start (stick while |T~| <= mu N, else slip along T~). |T~| = mu N
        is a constraint, not a rate: once the forces have drifted from it (a contact), it
        asks for a finite jump however short the step, and the step size would collapse."""
        x, mode = ti.static(self.state.x, self.mode)
        eps, sig = ti.static(self.model.eps_LJ, self.model.sigma)
        use_v_th, v_th = ti.static(self.model.terms.v_th, self.model.v_th)
        self._save_internal(r)
        for i in range(self.state.n_free[r]):
            if mode[r, i] == THRESHOLD:
                t = tangential(self.f_int[r, i])
                n_i = lj_normal(x[r, i][1], eps, sig)
                slow = True
                if ti.static(use_v_th):
                    slow = tangential(self.state.v[r, i]).norm() < v_th
                _, m = coulomb(t, n_i, self.state.mu[r], self.state.mu_k[r], slow)
                mode[r, i] = m
                if m == SLIP:
                    self.slip_dir[r, i] = t / ti.max(t.norm(), 1e-300)

    @ti.func
    def _publish(self, r):
        """The forces this integrator applies at the current state, for the observers:
        f_s = (T, N) by the active set (THRESHOLD: T = gamma v - T~, reported as SLIP)."""
        x, v, f, n_free, mode = ti.static(self.state.x, self.state.v, self.state.f,
                                          self.state.n_free, self.mode)
        eps, sig, y_c, gamma = ti.static(self.model.eps_LJ, self.model.sigma, self.y_c,
                                          self.model.gamma)
        self._save_internal(r)
        for i in range(self.state.extent(r)):
            fs = ti.Vector.zero(ti.f64, self.model.dim)
            m = mode[r, i]
            y = x[r, i][1]
            if i < n_free[r] and y < y_c:
                t = tangential(self.f_int[r, i])
                n_i = lj_normal(y, eps, sig)
                if m == STICK:
                    fs = -t
                elif m == SLIP:
                    fs = -self.state.mu_k[r] * n_i * self.slip_dir[r, i]
                elif m == THRESHOLD:
                    fs = gamma * v[r, i] - t
                fs[1] = n_i
            else:
                m = FREE
            self.state.f_s[r, i] = fs
            f[r, i] = self.f_int[r, i] + fs
            self.state.friction[r, i] = SLIP if m == THRESHOLD else m

    @ti.kernel
    def _publish_all(self):
        for k in range(ti.static(threads.iterations(self.state.x.shape[0]))):
            if threads.holds(k):
                r = k // threads.SPREAD
                self._publish(r)

    def publish_forces(self) -> None:
        """Overwrite state.f, f_s and friction with the forces of the active set."""
        self._publish_all()

    @ti.func
    def _start_step(self, r, dt, clamp_v):
        """x_n <- x; the prescribed beads move on at clamp_v, the free ones by their last
        velocity (Newton's first guess)."""
        x, v, n_free = ti.static(self.state.x, self.state.v, self.state.n_free)
        for i in range(self.state.first(r), self.model.N):   # (the beads before first(r) rest)
            self.xn[r, i] = x[r, i]
            if i >= n_free[r]:
                x[r, i][1] += dt * clamp_v
            else:
                x[r, i] += dt * v[r, i]

    @ti.func
    def _begin_attempt(self, r, dt, clamp_v):
        """An attempt at a step dt from the current state: x_n, Newton's first guess, the modes
        tried so far, the first pass of the friction set."""
        self.trial[r] = dt
        self._start_step(r, dt, clamp_v)
        for i in range(self.state.extent(r)):
            self.visited[r, i] = 1 << self.mode[r, i]
        self.passes[r] = 0
        self.stage[r] = SOLVING

    @ti.func
    def _after_solve(self, r, dt, solved):
        """A Newton solve of the attempt has ended (solved: 0 failed, 1 converged): the friction
        set is checked and the attempt goes on with another pass (up to MAX_PASSES), or ends
        (ENDING, its Step in verdict, the Count of the cause if it FAILED in failure)."""
        ended, ok, failed = 0, Step.FAILED, Count.REJECTED_FRICTION
        passes = self.passes[r]
        if self.stage[r] == CHATTERED:                     # the solve after a change of the set
            if passes == MAX_PASSES - 1 and dt <= CHATTER * self.dt_cap and solved == 1:
                ok = Step.CHATTER                          # the last pass: take the set as it is
            passes += 1
            ended = ti.cast(passes >= MAX_PASSES or ok != Step.FAILED, ti.i32)
            self.stage[r] = SOLVING
        elif solved == 0:
            failed = Count.REJECTED_NEWTON
            passes = MAX_PASSES + 1
            ended = 1
        elif self._update_set(r, dt) == 0:
            ok = Step.SOLVED
            passes += 1
            ended = 1
        else:
            # the set changed: solve once more with it before the next pass (on the last pass at
            # dt <= CHATTER dt_cap, the unsettled set is then taken). This solve once stood in
            # an `and` after those two tests, which Taichi does not short-circuit: it ran after
            # every change of the set, and still does, so that the steps stay bit for bit.
            self.stage[r] = CHATTERING
        self.passes[r] = passes
        if ended:
            self.stage[r] = ENDING
            self.counts[r, Count.PASSES] += passes
            if ok != Step.FAILED and self.negative[r] > 0:   # an unstable mode (buckling) grows at
                ok = Step.FAILED                               # a rate above 1 / dt: backward Euler
                failed = Count.REJECTED_UNSTABLE               # would damp it (1 / |1 - lambda dt|)
            self.verdict[r] = ok
            self.failure[r] = failed

    @ti.func
    def _end_attempt(self, r, dt, t, duration, clamp_v, ok, failed) -> ti.f64:
        """Accept the attempt's step (its local error below tol L, and any friction switch in it
        within event_tol of its start) and size the next one, or reject it and shrink it;
        returns the time advanced in the window."""
        x, n_free = ti.static(self.state.x, self.state.n_free)
        N, events = ti.static(self.model.N), self.events
        tol = self.tol * self.model.L
        err, worst = 0.0, 0
        if ok != Step.FAILED:
            err, worst = self._error(r, dt)
        switches, theta = 0, 0.0
        if ti.static(events.tol > 0.0):
            switches, theta = events.instant(r, self.mode, n_free[r])
        done = t
        if self.h[r] < self.step_floor:                    # collapsed (dt: cut by the window)
            self.stalled[r] = 1
            done = duration
        elif ok != Step.FAILED and err <= tol and (switches == 0 or theta * dt <= events.tol):
            done = t + dt
            if switches > 0:
                events.at[r] = events.t0[None] + t + theta * dt
            self._accept(r, dt, done, clamp_v, err, ok, switches)
        else:
            event = ok != Step.FAILED and err <= tol       # a switch too far into the step
            if event:
                self.counts[r, Count.REJECTED_EVENT] += 1
                self.counts[r, Count.EVENT_STEPS] += 1
                self.h[r] = events.retry(r, events.t0[None] + t + dt, dt, self.h[r], theta, self.mode,
                                         n_free[r])
            else:
                self._shrink(r, dt, err, worst, ok, failed)
            for i in range(N):
                x[r, i] = self.xn[r, i]
            if not event:                                  # (retry restored the accepted modes)
                self._leave_threshold(r)
        return done

    @ti.func
    def _accept(self, r, dt, t_end, clamp_v, err, ok, switches):
        """Take the attempt's step (ending at t_end in the window): the velocities, the feed's
        release, the next step size (grown by the error estimate but not right after a
        rejection; while a friction switch is located, friction_events') and the counts."""
        x, v, n_free = ti.static(self.state.x, self.state.v, self.state.n_free)
        tol, cap, events = self.tol * self.model.L, self.dt_cap, self.events
        for i in range(n_free[r]):
            v[r, i] = (x[r, i] - self.xn[r, i]) / dt
        self.state.release(r, clamp_v)
        self.longest[r] = ti.max(self.longest[r], dt)
        grow = 4.0
        if err > 0.0:
            grow = ti.min(4.0, 0.9 * ti.sqrt(tol / err))
        if self.cut[r] != 0:                               # the step after a rejection: no growth
            grow = ti.min(grow, 1.0)
            self.cut[r] = 0
        if dt < self.h[r]:
            self.counts[r, Count.TRUNCATED] += 1
        h = ti.min(cap, ti.max(self.h[r], dt) * ti.max(grow, 0.2))
        if ti.static(events.tol > 0.0):
            if switches > 0:
                self.counts[r, Count.EVENTS] += 1
            if switches > 0 or events.pending[r] != NONE:
                self.counts[r, Count.EVENT_STEPS] += 1
            events.keep(r, self.mode, self.model.N)
            h = ti.min(cap, events.after(r, events.t0[None] + t_end, h, switches, n_free[r]))
        self.h[r] = h
        self.counts[r, Count.ACCEPTED] += 1
        if ok == Step.CHATTER:
            self.counts[r, Count.CHATTER] += 1

    @ti.func
    def _shrink(self, r, dt, err, worst, ok, failed):
        """A rejected attempt (not at a friction switch): its cause counted, the step shrunk."""
        x, n_free, y_c = ti.static(self.state.x, self.state.n_free, self.y_c)
        tol = self.tol * self.model.L
        shrink = 0.25
        if failed == Count.REJECTED_UNSTABLE:
            shrink = 0.5
        elif ok != Step.FAILED:
            shrink = ti.max(0.2, 0.9 * ti.sqrt(tol / err))
            failed = Count.REJECTED_ERROR
            if self.xn[r, worst][1] < y_c or x[r, worst][1] < y_c:
                self.counts[r, Count.ERROR_AT_SUBSTRATE] += 1
            if worst >= n_free[r] - 3:
                self.counts[r, Count.ERROR_AT_FEED] += 1
        if failed != Count.REJECTED_ERROR:                 # Newton failed, or an unstable mode:
            self.kept_for[r, 0] = -1                       # the next solve refreshes the band
        self.counts[r, failed] += 1
        self.cause[r] = failed
        self.culprit[r] = worst if failed == Count.REJECTED_ERROR else -1
        self.cut[r] = 1
        self.h[r] = dt * shrink

    @ti.kernel
    def _advance(self, duration: ti.f64, clamp_v: ti.f64, attempts: ti.i32) -> ti.i32:
        """Advance each rod through the window of length duration, attempt by attempt, for at
        most LAUNCH_WORK / (beads) Newton iterations per rod (attempts: the incremental solver's
        bound, unused here): a launch may end inside an attempt, which the next goes on with
        (stage, trial, iters, passes; one attempt at N = 1e6 took 1.5-5 s). Returns the number
        of rods not through the window."""
        budget = ti.static(max(1, LAUNCH_WORK // (self.model.N * self.model.R)))
        unfinished = 0
        for k in range(ti.static(threads.iterations(self.state.x.shape[0]))):
            if threads.holds(k):
                r = k // threads.SPREAD
                t = self.elapsed[r]
                work = 0
                while work < budget and (self.stage[r] != IDLE or t < duration * (1.0 - 1e-12)):
                    work += 1                                  # about a sweep over the beads each
                    stage, dt = self.stage[r], self.trial[r]
                    if stage == IDLE:
                        self._begin_attempt(r, ti.min(self.h[r], duration - t), clamp_v)
                    elif stage == SOLVING or stage == CHATTERING:
                        solved = self._newton_iteration(r, dt)
                        if solved >= 0:
                            self.solved[r] = solved
                            self.stage[r] = SOLVED if stage == SOLVING else CHATTERED
                    elif stage == SOLVED or stage == CHATTERED:
                        self._after_solve(r, dt, self.solved[r])
                    else:                                      # ENDING
                        t = self._end_attempt(r, dt, t, duration, clamp_v, self.verdict[r], self.failure[r])
                        self.stage[r] = IDLE
                self.elapsed[r] = t
                if self.stage[r] != IDLE or t < duration * (1.0 - 1e-12):
                    unfinished += 1
        return unfinished

    @ti.kernel
    def _restart(self, h: ti.f64):
        """Each rod's next step at most h."""
        for r in range(self.h.shape[0]):
            self.h[r] = ti.min(self.h[r], h)

    def advance(self, n_steps: int, dt: float, clamp_v: float, between=None, resume: int | None = None) -> None:
        """Advance the simulated time n_steps * dt (dt: the loop's time quantum) adaptively;
        between(time advanced so far by the slowest rod, the accepted count at the window's
        start) after each launch; resume: that count, to go on inside a window from a checkpoint
        (its progress per rod is the field elapsed). Where clamp_v differs from the last window's
        (a protocol's new leg: the forcing jumps, and the last step's velocity no longer predicts
        the next), the step restarts from dt_init, as an ODE solver restarts at a discontinuity:
        a step across the transient that follows would pick its friction set at the step's end
        alone, and the set depends on the path (the tips of the push diagram's rows mu = 0.35 -
        0.40 slid back by up to 0.09 L at tol 1e-5 where AB2's stay)."""
        st = self.state
        if resume is None:
            before = int(self.counts.to_numpy()[:, Count.ACCEPTED].max())
            self.elapsed.fill(0.0)
        else:
            before = resume
        attempts = max(1, self.launch_work // (self.model.N * self.model.R))
        if self.restarts:
            if clamp_v != self.drive[None]:
                self._restart(self.dt_init)
            self.drive[None] = clamp_v
        self.events.t0[None] = st.t
        while self._advance(n_steps * dt, clamp_v, attempts) > 0:   # Python between launches:
            if between is not None:                                   # Ctrl-C is seen
                between(float(self.elapsed.to_numpy().min()), before,
                        iterate=bool(self.stage.to_numpy().any()))
        stalled = self.stalled.to_numpy().nonzero()[0]
        if len(stalled):
            r = int(stalled[0])
            bead = int(self.culprit.to_numpy()[r])
            cause = Count(int(self.cause.to_numpy()[r])).name.lower()
            raise SimulationError(f"the {self.name} step collapsed below its floor "
                                  f"({self.step_floor:.3g}), its last rejection: {cause}",
                                  st.t + float(self.elapsed.to_numpy()[r]), r,
                                  bead if bead >= 0 else None)
        if n_steps > 0:
            st.history = True
            st.t += n_steps * dt
            st.steps += int(self.counts.to_numpy()[:, Count.ACCEPTED].max()) - before
            st.clamp_drop -= clamp_v * dt * n_steps
