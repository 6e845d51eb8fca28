"""The stacked steady coil's radius and its error bar (issue: a steady coil of a slender string):
the thin string with friction between string and string (capsules of d = L_g / 20, mu_self = 1,
the coiling study's thin_mu_self1_45) fed from H = 3 L_g to 45 L_g, and the same feed changed
one ingredient at a time:
- bpl8: 8 beads per L_g instead of 6 (resolution);
- step: half the step, u dt = L_g / 320;
- seed1 .. seed7: other draws of the feeder's noise (the pattern a feed lays is one
  realisation: an ensemble says how often a stacked steady coil forms, and its spread);
- Q100: the feed 10x slower (Q = 100, the laying's quasi-static limit within ~1%); mu_self2:
  twice the friction between strings; mu1, mu1_seed1, mu1_seed2 (mu1_step at half the step):
  the substrate's mu = 1 = mu_self (a loop
  on the pile and one on the substrate then lie on floors of the same friction): physics, not
  numerics, so not in the error bar; H1, H10: fed from H = 1 and 10 L_g instead of 3 (the
  coiling study's rows from those heights, laid again with the settle fix); mu1_90: mu1 fed to
  90 L_g (does the stack without a friction contrast stay steady? hours: stopped at 60 L_g here,
  its loops in results/reanalysed_feeds.txt; run only with --long or --set mu1_90).
Each set is one coiling study in OUT/<name>/ (a rerun skips the feeds it finds there). Writes
benchmarks/results/stacked_coil.json and prints, per feed, what formed, R_C / L_g and the wall
time, then R_C over the draws of the noise that formed a steady coil and its error bar
(error_bar: their spread, R_C's standard error, the changes with resolution and step).
~1-15 minutes a feed on one core; the sets run at once on --jobs worker processes.

    python benchmarks/bench_stacked_coil.py [--out runs/stacked_coil] [--set NAME ...] [--long] [--jobs 2]
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from bench_coiling_study import STEP, THIN, friction, run_sets

HERE = Path(__file__).parent
BASE = friction(THIN, 1.0)
SETS = {"base": BASE, "bpl8": dict(BASE, beads_per_Lg=8), "step": dict(BASE, step=STEP / 2),
        **{f"seed{s}": dict(BASE, seed=s) for s in range(1, 8)}, "Q100": dict(BASE, Q=100.0),
        "mu_self2": friction(THIN, 2.0), "mu1": dict(BASE, mu=1.0),
        "mu1_seed1": dict(BASE, mu=1.0, seed=1), "H1": dict(BASE, heights=(1.0,)),
        "H10": dict(BASE, heights=(10.0,)), "mu1_90": dict(BASE, mu=1.0, fed=90.0),
        "mu1_seed2": dict(BASE, mu=1.0, seed=2), "mu1_step": dict(BASE, mu=1.0, step=STEP / 2)}
LONG = ("mu1_90",)
"""The sets of hours, left out of a full run without --long."""
H, FED = 3.0, 45.0
KEEP = ("R_C_over_Lg", "R_C_err_over_Lg", "R_C_sd_over_Lg", "loops", "steady_loops",
        "fed_steady_over_Lg", "layers", "pattern", "R_over_Lg", "overlap_over_sigma", "steps", "wall_s")


def error_bar(rows: dict) -> dict:
    """R_C / L_g over the draws of the noise (base, seed*) that formed a steady coil, with its
    error: the root sum of squares of the mean standard error of R_C, of the draws' spread
    (their standard deviation) and of the changes with resolution and step (from that mean);
    a check that formed no steady coil gives no change and is named in "not_steady"."""
    draws = {n: r["R_C_over_Lg"] for n, r in rows.items() if n == "base" or n.startswith("seed")}
    steady = {n: v for n, v in draws.items() if np.isfinite(v)}
    R = float(np.mean(list(steady.values()))) if steady else float("nan")
    spread = float(np.std(list(steady.values()), ddof=1)) if len(steady) > 1 else 0.0
    err = float(np.mean([rows[n]["R_C_err_over_Lg"] for n in steady])) if steady else float("nan")
    change = {n: rows[n]["R_C_over_Lg"] - R for n in ("bpl8", "step")
              if n in rows and np.isfinite(rows[n]["R_C_over_Lg"])}
    return {"R_C_over_Lg": R, "steady_draws": f"{len(steady)} of {len(draws)}", "draws": draws,
            "draws_sd": spread, "standard_error": err, "changes": change,
            "not_steady": [n for n, r in rows.items() if not np.isfinite(r["R_C_over_Lg"])],
            "error": float(np.sqrt(err ** 2 + spread ** 2 + sum(v ** 2 for v in change.values())))}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/stacked_coil", help="folder of the studies")
    p.add_argument("--set", nargs="*", choices=sorted(SETS), help="run only these sets (no summary)")
    p.add_argument("--long", action="store_true", help=f"a full run with {', '.join(LONG)} too (hours)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="sets at once")
    args = p.parse_args()
    out = Path(args.out)
    names = args.set or [n for n in SETS if args.long or n not in LONG]
    tasks = {}
    for name in names:
        options = dict(SETS[name])
        tasks[name] = (options, options.pop("heights", (H,)), options.pop("fed", FED))
    rows = {name: found[0] for name, found in run_sets(tasks, out, args.jobs).items()}
    for name, r in rows.items():
        print(f"{name:6s} {r['pattern']:28s} loops {r['loops']:2d} steady {r['steady_loops']:2d} "
              f"from {r['fed_steady_over_Lg']:5.1f} L_g  R_C/L_g {r['R_C_over_Lg']:.4f} "
              f"+- {r['R_C_err_over_Lg']:.4f}  layers {r['layers']:.2f}  newest {r['R_over_Lg']:.3f}  "
              f"{r['wall_s']:.0f} s", flush=True)
    if args.set:
        return
    bar = error_bar(rows)
    sets = {n: {"options": SETS[n], **{k: rows[n][k] for k in KEEP}} for n in rows}
    result = {"H_over_Lg": H, "fed_over_Lg": FED, "sets": sets, "R_C": bar}
    (HERE / "results" / "stacked_coil.json").write_text(json.dumps(result, indent=1, default=float))
    print(f"R_C / L_g = {bar['R_C_over_Lg']:.4f} +- {bar['error']:.4f}  (steady in {bar['steady_draws']} draws, "
          f"their sd {bar['draws_sd']:.4f}, standard error {bar['standard_error']:.4f}, changes "
          f"{ {k: round(v, 4) for k, v in bar['changes'].items()} }, not steady: {', '.join(bar['not_steady'])})")


if __name__ == "__main__":
    main()
