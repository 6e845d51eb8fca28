"""The coiling observables of finished (or stopped) feeds recomputed from their VTK frames with
today's observer (observers/coiling.coiling_rows): for each feed folder of the coiling studies
given, the newest loop of contact points at a few fed lengths, R_over_Lg (steady_coil over the
records, as coiling.csv has it) and the loops of the last frame (loops_of: the laid string cut
at each turn of its tangent). Written for the observer's fix of 2026-12-17: before it the
contact points were the substrate's alone, and a stacked coil's newest loops, on the pile, were
not among them (a 90 L_g feed "collapsed" to 0.41 L_g by that measure while its loops were
1.60 ... 1.13 L_g).

    python benchmarks/reanalyse_feeds.py STUDY_DIR [STUDY_DIR ...] [--at 32,42,54]
"""
from __future__ import annotations

import argparse
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np

from taichirod.friction import FREE, STICK
from taichirod.observers.base import Snapshot
from taichirod.observers.coiling import coiling_rows, laid_end, loop_row, loops_of, steady_coil
from taichirod.studies.coiling import coil_model

RUN_KEYS = ("fed", "samples", "integrator", "dt", "step", "settle")
"""study.json's keys that are not coil_model's."""


def frames(feed: Path) -> list[Path]:
    """The feed's VTK frames in time order (series.pvd)."""
    root = ET.parse(feed / "series.pvd").getroot()
    return [feed / d.get("file") for d in root.iter("DataSet")]


def snapshot(mesh) -> Snapshot:
    """A one-rod snapshot of a frame: positions, the beads touching the substrate, n_free."""
    x = mesh.points[None]
    touching = mesh.point_data["contact"] > 0
    zeros = np.zeros_like(x)
    return Snapshot(t=float(mesh.field_data["t"][0]), eps_y=np.zeros(1), x=x, v=zeros, force=zeros,
                    substrate=zeros, friction=np.where(touching, STICK, FREE)[None],
                    curvature=np.zeros(x.shape[:2]), energy=np.zeros(1), states=("",),
                    n_free=np.array([int(mesh.field_data["n_free"][0])]))


def reanalyse(feed: Path, options: dict, at: list[float]) -> dict:
    model = coil_model(fed=options["fed"], **{k: v for k, v in options.items() if k not in RUN_KEYS})
    L_g = float(model.L_g[0])
    rows, newest, snap = [], {}, None
    for f in frames(feed):
        mesh = meshio.read(f)
        snap = snapshot(mesh)
        fed = float(mesh.field_data["fed_length"][0]) / L_g
        row, = coiling_rows(snap, model)
        rows.append({"rod": 0, "fed": fed, **row})
        for a in at:
            if a not in newest and fed >= a:
                newest[a] = row["coil_radius"] / L_g
    x, n_free = snap.x[0], int(snap.n_free[0])
    end = laid_end(x, snap.contact[0], model, n_free)
    loops = [loop_row(x, a, b) for a, b, _ in loops_of(x, end)]
    return {"fed_over_Lg": rows[-1]["fed"], "R_over_Lg": steady_coil(rows)["R"] / L_g,
            "newest_over_Lg": {str(a): v for a, v in newest.items()},
            "newest_at_end_over_Lg": rows[-1]["coil_radius"] / L_g,
            "loops_over_Lg": [lp["radius"] / L_g for lp in loops],
            "layers_of_loops": [(lp["height"] - model.sigma) / (2 * model.sigma) + 1 for lp in loops]}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("studies", nargs="+", type=Path, help="coiling study folders (with study.json)")
    p.add_argument("--at", default="32,42,54", help="fed lengths / L_g at which to give the newest loop")
    args = p.parse_args()
    at = [float(a) for a in args.at.split(",")]
    for study in args.studies:
        options = json.loads((study / "study.json").read_text())
        for feed in sorted((study / "feeds").iterdir()):
            r = reanalyse(feed, options, at)
            print(f"{study.name}/{feed.name}: fed {r['fed_over_Lg']:.1f} L_g, R_over_Lg {r['R_over_Lg']:.3f}, "
                  f"newest loop {', '.join(f'{v:.3f} at {a}' for a, v in r['newest_over_Lg'].items())}, "
                  f"at the end {r['newest_at_end_over_Lg']:.3f}; loops "
                  f"{', '.join(f'{v:.3f}' for v in r['loops_over_Lg'])} "
                  f"(layers {', '.join(f'{v:.2f}' for v in r['layers_of_loops'])})", flush=True)


if __name__ == "__main__":
    main()
