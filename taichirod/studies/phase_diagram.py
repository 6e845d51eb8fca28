"""The phase diagram of Fig. 2 (push) and Fig. 4(e) (pull): the state P / PS / CS of the
strip at each (eps_y, mu), with the exact elastica's boundary mu_c(eps_y) (Eq. 3), its linear
limit 0.4451 sqrt(eps_y), the areal-contact strain (the semicircle's 1 - 2/pi and the exact
one), and the paper's experimental points drawn over it.

The push runs the SM's quasi-static protocol to eps_y = 0.7 in steps of 0.025 (one record,
one cell, per step); the pull pushes to 0.7 and then pulls back in the same steps, and its
cells are the records on the way back (SM "protocol for pulling processes").
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import theory
from .pushes import forget, push_sweep, write_rows

TOL, EVENT_TOL = 1e-5, 1e-6
"""The implicit step control of the diagrams (integrator_options). Where the slip begins, the
choice between PS and CS is decided by how well the step resolves the beads' switches between
sticking and sliding: without locating them (event_tol = 0) the row mu = 0.325 slipped to PS at
tol 1e-5 and 1e-7 where AB2 at dt = 1e-7 and 1e-8 slips to CS, and tol 1e-8 was needed; with
the switches located within EVENT_TOL (integrators/friction_events.py) every cell agrees at
tol 1e-5 (benchmarks/bench_phase_work_precision.py)."""
STEP_CONTROL = {"tol": TOL, "event_tol": EVENT_TOL}
EXPERIMENTS = ((0.19, 0.225), (0.14, 0.175))
"""The paper's experimental (eps_y, mu) at the slip (main text, Fig. 2)."""

COLUMNS = ["direction", "mu", "eps_y", "state", "x_end_over_L", "fx", "fy", "mu_c_elastica"]
MARK = {"P": ("^", "tab:green"), "PS": ("o", "tab:orange"), "CS": ("s", "tab:blue")}


def grid(quick: bool):
    """(mu values, d_eps, eps_max): the paper's 0.025 steps, or a coarse grid for --quick."""
    if quick:
        return np.round(np.arange(0.1, 1.0001, 0.15), 4), 0.05, 0.4
    return np.round(np.arange(0.05, 1.0001, 0.025), 4), 0.025, 0.7


def phase_diagram(out, protocol: str = "push", quick: bool = False, progress: bool = False,
                  parallel: dict | None = None) -> dict:
    """Run the study; writes OUT/phase_diagram_<protocol>.csv and .png. Returns a summary."""
    if protocol not in ("push", "pull"):
        raise ValueError(f"--protocol: push or pull, got {protocol!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mu, d_eps, eps_max = grid(quick)
    stem = out / f"phase_diagram_{protocol}"
    store = out / "tasks" / stem.name                     # finished tasks, kept if interrupted
    rows, model, wall = push_sweep(mu, kind=protocol, eps_max=eps_max, d_eps=d_eps, progress=progress,
                                   parallel=parallel, store=store, integrator_options=STEP_CONTROL)
    cells = [r for r in rows if r["direction"] == ("pull" if protocol == "pull" else "push")]
    eps = sorted({r["eps_y"] for r in cells})              # one solve per strain, not per cell
    mu_c = dict(zip(eps, theory.mu_c_curve(np.array(eps)).tolist()))
    for r in cells:
        r["mu_c_elastica"] = mu_c[r["eps_y"]]
    write_rows(stem.with_suffix(".csv"), cells, COLUMNS)
    forget(store)
    plot(cells, protocol, stem.with_suffix(".png"))
    counts = {s: sum(r["state"] == s for r in cells) for s in MARK}
    return {"cells": len(cells), "states": counts, "wall_s": wall, "N": model.N,
            "csv": str(stem.with_suffix(".csv")), "png": str(stem.with_suffix(".png"))}


def plot(cells, protocol, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9.0, 4.8), constrained_layout=True)
    draw(ax, cells, f"{protocol} protocol" + (" (the records on the way back)" if protocol == "pull" else ""))
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=130)
    plt.close(fig)


def draw(ax, cells, title: str) -> None:
    """The cells' states on ax, with the exact elastica's boundary, its linear limit, the
    areal-contact strains and the experimental points."""
    for state, (m, c) in MARK.items():
        sel = [r for r in cells if r["state"] == state]
        ax.scatter([r["eps_y"] for r in sel], [r["mu"] for r in sel], marker=m, s=18, color=c,
                   label=state)
    e_area = theory.eps_areal_contact()
    e = np.linspace(1e-3, 0.999 * e_area, 200)
    ax.plot(e, theory.mu_c_curve(e), "k-", lw=1.5, label=r"exact elastica $\mu_c(\epsilon_y)$")
    ax.plot(e, theory.linear_mu_c(e), "k--", lw=1, label=r"$0.4451\sqrt{\epsilon_y}$")
    ax.axvline(theory.EPS_MAX_SEMICIRCLE, color="gray", ls=":", lw=1, label=r"$1 - 2/\pi$")
    ax.axvline(e_area, color="gray", ls="-.", lw=1, label="areal contact (exact)")
    ex = np.array(EXPERIMENTS)
    ax.scatter(ex[:, 0], ex[:, 1], marker="*", s=160, color="crimson", zorder=5,
               label="experiments (paper)")
    ax.set_xlabel(r"$\epsilon_y$")
    ax.set_ylabel(r"$\mu$")
    ax.set_ylim(0, 1.05)
    ax.set_title(title)
