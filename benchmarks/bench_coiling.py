"""Coiling convergence: the steady coil radius of a 40 L_g feed from H = 3 L_g (mu = 0.2,
mu_k = 0.8 mu, Q = 10, k_ex b0^2 = 3 k_b, contact diameter L_g / 4, 50 records) with the
incremental solver at 6 beads per L_g (the study's string), against its step u dt, the
friction passes, Q (= 10 / drag) and the feeder's noise, and against AB2 at 4 beads per L_g
(benchmarks/data/coiling_ab2_bpl4.json; --ab2 reruns it, ~10 minutes). The resolution is
refined by ensembles (--ensemble, one file per resolution), which --work-precision plots.

R is the mean of the newest loop's radius over the steady records (n_loops >= 2), sd their
loop-to-loop spread (observers/coiling.steady_coil). Writes benchmarks/results/coiling.json
(after each run, so an interrupted run keeps what it has) and coiling.png, and prints a table.

    python benchmarks/bench_coiling.py [--quick] [--ab2]
    python benchmarks/bench_coiling.py --ensemble 6 [--beads-per-Lg 4] [--diameter-over-Lg 0.25]   # run-to-run spread
    python benchmarks/bench_coiling.py --work-precision   # error in R against wall time, from the ensembles
    python benchmarks/bench_coiling.py --long 100   # one feed to 100 L_g: does the coil become steady? (~11 min)
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from taichirod import runtime
from taichirod.observers.coiling import CoilingObserver, steady_coil
from taichirod.protocols import make_feed
from taichirod.simulation import Simulation
from taichirod.studies.coiling import NOISE_OVER_LG, STUDY, coil_model

HERE = Path(__file__).parent
AB2 = HERE / "data" / "coiling_ab2_bpl4.json"
OUT = HERE / "results"
H, FED, SAMPLES, K_EX = 3.0, 40.0, 50, STUDY["k_ex_ratio"]


def feed(integrator="incremental", beads_per_Lg=4, step=0.025, drag=1.0, passes=1, fed=FED, seed=0,
         diameter_over_Lg=0.0, noise_over_Lg=NOISE_OVER_LG):
    """One feed; step = u dt / b0 of the incremental solver; diameter_over_Lg: the contact
    diameter held fixed (0: b0, which thins the string as it is refined); noise_over_Lg: the
    feeder's imperfection. Returns its record."""
    model = coil_model(fed=fed, beads_per_Lg=beads_per_Lg, k_ex_ratio=K_EX, seed=seed,
                       diameter_over_Lg=diameter_over_Lg, noise_over_Lg=noise_over_Lg)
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
            "diameter_over_Lg": 2.0 * model.sigma / L_g, "noise_over_Lg": noise_over_Lg, "L_g": L_g,
            "R_over_Lg": s["R"] / L_g, "sd_over_Lg": s["sd"] / L_g, "steady_records": s["n"],
            "n_loops": coil.rows[-1]["n_loops"], "contact_over_Lg": coil.rows[-1]["contact_length"] / L_g,
            "steps": sim.state.steps, "wall_s": wall, "stepping_s": sim.wall_s,
            "rows": coil.rows}


BPL, D = STUDY["beads_per_Lg"], STUDY["diameter_over_Lg"]
"""The study's string (studies.coiling.STUDY): 6 beads per L_g, contact diameter L_g / 4."""


def plan(quick: bool):
    """The study's feed at 6 beads per L_g against its step u dt (L_g / 40 .. L_g / 320), the
    friction passes, Q = 10 / drag and the feeder's noise."""
    base = dict(beads_per_Lg=BPL, diameter_over_Lg=D)
    if quick:
        return [dict(base, step=0.15, fed=12.0), dict(base, step=0.075, fed=12.0)]
    step = BPL / 160
    return ([dict(base, step=step * f) for f in (4, 2, 1, 0.5)] + [dict(base, step=step, passes=2)]
            + [dict(base, step=step, drag=d) for d in (1 / 3, 1 / 10)]
            + [dict(base, step=step, noise_over_Lg=NOISE_OVER_LG * f) for f in (0.1, 10)])


def plot(runs, ref, path):
    """R against the step, Q and the noise, each varied alone from the study's feed; the band is
    the 6-beads-per-L_g ensemble's mean +- one run's sd (results/coiling_ensemble_bpl6_d0.25.json),
    the line AB2 at 4 beads per L_g, the dotted line the finest ensemble (12 beads per L_g)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    base = dict(passes=1, Q=10.0, noise_over_Lg=NOISE_OVER_LG, step_over_b0=BPL / 160)

    def varied(key):
        return sorted((r for r in runs if all(np.isclose(r[k], v) for k, v in base.items() if k != key)),
                      key=lambda r: r[key])

    ens = {b: _ensemble(f"coiling_ensemble_bpl{b}_d{D:g}.json") for b in (BPL, 12)}
    panels = [(ax[0], "step_over_b0", 1.0 / BPL, "step $u\\,dt / L_g$"),
              (ax[1], "Q", 1.0, "$Q = mg/(\\gamma u)$"),
              (ax[2], "noise_over_Lg", 1.0, "feeder noise $\\delta_x / L_g$")]
    for a, key, scale, label in panels:
        rs = varied(key)
        a.plot([r[key] * scale for r in rs], [r["R_over_Lg"] for r in rs], "o-",
               label=f"incremental, {BPL} beads per $L_g$, one run each")
        if ens[BPL] is not None:
            m, sd = ens[BPL]["R"], ens[BPL]["run_sd"]
            a.axhspan(m - sd, m + sd, color="C0", alpha=0.15, label=f"{BPL} beads per $L_g$: ensemble mean +- one run's sd")
        if ens[12] is not None:
            a.axhline(ens[12]["R"], color="C2", ls=":", label="12 beads per $L_g$ (ensemble mean)")
        if ref is not None:
            a.axhline(ref["R_over_Lg"], color="k", lw=1, label="AB2, 4 beads per $L_g$")
        a.set_xscale("log")
        a.minorticks_off()
        a.set_xticks([r[key] * scale for r in rs], [f"{r[key] * scale:.3g}" for r in rs])
        a.set_xlabel(label)
        a.set_ylabel("steady coil radius $R/L_g$")
    ax[0].legend(frameon=False, fontsize=7)
    fig.suptitle("40 $L_g$ fed from H = 3 $L_g$, mu = 0.2, d = $L_g$/4: the steady coil radius, "
                 "one parameter varied at a time")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _ensemble(name):
    """An ensemble file of results/ summarised: R / L_g's mean, standard error and one run's sd,
    the members, the median wall and stepping times of one run, the mean loops; None if absent."""
    if not (OUT / name).exists():
        return None
    runs = json.loads((OUT / name).read_text())["runs"]
    R = np.array([r["R_over_Lg"] for r in runs])
    return {"R": R.mean(), "sem": R.std(ddof=1) / np.sqrt(len(R)), "run_sd": R.std(ddof=1),
            "members": len(R), "wall_s": float(np.median([r["wall_s"] for r in runs])),
            "stepping_s": float(np.median([r["stepping_s"] for r in runs])),
            "loops": float(np.mean([r["n_loops"] for r in runs]))}


def ensemble(members: int, beads_per_Lg: int, diameter_over_Lg: float = 0.0) -> None:
    """The same feed, its step u dt = L_g / 160 stretched by 2% per member (member k: (1 + 0.02 k),
    seed k): R's run-to-run spread, the error bar of one run's R, and the ensemble mean with its
    standard error; the seed draws the feeder's noise. diameter_over_Lg: as in feed()."""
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


WORK_PRECISION = [("incremental", b, f"coiling_ensemble_bpl{b}_d0.25.json") for b in (4, 6, 8, 12)] + [
    ("incremental, full Newton (2f7caae)", 6, "coiling_ensemble_bpl6_d0.25_full_newton.json")]
"""The ensembles of the work-precision plot: (solver, beads per L_g, file in results/); the
finest incremental one is the reference."""


def work_precision() -> None:
    """|R - R_ref| / R_ref against the wall time of one run (the median over an ensemble), for
    the ensembles of WORK_PRECISION (--ensemble N --beads-per-Lg B --diameter-over-Lg 0.25)
    and AB2 at 4 beads per L_g (the same string: d = b0 = L_g / 4); R_ref the ensemble mean at
    the finest resolution, the bars the standard errors of the two means, added. Writes
    results/coiling_work_precision.{json,png} and prints the table."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    rows = [{"solver": solver, "beads_per_Lg": b, **_ensemble(name)} for solver, b, name in WORK_PRECISION
            if (OUT / name).exists()]
    ref = max((r for r in rows if r["solver"] == "incremental"), key=lambda r: r["beads_per_Lg"])
    ab2 = json.loads(AB2.read_text())
    rows.append({"solver": "ab2", "beads_per_Lg": 4, "R": ab2["R_over_Lg"], "sem": 0.0, "run_sd": None,
                 "members": 1, "wall_s": ab2["wall_s"], "stepping_s": ab2["stepping_s"], "loops": ab2["n_loops"]})
    for r in rows:
        r["error"] = abs(r["R"] - ref["R"]) / ref["R"]
        r["error_bar"] = (r["sem"] + ref["sem"]) / ref["R"] if r is not ref else ref["sem"] / ref["R"]
    fig, ax = plt.subplots(figsize=(6.2, 4.2), constrained_layout=True)
    for solver, marker in (("incremental", "o-"), ("incremental, full Newton (2f7caae)", "s"), ("ab2", "^")):
        rs = sorted((r for r in rows if r["solver"] == solver and r is not ref), key=lambda r: r["wall_s"])
        if rs:
            ax.errorbar([r["wall_s"] for r in rs], [r["error"] for r in rs], yerr=[r["error_bar"] for r in rs],
                        fmt=marker, capsize=3, label=solver)
            for r in rs:
                ax.annotate(f"{r['beads_per_Lg']}", (r["wall_s"], r["error"]), textcoords="offset points",
                            xytext=(4, 4), fontsize=8)
    ax.axhline(0.01, color="k", lw=0.8, ls=":", label="1%")
    ax.axvline(30.0, color="k", lw=0.8, ls="--", label="30 s")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("wall time of one 40 $L_g$ feed [s] (median of the ensemble; one core each,\n"
                  "two runs at a time on this 2-core machine: alone ~25% less)")
    ax.set_ylabel(f"$|R - R_{{ref}}| / R_{{ref}}$ ($R_{{ref}}$: {ref['beads_per_Lg']} beads per $L_g$)")
    ax.set_title("coil radius at H = 3 $L_g$, d = $L_g$/4: error against work\n(labels: beads per $L_g$; "
                 "bars: standard errors of the ensemble means)", fontsize=9)
    ax.legend(frameon=False, fontsize=8)
    fig.savefig(OUT / "coiling_work_precision.png", dpi=120)
    plt.close(fig)
    (OUT / "coiling_work_precision.json").write_text(json.dumps({"reference": ref, "rows": rows},
                                                                default=float, indent=1))
    print(f"{'solver':36s} {'b/Lg':>4s} {'runs':>4s} {'R/L_g':>7s} {'sem':>6s} {'run sd':>6s} {'loops':>5s} "
          f"{'error':>7s} {'wall s':>7s}")
    for r in rows:
        sd = "-" if r["run_sd"] is None else f"{r['run_sd']:.4f}"
        print(f"{r['solver']:36s} {r['beads_per_Lg']:4d} {r['members']:4d} {r['R']:7.4f} {r['sem']:6.4f} {sd:>6s} "
              f"{r['loops']:5.2f} {100 * r['error']:6.2f}% {r['wall_s']:7.1f}")
    print(f"wrote {OUT / 'coiling_work_precision.json'} and {OUT / 'coiling_work_precision.png'}")


def long_feed(fed: float) -> None:
    """The study's feed (6 beads per L_g, H = 3 L_g) to ``fed`` L_g: its records (fed length,
    loops, the newest loop's radius, contact length, all in L_g) in results/coiling_long_feed.json."""
    r = feed(beads_per_Lg=BPL, step=BPL / 160, fed=fed, diameter_over_Lg=D)
    L_g = r["L_g"]
    rows = [{"fed_over_Lg": x["fed_length"] / L_g, "n_loops": x["n_loops"], "R_over_Lg": x["coil_radius"] / L_g,
             "contact_over_Lg": x["contact_length"] / L_g} for x in r["rows"]]
    out = {k: v for k, v in r.items() if k != "rows"} | {"records": rows}
    (OUT / "coiling_long_feed.json").write_text(json.dumps(out, default=float, indent=1))
    for x in rows[::2]:
        print(f"fed {x['fed_over_Lg']:6.1f} L_g: loops {x['n_loops']:5.2f}, newest loop R {x['R_over_Lg']:6.3f} L_g, "
              f"contact {x['contact_over_Lg']:5.1f} L_g")
    print(f"{r['wall_s']:.0f} s; wrote {OUT / 'coiling_long_feed.json'}")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="two 12 L_g feeds (a check of the script)")
    p.add_argument("--ab2", action="store_true", help="rerun the AB2 reference (~10 minutes)")
    p.add_argument("--ensemble", type=int, default=0, help="instead: an ensemble of this many "
                   "members of one feed (steps 2%% apart)")
    p.add_argument("--beads-per-Lg", type=int, default=4, help="with --ensemble: the resolution")
    p.add_argument("--diameter-over-Lg", type=float, default=0.0, help="with --ensemble: the contact "
                   "diameter / L_g held (default 0: b0)")
    p.add_argument("--work-precision", action="store_true", help="instead: the error in R against "
                   "wall time, from the ensembles already in results/ (no runs)")
    p.add_argument("--plot", action="store_true", help="instead: draw coiling.png again from coiling.json")
    p.add_argument("--long", type=float, default=0.0, metavar="FED", help="instead: one feed of the "
                   "study's string to FED L_g, its records kept")
    args = p.parse_args()
    if args.work_precision:
        return work_precision()
    if args.plot:
        saved = json.loads((OUT / "coiling.json").read_text())
        return plot(saved["runs"], saved["ab2_reference"], OUT / "coiling.png")
    runtime.init()
    OUT.mkdir(exist_ok=True)
    if args.long:
        return long_feed(args.long)
    if args.ensemble:
        return ensemble(args.ensemble, args.beads_per_Lg, args.diameter_over_Lg)
    ref = json.loads(AB2.read_text()) if AB2.exists() and not args.quick else None
    if args.ab2:
        ref = feed("ab2")
        AB2.write_text(json.dumps(ref, default=float, indent=1))
    runs = []
    name = "coiling_quick" if args.quick else "coiling"
    print(f"{'integrator':12s} {'b/Lg':>4s} {'u dt/b0':>8s} {'Q':>5s} {'pass':>4s} {'noise':>7s} {'R/L_g':>7s} "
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
              f"{r['noise_over_Lg']:7.1e} "
              f"{r['R_over_Lg']:7.4f} {r['sd_over_Lg']:6.3f} {r['steady_records']:3d} {r['n_loops']:5.2f} "
              f"{r['contact_over_Lg']:10.3f} {r['wall_s']:7.1f}", flush=True)
    plot(runs, ref, OUT / f"{name}.png")
    print(f"wrote {OUT / (name + '.json')} and {OUT / (name + '.png')}")


if __name__ == "__main__":
    main()
