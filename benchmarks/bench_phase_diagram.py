"""The full push phase diagram (`taichirod study phase-diagram`: 39 mu x 28 eps_y cells, one
batch, the implicit integrator): wall time (compilation included) and the fraction of cells
whose state agrees with the Adams-Bashforth reference shipped in benchmarks/data/.

    python benchmarks/bench_phase_diagram.py        # -> benchmarks/results/phase_push.json,
                                                    #    renders/phase_push.png
"""
import csv
import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from taichirod.model import paper_model  # noqa: E402
from taichirod.studies import phase_diagram  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = sorted((ROOT / "benchmarks" / "data").glob("phase_ab2_*.csv"))


def cells(path, L=1.0):
    """{(mu, eps_y): row} of an observables.csv, or of the study's CSV (x_end_over_L * L)."""
    out = {}
    for r in csv.DictReader(open(path)):
        if "x_end_over_L" in r:
            r = {**r, "x_end": float(r["x_end_over_L"]) * L}
        out[(round(float(r["mu"]), 4), round(float(r["eps_y"]), 4))] = r
    return out


def main():
    out = ROOT / "runs" / "phase_push"
    t0 = time.perf_counter()
    summary = phase_diagram.phase_diagram(out, "push")
    total = time.perf_counter() - t0
    L = paper_model(N=summary["N"]).L
    fast = cells(out / "phase_diagram_push.csv", L)
    ref = {}
    for f in REFERENCE:
        ref.update(cells(f))
    common = [k for k in ref if k in fast]
    agree = [k for k in common if fast[k]["state"] == ref[k]["state"]]
    dx = max(abs(float(fast[k]["x_end"]) - float(ref[k]["x_end"])) / L for k in common)
    dfy = max(abs(float(fast[k]["fy"]) / float(ref[k]["fy"]) - 1) for k in common)
    result = {"cells": len(fast), "wall_s_total": total, "wall_s_run": summary["wall_s"],
              "reference_cells": len(common),
              "agreement": len(agree) / len(common), "max_x_end_error_over_L": dx,
              "max_fy_relative_error": dfy, "reference": [f.name for f in REFERENCE]}
    (ROOT / "benchmarks" / "results" / "phase_push.json").write_text(json.dumps(result, indent=2))
    plot(fast, ref)
    print(f"phase diagram: {len(fast)} cells in {total:.1f} s (the run with compilation "
          f"{summary['wall_s']:.1f} s); {len(agree)}/{len(common)} reference cells agree "
          f"({100 * len(agree) / len(common):.1f}%), max |dx_end|/L = {dx:.2e}, max |dfy/fy| = {dfy:.2e}")


def plot(fast, ref):
    """The study's diagram (phase_diagram.draw), the AB2 reference's states ringed over it."""
    fig, ax = plt.subplots(figsize=(9.0, 4.8), constrained_layout=True)
    phase_diagram.draw(ax, [{"mu": k[0], "eps_y": k[1], "state": r["state"]} for k, r in fast.items()],
                       "Push phase diagram, N = 30 (paper Fig. 2): implicit, AB2 ringed")
    for state, (m, _) in phase_diagram.MARK.items():
        pts = np.array([k for k, r in ref.items() if r["state"] == state])
        if len(pts):
            ax.scatter(pts[:, 1], pts[:, 0], marker=m, s=70, facecolors="none", edgecolors="k",
                       linewidths=0.8)
    ax.scatter([], [], marker="o", s=70, facecolors="none", edgecolors="k", label="AB2 reference")
    ax.set_xlim(0, 0.72)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(ROOT / "renders" / "phase_push.png", dpi=120)


if __name__ == "__main__":
    main()
