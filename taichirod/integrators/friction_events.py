"""Friction events of the implicit integrator, located in time instead of out-stepped.

A touching bead's friction mode (friction.py) switches between sticking and sliding where its
switching function g changes sign: g = |T~| - mu N for a stuck or slipping bead (stick -> slip,
slip -> stick, SM Eq. 9, or from sticking onto the threshold |T~| = mu N), and g = v . e, its
speed along its direction, for a bead sliding on the threshold (it sticks once that turns back).
Backward Euler applies the friction mode of the step's end over the whole step, so a step that
holds a switch places it at the step's start; the local error estimate does not see that kink
(implicit._error leaves those beads out). Here a step is taken only if its switches lie within
event_tol of its start. The instant is found by bracketing: an attempt that switched further in
is the bracket's upper end (its end, and g there in the old mode), the accepted state its lower
end, and the switch's instant is estimated by linear interpolation of g between them (zero if g
is already past the switch). The next attempt steps to event_tol / 2 before that estimate (an
approach, accepted if nothing switches in it: the lower end moves up; else it is the new upper
end), or, once the estimate is within event_tol, to event_tol / 2 beyond it: the step that holds
the switch near its start. Where the lower end has moved twice running, the upper end's g is
halved (the Illinois rule), so that a g far from linear over the bracket (the estimate 4x short
of the instant, measured) does not leave the upper end standing and the approach creeping.
Where g does not bracket the switch (the attempt's g in the old mode has not crossed: the switch
came from the friction set's own rules), the retry halves the step; where the upper end's g
brackets it for no bead, the next attempt goes to tol / 2 before that end, and once there with
nothing switched (that sample came from another start: a long step can switch a bead that shorter
ones do not) the step resumes its size before the event, as it does after the switch.
The step size does not shrink to a tolerance that must hold everywhere.
"""
import taichi as ti

from ..friction import FREE, STICK

NONE, APPROACH = 0, 1
"""pending[r]: no event being located; bracketing one (h_resume holds the step size before it)."""
THETA_MAX = 0.9   # the estimated fraction of a step at which a switch falls is at most this (halving: 0.5)


@ti.data_oriented
class FrictionEvents:
    def __init__(self, R: int, N: int, event_tol: float):
        self.tol = event_tol                                 # [2 b0 / u]
        self.mode_acc = ti.field(ti.i32, shape=(R, N))      # the friction mode at the last accepted state
        self.g_acc = ti.field(ti.f64, shape=(R, N))         # its switching function g there
        self.g_old = ti.field(ti.f64, shape=(R, N))         # g at the last solve in that mode
        self.g_end = ti.field(ti.f64, shape=(R, N))         # g at the last check of the friction set
        self.g_hi = ti.field(ti.f64, shape=(R, N))          # g at the bracket's upper end (beads switched there)
        self.switched_hi = ti.field(ti.i32, shape=(R, N))   # 1: the bead switched at the upper end
        self.t_hi = ti.field(ti.f64, shape=R)               # the upper end's time [2 b0 / u]
        self.illinois = ti.field(ti.f64, shape=R)           # the factor on g_hi (halved: Illinois)
        self.lower_moves = ti.field(ti.i32, shape=R)        # approaches accepted since the upper end moved
        self.h_resume = ti.field(ti.f64, shape=R)           # the step size before the event
        self.pending = ti.field(ti.i32, shape=R)            # NONE, APPROACH
        self.at = ti.field(ti.f64, shape=R)                 # the estimated instant of the last switch located
        self.at.fill(float("nan"))
        self.t0 = ti.field(ti.f64, shape=())                # the advance window's start [2 b0 / u]

    @ti.func
    def record(self, r, i, mode, g):
        """g of bead i at a solve in which it had the friction mode ``mode``."""
        self.g_end[r, i] = g
        if mode == self.mode_acc[r, i]:
            self.g_old[r, i] = g

    @ti.func
    def switched(self, r, i, mode) -> ti.i32:
        """1 if bead i touches, and sticks where it slid at the accepted state or slides where it
        stuck (SLIP and THRESHOLD both slide: between them the bead keeps moving, and a rejected
        step sends THRESHOLD back to the explicit rule, implicit._leave_threshold)."""
        was = self.mode_acc[r, i]
        return ti.cast(was != FREE and mode != FREE and (was == STICK) != (mode == STICK), ti.i32)

    @ti.func
    def fraction(self, r, i, g1) -> ti.f64:
        """Where, as a fraction of the way from the accepted state to a state at which bead i's g
        in its old mode is g1, g crosses zero (linear interpolation; 0: already past it there;
        -1: g1 does not bracket it)."""
        g0 = self.g_acc[r, i]
        sign = 1.0 if self.mode_acc[r, i] == STICK else -1.0   # g's sign once switched
        th = -1.0
        if sign * g0 >= 0.0:
            th = 0.0                                       # past the switch already
        elif sign * g1 > 0.0 and ti.abs(g0) < 1e30:
            th = g0 / (g0 - g1)
        return th

    @ti.func
    def instant(self, r, modes: ti.template(), n):
        """(how many of beads 0 .. n-1 switched in the attempt, the earliest estimated instant of
        those switches as a fraction of its step), in one pass."""
        k, theta = 0, THETA_MAX
        for i in range(n):
            if self.switched(r, i, modes[r, i]):
                k += 1
                th = self.fraction(r, i, self.g_old[r, i])
                theta = ti.min(theta, th if th >= 0.0 else 0.5)     # no bracket: halve
        return k, theta

    @ti.func
    def toward(self, gap, span) -> ti.f64:
        """The next attempt, the switch estimated ``gap`` ahead and the bracket's upper end ``span``
        ahead: an approach to tol / 2 before it, or, within tol, the step to tol / 2 beyond it."""
        h = gap - 0.5 * self.tol
        if gap <= self.tol:
            h = ti.min(span, gap + 0.5 * self.tol)
        return h

    @ti.func
    def retry(self, r, t_end, dt, h, theta, modes: ti.template(), n) -> ti.f64:
        """The attempt dt, ending at t_end, held a switch at theta dt > tol: it becomes the
        bracket's upper end, the modes go back to the accepted state's (the retry solves from
        it, so that g_old is g in those modes), and the next step size is returned."""
        if self.pending[r] == NONE:
            self.h_resume[r] = ti.max(h, dt)
        self.pending[r] = APPROACH
        self.t_hi[r] = t_end
        self.illinois[r] = 1.0
        self.lower_moves[r] = 0
        for i in range(n):
            self.switched_hi[r, i] = self.switched(r, i, modes[r, i])
            self.g_hi[r, i] = self.g_old[r, i]
            modes[r, i] = self.mode_acc[r, i]
        return self.toward(theta * dt, dt)

    @ti.func
    def after(self, r, t, h, switches, n) -> ti.f64:
        """A step was accepted, ending at t, holding ``switches`` switches: the next step size,
        from h, the error control's. While the event is bracketed: toward it, at most the size
        before it (where no bead's g at the upper end brackets the switch, up to that end); once
        it is held, or nothing switched up to within tol / 2 of the upper end (its sample came
        from another start, and a long step may switch a bead that shorter ones do not): at
        least that size. Call after keep."""
        if self.pending[r] != NONE:
            span = self.t_hi[r] - t
            if switches > 0 or span <= 0.5 * self.tol:    # held, or the upper end reached
                h = ti.max(h, self.h_resume[r])
                self.pending[r] = NONE
            else:                                          # an approach: the lower end moved up
                self.lower_moves[r] += 1
                if self.lower_moves[r] >= 2:
                    self.illinois[r] *= 0.5
                theta = 1.0
                for i in range(n):
                    if self.switched_hi[r, i]:
                        th = self.fraction(r, i, self.illinois[r] * self.g_hi[r, i])
                        if th >= 0.0:
                            theta = ti.min(theta, th)
                h = ti.min(self.h_resume[r], self.toward(theta * span, span))
        return h

    @ti.func
    def keep(self, r, modes: ti.template(), n):
        """The accepted state's modes and g, for the next step's events."""
        for i in range(n):
            self.mode_acc[r, i] = modes[r, i]
            self.g_acc[r, i] = self.g_end[r, i]
