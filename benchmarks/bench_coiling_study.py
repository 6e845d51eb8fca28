"""The coiling study as physics: R / L_g and the loops at 40 L_g against H / L_g from 0.75 to 10
(two seeds of the feeder's noise), against mu (0, 0.2, 1) and against Q (10, 30, 100), all with
the study's defaults (studies.coiling.STUDY: 6 beads per L_g, d = L_g / 4, u dt = L_g / 160).

Each set is one `taichirod study coiling` run in OUT/<name>/ (a rerun skips the feeds it finds
there). The error bar of R is the two seeds' spread (their sd) added to the resolution error
measured at H = 3 L_g (results/coiling_work_precision.json: 0.9% at 6 beads per L_g),
taken as the same fraction at every H. Writes benchmarks/results/coiling_study.json and
renders/coiling_study.png, and prints the table (~10 minutes on two cores).

    python benchmarks/bench_coiling_study.py [--out runs/coiling_study] [--jobs 2]
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from taichirod.observers.coiling import STEADY_LOOPS
from taichirod.studies.coiling import STUDY, coiling_study

HERE = Path(__file__).parent
HEIGHTS = (0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0)
FEW = (1.0, 3.0, 6.0)
def resolution_error() -> float:
    """|R - R_ref| / R_ref of the study's resolution at H = 3 L_g (benchmarks/results/
    coiling_work_precision.json, from bench_coiling.py --work-precision): its bias, added to the
    seeds' spread in the error bar."""
    rows = json.loads((HERE / "results" / "coiling_work_precision.json").read_text())["rows"]
    return next(r["error"] for r in rows if r["solver"] == "incremental"
                and r["beads_per_Lg"] == STUDY["beads_per_Lg"])
BASE = dict(Q=10.0, mu=0.2, seed=0)
"""What `taichirod study coiling` passes by default, so that a set run from the command line
(with --heights, --seed, --mu or --Q only) is found and skipped."""
SETS = {"H_seed0": dict(BASE, heights=HEIGHTS), "H_seed1": dict(BASE, heights=HEIGHTS, seed=1),
        "mu0": dict(BASE, heights=FEW, mu=0.0), "mu1": dict(BASE, heights=FEW, mu=1.0),
        "Q30": dict(BASE, heights=FEW, Q=30.0), "Q100": dict(BASE, heights=FEW, Q=100.0)}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/coiling_study", help="folder of the studies")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="feeds at once")
    args = p.parse_args()
    runs = {name: coiling_study(Path(args.out) / name, fed=40.0, parallel={"jobs": args.jobs}, **kw)
            for name, kw in SETS.items()}
    bias = resolution_error()
    table = []
    for h in HEIGHTS:
        pair = [next(r for r in runs[f"H_seed{k}"] if r["H_over_Lg"] == h) for k in (0, 1)]
        R = np.array([r["R_over_Lg"] for r in pair])
        loops = np.array([r["n_loops"] for r in pair])
        steady = bool(np.all(np.isfinite(R)))
        row = {"H_over_Lg": h, "R_over_Lg": float(R.mean()) if steady else None,
               "R_error": float(R.std(ddof=1) + bias * R.mean()) if steady else None,
               "seeds": R.tolist(), "n_loops": float(loops.mean()),
               "contact_over_Lg": float(np.mean([r["contact_over_Lg"] for r in pair])),
               "loop_sd_over_Lg": float(np.mean([r["R_sd_over_Lg"] for r in pair])) if steady else None}
        for name in ("mu0", "mu1", "Q30", "Q100"):
            other = [r for r in runs[name] if r["H_over_Lg"] == h]
            if other:
                row[name] = {"R_over_Lg": other[0]["R_over_Lg"], "n_loops": other[0]["n_loops"]}
        table.append(row)
    (HERE / "results" / "coiling_study.json").write_text(json.dumps(table, indent=1, default=float))
    plot(table, HERE.parent / "renders" / "coiling_study.png")
    print(f"{'H/L_g':>6s} {'R/L_g':>7s} {'+-':>6s} {'loops':>6s} {'contact':>7s}   mu = 0   mu = 1   Q = 30  Q = 100")
    for r in table:
        R = "no coil" if r["R_over_Lg"] is None else f"{r['R_over_Lg']:7.3f} {r['R_error']:6.3f}"
        extra = "".join(f" {r[n]['R_over_Lg']:5.2f}({r[n]['n_loops']:.1f})" if n in r else ""
                        for n in ("mu0", "mu1", "Q30", "Q100"))
        print(f"{r['H_over_Lg']:6.2f} {R:>14s} {r['n_loops']:6.2f} {r['contact_over_Lg']:7.1f} {extra}")
    print("wrote benchmarks/results/coiling_study.json and renders/coiling_study.png")


VARIANTS = (("mu0", "x", "mu = 0"), ("mu1", "s", "mu = 1"), ("Q30", "^", "Q = 30"), ("Q100", "v", "Q = 100"))
COLOURS = {"mu0": "C1", "mu1": "C2", "Q30": "C3", "Q100": "C4"}


def plot(table, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    coil = [r for r in table if r["R_over_Lg"] is not None]
    a.errorbar([r["H_over_Lg"] for r in coil], [r["R_over_Lg"] for r in coil],
               yerr=[r["R_error"] for r in coil], fmt="o-", capsize=3, label="mu = 0.2, Q = 10 (2 seeds)")
    for name, marker, label in VARIANTS[1:]:
        pts = [(r["H_over_Lg"], r[name]["R_over_Lg"]) for r in table if name in r
               and np.isfinite(r[name]["R_over_Lg"])]
        if pts:
            a.plot(*zip(*pts), marker, color=COLOURS[name], label=label)
    a.set_xlabel("feeding height $H / L_g$")
    a.set_ylabel("steady coil radius $R / L_g$")
    a.set_title("coil radius at 40 $L_g$ fed (none where the loops stay < 2)", fontsize=9)
    a.legend(frameon=False, fontsize=8)
    b.plot([r["H_over_Lg"] for r in table], [r["n_loops"] for r in table], "o-", label="mu = 0.2, Q = 10")
    for name, marker, label in VARIANTS:
        pts = [(r["H_over_Lg"], r[name]["n_loops"]) for r in table if name in r]
        if pts:
            b.plot(*zip(*pts), marker, color=COLOURS[name], label=label)
    b.axhline(STEADY_LOOPS, color="k", lw=0.8, ls=":", label=f"steady from {STEADY_LOOPS} loops")
    b.set_xlabel("feeding height $H / L_g$")
    b.set_ylabel("loops at 40 $L_g$ fed")
    b.legend(frameon=False, fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
