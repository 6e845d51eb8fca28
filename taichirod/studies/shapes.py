"""Fig. 4(a, b) and the SM's snapshots: the pinned shape at (eps_y, mu) = (0.10, 1.0) against
the exact elastica, the critical P state at (0.35, 1.0) near the P-PS boundary, and one example
each of P, PS (0.40, 0.6) and CS (0.25, 0.2), from one pushed batch over mu = 1.0, 0.6, 0.2."""
from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from ..compare import compare_pinned
from ..executor import run_tasks
from ..model import paper_model
from ..observers.base import Observer
from ..protocols import make_protocol
from ..simulation import Simulation
from .pushes import deal, forget, write_rows

SHOWN = {"a": (0.10, 1.0), "b": (0.35, 1.0), "P": (0.10, 1.0), "PS": (0.40, 0.6), "CS": (0.25, 0.2)}
"""panel -> (eps_y, mu)."""
COLUMNS = ["panel", "mu", "eps_y", "state", "bead", "x_over_L", "y_over_L"]


class Shapes(Observer):
    """The bead positions and states at the recorded strains that SHOWN asks for."""

    def begin(self, sim) -> None:
        self.model, self.kept = sim.model, {}

    def sample(self, snap) -> None:
        if not snap.record:
            return
        for r, mu in enumerate(self.model.mu):
            for panel, (eps, m) in SHOWN.items():
                if m == mu and abs(snap.eps_y[r] - eps) < 1e-9:
                    self.kept[panel] = (snap.x[r].copy(), snap.states[r],
                                        snap.substrate[r].sum(axis=0))


def shapes(out, quick: bool = False, progress: bool = False, parallel: dict | None = None) -> dict:
    """Run the study; writes OUT/shapes.csv and .png. Returns each panel's state and, where the
    exact elastica has a pinned state at the chain's real strain, the shape error / L.
    parallel: executor options (executor.run_tasks), the rods mu = 1.0, 0.6, 0.2 dealt to
    tasks (kept in OUT/tasks/shapes/ until the CSV is written)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mu_all = (1.0, 0.6, 0.2)
    model = paper_model(N=30, mu=mu_all, self_contact=False)
    parallel = parallel or {"jobs": 1}
    store = out / "tasks" / "shapes"
    parts, _, _ = run_tasks(partial(shapes_slice, progress=progress and parallel.get("jobs") == 1),
                            deal("mu", mu_all, 0.05 if quick else 0.025, parallel), store=store, **parallel)
    kept = {panel: (np.array(x), state, np.array(F)) for part in parts for panel, (x, state, F) in part.items()}
    rows, summary = [], {}
    for panel, (eps, mu) in SHOWN.items():
        x, state, F = kept[panel]
        error = float("nan")
        if state == "P":
            try:
                error = float(compare_pinned(x, F, model.EI).shape_error)
            except ValueError:                             # beyond the elastica's areal contact
                pass
        summary[panel] = {"state": state, "shape_error_over_L": error}
        rows += [{"panel": panel, "mu": mu, "eps_y": eps, "state": state, "bead": i,
                  "x_over_L": float(p[0] / model.L), "y_over_L": float(p[1] / model.L)}
                 for i, p in enumerate(x[:-1])]
    write_rows(out / "shapes.csv", rows, COLUMNS)
    forget(store)
    plot(kept, model, out / "shapes.png")
    return summary


def shapes_slice(mu, rods: range, d_eps: float, progress: bool = False) -> dict:
    """A task: the rods mu pushed to eps_y = 0.4 in steps d_eps; panel -> (x, state, F) of the
    panels SHOWN asks of them (lists, for the store)."""
    model = paper_model(N=30, mu=mu, self_contact=False)
    keep = Shapes()
    segments = make_protocol("push", model.L, model.u, 0.40, d_eps, 2.0)
    Simulation(model, segments, integrator="implicit", observers=[keep]).run(progress=progress)
    return {panel: (x.tolist(), state, F.tolist()) for panel, (x, state, F) in keep.kept.items()}


def plot(kept, model, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 4.4), constrained_layout=True)
    for ax, panel in zip(axes[:2], ("a", "b")):
        x, state, F = kept[panel]
        eps, mu = SHOWN[panel]
        pts = x[:-1] / model.L
        ax.plot(pts[:, 0], pts[:, 1], "s", ms=4, mfc="none", label=f"N = 30, {state}")
        try:
            c = compare_pinned(x, F, model.EI)
            cx, cy = c.exact.shape(400)
            S = np.linalg.norm(np.diff(x[:-1, :2], axis=0), axis=1).sum() / model.L
            sign = 1.0 if pts[len(pts) // 2, 0] >= pts[0, 0] else -1.0
            ax.plot(pts[0, 0] + sign * cx * S, pts[0, 1] + cy * S, "k-", lw=1,
                    label=f"exact elastica (error {c.shape_error:.1e} L)")
        except ValueError:
            ax.text(0.02, 0.02, "no pinned elastica at this strain (areal contact)",
                    transform=ax.transAxes, fontsize=7)
        ax.set_title(f"({panel}) $(\\epsilon_y, \\mu)$ = ({eps:g}, {mu:g})", fontsize=9)
    for panel, colour in zip(("P", "PS", "CS"), ("tab:green", "tab:orange", "tab:blue")):
        x, state, _ = kept[panel]
        eps, mu = SHOWN[panel]
        axes[2].plot(x[:-1, 0] / model.L, x[:-1, 1] / model.L, "o-", ms=3, color=colour,
                     label=f"{state}: ({eps:g}, {mu:g})")
    axes[2].set_title("examples of the states", fontsize=9)
    for ax in axes:
        ax.axhline(0.0, color="gray", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlabel("x / L")
        ax.legend(fontsize=7, loc="best")
    axes[0].set_ylabel("y / L")
    fig.savefig(path, dpi=130)
    plt.close(fig)
