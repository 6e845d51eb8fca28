"""The SM's bond-length dependence ("N = 15 / N = 30 / continuum"): the pinned state at
(eps_y, mu) = (0.10, 1.0) against the exact elastica as the chain is refined, N = 10 .. 240,
for the paper's clamp (k_b at the clamp vertex: an O(b0 / L) error) and the second-order clamp
(2 k_b there: O((b0 / L)^2), forces/bend.py), with the slopes of the errors fitted on
15 <= N <= 60. Beyond, the second-order clamp's errors reach a floor (1.5e-5 L in shape and
1.0% in f_y at N = 240) that refinement does not remove: the chain's extensibility (its axial
strain f_y EI / (L^2 EA) ~ 2%, against the inextensible elastica), which the third series, EA
raised 100-fold, shows falling as 1 / EA.

Each run starts from the linear-theory shape at eps_y = 0.1, holds the tip (mu -> inf) while
it settles, then records with mu = 1 (SM, compare.py: the comparison is made at the strain the
stretched chain really has)."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..compare import compare_pinned
from ..executor import run_tasks
from ..model import paper_model
from ..protocols import Segment
from ..simulation import Simulation
from .pushes import forget, write_rows

SERIES = {"paper": ("paper", 1.0), "second_order": ("second_order", 1.0),
          "second_order_stiff": ("second_order", 100.0)}
"""name -> (clamp, factor on the paper's k_st)."""
COLUMNS = ["clamp", "N", "shape_error_over_L", "fy_error", "mu_error", "state", "wall_s", "k_st_factor"]
ERRORS = {"shape_error_over_L": "shape (largest distance / L)", "fy_error": "|f_y / f_y,exact - 1|",
          "mu_error": "|mu_c / mu_c,exact - 1|"}


def pinned_simulation(N: int, clamp: str = "paper", k_st_factor: float = 1.0,
                      integrator: str = "implicit", dt: float | None = None,
                      tol: float | None = None) -> tuple:
    """(model, sim): the pinned run at eps_y = 0.10 (L = 14) from the buckled start, not yet run."""
    model = paper_model(N=N, length=14.0, mu=(1.0,), self_contact=False, clamp=clamp,
                        k_st=2.25e5 * k_st_factor, initial="buckled", eps_start=0.1)
    segments = [Segment(0.02, 0.0, "wait", False, pinned=True), Segment(0.05, 0.0, "wait", True)]
    sim = Simulation(model, segments, integrator=integrator, dt=dt,
                     integrator_options={"tol": tol} if tol else None)
    return model, sim


def pinned(N: int, clamp: str = "paper", k_st_factor: float = 1.0, integrator: str = "implicit",
           dt: float | None = None, tol: float | None = None) -> dict:
    """One pinned state at eps_y = 0.10 (L = 14) against the exact elastica."""
    model, sim = pinned_simulation(N, clamp, k_st_factor, integrator, dt, tol)
    t0 = time.perf_counter()
    snap = sim.run()
    c = compare_pinned(snap.x[0], snap.substrate[0].sum(axis=0), model.EI)
    return {"N": N, "clamp": clamp, "integrator": integrator, "k_st_factor": k_st_factor,
            "dt": sim.dt if integrator == "ab2" else None, "tol": tol, "steps": sim.state.steps,
            "wall_s": time.perf_counter() - t0, "stepping_s": sim.wall_s, "compile_s": sim.compile_s,
            "state": snap.states[0], "shape_error_over_L": c.shape_error, "fy_error": c.fy_error,
            "mu_error": c.mu_error}


def slope(rows, key) -> float:
    """d log(error) / d log(N), fitted on 15 <= N <= 60."""
    sel = [r for r in rows if 15 <= r["N"] <= 60]
    return float(np.polyfit(np.log([r["N"] for r in sel]), np.log([r[key] for r in sel]), 1)[0])


def discretization(out, quick: bool = False, progress: bool = False, parallel: dict | None = None) -> dict:
    """Run the study; writes OUT/discretization.csv and .png. Returns the errors at N = 15 and
    30 and the fitted slopes per series. parallel: executor options (executor.run_tasks), one
    task per run (kept in OUT/tasks/discretization/ until the CSV is written)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    Ns = (15, 20, 30, 60) if quick else (10, 15, 20, 30, 60, 120, 240)
    store = out / "tasks" / "discretization"
    tasks = [(f"{name}_N{N}", (N, *SERIES[name])) for name in SERIES for N in Ns
             if not (quick and name == "second_order_stiff" and N < 30)]   # --quick: its floor only
    rows, _, _ = run_tasks(pinned, tasks, store=store, **(parallel or {"jobs": 1}))
    write_rows(out / "discretization.csv", rows, COLUMNS)
    forget(store)
    summary = {}
    for name in SERIES:
        sel = [r for r, t in zip(rows, tasks) if t[0].startswith(f"{name}_N")]
        summary[name] = {"slopes": {k: round(slope(sel, k), 3) for k in ERRORS},
                          "shape_error": {r["N"]: float(f"{r['shape_error_over_L']:.3g}") for r in sel
                                          if r["N"] in (15, 30)}}
    plot(rows, summary, out / "discretization.png")
    return summary


def plot(rows, summary, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    for ax, (key, label) in zip(axes, ERRORS.items()):
        for (name, (clamp, k_st)), m in zip(SERIES.items(), ("o-", "s-", "^--")):
            sel = [r for r in rows if (r["clamp"], r["k_st_factor"]) == (clamp, k_st)]
            stiff = f", EA x {k_st:g}" if k_st != 1.0 else ""
            ax.loglog([r["N"] for r in sel], [r[key] for r in sel], m, ms=4,
                      label=f"{clamp} clamp{stiff} (slope {summary[name]['slopes'][key]:.2f})")
        ax.set_xlabel("N (beads)")
        ax.set_title(label, fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle(r"pinned state $(\epsilon_y, \mu) = (0.10, 1.0)$ against the exact elastica", fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)
