"""Fig. 4(c, d): the slip distance x_end / L against eps_y at mu = 0.2, for the quasi-static
push and for the push followed by the pull back (the records on the way back), with the exact
elastica's quasi-static branch: pinned up to eps_slip(mu), then the tip on the friction
threshold f_x = mu f_y (theory.sliding_x_end). The paper: the tip slips at P -> CS, and on the
way back the strip never returns to P (hysteresis)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import theory
from .pushes import forget, push_sweep, write_rows

MU = 0.2
COLUMNS = ["direction", "mu", "eps_y", "state", "x_end_over_L", "slip_over_L_elastica"]


def slip_hysteresis(out, quick: bool = False, progress: bool = False, parallel: dict | None = None) -> dict:
    """Run the study; writes OUT/slip_hysteresis.csv and .png. Returns a summary. parallel:
    executor options (one task: the one rod, kept in OUT/tasks/ until the CSV is written)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    d_eps, eps_max = (0.05, 0.35) if quick else (0.0125, 0.35)
    store = out / "tasks" / "slip_hysteresis"
    rows, model, wall = push_sweep((MU,), kind="pull", eps_max=eps_max, d_eps=d_eps, progress=progress,
                                   parallel=parallel, store=store)
    branch = theory.sliding_x_end(MU, [r["eps_y"] for r in rows])
    for r, b in zip(rows, branch):
        r["slip_over_L_elastica"] = float(b) if r["direction"] == "push" else float("nan")
    write_rows(out / "slip_hysteresis.csv", rows, COLUMNS)
    forget(store)
    plot(rows, out / "slip_hysteresis.png")
    back = [r for r in rows if r["direction"] == "pull"]
    return {"rows": len(rows), "eps_slip_elastica": theory.eps_slip(MU),
            "P_on_the_way_back": sum(r["state"] == "P" for r in back), "wall_s": wall, "N": model.N}


def plot(rows, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    e = np.linspace(0.0, 0.35, 141)
    ax.plot(e, theory.sliding_x_end(MU, e), "k-", lw=1.2,
            label=r"elastica, tip on the threshold $f_x = \mu f_y$")
    for direction, m, c in (("push", "s", "tab:blue"), ("pull", "o", "tab:orange")):
        sel = [r for r in rows if r["direction"] == direction]
        ax.plot([r["eps_y"] for r in sel], [abs(r["x_end_over_L"]) for r in sel], m + "-", ms=4,
                color=c, mfc="none" if direction == "pull" else c, label=direction)
    ax.set_xlabel(r"$\epsilon_y$")
    ax.set_ylabel(r"$|x_{\rm end}| / L$")
    ax.set_title(rf"$\mu$ = {MU:g}")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=130)
    plt.close(fig)
