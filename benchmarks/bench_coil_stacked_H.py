"""R_C against H of the stacked coil: the thin string with friction between string and string
(capsules of d = L_g / 20, 6 beads per L_g, mu_self = 1, substrate mu = 0.2, Q = 10), fed from
H = 0.5-10 L_g to 90 L_g and from H = 20, 30 L_g to 110 L_g (the laying's lengths,
bench_coiling_study.py), each height twice: the whole coil in the solver (the reference), and
with a horizon of 15 L_g (integrator.horizon, levers section 15); 300 records, one feed per set
on --jobs workers (a rerun reuses the finished feeds). Writes benchmarks/results/coil_stacked_H.json
(one row per height: each feed's R_C and its standard error, loops, pattern, layers and wall, and
the horizon's deviation) and renders/coil_stacked_H.png (R_C / L_g against H / L_g beside the
laying's of coiling_study.json, and each reference feed's loops as laid), and prints the table
(README "Coiling physics", the two regimes).

    python benchmarks/bench_coil_stacked_H.py [--out runs/coil_stacked_H] [--jobs 2]
"""
import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from bench_coiling_study import L_G, RESULT, THIN, friction, loops, run_sets

HERE = Path(__file__).parent
HORIZON = 15.0
STRING = friction(THIN, 1.0)
HEIGHTS = (0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 30.0)
FED = {h: 90.0 if h <= 10 else 110.0 for h in HEIGHTS}
SETS = {**{f"full_H_{h:g}": (STRING, (h,), FED[h]) for h in HEIGHTS},
        **{f"H_{h:g}": (dict(STRING, horizon=HORIZON), (h,), FED[h]) for h in HEIGHTS}}
"""full_H_h: the whole coil in the solver; H_h: with the horizon."""
OUT = HERE / "results" / "coil_stacked_H.json"
PLOT = HERE.parent / "renders" / "coil_stacked_H.png"


def plot(rows: list[dict], out: Path, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.6), constrained_layout=True)
    laying = json.loads(RESULT.read_text())["sets"]
    lay = sorted(r for name in ("laying", "laying_high") for r in
                 ((x["H_over_Lg"], x["R_C_over_Lg"]) for x in laying[name]["rows"]))
    a.plot(*zip(*lay), "o-", color="0.5", mfc="none", label="the laying (no self-contact), coiling_study.json")
    for key, style, label in (("full", "*-", "stacked coil, mu_self = 1 ($R_C$, standard error)"),
                              ("horizon", "o:", f"the same with a horizon of {HORIZON:g} $L_g$")):
        pts = [(r["H_over_Lg"], r[key]) for r in rows if np.isfinite(r[key]["R_C_over_Lg"])]
        a.errorbar([h for h, _ in pts], [f["R_C_over_Lg"] for _, f in pts], yerr=[f["R_C_err_over_Lg"] for _, f in pts],
                   fmt=style, color="C3", mfc="C3" if key == "full" else "none", ms=10 if key == "full" else 7,
                   capsize=3, label=label)
        for r in rows:
            if not np.isfinite(r[key]["R_C_over_Lg"]):
                a.plot(r["H_over_Lg"], r[key]["last_loop_over_Lg"], "x", color="C3", ms=8)
    a.set_xscale("log")
    a.set_xlabel("$H/L_g$")
    a.set_ylabel("$R_C/L_g$ (x: the last loop, no steady coil)")
    a.legend(fontsize=7, frameon=False)
    cmap = plt.get_cmap("viridis")
    for k, r in enumerate(rows):
        lp = loops(out / f"full_H_{r['H_over_Lg']:g}", r["H_over_Lg"])
        b.plot([x["fed_length"] / L_G for x in lp], [x["radius"] / L_G for x in lp], "o-", ms=3,
               color=cmap(k / max(1, len(rows) - 1)), label=f"H = {r['H_over_Lg']:g} $L_g$")
    b.set_xlabel("fed length $/L_g$ when the loop was laid (the reference feeds)")
    b.set_ylabel("the loop's radius $/L_g$")
    b.legend(fontsize=7, frameon=False, ncol=2)
    fig.savefig(path, dpi=130)
    plt.close(fig)


KEEP = ("R_C_over_Lg", "R_C_err_over_Lg", "R_C_sd_over_Lg", "loops", "steady_loops", "fed_steady_over_Lg",
        "layers", "pattern", "wall_s", "steps")


def feed_row(runs: dict, out: Path, name: str, h: float) -> dict:
    (r,) = runs[name]
    radii = [x["radius"] / L_G for x in loops(out / name, h)]
    return {**{k: r[k] for k in KEEP}, "last_loop_over_Lg": radii[-1] if radii else None, "loops_over_Lg": radii}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/coil_stacked_H", help="folder of the feeds")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="feeds at once")
    args = p.parse_args()
    out = Path(args.out)
    t0 = time.perf_counter()
    runs = run_sets(SETS, out, args.jobs, order=sorted(SETS, key=lambda n: (not n.startswith("full"), -float(n.split("_")[-1]))))
    wall = time.perf_counter() - t0
    rows = []
    for h in HEIGHTS:
        full, cut = feed_row(runs, out, f"full_H_{h:g}", h), feed_row(runs, out, f"H_{h:g}", h)
        rows.append({"H_over_Lg": h, "fed_over_Lg": FED[h], "full": full, "horizon": cut,
                     "deviation": cut["R_C_over_Lg"] / full["R_C_over_Lg"] - 1.0})
    OUT.write_text(json.dumps({"options": STRING, "horizon": HORIZON, "rows": rows,
                               "wall_s": {"call": wall, "jobs": args.jobs}}, indent=1, default=float))
    plot(rows, out, PLOT)
    print("H / L_g  fed / L_g  R_C / L_g +- err (pattern, layers, wall)  with the horizon  deviation")
    for r in rows:
        f, c = r["full"], r["horizon"]
        print(f"{r['H_over_Lg']:7g}  {r['fed_over_Lg']:9g}  {f['R_C_over_Lg']:.4f} +- {f['R_C_err_over_Lg']:.4f} "
              f"({f['pattern']}, {f['layers']:.2f}, {f['wall_s']:.0f} s)  {c['R_C_over_Lg']:.4f} ({c['wall_s']:.0f} s)  "
              f"{100 * r['deviation']:+.2f}%")
    print(f"{wall:.0f} s on {args.jobs} workers; {OUT}, {PLOT}")


if __name__ == "__main__":
    main()
