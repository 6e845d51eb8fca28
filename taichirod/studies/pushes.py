"""The paper's pushed strip as a study: one batch over mu under a clamp protocol (SM
"Detailed procedure to generate the phase diagram"), the observables of every record kept in
memory (observers/observables.rows), written as CSV. Used by the figure studies
(phase_diagram, force_strain, slip_hysteresis)."""
from __future__ import annotations

import csv
import io
import time
from pathlib import Path

from ..files import replace_text
from ..model import paper_model
from ..observers.base import Observer
from ..observers.observables import rows
from ..protocols import make_protocol
from ..simulation import Simulation


class Records(Observer):
    """The observables rows of every recorded instant, with the protocol's direction: "push"
    while the clamp has gone down to the record, "pull" once it comes back up."""

    def begin(self, sim) -> None:
        self.model, self.rows, self._deepest = sim.model, [], -1.0

    def sample(self, snap) -> None:
        if not snap.record:
            return
        eps = float(snap.eps_y[0])
        direction = "pull" if eps < self._deepest - 1e-12 else "push"
        self._deepest = max(self._deepest, eps)
        for row in rows(snap, self.model):
            self.rows.append({**row, "direction": direction, "x_end_over_L": row["x_end"] / self.model.L})


def push_sweep(mu, kind: str = "push", eps_max: float = 0.7, d_eps: float = 0.025,
               wait_factor: float = 2.0, N: int = 30, progress: bool = False, **model_options):
    """Run the paper's strip (N beads, no self-contact: a pushed strip does not fold) for
    every mu at once under the protocol ``kind``, with the implicit integrator (it reproduces
    AB2's states and forces: README "Speed and accuracy"). Returns (rows, model, wall_s)."""
    model = paper_model(N=N, mu=tuple(float(m) for m in mu), self_contact=False, **model_options)
    records = Records()
    segments = make_protocol(kind, model.L, model.u, eps_max, d_eps, wait_factor)
    sim = Simulation(model, segments, integrator="implicit", observers=[records])
    t0 = time.perf_counter()
    sim.run(progress=progress)
    return records.rows, model, time.perf_counter() - t0


def write_rows(path: Path, rows: list[dict], columns: list[str]) -> None:
    """The columns of rows as CSV (floats to 8 digits), written atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: (f"{v:.8g}" if isinstance(v, float) else v) for k, v in row.items()})
    replace_text(Path(path), buf.getvalue())
