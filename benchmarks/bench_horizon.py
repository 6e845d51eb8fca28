"""R_C against the horizon (integrator.horizon, integrators/settle.py): the 100 L_g feed of the
thin string (d = L_g / 20, seeds 0 and 1) and the thinner one (d = L_g / 50), from H = 3 L_g with
mu_self = 1 and 300 records (bench_coil_feed_profile.profile), without a horizon (the reference)
and with horizons of 5-40 L_g. Writes benchmarks/results/coil_horizon.json (one row per feed: its
summary less the per-window rows, and R_C's deviation from the reference of its string and seed),
rewritten as each feed ends, and prints the table (README "Coiling physics", Speed; levers
section 15). Feeds run --jobs at a time, one core each: their walls are side by side.

--ensemble: R_C over five draws of the feeder's noise (seeds 0-4) of the thin string fed to 90 L_g
from H = 3 L_g (the coiling study's feed, bench_coil_stacked_H.py's H = 3), each without a horizon
and with 15 L_g, in RUNS/coil_horizon_ensemble (a rerun reuses the finished feeds): writes
benchmarks/results/coil_horizon_ensemble.json (each draw's R_C and its standard error, and the
two ensembles' means, standard deviations and standard errors) and prints them.

    python benchmarks/bench_horizon.py [--jobs 2] [--out JSON]
    python benchmarks/bench_horizon.py --ensemble [--runs runs] [--jobs 2]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

OUT = Path(__file__).parent / "results" / "coil_horizon.json"
ENSEMBLE = Path(__file__).parent / "results" / "coil_horizon_ensemble.json"
SEEDS = (0, 1, 2, 3, 4)
FEEDS = ([(0.05, 0, h) for h in (None, 5.0, 10.0, 15.0, 20.0, 40.0)]
         + [(0.05, 1, h) for h in (None, 15.0, 20.0)] + [(0.02, 0, h) for h in (None, 15.0, 20.0)])


def one(diameter: float, seed: int, horizon: float | None) -> dict:
    from bench_coil_feed_profile import profile
    return profile(100.0, diameter, 1.0, records=300, seed=seed, horizon=horizon)["summary"]


def table(rows: list[dict]) -> list[dict]:
    """rows with R_C's deviation from the feed without a horizon of the same string and seed."""
    ref = {(r["diameter_over_Lg"], r["seed"]): r["R_C_over_Lg"] for r in rows if r["horizon"] is None}
    for r in rows:
        base = ref.get((r["diameter_over_Lg"], r["seed"]))
        r["R_C_deviation"] = None if base is None else r["R_C_over_Lg"] / base - 1.0
    return sorted(rows, key=lambda r: (r["diameter_over_Lg"], r["seed"], r["horizon"] or 1e9))


def ensemble(runs: Path, jobs: int) -> dict:
    """The thin string's 90 L_g feed from H = 3 L_g over SEEDS, without a horizon and with 15 L_g."""
    from bench_coiling_study import THIN, friction, run_sets
    string = friction(THIN, 1.0)
    sets = {f"{kind}_s{k}": (dict(string, **({"seed": k} if k else {}), **extra), (3.0,), 90.0)
            for kind, extra in (("full", {}), ("h15", {"horizon": 15.0})) for k in SEEDS}
    done = run_sets(sets, runs / "coil_horizon_ensemble", jobs)
    out = {"fed_over_Lg": 90.0, "H_over_Lg": 3.0, "horizon": 15.0, "seeds": list(SEEDS)}
    for kind in ("full", "h15"):
        rows = [done[f"{kind}_s{k}"][0] for k in SEEDS]
        R = np.array([r["R_C_over_Lg"] for r in rows])
        out[kind] = {"R_C_over_Lg": R.tolist(), "R_C_err_over_Lg": [r["R_C_err_over_Lg"] for r in rows],
                     "wall_s": [r["wall_s"] for r in rows], "patterns": [r["pattern"] for r in rows],
                     "mean": float(R.mean()), "sd": float(R.std(ddof=1)), "sem": float(R.std(ddof=1) / np.sqrt(len(R)))}
    full, cut = out["full"], out["h15"]
    out["difference"] = {"mean": cut["mean"] / full["mean"] - 1.0,
                         "sem": float(np.hypot(full["sem"], cut["sem"]) / full["mean"]),
                         "per_seed": [b / a - 1.0 for a, b in zip(full["R_C_over_Lg"], cut["R_C_over_Lg"])]}
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--jobs", type=int, default=2, help="feeds at once, one core each")
    p.add_argument("--out", type=Path, default=None, help="the JSON written")
    p.add_argument("--ensemble", action="store_true", help="the five draws at H = 3 L_g instead")
    p.add_argument("--runs", type=Path, default=Path("runs"), help="--ensemble: folder of its feeds")
    args = p.parse_args()
    if args.ensemble:
        out = ensemble(args.runs, args.jobs)
        (args.out or ENSEMBLE).write_text(json.dumps(out, indent=1, default=float))
        for kind in ("full", "h15"):
            e = out[kind]
            print(f"{kind:5s} R_C / L_g {' '.join(f'{r:.4f}' for r in e['R_C_over_Lg'])}: "
                  f"{e['mean']:.4f} +- {e['sem']:.4f} (sd {e['sd']:.4f})")
        d = out["difference"]
        print(f"the horizon's change of the mean {100 * d['mean']:+.2f}% +- {100 * d['sem']:.2f}%, per draw "
              f"{', '.join(f'{100 * x:+.1f}%' for x in d['per_seed'])}")
        return
    args.out = args.out or OUT
    rows = []
    with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        for done in as_completed([pool.submit(one, *f) for f in FEEDS]):
            rows = table(rows + [done.result()])
            args.out.write_text(json.dumps(rows, indent=1, default=float))
    print("d / L_g  seed  horizon / L_g  R_C / L_g  deviation  stepping [s]  pattern")
    for r in rows:
        dev = "" if r["R_C_deviation"] is None else f"{100 * r['R_C_deviation']:+.2f}%"
        print(f"{r['diameter_over_Lg']:7g}  {r['seed']:4d}  {r['horizon'] or 'none':>13}  {r['R_C_over_Lg']:9.4f}  "
              f"{dev:>9}  {r['stepping_s']:12.0f}  {r['pattern']}")


if __name__ == "__main__":
    main()
