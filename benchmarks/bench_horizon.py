"""R_C against the horizon (integrator.horizon, integrators/settle.py): the 100 L_g feed of the
thin string (d = L_g / 20, seeds 0 and 1) and the thinner one (d = L_g / 50), from H = 3 L_g with
mu_self = 1 and 300 records (bench_coil_feed_profile.profile), without a horizon (the reference)
and with horizons of 5-40 L_g. Writes benchmarks/results/coil_horizon.json (one row per feed: its
summary less the per-window rows, and R_C's deviation from the reference of its string and seed),
rewritten as each feed ends, and prints the table (README "Coiling physics", Speed; levers
section 15). Feeds run --jobs at a time, one core each: their walls are side by side.

    python benchmarks/bench_horizon.py [--jobs 2] [--out JSON]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

OUT = Path(__file__).parent / "results" / "coil_horizon.json"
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


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--jobs", type=int, default=2, help="feeds at once, one core each")
    p.add_argument("--out", type=Path, default=OUT, help="the JSON written")
    args = p.parse_args()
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
