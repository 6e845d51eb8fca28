"""Fig. 3: the substrate's total tangential and normal forces f_x, f_y = F L^2 / EI on the
pushed strip against eps_y, at mu = 0.225 (P -> CS: the tip slips and the forces drop at
once) and mu = 0.40 (P -> PS: continuous), with the exact pinned elastica's f_x, f_y, which
the P states follow. The plot shows |f_x|: the strip buckles to either side (here to -x)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import theory
from .pushes import forget, push_sweep, write_rows

MU = (0.225, 0.40)
COLUMNS = ["mu", "eps_y", "state", "fx", "fy", "x_end_over_L", "fx_elastica", "fy_elastica"]


def force_strain(out, quick: bool = False, progress: bool = False, parallel: dict | None = None) -> dict:
    """Run the study; writes OUT/force_strain.csv and .png. Returns a summary with, per mu,
    the first strain that is not P and its state."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    d_eps, eps_max = (0.05, 0.45) if quick else (0.0125, 0.5)
    store = out / "tasks" / "force_strain"                # finished tasks, kept if interrupted
    rows, model, wall = push_sweep(MU, kind="push", eps_max=eps_max, d_eps=d_eps, progress=progress,
                                   parallel=parallel, store=store)
    e_area = theory.eps_areal_contact()
    pins = {e: theory.solve_pinned(e) for e in {r["eps_y"] for r in rows} if 0 < e < e_area}
    for r in rows:
        pin = pins.get(r["eps_y"])                         # one solve per strain, not per mu
        r["fx_elastica"] = pin.fx if pin else float("nan")
        r["fy_elastica"] = pin.fy if pin else float("nan")
    write_rows(out / "force_strain.csv", rows, COLUMNS)
    forget(store)
    plot(rows, out / "force_strain.png")
    first = {}
    for mu in MU:
        later = [r for r in rows if r["mu"] == mu and r["state"] != "P"]
        first[mu] = (later[0]["eps_y"], later[0]["state"]) if later else (float("nan"), "P")
    return {"rows": len(rows), "first_slip": first, "wall_s": wall, "N": model.N}


def plot(rows, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    e = np.linspace(0.005, 0.999 * theory.eps_areal_contact(), 120)
    pins = [theory.solve_pinned(x) for x in e]
    for ax, key in zip(axes, ("fx", "fy")):
        ax.plot(e, [getattr(p, key) for p in pins], "k-", lw=1.2, label="exact pinned elastica")
        for mu, c in zip(MU, ("tab:blue", "tab:orange")):
            sel = [r for r in rows if r["mu"] == mu]
            ax.plot([r["eps_y"] for r in sel], [abs(r[key]) for r in sel], "o-", ms=3, color=c,
                    label=rf"$\mu$ = {mu:g}")
        ax.set_xlabel(r"$\epsilon_y$")
        ax.set_ylabel(rf"$|f_{key[1]}| = |F_{key[1]}| L^2 / EI$")
    axes[0].set_title("(the strip buckles to either side: f_x's sign is a mirror image)", fontsize=8)
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=130)
    plt.close(fig)
