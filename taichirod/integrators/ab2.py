"""Second-order Adams-Bashforth for gamma dr/dt = F (the paper's integrator, dt = 1e-7):
r_{n+1} = r_n + dt/gamma (3/2 F_n - 1/2 F_{n-1}); the first step is explicit Euler.
Stable for dt * lambda_max < 1 (the real-axis limit of AB2), lambda_max = Model.rate_max."""

import taichi as ti

from ..forces import Probe, build_forces
from . import threads


PAPER_DT = 1e-7


@ti.data_oriented
class AdamsBashforth2:
    name = "ab2"
    stability = 1.0      # dt * rate_max must stay below this
    launch_work = 6_000_000  # steps x beads per kernel launch (~0.2 s): Ctrl-C is seen soon

    def __init__(self, model, state):
        self.model, self.state = model, state
        self._force, _ = build_forces(model, state)
        self._probe = Probe(model, state)

    def dt_max(self) -> float:
        """The explicit stability bound of dt."""
        return self.stability / self.model.rate_max

    def stats(self) -> dict:
        """Nothing to report: a fixed step, no step control (see BackwardEuler.stats)."""
        return {}

    def default_dt(self) -> float:
        """The paper's dt = 1e-7, in the same ratio to the bound as for the paper's chain."""
        from ..model import paper_model
        return PAPER_DT * paper_model(self_contact=False).rate_max / self.model.rate_max

    @ti.kernel
    def _advance(self, n: ti.i32, dt: ti.f64, clamp_v: ti.f64, euler_first: ti.i32):
        x, v, f, n_free = ti.static(self.state.x, self.state.v, self.state.f, self.state.n_free)
        N, gamma = ti.static(self.model.N, self.model.gamma)
        for k in range(ti.static(threads.iterations(x.shape[0]))):
            if threads.holds(k):
                r = k // threads.SPREAD
                for s in range(n):
                    self._force(r)
                    for i in range(N):
                        if i < n_free[r]:
                            vi = f[r, i] / gamma
                            if euler_first != 0 and s == 0:
                                x[r, i] += dt * vi
                            else:
                                x[r, i] += dt * (1.5 * vi - 0.5 * v[r, i])
                            v[r, i] = vi
                        else:                          # prescribed: the clamp (or the feeder)
                            x[r, i][1] += dt * clamp_v
                    self.state.release(r, clamp_v)

    def publish_forces(self) -> None:
        """Fill state.f, f_s and friction for the observers: the explicit rule at the current state."""
        self._probe.evaluate()

    def advance(self, n_steps: int, dt: float, clamp_v: float, between=None, resume: int | None = None) -> None:
        """Take n_steps of size dt while the prescribed beads (i >= state.n_free) move
        along y at clamp_v (negative: down); between(time advanced so far, steps taken) after
        each launch; resume: the steps of this window already taken (from a checkpoint)."""
        st = self.state
        per_launch = max(1, self.launch_work // (self.model.N * self.model.R))
        left = n_steps - (resume or 0)
        while True:                                    # Python between launches: Ctrl-C is seen
            k = min(per_launch, left)
            self._advance(k, dt, clamp_v, 0 if st.history else 1)
            st.history = st.history or k > 0
            left -= k
            if left == 0:
                break
            if between is not None:
                between((n_steps - left) * dt, n_steps - left)
        if n_steps > 0:
            st.t += n_steps * dt
            st.steps += n_steps
            st.clamp_drop -= clamp_v * dt * n_steps
