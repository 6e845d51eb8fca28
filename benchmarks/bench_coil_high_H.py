"""Which ingredient makes the laying's R_C rise from H = 10 to 30 L_g, where the gravitational
regime of coiling theory has it independent of H (Habibi et al. 2007; README "Coiling physics",
the two regimes)? The laying alone (bench_coiling_study's LAYING: no self-contact, 6 beads per
L_g, 300 records, fed 90 L_g, 110 from H = 20), one ingredient changed at a time against the
study's own sets (laying, laying_high, laying_Q100, laying_Q100_high):
- EA_x10_Q100: the stretch, EA L_g^2 / EI = 1600 instead of 160 (a hanging 30 L_g string strains
  by 1.9% at its top instead of 19%), at Q = 100;
- Q1000_high: the feed 10x slower again (Q = 1000) at H = 20, 30 (the study has Q = 1000 at
  H <= 10 only);
- mu1_high: the substrate's mu = 1 at H = 20, 30 (the study has it at H <= 10);
- bpl8_high: 8 beads per L_g at H = 20, 30 (the study's resolution check is at H <= 10).
Writes benchmarks/results/coil_high_H.json and prints the table (~7 minutes on two workers, the sets at once).

    python benchmarks/bench_coil_high_H.py [--out runs/coil_high_H] [--jobs 2]
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from bench_coiling_study import LAYING, run_sets

RESULT = Path(__file__).parent / "results" / "coil_high_H.json"
SETS = {
    "EA_x10_Q100": (dict(LAYING, Q=100.0, EA_over_EI=1600.0), (10.0,), 90.0),
    "EA_x10_Q100_high": (dict(LAYING, Q=100.0, EA_over_EI=1600.0), (20.0, 30.0), 110.0),
    "Q1000_high": (dict(LAYING, Q=1000.0), (20.0, 30.0), 110.0),
    "mu1_high": (dict(LAYING, mu=1.0), (20.0, 30.0), 110.0),
    "bpl8_high": (dict(LAYING, beads_per_Lg=8), (20.0, 30.0), 110.0),
}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/coil_high_H", help="folder of the sets")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="sets at once")
    args = p.parse_args()
    runs = run_sets(SETS, Path(args.out), args.jobs)
    keep = ("H_over_Lg", "R_C_over_Lg", "R_C_err_over_Lg", "steady_loops", "fed_steady_over_Lg", "pattern", "wall_s")
    rows = {n: [{k: r[k] for k in keep} for r in rs] for n, rs in runs.items()}
    RESULT.write_text(json.dumps({"sets": {n: {"options": SETS[n][0], "fed_over_Lg": SETS[n][2], "rows": rows[n]}
                                           for n in SETS}}, indent=1, default=float))
    for n in SETS:
        for r in rows[n]:
            print(f"{n:18s} H/L_g {r['H_over_Lg']:4g}  R_C/L_g {r['R_C_over_Lg']:.4f} +- {r['R_C_err_over_Lg']:.4f}  "
                  f"{r['steady_loops']} steady loops from {r['fed_steady_over_Lg']:.1f} L_g  {r['pattern']}  {r['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
