"""The default of --jobs (executor.default_jobs): where a sweep on worker processes starts to beat
one process (which spreads the rods over the cores, integrators/threads.py). `taichirod run` of the
pinned scene's sweep over R values of mu (0.05 .. 1) for R = 2 .. 32, pushed to eps_y = 0.3 at
tol 1e-8 (the rods below mu_c slip and take most of the steps) and, --short, to the scene's
0.1 at its tol 1e-5, with --jobs 1 and --jobs 2, the whole command timed (start-up,
compilation, the merge), one run each. Writes benchmarks/results/jobs.json (jobs_short.json)
and prints the table.

    python benchmarks/bench_jobs.py [--rods 2,4,8,16,32] [--short]
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
SCENE = ["scenes/pinned.toml", "--set", "output.vtk=false", "--quiet"]
LONG = ["--set", "protocol.eps_max=0.3", "--set", "integrator.tol=1e-8"]


def timed_sweep(rods: int, jobs: int, out: Path, push: list[str]) -> float:
    mu = ", ".join(f"{m:.4g}" for m in np.linspace(0.05, 1.0, rods))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "taichirod.cli", "run", *SCENE, *push, "--set", f"sweep.mu=[{mu}]",
                    "--out", str(out), "--jobs", str(jobs)], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rods", default="2,4,8,16,32")
    ap.add_argument("--short", action="store_true", help="the scene's own push, eps_y to 0.1 at tol 1e-5")
    args = ap.parse_args()
    rods = [int(r) for r in args.rods.split(",")]
    push = [] if args.short else LONG
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for R in rods:
            one, two = (timed_sweep(R, jobs, Path(tmp) / f"R{R}_j{jobs}", push) for jobs in (1, 2))
            rows.append({"rods": R, "jobs_1_s": round(one, 2), "jobs_2_s": round(two, 2),
                         "speedup": round(one / two, 3)})
            print(f"R = {R:3d}: --jobs 1 {one:6.1f} s, --jobs 2 {two:6.1f} s ({one / two:.2f}x)", flush=True)
    (RESULTS / f"jobs{'_short' * args.short}.json").write_text(json.dumps(
        {"scene": SCENE + push, "note": "shared 2-core machine, one run each", "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
