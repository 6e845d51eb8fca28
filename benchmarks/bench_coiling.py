"""Coiling convergence: the steady coil radius of a 40 L_g feed from H = 3 L_g (mu = 0.2,
mu_k = 0.8 mu, Q = 10, k_ex b0^2 = 3 k_b, 50 records) with the incremental solver, against its
step u dt / b0, the resolution (beads per L_g, at u dt = L_g / 160), the friction passes and
Q (= 10 / drag), and
against AB2 at 4 beads per L_g (benchmarks/data/coiling_ab2_bpl4.json, 552 s; --ab2 reruns it).

R is the mean of the newest loop's radius over the steady records (n_loops >= 2), sd their
loop-to-loop spread (observers/coiling.steady_coil). Writes benchmarks/results/coiling.json
(after each run, so an interrupted run keeps what it has) and coiling.png, and prints a table.

    python benchmarks/bench_coiling.py [--quick] [--ab2]
    python benchmarks/bench_coiling.py --ensemble 6 [--beads-per-Lg 4] [--diameter-over-Lg 0.25]   # run-to-run spread
    python benchmarks/bench_coiling.py --fixed-diameter   # refinement at a fixed string thickness
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from taichirod import runtime
from taichirod.observers.coiling import CoilingObserver, steady_coil
from taichirod.protocols import make_feed
from taichirod.simulation import Simulation
from taichirod.studies.coiling import coil_model

HERE = Path(__file__).parent
AB2 = HERE / "data" / "coiling_ab2_bpl4.json"
OUT = HERE / "results"
H, FED, SAMPLES, K_EX = 3.0, 40.0, 50, 3.0


def feed(integrator="incremental", beads_per_Lg=4, step=0.025, drag=1.0, passes=1, fed=FED, seed=0,
         diameter_over_Lg=0.0):
    """One feed; step = u dt / b0 of the incremental solver; diameter_over_Lg: the contact
    diameter held fixed (0: b0, which thins the string as it is refined). Returns its record."""
    model = coil_model(fed=fed, beads_per_Lg=beads_per_Lg, k_ex_ratio=K_EX, seed=seed,
                       diameter_over_Lg=diameter_over_Lg)
    coil = CoilingObserver()
    options = ({"dt": step * model.b0 / model.u, "drag": drag, "passes": passes}
               if integrator == "incremental" else None)
    sim = Simulation(model, make_feed(model, H * float(model.L_g[0]), model.L, samples=SAMPLES),
                     integrator=integrator, observers=[coil], integrator_options=options)
    t0 = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - t0
    L_g = float(model.L_g[0])
    s = steady_coil(coil.rows)
    return {"integrator": integrator, "beads_per_Lg": beads_per_Lg, "fed_over_Lg": fed,
            "step_over_b0": step if integrator == "incremental" else None,
            "Q": 10.0 / drag if drag > 0 else float("inf"), "passes": passes, "seed": seed,
            "diameter_over_Lg": 2.0 * model.sigma / L_g,
            "R_over_Lg": s["R"] / L_g, "sd_over_Lg": s["sd"] / L_g, "steady_records": s["n"],
            "n_loops": coil.rows[-1]["n_loops"], "contact_over_Lg": coil.rows[-1]["contact_length"] / L_g,
            "steps": sim.state.steps, "wall_s": wall, "stepping_s": sim.wall_s,
            "rows": coil.rows}


def plan(quick: bool):
    if quick:
        return [dict(step=0.1, fed=12.0), dict(step=0.05, fed=12.0)]
    return ([dict(step=s) for s in (0.1, 0.05, 0.025, 0.0125)]
            + [dict(step=0.025, passes=2)]
            + [dict(step=0.025, drag=d) for d in (1 / 3, 1 / 10)]
            + [dict(step=0.025 * b / 4, beads_per_Lg=b) for b in (6, 8, 12, 16)])


def plot(runs, ref, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 4, figsize=(17, 3.8), constrained_layout=True)
    base = [r for r in runs if r["beads_per_Lg"] == 4 and r["Q"] == 10 and r["passes"] == 1]
    panels = [(ax[0], base, "step_over_b0", "step $u\\,dt/b_0$ (4 beads per $L_g$)", True),
              (ax[1], [r for r in runs if r["step_over_b0"] == 0.025 * r["beads_per_Lg"] / 4
                       and r["Q"] == 10 and r["passes"] == 1],
               "beads_per_Lg", "beads per $L_g$ ($u\\,dt = L_g/160$)", False),
              (ax[2], [r for r in runs if r["step_over_b0"] == 0.025 and r["beads_per_Lg"] == 4 and r["passes"] == 1],
               "Q", "$Q = mg/(\\gamma u)$ (4 beads per $L_g$)", True)]
    for a, rs, key, label, logx in panels:
        rs = sorted(rs, key=lambda r: r[key])
        a.errorbar([r[key] for r in rs], [r["R_over_Lg"] for r in rs], yerr=[r["sd_over_Lg"] for r in rs],
                   fmt="o-", capsize=3, label="incremental (bars: loop-to-loop sd)")
        if ref is not None:
            a.axhline(ref["R_over_Lg"], color="k", lw=1, label="AB2, 4 beads per $L_g$")
            a.axhspan(ref["R_over_Lg"] - ref["sd_over_Lg"], ref["R_over_Lg"] + ref["sd_over_Lg"],
                      color="k", alpha=0.08)
        if logx:
            a.set_xscale("log")
        a.set_xlabel(label)
        a.set_ylabel("steady coil radius $R/L_g$")
    ax[0].legend(frameon=False, fontsize=8)
    if ref is not None:
        pts = base + [ref]
        ax[3].loglog([r["wall_s"] for r in base],
                     [abs(r["R_over_Lg"] - ref["R_over_Lg"]) / ref["R_over_Lg"] for r in base], "o-",
                     label="incremental, $u\\,dt/b_0$ = " + ", ".join(f"{r['step_over_b0']:g}" for r in base))
        ax[3].axvline(ref["wall_s"], color="k", lw=1, label=f"AB2 ({ref['wall_s']:.0f} s)")
        ax[3].set_xlabel("wall time [s]")
        ax[3].set_ylabel("$|R - R_{AB2}| / R_{AB2}$ (4 beads per $L_g$)")
        ax[3].legend(frameon=False, fontsize=8)
        del pts
    fig.suptitle(f"40 $L_g$ fed from H = 3 $L_g$, mu = 0.2: the steady coil radius")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def ensemble(members: int, beads_per_Lg: int, diameter_over_Lg: float = 0.0) -> None:
    """The same feed, its step u dt = L_g / 160 stretched by 2% per member (member k: (1 + 0.02 k),
    seed k): R's run-to-run spread, the error bar of one run's R, and the ensemble mean with its
    standard error. (The seed alone changes nothing: the initial noise, on the 2 hanging beads,
    has decayed before the string lands.) diameter_over_Lg: as in feed()."""
    runs = []
    tag = f"_d{diameter_over_Lg:g}" if diameter_over_Lg else ""
    path = OUT / f"coiling_ensemble_bpl{beads_per_Lg}{tag}.json"
    for seed in range(members):
        runs.append(feed(beads_per_Lg=beads_per_Lg, step=0.025 * beads_per_Lg / 4 * (1 + 0.02 * seed),
                         seed=seed, diameter_over_Lg=diameter_over_Lg))
        r = runs[-1]
        print(f"member {seed}: R/L_g {r['R_over_Lg']:.4f} (sd {r['sd_over_Lg']:.3f}, {r['steady_records']} "
              f"records), loops {r['n_loops']:.2f}, contact/L_g {r['contact_over_Lg']:.3f}, {r['wall_s']:.1f} s",
              flush=True)
        R = np.array([x["R_over_Lg"] for x in runs])
        summary = {"beads_per_Lg": beads_per_Lg, "diameter_over_Lg": runs[0]["diameter_over_Lg"],
                   "members": len(runs), "R_mean": R.mean(),
                   "R_run_sd": R.std(ddof=1) if len(R) > 1 else None,
                   "R_sem": R.std(ddof=1) / np.sqrt(len(R)) if len(R) > 1 else None,
                   "runs": [{k: v for k, v in x.items() if k != "rows"} for x in runs]}
        path.write_text(json.dumps(summary, default=float, indent=1))
    print(f"{beads_per_Lg} beads per L_g, {members} members: R/L_g = {summary['R_mean']:.4f} "
          f"+- {summary['R_sem']:.4f} (standard error; one run's sd {summary['R_run_sd']:.4f}); wrote {path}")


def fixed_diameter() -> None:
    """The resolution series with the contact diameter held at L_g / 4 (the 4-beads-per-L_g
    string's): R against beads per L_g at u dt = L_g / 160, a Richardson extrapolation of the
    finest three (order fitted), and coarser steps at 8 beads per L_g (the fast setting)."""
    path = OUT / "coiling_fixed_diameter.json"
    runs = []
    todo = ([dict(beads_per_Lg=b, step=0.025 * b / 4) for b in (4, 6, 8, 12, 16)]
            + [dict(beads_per_Lg=8, step=s) for s in (0.1, 0.2)])
    for kw in todo:
        runs.append(feed(diameter_over_Lg=0.25, **kw))
        r = runs[-1]
        print(f"{r['beads_per_Lg']:3d} beads per L_g, u dt/b0 {r['step_over_b0']:g}: R/L_g {r['R_over_Lg']:.4f} "
              f"(sd {r['sd_over_Lg']:.3f}), loops {r['n_loops']:.2f}, contact/L_g {r['contact_over_Lg']:.3f}, "
              f"overlap {max(x['overlap_max'] for x in r['rows']) / (0.125 * 4):.3f} sigma, {r['wall_s']:.1f} s", flush=True)
        path.write_text(json.dumps({"runs": [{k: v for k, v in x.items() if k != "rows"} for x in runs]},
                                   default=float, indent=1))
    out = summarise(runs)
    path.write_text(json.dumps(out, default=float, indent=1))
    c, f = out["converged"], out["richardson"]
    print(f"Richardson from {f['beads_per_Lg']} beads per L_g: order {f['order']}, R/L_g -> {f['R_inf']}; "
          f"from {c['beads_per_Lg']}: R/L_g = {c['R']:.4f} +- {c['half_range']:.4f} (mean, half range); wrote {path}")


def summarise(runs: list[dict]) -> dict:
    """Richardson R = R_inf + C h^p (h = 1 / beads per L_g) through the coarsest three of the
    series, and the converged value: the mean and half range of the finest three."""
    series = sorted((r for r in runs if r["step_over_b0"] == 0.025 * r["beads_per_Lg"] / 4),
                    key=lambda r: r["beads_per_Lg"])
    h = np.array([1.0 / r["beads_per_Lg"] for r in series[:3]])
    R = np.array([r["R_over_Lg"] for r in series[:3]])
    ratio = (R[0] - R[1]) / (R[1] - R[2])            # = (h0^p - h1^p) / (h1^p - h2^p)
    f = lambda q: (h[0] ** q - h[1] ** q) / (h[1] ** q - h[2] ** q) - ratio     # noqa: E731
    p = R_inf = None
    if f(0.5) * f(8.0) < 0:
        p = brentq(f, 0.5, 8.0)
        R_inf = R[2] - (R[1] - R[2]) * h[2] ** p / (h[1] ** p - h[2] ** p)
    fine = np.array([r["R_over_Lg"] for r in series[-3:]])
    return {"runs": [{k: v for k, v in x.items() if k != "rows"} for x in runs],
            "richardson": {"beads_per_Lg": [r["beads_per_Lg"] for r in series[:3]], "order": p, "R_inf": R_inf},
            "converged": {"beads_per_Lg": [r["beads_per_Lg"] for r in series[-3:]], "R": fine.mean(),
                          "half_range": 0.5 * (fine.max() - fine.min())}}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="two 12 L_g feeds (a check of the script)")
    p.add_argument("--ab2", action="store_true", help="rerun the AB2 reference (~10 minutes)")
    p.add_argument("--ensemble", type=int, default=0, help="instead: an ensemble of this many "
                   "members of one feed (steps 2%% apart)")
    p.add_argument("--beads-per-Lg", type=int, default=4, help="with --ensemble: the resolution")
    p.add_argument("--diameter-over-Lg", type=float, default=0.0, help="with --ensemble: the contact "
                   "diameter / L_g held (default 0: b0)")
    p.add_argument("--fixed-diameter", action="store_true", help="instead: refine at a fixed contact "
                   "diameter L_g / 4 (4 to 16 beads per L_g, ~20 minutes)")
    args = p.parse_args()
    runtime.init()
    OUT.mkdir(exist_ok=True)
    if args.ensemble:
        return ensemble(args.ensemble, args.beads_per_Lg, args.diameter_over_Lg)
    if args.fixed_diameter:
        return fixed_diameter()
    ref = json.loads(AB2.read_text()) if AB2.exists() and not args.quick else None
    if args.ab2:
        ref = feed("ab2")
        AB2.write_text(json.dumps(ref, default=float, indent=1))
    runs = []
    name = "coiling_quick" if args.quick else "coiling"
    print(f"{'integrator':12s} {'b/Lg':>4s} {'u dt/b0':>8s} {'Q':>5s} {'pass':>4s} {'R/L_g':>7s} "
          f"{'sd':>6s} {'n':>3s} {'loops':>5s} {'contact/Lg':>10s} {'wall s':>7s}")
    for r in ([ref] if ref else []) + [None] * len(plan(args.quick)):
        if r is None:
            r = feed(**plan(args.quick)[len(runs)])
            runs.append(r)
            (OUT / f"{name}.json").write_text(json.dumps(
                {"ab2_reference": {k: v for k, v in ref.items() if k != "rows"} if ref else None,
                 "runs": [{k: v for k, v in x.items() if k != "rows"} for x in runs]},
                default=float, indent=1))
        step = "-" if r["step_over_b0"] is None else f"{r['step_over_b0']:g}"
        print(f"{r['integrator']:12s} {r['beads_per_Lg']:4d} {step:>8s} {r['Q']:5.3g} {r['passes']:4d} "
              f"{r['R_over_Lg']:7.4f} {r['sd_over_Lg']:6.3f} {r['steady_records']:3d} {r['n_loops']:5.2f} "
              f"{r['contact_over_Lg']:10.3f} {r['wall_s']:7.1f}", flush=True)
    plot(runs, ref, OUT / f"{name}.png")
    print(f"wrote {OUT / (name + '.json')} and {OUT / (name + '.png')}")


if __name__ == "__main__":
    main()
