"""The SM's "On the modeling of kinetic friction": the push phase diagram (Fig. 2) with a
velocity threshold on static friction, a bead sticking (SM Eq. 9) only while its in-plane
speed |dx_j/dt| < v_th, for v_th = delta_x / delta_t and 0.01 delta_x / delta_t (the SM's
delta_x = 1e-4 b0, delta_t = 1e-7 (2 b0 / u): 500 u and 5 u), against the rule without a
threshold. The paper: the P boundary does not move (the slip is decided statically), and only
the PS-CS boundary shifts, CS reaching larger mu at the small threshold.

The speed threshold is an event that the implicit step must resolve. The diagrams without a
threshold and at dx/dt run at the phase diagram's step control (phase_diagram.STEP_CONTROL:
tol 1e-5, the friction switches located within 1e-6); the one at 0.01 dx/dt (5 u) runs at
tol 1e-8 (CONTROL): there the row mu = 0.40 is not converged with the switches located (CS from
eps_y = 0.375 at tol 1e-5, 3e-6 and 3e-7, PS at 1e-6, where AB2 at dt = 1e-7 holds PS:
benchmarks/data/kinetic_ab2_mu0.40_v5_to0.40.json), and tol 1e-5 without locating them slid
mu = 0.30 and 0.40 to CS where AB2 holds P or PS (benchmarks/bench_kinetic_friction.py).
"""
from __future__ import annotations

from pathlib import Path

from ..integrators.ab2 import PAPER_DT
from ..model import B0_PAPER
from .phase_diagram import MARK, STEP_CONTROL, draw, grid
from .pushes import forget, push_sweep, write_rows

DELTA_X_OVER_DELTA_T = 1e-4 * B0_PAPER / PAPER_DT
"""The SM's delta_x / delta_t [u]: its noise 1e-4 b0 over its AB2 step 1e-7 (2 b0 / u)."""
THRESHOLDS = {"none": None, "dx/dt": DELTA_X_OVER_DELTA_T, "0.01 dx/dt": 0.01 * DELTA_X_OVER_DELTA_T}
"""The rule without a threshold (the main text) and the SM's two thresholds."""
CONTROL = {"none": STEP_CONTROL, "dx/dt": STEP_CONTROL, "0.01 dx/dt": {"tol": 1e-8, "event_tol": 0.0}}
"""The implicit integrator's options per threshold (above)."""
QUICK = ((0.4, 1.0), 0.05, 0.4)
"""--quick's (mu, d_eps, eps_max): two rods that go P -> PS (a sliding rod with the threshold
takes 30-80 s at tol 1e-8: the slip's length with v_th is tests/test_implicit.py's)."""
COLUMNS = ["v_th", "v_th_over_u", "mu", "eps_y", "state", "x_end_over_L", "fx", "fy"]


def kinetic_friction(out, quick: bool = False, progress: bool = False, parallel: dict | None = None) -> dict:
    """Run the study; writes OUT/kinetic_friction.csv and .png. Returns a summary: the states
    counted per threshold, the cells whose state differs from the rule without one, and
    whether the P cells are the same for every threshold."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mu, d_eps, eps_max = QUICK if quick else grid(False)
    cells, walls = {}, {}
    stores = {name: out / "tasks" / f"kinetic_friction_{_slug(name)}" for name in THRESHOLDS}  # kept
    for name, v_th in THRESHOLDS.items():                                               # if interrupted
        rows, model, walls[name] = push_sweep(mu, kind="push", eps_max=eps_max, d_eps=d_eps,
                                              progress=progress, parallel=parallel, store=stores[name],
                                              integrator_options=CONTROL[name],
                                              **({} if v_th is None else {"v_th": v_th}))
        cells[name] = [{**r, "v_th": name, "v_th_over_u": v_th if v_th else float("inf")} for r in rows]
    write_rows(out / "kinetic_friction.csv", [r for rows in cells.values() for r in rows], COLUMNS)
    for store in stores.values():
        forget(store)
    plot(cells, out / "kinetic_friction.png")
    states = {name: {(r["mu"], r["eps_y"]): r["state"] for r in rows} for name, rows in cells.items()}
    base = states["none"]
    pinned = {name: {k for k, s in st.items() if s == "P"} for name, st in states.items()}
    return {"cells": len(base),
            "states": {name: {s: sum(v == s for v in st.values()) for s in MARK} for name, st in states.items()},
            "changed": {name: sum(st[k] != base[k] for k in base) for name, st in states.items() if name != "none"},
            "same_P": all(p == pinned["none"] for p in pinned.values()),
            "wall_s": sum(walls.values()), "N": model.N}


def _slug(name: str) -> str:
    return name.replace(" ", "_").replace("/", "_over_").replace(".", "p")


def plot(cells: dict, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(cells), figsize=(5.0 * len(cells) + 2.5, 4.6), sharey=True,
                             constrained_layout=True)
    for ax, (name, rows) in zip(axes, cells.items()):
        v_th = THRESHOLDS[name]
        draw(ax, rows, "no threshold (main text)" if v_th is None else rf"$v_{{th}}$ = {name} = {v_th:g} u")
    axes[-1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=130)
    plt.close(fig)
