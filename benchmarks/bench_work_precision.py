"""Work against precision: wall time of the stepping against the error, for each integrator.

(a) the pinned state at (eps_y, mu) = (0.10, 1.0) against the exact clamped-pinned elastica
    (taichirod.compare): N in {15, 30, 60, 120} at fixed strip length L = 14 (the same strip,
    refined), both clamp representations, the paper's k_st and 10x stiffer; the run starts
    from the linear-theory shape, settles 0.02 with the tip held and relaxes 0.05 (the strip
    relaxes in ~0.03); AB2 at its default dt (the paper's 1e-7 at N = 30) and at 0.9 of its bound.
(b) the slip distance x_end / L after the P -> CS slip at mu = 0.2 (push from eps_y 0.15 to
    0.2, waits of 0.25 t_push) against AB2 at dt = 5e-8 (converged: its error is O(dt^2)).
PyElastica's records (benchmarks/bench_pyelastica.py) join panel (a) if present.

    python benchmarks/bench_work_precision.py [--quick]
        -> benchmarks/results/work_precision.json, renders/work_precision.png
"""
import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from taichirod.model import paper_model  # noqa: E402
from taichirod.protocols import make_protocol  # noqa: E402
from taichirod.simulation import Simulation  # noqa: E402
from taichirod.studies import discretization  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def run(model, segments, integrator, **kw):
    sim = Simulation(model, segments, integrator=integrator, **kw)
    snap = sim.run()
    return sim, snap


def pinned(N, clamp, k_st_factor, integrator, dt=None, tol=None):
    """studies/discretization.pinned, timed by its stepping alone."""
    r = discretization.pinned(N, clamp, k_st_factor, integrator, dt=dt, tol=tol)
    return {**r, "study": "pinned", "shape_error": r["shape_error_over_L"], "wall_s": r["stepping_s"]}


def slip(integrator, dt=None, tol=None):
    model = paper_model(mu=(0.2,), self_contact=False, initial="buckled", eps_start=0.15)
    segs = make_protocol("push", model.L, 1.0, 0.2, 0.05, 0.25, 0.15, settle=0.02)
    sim, snap = run(model, segs, integrator, dt=dt, integrator_options={"tol": tol} if tol else None)
    return {"study": "slip", "integrator": integrator, "N": model.N, "dt": dt, "tol": tol,
            "steps": sim.state.steps, "wall_s": sim.wall_s, "compile_s": sim.compile_s,
            "state": snap.states[0], "x_end_over_L": float(snap.x[0, 0, 0]) / model.L}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer cases (a minute)")
    quick = ap.parse_args().quick
    recs = []
    Ns = (15, 30) if quick else (15, 30, 60, 120)
    tols = (1e-3, 1e-5) if quick else (1e-3, 1e-4, 1e-5, 1e-6)
    for clamp in ("paper", "second_order"):
        for N in Ns:
            for kf in ((1,) if quick or clamp == "paper" else (1, 10)):
                for tol in tols:
                    recs.append(pinned(N, clamp, kf, "implicit", tol=tol))
                    print(recs[-1], flush=True)
                if N <= (30 if quick else 60) and kf == 1:
                    probe = paper_model(N=N, length=14.0, clamp=clamp)
                    bound = 1.0 / probe.rate_max
                    for dt in ({0.9 * bound} if N == 60 else {0.9 * bound, 1e-7 * 4.68e6 / probe.rate_max}):
                        recs.append(pinned(N, clamp, kf, "ab2", dt=dt))
                        print(recs[-1], flush=True)
    ref = slip("ab2", dt=(1e-7 if quick else 5e-8))
    recs.append(ref | {"reference": True})
    print(recs[-1], flush=True)
    for dt in ((2e-7,) if quick else (2e-7, 1e-7)):
        recs.append(slip("ab2", dt=dt))
        print(recs[-1], flush=True)
    for tol in ((1e-3, 1e-5) if quick else (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)):
        recs.append(slip("implicit", tol=tol))
        print(recs[-1], flush=True)
    for r in recs:
        if r["study"] == "slip":
            r["slip_error"] = abs(r["x_end_over_L"] - ref["x_end_over_L"])
    (RESULTS / "work_precision.json").write_text(json.dumps(recs, indent=1, default=float))
    plot(recs)
    report(recs)


def report(recs):
    print("\n(a) pinned state vs exact elastica: the same N and clamp, AB2 against implicit")
    for clamp in ("paper", "second_order"):
        for N in sorted({r["N"] for r in recs if r["study"] == "pinned"}):
            sel = [r for r in recs if r["study"] == "pinned" and r["N"] == N and r["clamp"] == clamp
                   and r["k_st_factor"] == 1]
            ab2 = [r for r in sel if r["integrator"] == "ab2"]
            imp = [r for r in sel if r["integrator"] == "implicit"]
            if not imp:
                continue
            best = min(imp, key=lambda r: r["wall_s"] if r["shape_error"] <= 1.05 * min(
                q["shape_error"] for q in imp) else 1e9)
            line = (f"  {clamp:12s} N={N:4d}: implicit tol {best['tol']:.0e} shape {best['shape_error']:.2e} "
                    f"fy {best['fy_error']:.2e} in {1e3 * best['wall_s']:.1f} ms")
            if ab2:
                a = min(ab2, key=lambda r: r["wall_s"])
                line += (f" | ab2 dt {a['dt']:.2e} shape {a['shape_error']:.2e} in {a['wall_s']:.2f} s"
                         f" -> speed-up {a['wall_s'] / best['wall_s']:.0f}x")
            print(line)
    print("(b) slip distance x_end/L at mu = 0.2 vs AB2 dt = 5e-8")
    for r in recs:
        if r["study"] == "slip" and not r.get("reference"):
            label = f"dt {r['dt']:.1e}" if r["integrator"] == "ab2" else f"tol {r['tol']:.0e}"
            print(f"  {r['integrator']:8s} {label}: error {r['slip_error']:.2e} in {r['wall_s']:.3f} s "
                  f"({r['steps']} steps, compile {r['compile_s']:.1f} s)")


def plot(recs):
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4))
    colours = {15: "tab:blue", 30: "tab:orange", 60: "tab:green", 120: "tab:red"}
    for r in recs:
        if r["study"] != "pinned":
            continue
        m = "o" if r["integrator"] == "implicit" else "s"
        face = colours[r["N"]] if r["clamp"] == "second_order" else "none"
        a.scatter(r["wall_s"], r["shape_error"], marker=m if r["k_st_factor"] == 1 else "D",
                  facecolors=face, edgecolors=colours[r["N"]], s=30)
    pyel = RESULTS / "pyelastica_pinned.json"
    if pyel.exists():
        for r in json.loads(pyel.read_text()):
            a.scatter(r["wall_s"], r["shape_error"], marker="x", color=colours.get(r["n_elem"], "k"), s=30)
    for N, c in colours.items():
        a.scatter([], [], color=c, label=f"N = {N}")
    a.scatter([], [], marker="o", facecolors="none", edgecolors="k", label="implicit (hollow: paper clamp)")
    a.scatter([], [], marker="s", facecolors="k", edgecolors="k", label="ab2 (filled: second-order clamp)")
    a.scatter([], [], marker="D", facecolors="k", edgecolors="k", label="implicit, 10 k_st")
    a.scatter([], [], marker="x", color="k", label="PyElastica (n_elem)")
    a.set(xscale="log", yscale="log", xlabel="wall time of the stepping [s]",
          ylabel="largest distance to the exact elastica / L", title="(a) pinned state (0.10, 1.0)")
    a.legend(fontsize=7)
    for integ, m in (("ab2", "s"), ("implicit", "o")):
        sel = [r for r in recs if r["study"] == "slip" and r["integrator"] == integ and not r.get("reference")]
        b.plot([r["wall_s"] for r in sel], [max(r["slip_error"], 1e-12) for r in sel], m + "-", label=integ)
    b.set(xscale="log", yscale="log", xlabel="wall time of the stepping [s]",
          ylabel="|x_end/L - reference|", title="(b) slip distance after P->CS, mu = 0.2")
    b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(ROOT / "renders" / "work_precision.png", dpi=110)


if __name__ == "__main__":
    main()
