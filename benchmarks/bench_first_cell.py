"""Why the push diagram's first cell (mu = 0.05, eps_y = 0.025) is the one tip that spreads with
every step control: at the paper's record instant (t_wait = 2 t_push, SM) its strip is still
sliding, so x_end there times the slide, it is not a state of rest.

1. Every cell of the diagram at the study's control: the beads' largest speed |v| at each record
   (at rest: ~1e-9), and the cells above 1e-3.
2. The first cell's x_end / L by AB2 at dt = 2e-7 (the shipped reference's), 1e-7 and 5e-8, and
   by the implicit integrator at the study's control and at tol 1e-8, each with the paper's
   wait, and with a wait 4x longer (AB2 at 2e-7 only: at 5e-8 it takes minutes).

    python benchmarks/bench_first_cell.py      # ~4 minutes here
        -> benchmarks/results/first_cell.json
"""
import json
import time
from pathlib import Path

import numpy as np

from taichirod import runtime
from taichirod.model import paper_model
from taichirod.observers.base import Observer
from taichirod.protocols import make_protocol
from taichirod.simulation import Simulation
from taichirod.studies.phase_diagram import STEP_CONTROL, grid

OUT = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "first_cell.json"
MOVING = 1e-3                      # |v| above this at a record: still sliding [b0 per time unit]


class Speeds(Observer):
    """At each record: eps_y, every rod's largest bead speed and its tip x_end / L."""

    def begin(self, sim) -> None:
        self.L, self.records = sim.model.L, []

    def sample(self, snap) -> None:
        if snap.record:
            self.records.append((float(snap.eps_y[0]), np.abs(snap.v).max(axis=(1, 2)),
                                 snap.x[:, 0, 0] / self.L, list(snap.states)))


def run(mu, eps_max: float, wait_factor: float, integrator: str, **options) -> Speeds:
    model = paper_model(N=30, mu=tuple(mu), self_contact=False)
    seen = Speeds()
    Simulation(model, make_protocol("push", model.L, model.u, eps_max, 0.025, wait_factor),
               integrator=integrator, observers=[seen], **options).run()
    runtime.reset()
    return seen


def main() -> None:
    mu, _, eps_max = grid(False)
    diagram = run(mu, eps_max, 2.0, "implicit", integrator_options=STEP_CONTROL)
    speeds = np.array([v for _, v, _, _ in diagram.records])
    moving = [{"mu": float(mu[r]), "eps_y": round(diagram.records[i][0], 4), "max_v": float(speeds[i, r])}
              for i, r in np.argwhere(speeds > MOVING)]
    first = []
    controls = [("ab2", 2.0, {"dt": dt}) for dt in (2e-7, 1e-7, 5e-8)] + [("ab2", 8.0, {"dt": 2e-7})]
    controls += [("implicit", wf, {"integrator_options": c}) for c in (STEP_CONTROL, {"tol": 1e-8, "event_tol": 0.0})
                 for wf in (2.0, 8.0)]
    for integrator, wf, options in controls:
        t0 = time.perf_counter()
        _, speed, x_end, states = run((0.05,), 0.025, wf, integrator, **options).records[0]
        first.append({"integrator": integrator, "wait_factor": wf, "dt": options.get("dt"),
                      **options.get("integrator_options", {}), "x_end_over_L": float(x_end[0]),
                      "max_v": float(speed[0]), "state": states[0], "wall_s": round(time.perf_counter() - t0, 1)})
        print(first[-1], flush=True)
    out = {"moving_at_record": moving, "median_max_v": float(np.median(speeds)), "first_cell": first}
    OUT.write_text(json.dumps(out, indent=1))
    print(f"cells sliding at their record (|v| > {MOVING:g}): {moving}")
    print(f"median |v| at a record {out['median_max_v']:.2g}; -> {OUT}")


if __name__ == "__main__":
    main()
