"""Friction events of the implicit integrator, located in time instead of out-stepped.

A touching bead's friction mode (friction.py) switches between sticking and sliding where its
switching function g changes sign: g = |T~| - mu N for a stuck or slipping bead (stick -> slip,
slip -> stick, SM Eq. 9, or from sticking onto the threshold |T~| = mu N), and g = v . e, its
speed along its direction, for a bead sliding on the threshold (it sticks once that turns back).
Backward Euler applies the friction mode of the step's end over the whole step, so a step that
holds a switch places it at the step's start; the local error estimate does not see that kink
(implicit._error leaves those beads out). Here the switch's instant is estimated by linear
interpolation of g between the accepted state and the step's solve in the old mode (zero if g
was already past the switch, one half where g does not bracket it), and the step is taken only
if that instant lies within event_tol of its start. Otherwise it is retried from the accepted
state's modes up to event_tol / 2 before the estimate (regula falsi), and the step after that
approach, at the size before the event, holds the switch near its start. The step size does not
shrink to a tolerance that must hold everywhere.
"""
import taichi as ti

from ..friction import FREE, STICK

NONE, APPROACH = 0, 1
"""pending[r]: no event being located; stepping up to one (h_resume holds the step size before it)."""
THETA_MAX = 0.9   # the estimated fraction of a step at which a switch falls is at most this (halving: 0.5)


@ti.data_oriented
class FrictionEvents:
    def __init__(self, R: int, N: int, event_tol: float):
        self.tol = event_tol                                 # [2 b0 / u]
        self.mode_acc = ti.field(ti.i32, shape=(R, N))      # the friction mode at the last accepted state
        self.g_acc = ti.field(ti.f64, shape=(R, N))         # its switching function g there
        self.g_old = ti.field(ti.f64, shape=(R, N))         # g at the last solve in that mode
        self.g_end = ti.field(ti.f64, shape=(R, N))         # g at the last check of the friction set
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
    def instant(self, r, modes: ti.template(), n):
        """(how many of beads 0 .. n-1 switched in the attempt, the earliest estimated instant of
        those switches as a fraction of its step), in one pass."""
        k, theta = 0, THETA_MAX
        for i in range(n):
            if self.switched(r, i, modes[r, i]):
                k += 1
                g0, g1 = self.g_acc[r, i], self.g_old[r, i]
                sign = 1.0 if self.mode_acc[r, i] == STICK else -1.0   # g's sign once switched
                th = 0.5
                if sign * g0 >= 0.0:
                    th = 0.0                               # past the switch already
                elif sign * g1 > 0.0 and ti.abs(g0) < 1e30:
                    th = g0 / (g0 - g1)
                theta = ti.min(theta, th)
        return k, theta

    @ti.func
    def retry(self, r, dt, h, theta, modes: ti.template(), n) -> ti.f64:
        """The attempt dt held a switch at theta dt > tol: the modes go back to the accepted
        state's (the retry solves from it, so that g_old is g in those modes), and the next step
        size is returned, up to tol / 2 before the switch's estimated instant."""
        if self.pending[r] == NONE:
            self.h_resume[r] = ti.max(h, dt)
        self.pending[r] = APPROACH
        for i in range(n):
            modes[r, i] = self.mode_acc[r, i]
        return theta * dt - 0.5 * self.tol

    @ti.func
    def after(self, r, h) -> ti.f64:
        """A step was accepted: the next step size, from h, the error control's (after an
        approach: at least the size before the event)."""
        if self.pending[r] != NONE:
            h = ti.max(h, self.h_resume[r])
            self.pending[r] = NONE
        return h

    @ti.func
    def keep(self, r, modes: ti.template(), n):
        """The accepted state's modes and g, for the next step's events."""
        for i in range(n):
            self.mode_acc[r, i] = modes[r, i]
            self.g_acc[r, i] = self.g_end[r, i]
