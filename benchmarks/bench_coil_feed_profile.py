"""Where a coiling feed with contact spends its time: one feed of the incremental solver from
H = 3 L_g (the study's string at 6 beads per L_g, k_ex b0^2 = 3 k_b, capsules of d = diameter L_g), timed per record
window (an observer) with the step control's counts (integrator_stats) at its end. Writes
benchmarks/results/coil_feed_profile.json (the summary and one row per window: wall [s],
accepted and rejected steps, Newton iterations, factorisations, Woodbury terms of the last
Jacobian and the most left out beyond its capacity so far (woodbury_dropped, added 2026-12-18),
beads at rest (the prefix n_rest, and all asleep), free beads), rewritten after each window
while the feed runs (summary {"unfinished": true}), and prints the summary (README
"Coiling physics", Speed).

    python benchmarks/bench_coil_feed_profile.py [--fed 45] [--diameter 0.02] [--mu-self 1]
        [--records 100] [--seed 0] [--eps 1e-6] [--eps-self 1e-5] [--horizon 10] [--out JSON]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from taichirod.integrators import CREEP_LENGTH, SELF_CREEP_LENGTH
from taichirod.files import replace_text
from taichirod.integrators.implicit import Count
from taichirod.integrators.settle import SETTLE_STEPS
from taichirod.observers.base import Observer
from taichirod.observers.coiling import CoilingObserver
from taichirod.protocols import make_feed
from taichirod.simulation import Simulation
from taichirod.studies.coiling import STEP_OVER_LG, STUDY, coil_model

OUT = Path(__file__).parent / "results" / "coil_feed_profile.json"
COUNTS = ("ACCEPTED", "REJECTED_NEWTON", "NEWTON", "HESSIANS")


class WindowProfile(Observer):
    """Per record window: its wall time and the step control's counts at its end; with a path,
    the windows so far are written there after each (a long feed cut short keeps them)."""

    def __init__(self, path: Path | None = None):
        self.path = path

    def begin(self, sim):
        self.sim, self.windows, self.last = sim, [], time.perf_counter()

    def sample(self, snap):
        now, it = time.perf_counter(), self.sim.integrator
        counts = it.counts.to_numpy()[0]
        self.windows.append({"wall_s": now - self.last, **{k.lower(): int(counts[Count[k]]) for k in COUNTS},
                             "woodbury_terms": int(it.contact.m.to_numpy()[0]),
                             "woodbury_dropped": int(it.contact.dropped.to_numpy()[0]),
                             "n_rest": int(self.sim.state.n_rest.to_numpy()[0]),
                             "n_asleep": int((it.settling.still.to_numpy()[0, :int(snap.n_free[0])]
                                              >= SETTLE_STEPS).sum()),
                             "n_free": int(snap.n_free[0])})
        self.last = now
        if self.path is not None:
            replace_text(self.path, json.dumps({"summary": {"unfinished": True}, "windows": self.windows}, indent=1))


def profile(fed: float, diameter: float, mu_self: float, records: int = 100, seed: int = 0,
            eps: float = CREEP_LENGTH, eps_self: float = SELF_CREEP_LENGTH, out: Path | None = None,
            horizon: float | None = None) -> dict:
    model = coil_model(fed=fed, beads_per_Lg=6, diameter_over_Lg=diameter, contact="segments",
                       mu_self=mu_self, k_ex_ratio=STUDY["k_ex_ratio"], seed=seed)
    L_g = float(model.L_g[0])
    dt = STEP_OVER_LG * L_g / model.u
    coil, windows = CoilingObserver(), WindowProfile(out)
    sim = Simulation(model, make_feed(model, 3.0 * L_g, model.L, samples=records),
                     integrator="incremental", dt=dt, observers=[coil, windows],
                     integrator_options={"dt": dt, "eps": eps, "eps_self": eps_self, "horizon": horizon})
    t0 = time.perf_counter()
    sim.run()
    laid = coil.coil(0)
    stats = {k: v[0] for k, v in sim.integrator.stats().items() if isinstance(v, list) and len(v) == 1}
    summary = {"fed_over_Lg": fed, "diameter_over_Lg": diameter, "mu_self": mu_self, "N": model.N,
               "records": records, "seed": seed, "eps": eps, "eps_self": eps_self, "horizon": horizon,
               "loops_over_Lg": [lp["radius"] / L_g for lp in coil.loops[0]],
               "wall_s": time.perf_counter() - t0, "compile_s": sim.compile_s,
               "stepping_s": sum(w["wall_s"] for w in windows.windows), **stats,
               "R_C_over_Lg": laid["R_C"] / L_g, "pattern": laid["pattern"]}
    return {"summary": summary, "windows": windows.windows}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fed", type=float, default=45.0, help="fed length / L_g")
    p.add_argument("--diameter", type=float, default=0.02, help="contact diameter / L_g")
    p.add_argument("--mu-self", type=float, default=1.0, help="friction between string and string")
    p.add_argument("--records", type=int, default=100, help="record windows (the study: 300)")
    p.add_argument("--seed", type=int, default=0, help="the feeder's noise")
    p.add_argument("--eps", type=float, default=CREEP_LENGTH, help="the solver's creep length on the substrate [b0]")
    p.add_argument("--eps-self", type=float, default=SELF_CREEP_LENGTH,
                   help="its creep length between string and string [b0]")
    p.add_argument("--horizon", type=float, default=None,
                   help="the coil behind the touchdown kept in the solver [L_g] (default: all)")
    p.add_argument("--out", type=Path, default=OUT, help="the JSON written")
    args = p.parse_args()
    result = profile(args.fed, args.diameter, args.mu_self, args.records, args.seed, args.eps,
                     args.eps_self, args.out, args.horizon)
    args.out.write_text(json.dumps(result, indent=1, default=float))
    s = result["summary"]
    print(f"{s['fed_over_Lg']:g} L_g, d = {s['diameter_over_Lg']:g} L_g, mu_self = {s['mu_self']:g}: "
          f"{s['stepping_s']:.0f} s stepping (+ {s['compile_s']:.0f} s kernels' preparation), "
          f"{s['accepted']} steps, {s['newton']} Newton iterations, {s['hessians']} factorisations; "
          f"{s['pattern']}, R_C / L_g = {s['R_C_over_Lg']:.4f}, loops / L_g "
          f"{', '.join(f'{r:.3f}' for r in s['loops_over_Lg'])}")
    walls = [w["wall_s"] for w in result["windows"]]
    tail = sum(walls[int(0.85 * len(walls)):]) / sum(walls)
    print(f"the last 15% of the feed: {100 * tail:.0f}% of the stepping")


if __name__ == "__main__":
    main()
