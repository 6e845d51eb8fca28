"""taichirod against PyElastica on the pinned state (0.10, 1.0) from the buckled start, n = 30.

Issue 23's target: ">= 100x faster than PyElastica at n = 30, at >= 10x lower shape error,
both run in one benchmark". This script runs both codes in one process, each with its more
accurate clamp, from its linear-theory ("buckled") start at eps_y = 0.10 to rest, PyElastica at
n = 30 and taichirod at the same N = 30 and at N = 90 (TR_N: speed against error, the targets
judged at each):

* PyElastica: benchmarks/bench_pyelastica.py's set-up (bench_pyelastica.relax), n_elem = 30
  with the "half" clamp (element 0 centred on the clamp: 29.5 elements of L/29.5 in the free
  strip, 31 nodes, 30 of them at or below the clamp), L/r = 200, damped with PositionVerlet at
  its stable dt until no node moves more than 1e-9 L over 0.02 T. The tip is a hinge (no
  friction law).
* taichirod: benchmarks/bench_work_precision.py's pinned run (it calls
  taichirod.studies.discretization.pinned, whose set-up is discretization.pinned_simulation),
  N = 30 beads with the "second_order" clamp (L = 28 b0: 28 bonds and 29 beads from the tip to
  the clamp bead N-2, one bead above it; at N = 90, L = 88 b0), the implicit integrator at its default tol (1e-5),
  the paper's k_st; 0.02 with the tip held, then 0.05 under mu = 1 (the strip relaxes in
  ~0.03; its errors are the same to 3 digits for tol 1e-3 .. 1e-6 and for AB2).

Timed: the stepping alone, the median of REPEATS runs, each on a freshly built system.
Not timed: PyElastica's numba JIT warm-up (once, before the runs) and the rod's set-up;
taichirod's kernel preparation/JIT (Simulation.compile_s), the model's set-up and Taichi's
import and init; for both, the exact elastica and the error measurement.

Shape error, measured by one function (shape_errors) on both codes' nodes, ordered from the
tip to the clamp point (PyElastica "half": the centre of the clamped element 0):
* shape_error_nominal: the largest distance of the nodes, shifted so the tip is at the
  origin, to solve_pinned(0.10), in units of the rest length L of the free strip;
* shape_error_real_strain: taichirod.compare.compare_pinned's (the project's convention,
  README's 2.2e-4 L): the exact elastica at the strain the chain really has,
  eps = 1 - (y_clamp - y_tip) / S, lengths in units of the strip's deformed arc length S.
They differ much for taichirod: the paper's chain is extensible (EA L^2 / EI = 1960 against
1.6e5 for PyElastica's rod) and its tip sits in the LJ wall, below the substrate height from
which the clamp's (1 - eps) L is measured, so its real strain at "eps_y = 0.10" is ~0.083.

    python benchmarks/bench_pinned_pyelastica.py   # ~1 min; needs pyelastica (bench extra)
        -> benchmarks/results/pinned_vs_pyelastica.json and a table
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_pyelastica as bp  # noqa: E402  (exits with a message without pyelastica)

from taichirod.compare import compare_pinned  # noqa: E402
from taichirod.studies.discretization import pinned_simulation  # noqa: E402
from taichirod.theory import distance_to_curve, solve_pinned  # noqa: E402

N = 30                       # PyElastica's n_elem
TR_N = (30, 90)              # taichirod's beads: the same resolution, and one ~10x more accurate
EPS = bp.EPS                 # 0.10, the paper's pinned case (0.10, 1.0); mu = 1 in taichirod
PYEL_CLAMP = "half"          # PyElastica's more accurate clamp (bench_pyelastica.py)
TR_CLAMP = "second_order"    # taichirod's more accurate clamp
REPEATS = 3
SPEED_TARGET = 100.0
ERROR_TARGET = 10.0
METRICS = ("shape_error_nominal", "shape_error_real_strain")
RESULTS = Path(__file__).resolve().parent / "results" / "pinned_vs_pyelastica.json"


def shape_errors(strip: np.ndarray, L: float, curve: np.ndarray) -> dict:
    """strip: [K, 2] nodes from the tip to the clamp point; L: the free strip's rest length;
    curve: solve_pinned(EPS)'s shape. Both measures of the module's docstring."""
    pts = strip - strip[0]
    if pts[len(pts) // 2, 0] < 0:                        # the exact branch buckles to +x
        pts[:, 0] *= -1
    nominal = float(distance_to_curve(pts / L, curve).max())
    above = strip[-1] + (strip[-1] - strip[-2])           # compare_pinned drops the last row
    c = compare_pinned(np.vstack([strip, above]), np.zeros(2), 1.0)
    return {"shape_error_nominal": nominal, "shape_error_real_strain": float(c.shape_error),
            "eps_real": float(c.eps_real)}


def run_pyelastica(curve) -> dict:
    rod, _, rec = bp.relax(N, 1.0, PYEL_CLAMP)
    pos = rod.position_collection[:2]
    if not rec["converged"]:
        raise RuntimeError(f"PyElastica did not reach rest: {rec}")
    if PYEL_CLAMP == "half":      # nodes n .. 1, then the clamped element's centre
        strip = np.vstack([pos[:, :0:-1].T, 0.5 * (pos[:, 0] + pos[:, 1])])
    else:                         # nodes n .. 0, node 0 at the clamp
        strip = pos[:, ::-1].T
    return {**rec, **shape_errors(strip, 1.0, curve)}


def run_taichirod(curve, n: int) -> dict:
    model, sim = pinned_simulation(n, TR_CLAMP)
    snap = sim.run()
    x = snap.x[0]
    rec = {"code": "taichirod", "clamp": TR_CLAMP, "N": n, "integrator": "implicit",
           "tol": sim.integrator.tol if hasattr(sim.integrator, "tol") else None,
           "steps": sim.state.steps, "wall_s": sim.wall_s, "compile_s": sim.compile_s,
           "state": snap.states[0], "L": model.L, "b0": model.b0,
           "EA_L2_over_EI": model.k_st * model.b0 * model.L**2 / model.EI}
    if rec["state"] != "P":
        raise RuntimeError(f"taichirod's tip did not stay pinned: {rec}")
    return {**rec, **shape_errors(x[:-1, :2], model.L, curve)}


def summary(runs: list[dict]) -> dict:
    w = [r["wall_s"] for r in runs]
    out = {"wall_s_median": statistics.median(w), "wall_s_min": min(w), "wall_s_max": max(w)}
    for m in METRICS + ("eps_real",):
        v = [r[m] for r in runs]
        out[m] = statistics.median(v)
        out[m + "_spread"] = max(v) - min(v)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=REPEATS)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    curve = np.column_stack(solve_pinned(EPS).shape(20001))

    print(f"numba warm-up {bp.warm_up():.1f} s (not timed)", flush=True)
    pyel, tr = [], {n: [] for n in TR_N}
    for i in range(args.repeats):         # interleaved, so both see the same machine load
        pyel.append(run_pyelastica(curve))
        print(f"  pyelastica run {i + 1}: {pyel[-1]['wall_s']:.3f} s, {pyel[-1]['steps']} steps",
              flush=True)
        for n in TR_N:
            tr[n].append(run_taichirod(curve, n))
            print(f"  taichirod  run {i + 1}, N = {n}: {tr[n][-1]['wall_s'] * 1e3:.2f} ms, "
                  f"{tr[n][-1]['steps']} steps (+ {tr[n][-1]['compile_s']:.1f} s kernel preparation, "
                  f"not timed)", flush=True)
    sp, st = summary(pyel), {n: summary(tr[n]) for n in TR_N}
    targets = {}
    for n in TR_N:
        speed = sp["wall_s_median"] / st[n]["wall_s_median"]
        ratios = {m: sp[m] / st[n][m] for m in METRICS}
        targets[f"N{n}"] = {"speed_ratio": speed, "speed_met": speed >= SPEED_TARGET,
                            **{f"error_ratio_{m}": ratios[m] for m in METRICS},
                            **{f"error_met_{m}": ratios[m] >= ERROR_TARGET for m in METRICS}}
    import taichi
    doc = {"problem": {"eps_y": EPS, "mu": 1.0, "n": N, "taichirod_N": list(TR_N),
                       "start": "buckled (linear theory)",
                       "pyelastica_clamp": PYEL_CLAMP, "taichirod_clamp": TR_CLAMP,
                       "repeats": args.repeats,
                       "timed": "stepping only (JIT/kernel preparation and set-up excluded)"},
           "versions": {"pyelastica": metadata.version("pyelastica"), "taichi": taichi.__version__},
           "pyelastica": {"summary": sp, "runs": pyel},
           "taichirod": {f"N{n}": {"summary": st[n], "runs": tr[n]} for n in TR_N},
           "targets": {"speed": SPEED_TARGET, "error": ERROR_TARGET, **targets}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1, default=float) + "\n")

    print(f"\npinned (eps_y, mu) = ({EPS:.2f}, 1.0) from the buckled start, PyElastica n = {N}, "
          f"median of {args.repeats}; shape errors: nominal = vs solve_pinned({EPS}) / rest L, "
          f"real = compare_pinned (at the chain's real strain) / S")
    hdr = (f"{'code':10} {'clamp':12} {'n':>3} {'wall_s med':>10} {'shape nominal':>13} "
           f"{'shape real':>10} {'eps_real':>8} {'speed x':>8} {'err x nom':>9} {'err x real':>10}")
    print(hdr)
    print("-" * len(hdr))
    rows = [("pyelastica", PYEL_CLAMP, N, sp, (1.0, 1.0, 1.0))]
    rows += [("taichirod", TR_CLAMP, n, st[n], (targets[f"N{n}"]["speed_ratio"],
                                              *(targets[f"N{n}"][f"error_ratio_{m}"] for m in METRICS)))
             for n in TR_N]
    for code, clamp, n, sm, x in rows:
        print(f"{code:10} {clamp:12} {n:3d} {sm['wall_s_median']:10.4g} "
              f"{sm['shape_error_nominal']:13.2e} {sm['shape_error_real_strain']:10.2e} "
              f"{sm['eps_real']:8.4f} {x[0]:8.0f} {x[1]:9.2f} {x[2]:10.2f}")

    def yes(b):
        return "met" if b else "NOT met"

    for n in TR_N:
        t = targets[f"N{n}"]
        print(f"taichirod N = {n}: >= {SPEED_TARGET:g}x faster: {yes(t['speed_met'])} "
              f"({t['speed_ratio']:.0f}x); >= {ERROR_TARGET:g}x lower shape error: nominal "
              f"{yes(t['error_met_shape_error_nominal'])} ({t['error_ratio_shape_error_nominal']:.2f}x), "
              f"real strain {yes(t['error_met_shape_error_real_strain'])} "
              f"({t['error_ratio_shape_error_real_strain']:.2f}x)")
    print("(ratios: PyElastica / taichirod; > 1 means taichirod is faster / more accurate)")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
