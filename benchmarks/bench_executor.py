"""The executor on this machine (2 cores): the phase diagram at twice the paper's resolution in
each direction (d_eps = d_mu = 0.0125, mu 0.05 .. 1, eps_y to 0.7: 77 rods, 56 strains) and a
coiling study of 20 short feeds (H / L_g = 1 .. 4.8, 10 L_g fed at 4 beads per L_g), each run in
one process, on the local pool with --jobs 2, and on a 2-worker dask LocalCluster. Writes
benchmarks/results/executor.json and prints the wall times and their ratios.

    python benchmarks/bench_executor.py [--quick]
"""
import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from taichirod.executor import cores
from taichirod.studies.coiling import coiling_study
from taichirod.studies.pushes import push_sweep

RESULTS = Path(__file__).parent / "results" / "executor.json"
VARIANTS = {"one process": None, "local --jobs 2": {"executor": "local", "jobs": 2},
            "dask 2 workers": {"executor": "dask", "jobs": 2}}


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a coarse grid and 4 feeds")
    args = ap.parse_args()
    mu = np.round(np.arange(0.05, 1.0001, 0.1 if args.quick else 0.0125), 4)
    d_eps, eps_max = (0.05, 0.3) if args.quick else (0.0125, 0.7)
    heights = tuple(np.round(np.linspace(1.0, 4.8, 4 if args.quick else 20), 3))
    out = {"machine_cores": cores(), "phase_diagram": {"rods": len(mu), "d_eps": d_eps, "eps_max": eps_max},
           "coiling": {"feeds": len(heights), "fed_over_Lg": 10, "beads_per_Lg": 4}, "wall_s": {}}
    for name, parallel in VARIANTS.items():
        phase = timed(lambda: push_sweep(mu, eps_max=eps_max, d_eps=d_eps, parallel=parallel))
        folder = Path(tempfile.mkdtemp())
        coil = timed(lambda: coiling_study(folder, heights=heights, fed=10.0, beads_per_Lg=4,
                                           diameter_over_Lg=0.0, k_ex_ratio=1.0,   # as measured
                                           samples=20, parallel=parallel))
        shutil.rmtree(folder)
        out["wall_s"][name] = {"phase_diagram": phase, "coiling": coil}
        print(f"{name:16s} phase diagram {phase:7.1f} s   coiling study {coil:7.1f} s", flush=True)
    base = out["wall_s"]["one process"]
    out["speedup"] = {name: {k: base[k] / v for k, v in w.items()} for name, w in out["wall_s"].items()}
    for name, s in out["speedup"].items():
        print(f"{name:16s} speed-up: phase diagram {s['phase_diagram']:.2f}x, coiling {s['coiling']:.2f}x")
    if not args.quick:
        RESULTS.write_text(json.dumps(out, indent=2))
        print(f"written {RESULTS}")


if __name__ == "__main__":
    main()
