"""Cost of a time step against N with self-contact on: the Verlet list of forces/cell_list.py
against the all-pairs search and against no contact at all (AB2, 3D, one rod, CPU).

    python benchmarks/bench_contact_scaling.py [--quick]

The configuration is dense: a stack of touching turns (a helix of radius 2 [2 b0] and pitch
1.96 sigma, ~25 beads per turn), every bead in contact with the turns above and below, under
gravity on the substrate (the coil model of studies/coiling.py, k_ex b0^2 = k_b). Writes
benchmarks/results/contact_scaling.json (and .csv), then draws renders/contact_scaling.png
from that file: time per step against N, log-log, with a line of slope 1.
"""
import argparse
import csv
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import taichi as ti

from taichirod.forces import excluded_volume
from taichirod.integrators import make_integrator
from taichirod.state import State
from taichirod.studies.coiling import coil_model

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results" / "contact_scaling.json"
PLOT = ROOT / "renders" / "contact_scaling.png"
SIZES = [100, 300, 1000, 3000, 10000]
ALL_PAIRS_UP_TO = 3000
DT = 5e-7          # below the bound of stretch + bend + contact of the coil model (9.2e-7)


def stack(model):
    """Touching turns: a helix of radius 2, pitch 1.96 sigma, N beads b0 apart."""
    radius, pitch = 2.0, 1.96 * model.sigma
    turn = np.hypot(2 * np.pi * radius, pitch)
    phi = 2 * np.pi * model.b0 * np.arange(model.N) / turn
    return np.column_stack([radius * np.cos(phi), 1.05 * model.sigma + pitch * phi / (2 * np.pi),
                            radius * np.sin(phi)])


def time_steps(N, method, seconds):
    """Best microseconds per AB2 step over three timings (compilation and first build excluded)."""
    model = coil_model(fed=(N - 2) / 8)                          # N beads, 8 per L_g
    if method == "none":
        model = dataclasses.replace(model, terms=dataclasses.replace(model.terms, self_contact=False))
    saved = excluded_volume.ALL_PAIRS_MAX_N
    excluded_volume.ALL_PAIRS_MAX_N = 10**9 if method == "all_pairs" else 0
    try:
        state = State(model)
        state.set_positions(stack(model)[None])
        ab2 = make_integrator("ab2", model, state)
    finally:
        excluded_volume.ALL_PAIRS_MAX_N = saved
    ab2.advance(2, DT, 0.0)
    ti.sync()
    t0 = time.perf_counter()
    ab2.advance(10, DT, 0.0)
    ti.sync()
    n = max(10, int(seconds / max((time.perf_counter() - t0) / 10, 1e-9)))
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        ab2.advance(n, DT, 0.0)
        ti.sync()
        best = min(best, (time.perf_counter() - t0) / n)
    row = {"N": N, "method": method, "us_per_step": best * 1e6, "steps": 3 * n}
    if method == "cell_list":
        nl = state.neighbours
        row["pairs"] = int(nl.n_pairs.to_numpy()[0])
        row["builds_in_run"] = int(nl.builds.to_numpy()[0])
        row["us_per_build"] = time_build(nl) * 1e6
    return row


def time_build(nl, repeats=20):
    """Seconds per forced rebuild of the list (x_ref invalidated before each)."""
    best = np.inf
    for _ in range(repeats):
        nl.x_ref.fill(1e150)
        ti.sync()
        t0 = time.perf_counter()
        nl._refresh()
        ti.sync()
        best = min(best, time.perf_counter() - t0)
    return best


def measure(sizes, seconds):
    rows = []
    for N in sizes:
        for method in ("cell_list", "all_pairs", "none"):
            if method == "all_pairs" and N > ALL_PAIRS_UP_TO:
                continue
            rows.append(time_steps(N, method, seconds))
            r = rows[-1]
            more = f"   pairs {r['pairs']:6d}, rebuild {r['us_per_build']:8.1f} us" if "pairs" in r else ""
            print(f"N = {N:6d}  {method:10s} {r['us_per_step']:10.2f} us/step{more}", flush=True)
    return rows


def slope(rows, method):
    pts = np.array([(r["N"], r["us_per_step"]) for r in rows if r["method"] == method])
    return float(np.polyfit(np.log(pts[:, 0]), np.log(pts[:, 1]), 1)[0]) if len(pts) > 1 else float("nan")


def plot(results_path=RESULTS, out=PLOT):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = json.loads(Path(results_path).read_text())
    rows = data["rows"]
    fig, ax = plt.subplots(figsize=(5.5, 4), constrained_layout=True)
    for method, style in (("cell_list", "o-"), ("all_pairs", "s--"), ("none", "^:")):
        pts = sorted((r["N"], r["us_per_step"]) for r in rows if r["method"] == method)
        if pts:
            label = {"cell_list": "Verlet list (cell list)", "all_pairs": "all pairs",
                     "none": "no self-contact"}[method]
            ax.loglog(*zip(*pts), style, label=f"{label}, slope {data['slopes'][method]:.2f}")
    ref = sorted((r["N"], r["us_per_step"]) for r in rows if r["method"] == "cell_list")
    N0, t0 = ref[0]
    Ns = np.array([ref[0][0], ref[-1][0]], dtype=float)
    ax.loglog(Ns, t0 * Ns / N0, "k-", lw=0.8, alpha=0.5, label="slope 1")
    ax.set_xlabel("beads N")
    ax.set_ylabel("time per step [us]")
    ax.set_title("AB2 step, 3D, self-contact on (a stack of touching turns)")
    ax.legend(fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N up to 1000, shorter timings")
    a = ap.parse_args()
    sizes = SIZES[:3] if a.quick else SIZES
    t0 = time.perf_counter()
    rows = measure(sizes, seconds=0.1 if a.quick else 0.4)
    data = {"rows": rows, "slopes": {m: slope(rows, m) for m in ("cell_list", "all_pairs", "none")},
            "dt": DT, "machine_note": "CPU backend, one rod (serial per rod), float64",
            "wall_s": time.perf_counter() - t0}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(data, indent=2))
    with open(RESULTS.with_suffix(".csv"), "w", newline="") as f:
        keys = ["N", "method", "us_per_step", "steps", "pairs", "builds_in_run", "us_per_build"]
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in keys})
    plot()
    print("slopes of log t / log N:", {k: round(v, 3) for k, v in data["slopes"].items()})
    print(f"wrote {RESULTS.relative_to(ROOT)}, {PLOT.relative_to(ROOT)} in {data['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
