"""The settled coil: beads at rest leave the incremental solver's Newton system.

A coil is laid in chain order, the tip first, and on a frictional floor the part laid long ago
no longer moves. A bead that has stayed within SETTLE_MOVE of where it was for SETTLE_STEPS
steps, moving by less than CREEP eps on the substrate (sliding or lifting off it) and slipping
by less than CREEP eps_self against another string in each of them (eps, eps_self the friction's
creep lengths), is asleep: held where it is, it exerts its forces on the moving beads (bonds,
bending and contacts that reach one) but has no Newton row, and its contacts with moving beads
are one-sided terms in the chain's band, not Woodbury terms. A bead that the string lifts off the
floor slowly (1e-5 b0 a step, well within SETTLE_MOVE over SETTLE_STEPS) is on its way to a
slide, its normal force falling: held, it would keep its friction and start the slide up to
AUDIT steps late, and the line then lays otherwise (tests/test_settle.py: 0.22 L_g off the
string solved whole, before its lift counted). Once every bead before it sleeps too, it joins
the beads 0 .. n_rest - 1 (State.n_rest), which no loop of the solver visits: a step then costs
the moving part (the hanging string and the newest loops), not the whole coil. Every AUDIT
steps one step is solved for the whole string; a resting bead that moves in it by more than
SETTLE_MOVE, or slips, wakes: a loop that a new one pushes off the pile slides as it would have.
Between audits a resting bead is held: what it would have done is a creep below CREEP eps a
step, or a slide that starts up to AUDIT steps late. Checked against the whole string solved at
every step (tests/test_settle.py).

With a horizon h (``integrator.horizon``, in L_g), the coil laid more than h before the
touchdown (the newest bead that rests on the substrate or on the string) is buried: the beads
0 .. buried - 1 rest for good, audits included, as a rigid pile under the moving part. The pile of
a long feed is not at rest in the smoothed friction, which creeps at the threshold
(benchmarks/results/coil_solver_levers.md section 8): buried, that creep is left out, and a step
costs the hanging string and the last h of the coil however long the feed (section 15: R_C
against h).
"""
import numpy as np
import taichi as ti

SETTLE_STEPS = 50
"""Steps for which a bead stays within SETTLE_MOVE before it rests."""

SETTLE_MOVE = 1e-3
"""The move [b0] within which a bead counts as still (over SETTLE_STEPS steps)."""

AUDIT = 50
"""Steps between the steps solved for the whole string."""

CREEP = 3.0
"""A bead rests only while its slip in a step stays below CREEP eps: its friction below
c / sqrt(1 + 1 / CREEP^2) = 0.95 c, stuck with a margin. The smoothed friction at f = |friction| / c
slips eps / sqrt(1 / f^2 - 1) a step: a bead of a line dragged on the threshold (f ~ 0.99: 7 eps
a step at eps = 1e-6 b0) is slower than SETTLE_MOVE / SETTLE_STEPS, and held it is not dragged
(tests/test_settle.py: 0.13-0.26 L_g off the string solved whole without this test; 1e-4 L_g
with it, 0.016 L_g at CREEP = 10)."""

MOVING = 4
"""The beads before the clamp pair that always move (the newest part of the string)."""


@ti.data_oriented
class Settling:
    def __init__(self, model, state, slipped, touchdown, horizon: float | None = None):
        """slipped: the solver's ti.func (r, bead) -> 1 if the bead moved on the substrate by
        more than CREEP eps, or slipped against another string by more than CREEP eps_self, in
        the step just taken; touchdown: its ti.func (r) -> the newest free bead resting on the
        substrate or on the string (-1: none); horizon: the coil's length behind the touchdown
        that stays in the solver, in L_g (None: all of it)."""
        R, N, D = model.R, model.N, model.dim
        self.model, self.state, self.slipped = model, state, slipped
        self.anchor = ti.field(ti.types.vector(D, ti.f64), shape=(R, N))  # where it was still from
        self.still = ti.field(ti.i32, shape=(R, N))         # steps it has been still
        self.since_audit = ti.field(ti.i32, shape=R)        # steps since the last audit
        self.resting = ti.field(ti.i32, shape=R)            # n_rest before an audit step (-1: none)
        self.audits = ti.field(ti.i64, shape=R)             # audit steps taken
        self.woken = ti.field(ti.i64, shape=R)              # beads woken by an audit
        self.slept = ti.field(ti.i64, shape=R)              # bead-steps asleep (n_rest included)
        self.buried = ti.field(ti.i32, shape=R)             # beads 0 .. buried - 1 rest for good
        self.depth = ti.field(ti.i32, shape=R)              # the horizon in beads
        self.resting.fill(-1)
        self.touchdown, self.has_horizon = touchdown, horizon is not None
        if horizon is not None:
            self.depth.from_numpy(np.ceil(horizon * np.asarray(model.L_g) / model.b0).astype(np.int32))

    @ti.func
    def asleep(self, r, i) -> ti.i32:
        """1 if bead i rests though an earlier bead moves (not in an audit step)."""
        return ti.cast(self.resting[r] < 0 and self.still[r, i] >= SETTLE_STEPS, ti.i32)

    @ti.func
    def before(self, r):
        """At a step's start: every AUDIT steps the step is solved for the whole string."""
        if self.since_audit[r] >= AUDIT:
            self.resting[r] = self.state.n_rest[r]
            self.state.n_rest[r] = self.buried[r]

    @ti.func
    def after(self, r, xn: ti.template()):
        """After an accepted step from xn: count the still beads; after an audit, wake the resting
        beads that moved faster than the drift or slipped (and all after them); else let the still ones rest."""
        x, v, n_rest = ti.static(self.state.x, self.state.v, self.state.n_rest)
        b0 = ti.static(self.model.b0)
        nf = self.state.n_free[r]
        if ti.static(self.has_horizon):
            self.buried[r] = ti.max(self.buried[r], ti.min(nf - MOVING, self.touchdown(r) - self.depth[r]))
        self.slept[r] += n_rest[r]
        for i in range(n_rest[r], nf):
            self.slept[r] += self.asleep(r, i)
            if (x[r, i] - self.anchor[r, i]).norm() > SETTLE_MOVE * b0 or self.slipped(r, i):
                self.anchor[r, i] = x[r, i]
                self.still[r, i] = 0
            else:
                self.still[r, i] += 1
        self.since_audit[r] += 1
        if self.resting[r] >= 0:                            # an audit step: wake the beads
            self.audits[r] += 1                             # that moved more than SETTLE_MOVE
            self.since_audit[r] = 0
            n_rest[r] = self.resting[r]
            for i in range(self.buried[r], nf):
                if (x[r, i] - xn[r, i]).norm() > SETTLE_MOVE * b0 or self.slipped(r, i):
                    if self.still[r, i] >= SETTLE_STEPS:
                        self.woken[r] += 1
                    self.still[r, i] = 0
                    self.anchor[r, i] = x[r, i]
                    n_rest[r] = ti.min(n_rest[r], i)
                elif self.still[r, i] >= SETTLE_STEPS:     # rests again: no velocity from the
                    v[r, i] = ti.Vector.zero(ti.f64, self.model.dim)   # audit's catch-up
            self.resting[r] = -1
        n = n_rest[r]
        while n < self.buried[r]:
            v[r, n] = ti.Vector.zero(ti.f64, self.model.dim)
            n += 1
        while n < nf - MOVING and self.still[r, n] >= SETTLE_STEPS:
            v[r, n] = ti.Vector.zero(ti.f64, self.model.dim)
            n += 1
        n_rest[r] = n

    @ti.func
    def failed(self, r):
        """After a rejected step: an audit is given back its resting beads, to be tried again."""
        if self.resting[r] >= 0:
            self.state.n_rest[r] = self.resting[r]
            self.resting[r] = -1
