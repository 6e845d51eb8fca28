"""Friction events of the implicit integrator, located in time instead of out-stepped.

A touching bead's friction mode (friction.py) switches where g = |T~| - mu N changes sign
(stick -> slip, slip -> stick, SM Eq. 9), or from sticking onto the threshold |T~| = mu N and
off it back to sticking. A step
across a switch has a kink inside, which the local error estimate does not see (implicit._error
leaves those beads out), so the switch would be placed anywhere within the step. Here a step
whose solution has a touching bead stuck where it slid at the last accepted state, or sliding
where it stuck, is accepted
only if it is at most event_tol long. A longer one is rejected and retried up to the switch, its
instant estimated by linear interpolation of g between the accepted state and the step's solve
in the old mode (regula falsi; halving where g does not bracket it: the threshold's modes); the
step after that approach, event_tol long, holds the switch. Then the step size returns to the
one before the event, instead of shrinking every step to a tolerance that must hold everywhere.
"""
import taichi as ti

from ..friction import FREE, SLIP, STICK

NONE, APPROACH, WINDOW = 0, 1, 2
"""pending[r]: no event located; stepping up to its estimated instant; the step that should hold it."""
THETA = (0.02, 0.9)   # the estimated fraction of a step at which the switch falls is clipped to this


@ti.data_oriented
class FrictionEvents:
    def __init__(self, R: int, N: int, event_tol: float):
        self.tol = event_tol                                 # [2 b0 / u]
        self.mode_acc = ti.field(ti.i32, shape=(R, N))      # the friction mode at the last accepted state
        self.g_acc = ti.field(ti.f64, shape=(R, N))         # g = |T~| - mu N there
        self.g_old = ti.field(ti.f64, shape=(R, N))         # g at the last solve in that mode
        self.g_end = ti.field(ti.f64, shape=(R, N))         # g at the last check of the friction set
        self.h_resume = ti.field(ti.f64, shape=R)           # the step size before the event
        self.pending = ti.field(ti.i32, shape=R)            # NONE, APPROACH, WINDOW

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
    def count(self, r, modes: ti.template(), n) -> ti.i32:
        """How many of beads 0 .. n-1 switched in the attempt."""
        k = 0
        for i in range(n):
            k += self.switched(r, i, modes[r, i])
        return k

    @ti.func
    def fraction(self, r, modes: ti.template(), n) -> ti.f64:
        """The earliest estimated instant of the attempt's switches, a fraction of its step."""
        theta = 1.0
        for i in range(n):
            if self.switched(r, i, modes[r, i]):
                g0, g1, was = self.g_acc[r, i], self.g_old[r, i], self.mode_acc[r, i]
                th = 0.5
                if (was == STICK or was == SLIP) and g0 * g1 < 0.0 and ti.abs(g0) < 1e30:
                    th = g0 / (g0 - g1)
                theta = ti.min(theta, th)
        return ti.min(THETA[1], ti.max(THETA[0], theta))

    @ti.func
    def retry(self, r, dt, h, modes: ti.template(), n) -> ti.f64:
        """The attempt dt > tol held a switch: the modes go back to the accepted state's (the
        retry solves from it, so g_old is g there), and the next step size is returned, up to
        just before the switch's estimated instant (or the window onto it, if that is nearer
        than tol)."""
        if self.pending[r] == NONE:
            self.h_resume[r] = ti.max(h, dt)
        self.pending[r] = APPROACH
        to_event = self.fraction(r, modes, n) * dt
        for i in range(n):
            modes[r, i] = self.mode_acc[r, i]
        step = to_event - 0.5 * self.tol
        if to_event <= self.tol:
            step = self.tol
        return step

    @ti.func
    def after(self, r, switches, h) -> ti.f64:
        """A step was accepted (switches: how many beads switched in it, then at dt <= tol): the
        next step size, from h, the error control's."""
        state = self.pending[r]
        if switches > 0:
            if state != NONE:
                h = ti.max(h, self.h_resume[r])
            self.pending[r] = NONE
        elif state == APPROACH:
            h = ti.min(h, self.tol)
            self.pending[r] = WINDOW
        elif state == WINDOW:                              # the switch came later than estimated
            h = ti.max(h, self.h_resume[r])
            self.pending[r] = NONE
        return h

    @ti.func
    def keep(self, r, modes: ti.template(), n):
        """The accepted state's modes and g, for the next step's events."""
        for i in range(n):
            self.mode_acc[r, i] = modes[r, i]
            self.g_acc[r, i] = self.g_end[r, i]
