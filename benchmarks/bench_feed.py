"""The feed with each integrator: wall time, steps, what shortened the implicit steps, and how far
the implicit feed lies from AB2 at the same resolution.

The case: a 3D string fed from H = 3 L_g (L_g = 4, 4 beads per L_g, Q = 10, mu = 0.2,
k_ex b0^2 = 3 k_b, the coiling study's set-up) to ``--fed`` L_g (default 10), recorded 50 times.
AB2 runs at its default dt; the implicit integrator at each ``--tol``. Each record compares the
contact length with AB2's at the same fed length; the final shapes are compared by the distance
of each bead from the feed's axis (the buckling picks a random azimuth) and its height.

    python benchmarks/bench_feed.py [--fed 10] [--tol 1e-3,1e-4]
        -> benchmarks/results/feed.json (printed as a table too)
"""
import argparse
import json
from pathlib import Path

import numpy as np

from taichirod.observers.coiling import CoilingObserver
from taichirod.protocols import make_feed
from taichirod.simulation import Simulation
from taichirod.studies.coiling import coil_model

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def feed(fed, integrator, tol=None):
    model = coil_model(fed=fed, beads_per_Lg=4, k_ex_ratio=3.0)
    coil = CoilingObserver()
    sim = Simulation(model, make_feed(model, 3.0 * float(model.L_g[0]), model.L, samples=50),
                     integrator=integrator, observers=[coil],
                     integrator_options={"tol": tol} if tol else None)
    sim.run()
    x = sim.state.x.to_numpy()[0]
    out = {"integrator": integrator, "tol": tol, "fed_over_Lg": fed, "steps": sim.state.steps,
           "wall_s": sim.wall_s, "compile_s": sim.compile_s,
           "contact_length": [r["contact_length"] for r in coil.rows],
           "n_loops": [r["n_loops"] for r in coil.rows],
           "axis_distance": np.hypot(x[:, 0], x[:, 2]).tolist(), "height": x[:, 1].tolist()}
    if integrator == "implicit":
        out["counts"] = {k: v[0] for k, v in sim.integrator.stats().items()}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fed", type=float, default=10.0)
    ap.add_argument("--tol", default="1e-3,1e-4")
    args = ap.parse_args()
    ref = feed(args.fed, "ab2")
    runs = [ref] + [feed(args.fed, "implicit", float(t)) for t in args.tol.split(",")]
    c_ref = np.array(ref["contact_length"])
    print(f"feed of {args.fed:g} L_g from H = 3 L_g, 4 beads per L_g (b0 = 1):")
    print(f"{'integrator':>10} {'tol':>7} {'steps':>9} {'wall s':>7} {'contact':>8} {'loops':>6} "
          f"{'max |d contact|':>15} {'shape d_axis':>12}")
    for r in runs:
        r["contact_diff_max"] = float(np.abs(np.array(r["contact_length"]) - c_ref).max())
        r["axis_distance_diff_max"] = float(np.abs(np.array(r["axis_distance"])
                                                   - np.array(ref["axis_distance"])).max())
        print(f"{r['integrator']:>10} {r['tol'] or '-':>7} {r['steps']:>9} {r['wall_s']:>7.1f} "
              f"{r['contact_length'][-1]:>8.1f} {r['n_loops'][-1]:>6.2f} "
              f"{r['contact_diff_max']:>15.1f} {r['axis_distance_diff_max']:>12.3f}")
        if "counts" in r:
            print("           " + ", ".join(f"{k} {v}" for k, v in r["counts"].items()))
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / "feed.json"
    path.write_text(json.dumps({"case": "H = 3 L_g, 4 beads per L_g, Q = 10, mu = 0.2, k_ex b0^2 = 3 k_b",
                                "runs": runs}, indent=1))
    print(f"-> {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
