"""R_C against H of the stacked coil: the thin string with friction between string and string
(capsules of d = L_g / 20, 6 beads per L_g, mu_self = 1, substrate mu = 0.2, Q = 10), fed from
H = 0.5-10 L_g to 90 L_g and from H = 20, 30 L_g to 110 L_g (the laying's lengths,
bench_coiling_study.py), with a horizon of 15 L_g (integrator.horizon: R_C within 0.5% of the
feed without one at H = 3 L_g, levers section 15), 300 records, one feed per set on --jobs
workers. Writes benchmarks/results/coil_stacked_H.json (each feed's row: R_C and its standard
error, the loops, the pattern, the layers, the wall) and renders/coil_stacked_H.png (R_C / L_g
against H / L_g beside the laying's of coiling_study.json, and each feed's loops as laid), and
prints the table (README "Coiling physics", the two regimes).

    python benchmarks/bench_coil_stacked_H.py [--out runs/coil_stacked_H] [--jobs 2]
"""
import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from bench_coiling_study import L_G, RESULT, SAMPLES, THIN, friction, loops, run_sets

HERE = Path(__file__).parent
HORIZON = 15.0
STRING = dict(friction(THIN, 1.0), horizon=HORIZON)
SETS = {f"H_{h:g}": (STRING, (h,), 90.0 if h <= 10 else 110.0) for h in (0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 30.0)}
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
    steady = [r for r in rows if np.isfinite(r["R_C_over_Lg"])]
    a.errorbar([r["H_over_Lg"] for r in steady], [r["R_C_over_Lg"] for r in steady],
               yerr=[r["R_C_err_over_Lg"] for r in steady], fmt="*-", color="C3", ms=10, capsize=3,
               label=f"stacked coil, mu_self = 1, horizon {HORIZON:g} $L_g$ ($R_C$, standard error)")
    for r in rows:
        if not np.isfinite(r["R_C_over_Lg"]):
            a.plot(r["H_over_Lg"], r["last_loop_over_Lg"], "x", color="C3", ms=8)
    a.set_xscale("log")
    a.set_xlabel("$H/L_g$")
    a.set_ylabel("$R_C/L_g$ (x: the last loop, no steady coil)")
    a.legend(fontsize=7, frameon=False)
    cmap = plt.get_cmap("viridis")
    for k, r in enumerate(rows):
        lp = loops(out / f"H_{r['H_over_Lg']:g}", r["H_over_Lg"])
        b.plot([x["fed_length"] / L_G for x in lp], [x["radius"] / L_G for x in lp], "o-", ms=3,
               color=cmap(k / max(1, len(rows) - 1)), label=f"H = {r['H_over_Lg']:g} $L_g$")
    b.set_xlabel("fed length $/L_g$ when the loop was laid")
    b.set_ylabel("the loop's radius $/L_g$")
    b.legend(fontsize=7, frameon=False, ncol=2)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/coil_stacked_H", help="folder of the feeds")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="feeds at once")
    args = p.parse_args()
    out = Path(args.out)
    t0 = time.perf_counter()
    runs = run_sets(SETS, out, args.jobs, order=sorted(SETS, key=lambda n: -float(n[2:])))
    wall = time.perf_counter() - t0
    keep = ("H_over_Lg", "R_C_over_Lg", "R_C_err_over_Lg", "R_C_sd_over_Lg", "loops", "steady_loops",
            "fed_steady_over_Lg", "layers", "pattern", "wall_s", "steps")
    rows = []
    for name, (_, (h,), fed) in SETS.items():
        (r,) = runs[name]
        radii = [x["radius"] / L_G for x in loops(out / name, h)]
        rows.append({**{k: r[k] for k in keep}, "fed_over_Lg": fed, "last_loop_over_Lg": radii[-1] if radii else None,
                     "loops_over_Lg": radii})
    OUT.write_text(json.dumps({"options": STRING, "rows": rows, "wall_s": {"call": wall, "jobs": args.jobs}},
                              indent=1, default=float))
    plot(rows, out, PLOT)
    print("H / L_g  fed / L_g  R_C / L_g  +- err   loops  layers  pattern  wall [s]")
    for r in rows:
        print(f"{r['H_over_Lg']:7g}  {r['fed_over_Lg']:9g}  {r['R_C_over_Lg']:9.4f}  {r['R_C_err_over_Lg']:6.4f}  "
              f"{r['loops']:5d}  {r['layers']:6.2f}  {r['pattern']}  {r['wall_s']:.0f}")
    print(f"{wall:.0f} s on {args.jobs} workers; {OUT}, {PLOT}")


if __name__ == "__main__":
    main()
