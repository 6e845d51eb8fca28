"""Work against precision of the push phase diagram (Fig. 2, 39 mu x 28 eps_y cells): the
implicit integrator's old step control (friction switches not located, event_tol = 0) at
tol 1e-5 .. 1e-8, and the new one (switches located within event_tol,
integrators/friction_events.py) at a few (tol, event_tol). Each setting runs the diagram's
batch in a fresh process (so its wall time includes Python's and Taichi's start and the kernels'
compilation or cache load, as `taichirod study phase-diagram` would) and is compared cell by cell
with the AB2 reference shipped in benchmarks/data/ (240 cells) and with the old control at
tol 1e-8 (all 1092 cells): cells whose state differs, and the largest |x_end| difference / L.

    python benchmarks/bench_phase_work_precision.py [--plot]   # --plot: redraw from the JSON
        -> benchmarks/results/phase_work_precision.json, benchmarks/results/phase_work_precision.png
"""
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
OLD = [(tol, 0.0) for tol in (1e-5, 1e-6, 1e-7, 3e-8, 1e-8)]
NEW = [(1e-4, 1e-6), (1e-5, 1e-6), (1e-5, 1e-7), (1e-6, 1e-6), (1e-5, 1e-5), (1e-4, 1e-5)]
REFERENCE = (1e-8, 0.0)


def one(tol: float, event_tol: float) -> dict:
    """In the child process: the diagram's batch at (tol, event_tol); its cells and timings."""
    from taichirod.simulation import Simulation
    from taichirod.studies.phase_diagram import grid
    from taichirod.studies.pushes import push_sweep
    seen = {}
    run = Simulation.run

    def timed(sim, *a, **k):
        out = run(sim, *a, **k)
        seen.update(compile_s=sim.compile_s, stepping_s=sim.wall_s,
                    stats={k: sum(v) for k, v in sim.integrator.stats().items()})
        return out

    Simulation.run = timed
    mu, d_eps, eps_max = grid(False)
    rows, _, _ = push_sweep(mu, eps_max=eps_max, d_eps=d_eps,
                            integrator_options={"tol": tol, "event_tol": event_tol})
    cells = [[r["mu"], r["eps_y"], r["state"], float(f"{r['x_end_over_L']:.8g}")] for r in rows]
    return {"tol": tol, "event_tol": event_tol, "cells": cells, **seen}


def measure(tol: float, event_tol: float) -> dict:
    """A setting in a fresh process, timed from its start to its end."""
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, __file__, "--one", repr(tol), repr(event_tol)],
                         check=True, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "wall_s": wall}


def ab2_reference() -> dict:
    """{(mu, eps_y): (state, x_end / L)} of the shipped AB2 reference (N = 30, L = 14)."""
    ref = {}
    for f in sorted((ROOT / "benchmarks" / "data").glob("phase_ab2_*.csv")):
        for r in csv.DictReader(open(f)):
            ref[(round(float(r["mu"]), 4), round(float(r["eps_y"]), 4))] = (r["state"], float(r["x_end"]) / 14.0)
    return ref


def keyed(cells: list) -> dict:
    """{(mu, eps_y): (state, x_end / L)} of a setting's cells."""
    return {(round(m, 4), round(e, 4)): (s, x) for m, e, s, x in cells}


FIRST = (0.05, 0.025)
"""The first cell, a complete slip from the first push, whose tip spreads with every control."""


def compare(cells: list, ref: dict) -> dict:
    """Cells of ref whose state differs, and the largest |x_end| difference / L over them (and
    over them but the first cell)."""
    got = keyed(cells)
    keys = [k for k in ref if k in got]
    dx = {k: abs(got[k][1] - ref[k][1]) for k in keys}
    return {"cells": len(keys), "differ": sorted(k for k in keys if got[k][0] != ref[k][0]),
            "max_dx_over_L": max(dx.values()),
            "max_dx_over_L_but_first": max(v for k, v in dx.items() if k != FIRST)}


def compared(records: list) -> list:
    """The records with their comparisons against AB2 and the first (tol 1e-8) record."""
    ab2, tight = ab2_reference(), keyed(records[0]["cells"])
    for r in records:
        r["vs_ab2"], r["vs_tol1e-8"] = compare(r["cells"], ab2), compare(r["cells"], tight)
    return records


def main():
    records = [measure(*REFERENCE)]
    print(f"reference tol {REFERENCE[0]:g}: {records[0]['wall_s']:.1f} s", flush=True)
    for tol, ev in [s for s in OLD + NEW if s != REFERENCE]:
        records.append(measure(tol, ev))
        print(f"tol {tol:g} event_tol {ev:g}: {records[-1]['wall_s']:.1f} s", flush=True)
    compared(records)
    (RESULTS / "phase_work_precision.json").write_text(json.dumps(records))
    report(records)
    plot(records)


def report(records):
    print("control  tol    event_tol  wall [s]  compile  stepping  differ AB2 / 1e-8  max dx/L AB2, 1e-8 (but the first cell)  events")
    for r in records:
        kind = "new" if r["event_tol"] > 0 else "old"
        a, t = r["vs_ab2"], r["vs_tol1e-8"]
        print(f"{kind:7s} {r['tol']:6.0e} {r['event_tol']:9.0e} {r['wall_s']:9.1f} {r['compile_s']:8.1f} "
              f"{r['stepping_s']:9.1f}  {len(a['differ']):3d}/{a['cells']} {len(t['differ']):4d}/{t['cells']}"
              f"   {a['max_dx_over_L_but_first']:.1e}, {t['max_dx_over_L_but_first']:.1e}   {r['stats']['events']}")


def plot(records):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
    for old, m, c in ((True, "s", "tab:blue"), (False, "o", "tab:orange")):
        sel = sorted((r for r in records if (r["event_tol"] == 0) == old), key=lambda r: r["wall_s"])
        kind = "old control (switches not located)" if old else "new control (switches located)"
        walls = [r["wall_s"] for r in sel]
        a.plot(walls, [len(r["vs_ab2"]["differ"]) for r in sel], m, color=c, label=f"{kind}: against AB2 ({sel[0]['vs_ab2']['cells'] if sel else 0})")
        a.plot(walls, [len(r["vs_tol1e-8"]["differ"]) for r in sel], m, color=c, mfc="none",
               label=f"{kind}: against tol 1e-8 (1092)")
        b.plot(walls, [r["vs_ab2"]["max_dx_over_L_but_first"] for r in sel], m, color=c, label=f"{kind}: against AB2")
        b.plot(walls, [max(r["vs_tol1e-8"]["max_dx_over_L_but_first"], 1e-6) for r in sel], m, color=c, mfc="none",
               label=f"{kind}: against tol 1e-8")
        for r, w in zip(sel, walls):
            name = f"{r['tol']:.0e}" + (f", {r['event_tol']:.0e}" if r["event_tol"] else "")
            a.annotate(name, (w, len(r["vs_tol1e-8"]["differ"])), fontsize=7, rotation=30)
            b.annotate(name, (w, r["vs_ab2"]["max_dx_over_L_but_first"]), fontsize=7, rotation=30)
    a.set(xscale="log", xlabel="wall time, one process, compilation included [s]",
          ylabel="cells whose state differs", title="(a) push phase diagram: states")
    b.axhline(2e-4, color="gray", ls=":", lw=1, label="2e-4 L")
    b.set(xscale="log", yscale="log", xlabel="wall time, one process, compilation included [s]",
          ylabel="max |x_end difference| / L (1e-6: none)",
          title="(b) tip positions, but the first cell (0.05, 0.025)")
    a.legend(fontsize=6)
    b.legend(fontsize=6)
    fig.savefig(RESULTS / "phase_work_precision.png", dpi=110)


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--one":
        print(json.dumps(one(float(sys.argv[2]), float(sys.argv[3]))))
    elif sys.argv[1:] == ["--plot"]:
        saved = json.loads((RESULTS / "phase_work_precision.json").read_text())
        report(compared(saved))
        plot(saved)
    else:
        main()
