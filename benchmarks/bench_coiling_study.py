"""The coiling study as physics (issue: a steady coil of a slender string): the steady coil
radius R_C / L_g (observers/coiling.steady_loops) against H / L_g, and what forms instead.

Sets, each one coiling study in OUT/<name>/ (a rerun skips the feeds it finds there):
- laying: the string's loops pass through each other (no self-contact): the laying mechanics
  alone, H = 0.5 .. 30 L_g, and its checks at H = 1, 3, 10: 8 beads per L_g (resolution), half
  the step, the feeder's noise of seed 1, every bead solved at every step (settle off, H = 3);
  the substrate's mu = 1; the slower feeds Q = 100
  (H = 0.5 .. 10) and 1000 (H = 1, 3, 10) towards the quasi-static limit;
- thin, thinner, thick: the string with self-contact, capsules of d = L_g / 20 with mu_self = 0,
  0.2, 0.5 and 1 fed to 45 L_g (_45; with --long also 0 and 1 to 90 L_g: mu_self = 1 took 55 minutes on 2026-12-22), of
  d = L_g / 50 with mu_self = 1, and of d = L_g / 4 with mu_self = 0 and 0.5, all from H = 3 L_g
  (the costly sets: 1-7 minutes a feed on 2026-12-21).
All at 6 beads per L_g (but the resolution check), Q = 10, mu = 0.2, u dt = L_g / 160, 300
records. The error bar of R_C is the root sum of squares of its standard error and of the
changes with resolution, step, seed (and settling, at H = 3) at the nearest of H = 1, 3, 10, as
the same fraction of R_C (Q is a parameter of the physics, the feed speed: its sets are their
own curves). Writes benchmarks/results/coiling_study.json and
renders/coiling_study.png (wall_s: this call's, on jobs workers, and the sum of the feeds' own; the
feeds that a rerun reuses take none of the call's), and prints the table. The sets run on
--jobs worker processes at once, one set a worker (its feeds one after another), the costliest
first by the wall times of the last coiling_study.json; a rerun reuses the finished feeds.

    python benchmarks/bench_coiling_study.py [--out runs/coiling_study] [--jobs 2] [--long] [--set NAME ...]
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import time
from functools import partial
from pathlib import Path

import numpy as np

from taichirod.executor import run_tasks
from taichirod.studies.coiling import coil_model, coiling_study, feed_folder

HERE = Path(__file__).parent
L_G = float(coil_model(fed=1.0).L_g[0])
"""The study's L_g in the model's units (loops.csv is in those)."""
LAYING = dict(self_contact=False, beads_per_Lg=6, diameter_over_Lg=0.05, contact="segments")
THIN = dict(beads_per_Lg=6, diameter_over_Lg=0.05, contact="segments")
CHECKS = (1.0, 3.0, 10.0)


def friction(string: dict, mu_self: float) -> dict:
    """The string's options with friction between string and string mu_self (0: the default,
    left out, as the study's own record of its options leaves it)."""
    return dict(string, mu_self=mu_self) if mu_self else dict(string)


STEP = 6 / 160
"""The study's step u dt / b0 (u dt = L_g / 160 at 6 beads per L_g); laying_step halves it."""
SETS = {
    "laying": (LAYING, (0.5, 1.0, 2.0, 3.0, 5.0, 10.0), 90.0),
    "laying_high": (LAYING, (20.0, 30.0), 110.0),
    "laying_bpl8": (dict(LAYING, beads_per_Lg=8), CHECKS, 90.0),
    "laying_step": (dict(LAYING, step=STEP / 2), CHECKS, 90.0),
    "laying_solve_all": (dict(LAYING, settle=False), (3.0,), 90.0),
    "laying_Q100": (dict(LAYING, Q=100.0), (0.5, 1.0, 2.0, 3.0, 5.0, 10.0), 90.0),
    "laying_Q100_high": (dict(LAYING, Q=100.0), (20.0, 30.0), 110.0),
    "laying_Q1000": (dict(LAYING, Q=1000.0), CHECKS, 90.0),
    "laying_seed1": (dict(LAYING, seed=1), CHECKS, 90.0),
    "laying_mu1": (dict(LAYING, mu=1.0), (0.5, 1.0, 2.0, 3.0, 5.0, 10.0), 90.0),
    **{f"thin_mu_self{mu:g}_45": (friction(THIN, mu), (3.0,), 45.0) for mu in (0.0, 0.2, 0.5, 1.0)},
    "thinner_mu_self1_45": (friction(dict(THIN, diameter_over_Lg=0.02), 1.0), (3.0,), 45.0),
    **{f"thick_mu_self{mu:g}": (friction(dict(THIN, diameter_over_Lg=0.25), mu), (3.0,), 45.0) for mu in (0.0, 0.5)},
}
LONG = {f"thin_mu_self{mu:g}": (friction(THIN, mu), (3.0,), 90.0) for mu in (0.0, 1.0)}
"""--long: the thin string to 90 L_g (mu_self = 1: 55 minutes beside another run, a steady stacked
coil, README; mu_self = 0 not rerun since the settle fix)."""
EVERY = {**SETS, **LONG}
SAMPLES = 300
RESULT = HERE / "results" / "coiling_study.json"


def run_set(sets: dict, out: Path, name: str) -> list[dict]:
    """Set name's coiling study (sets: name -> (options, heights, fed)) in out/name, its feeds one
    after another in this process."""
    options, heights, fed = sets[name]
    return coiling_study(out / name, heights=heights, fed=fed, samples=SAMPLES, parallel={"jobs": 1}, **options)


def run_sets(sets: dict, out: Path, jobs: int, order: list[str] | None = None) -> dict[str, list[dict]]:
    """{name: rows} of every set of sets (name -> (options, heights, fed)), in out/name, the sets at
    once on jobs worker processes, taken in order (default: that of sets)."""
    order = order or list(sets)
    out.mkdir(parents=True, exist_ok=True)
    results, _, _ = run_tasks(partial(run_set, sets, out), [(name, (name,)) for name in order], jobs=jobs,
                              marks=out / "attempts", progress=True)
    done = dict(zip(order, results))
    return {name: done[name] for name in sets}


def costliest_first(names: list[str]) -> list[str]:
    """names ordered by their wall time in the last RESULT (the sets it lacks first)."""
    try:
        last = json.loads(RESULT.read_text())["sets"]
    except (OSError, ValueError, KeyError):
        last = {}
    cost = {name: sum(r["wall_s"] for r in last[name]["rows"]) if name in last else float("inf") for name in names}
    return sorted(names, key=lambda name: -cost[name])


def loops(out: Path, h: float) -> list[dict]:
    with open(feed_folder(out, h) / "loops.csv", newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def error_bars(runs: dict) -> dict:
    """{H: error of R_C / L_g} for the laying sets: the root sum of squares of R_C's standard
    error and of the numerical changes (resolution, step, seed, settling) measured at the
    nearest of CHECKS, as a fraction of R_C there."""
    by = {name: {r["H_over_Lg"]: r for r in rows} for name, rows in runs.items()}
    frac = {}
    for h in CHECKS:
        R = by["laying"][h]["R_C_over_Lg"]
        changes = [by[name][h]["R_C_over_Lg"] - R for name in ("laying_bpl8", "laying_step", "laying_seed1",
                                                               "laying_solve_all") if h in by[name]]
        frac[h] = float(np.sqrt(np.sum(np.square(changes)))) / R
    out = {}
    for name in ("laying", "laying_high"):
        for h, r in by[name].items():
            near = min(CHECKS, key=lambda c: abs(np.log(c / h)))
            out[h] = float(np.hypot(r["R_C_err_over_Lg"], frac[near] * r["R_C_over_Lg"]))
    return out


CONTACT = {"thin_mu_self0_45": "C0", "thin_mu_self0.5_45": "C1", "thin_mu_self1_45": "C3",
           "thick_mu_self0": "C2", "thick_mu_self0.5": "C4"}
"""The sets with self-contact that the plot draws, and their colours."""


def plot(runs: dict, bars: dict, out_dir: Path, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.6), constrained_layout=True)
    lay = sorted(runs["laying"] + runs["laying_high"], key=lambda r: r["H_over_Lg"])
    H = np.array([r["H_over_Lg"] for r in lay])
    a.errorbar(H, [r["R_C_over_Lg"] for r in lay], yerr=[bars[h] for h in H], fmt="o-", color="k",
               capsize=3, label="no self-contact (loops pass through), Q = 10, $\\mu$ = 0.2")
    for name, style in (("laying_mu1", "D-"), ("laying_Q100", "^--"), ("laying_Q1000", ">:")):
        pts = sorted((r["H_over_Lg"], r["R_C_over_Lg"]) for r in runs[name] + runs.get(name + "_high", []))
        a.plot(*zip(*pts), style, color="0.45", mfc="none", ms=7, label=name.replace("laying_", "no self-contact, "))
    for name, color in CONTACT.items():
        for r in runs[name]:
            steady = np.isfinite(r["R_C_over_Lg"])
            last = loops(out_dir / name, r["H_over_Lg"])[-1]["radius"] / L_G
            a.plot(r["H_over_Lg"], r["R_C_over_Lg"] if steady else last, "*" if steady else "x",
                   color=color, ms=11 if steady else 8,
                   label=f"{name}: " + ("$R_C$" if steady else "last loop") + f" ({r['pattern']})")
    a.set_xscale("log")
    a.set_xlabel("$H/L_g$")
    a.set_ylabel("$R_C/L_g$")
    a.legend(fontsize=6, frameon=False)
    a.set_title("steady coil radius (error bar: standard error, resolution, step, seed, settling)", fontsize=9)
    for name, color in {"laying": "k", **CONTACT}.items():
        lp = loops(out_dir / name, 3.0)
        b.plot([x["fed_length"] / L_G for x in lp], [x["radius"] / L_G for x in lp], "o-", color=color,
               label=name)
    b.set_xlabel("fed length $/L_g$ when the loop was laid (H = 3 $L_g$)")
    b.set_ylabel("the loop's radius $/L_g$")
    b.legend(fontsize=7, frameon=False)
    b.set_title("each loop as laid", fontsize=9)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/coiling_study", help="folder of the studies")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="sets at once")
    p.add_argument("--long", action="store_true", help="also the thin string to 90 L_g (LONG)")
    p.add_argument("--set", nargs="*", choices=sorted(EVERY), help="run only these sets (no json, no plot)")
    args = p.parse_args()
    out = Path(args.out)
    sets = ({name: EVERY[name] for name in args.set} if args.set
            else {**SETS, **(LONG if args.long else {})})
    t0 = time.perf_counter()
    runs = run_sets(sets, out, args.jobs, order=costliest_first(list(sets)))
    wall = time.perf_counter() - t0
    feeds_s = sum(r["wall_s"] for rows in runs.values() for r in rows)
    bars = {} if args.set else error_bars(runs)
    if not args.set:
        keep = ("H_over_Lg", "R_C_over_Lg", "R_C_err_over_Lg", "R_C_sd_over_Lg", "loops", "steady_loops",
                "fed_steady_over_Lg", "layers", "pattern", "R_over_Lg", "wall_s", "steps")
        result = {"sets": {name: {"options": sets[name][0], "fed_over_Lg": sets[name][2],
                                  "rows": [{k: r[k] for k in keep} for r in rows]} for name, rows in runs.items()},
                  "R_C_error_over_Lg": {str(h): e for h, e in sorted(bars.items())},
                  "wall_s": {"call": wall, "jobs": args.jobs, "feeds": feeds_s}}
        RESULT.write_text(json.dumps(result, indent=1, default=float))
        plot(runs, bars, out, HERE.parent / "renders" / "coiling_study.png")
    for name, rows in runs.items():
        for r in rows:
            err = bars.get(r["H_over_Lg"]) if name.startswith("laying") and name in ("laying", "laying_high") else None
            print(f"{name:18s} H/L_g {r['H_over_Lg']:5g}  R_C/L_g {r['R_C_over_Lg']:.4f}"
                  + (f" +- {err:.4f}" if err is not None else "")
                  + f"  loops {r['loops']:2d}  steady from {r['fed_steady_over_Lg']:.1f} L_g  "
                  f"layers {r['layers']:.2f}  {r['pattern']}  (newest loop {r['R_over_Lg']:.3f})  {r['wall_s']:.0f} s")
    print(f"{len(sets)} sets, {sum(len(rows) for rows in runs.values())} feeds in {wall:.0f} s on {args.jobs} "
          f"worker{'s' * (args.jobs > 1)} (the feeds' own wall times: {feeds_s:.0f} s)")


if __name__ == "__main__":
    main()
