"""The paper's pushed strip as a study: one batch over mu under a clamp protocol (SM
"Detailed procedure to generate the phase diagram"), the observables of every record kept in
memory (observers/observables.rows), written as CSV. Used by the figure studies
(phase_diagram, force_strain, slip_hysteresis)."""
from __future__ import annotations

import csv
import io
import shutil
import time
from functools import partial
from pathlib import Path

from ..executor import cores, run_tasks
from ..files import replace_text
from ..model import paper_model
from ..observers.base import Observer
from ..observers.observables import rows
from ..protocols import make_protocol
from ..simulation import Simulation
from ..sweep import interleave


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
               wait_factor: float = 2.0, N: int = 30, progress: bool = False, parallel: dict | None = None,
               store: Path | None = None, integrator: str = "implicit", integrator_options: dict | None = None,
               **model_options):
    """Run the paper's strip (N beads, no self-contact: a pushed strip does not fold) for
    every mu at once under the protocol ``kind``, with the implicit integrator by default (it
    reproduces AB2's states and forces: README "Speed and accuracy"; integrator_options: its
    options, e.g. tol). parallel: executor options
    (executor, jobs, scheduler: executor.run_tasks; default one batch in this process), the mu
    dealt round-robin to that many tasks, their rows merged record by record as one batch
    writes them; store: where each finished task is kept (run_tasks), so that a study
    interrupted and started again skips it. Returns (rows, model, wall_s)."""
    mu = tuple(float(m) for m in mu)
    model = paper_model(N=N, mu=mu, self_contact=False, **model_options)
    options = (kind, eps_max, d_eps, wait_factor, N, integrator, integrator_options, model_options)
    parallel = parallel or {"jobs": 1}
    tasks = deal("mu", mu, options, parallel)
    t0 = time.perf_counter()
    parts, _, _ = run_tasks(partial(push_slice, progress=progress and len(tasks) == 1), tasks, store=store,
                            **parallel)
    rows = interleave(parts, [len(t[1][0]) for t in tasks])      # record by record, then rod by rod
    R = len(mu)
    rows = [row for j in range(0, len(rows), R) for row in sorted(rows[j:j + R], key=lambda r: r["rod"])]
    return rows, model, time.perf_counter() - t0


def deal(name: str, items: tuple, options, parallel: dict) -> list[tuple[str, tuple]]:
    """The rods ``items`` of a batch dealt round-robin to as many tasks as the executor has
    workers, so that they share the slow (slipping) rods: (key, (items[k::n], their numbers in
    the batch, options)) for the executor (run_tasks)."""
    n = min(len(items), parallel.get("jobs") or cores())
    return [(f"{name}{k:04d}", (items[k::n], range(k, len(items), n), options)) for k in range(n)]


def push_slice(mu, rods: range, options: tuple, progress: bool = False) -> list[dict]:
    """A task: the rows of the rods mu of push_sweep (their numbers there: rods)."""
    kind, eps_max, d_eps, wait_factor, N, integrator, integrator_options, model_options = options
    model = paper_model(N=N, mu=mu, self_contact=False, **model_options)
    records = Records()
    segments = make_protocol(kind, model.L, model.u, eps_max, d_eps, wait_factor)
    Simulation(model, segments, integrator=integrator, observers=[records],
               integrator_options=integrator_options).run(progress=progress)
    return [{**row, "rod": rods[row["rod"]]} for row in records.rows]


def forget(store: Path) -> None:
    """Remove a finished study's task store (push_sweep), and its folder once empty."""
    shutil.rmtree(store, ignore_errors=True)
    if store.parent.is_dir() and not any(store.parent.iterdir()):
        store.parent.rmdir()


def write_rows(path: Path, rows: list[dict], columns: list[str]) -> None:
    """The columns of rows as CSV (floats to 8 digits), written atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: (f"{v:.8g}" if isinstance(v, float) else v) for k, v in row.items()})
    replace_text(Path(path), buf.getvalue())
