"""A scene, end to end: model -> simulation -> observers -> files in the output folder.

DIR/observables.csv  one row per recorded instant and rod (observers/observables.py)
DIR/final.csv        bead positions of the last state, chain order: rod, bead, x, y[, z]
DIR/summary.json     the scene, the final state, timings, EI and L
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from .model import Model, from_scene
from .observers.observables import ObservablesCSV, rows
from .protocols import make_protocol
from .simulation import Simulation


def build_simulation(scene, observers=()) -> Simulation:
    model = from_scene(scene)
    p = scene.protocol
    segments = make_protocol(p.kind, model.L, model.u, p.eps_max, p.d_eps, p.wait_factor,
                             p.eps_start, p.settle)
    return Simulation(model, segments, integrator=scene.integrator.name, dt=scene.integrator.dt,
                      observers=observers, chunk=scene.integrator.chunk)


def write_final(path: Path, x: np.ndarray) -> None:
    R, N, D = x.shape
    names = ["rod", "bead", "x", "y", "z"][: 2 + D]
    table = np.column_stack([np.repeat(np.arange(R), N), np.tile(np.arange(N), R), x.reshape(R * N, D)])
    np.savetxt(path, table, delimiter=",", header=",".join(names), comments="",
               fmt=["%d", "%d"] + ["%.12g"] * D)


def describe(model: Model) -> dict:
    return {"N": model.N, "R": model.R, "dim": model.dim, "b0": model.b0, "sigma": model.sigma,
            "gamma": model.gamma, "k_st": model.k_st, "k_b": model.k_b, "k_ex": model.k_ex,
            "eps_LJ": model.eps_LJ, "EI": model.EI, "L": model.L,
            "L_spans": "bead 1 (the tip) to bead N-1 (the lower clamp bead), 1-based: (N-2) b0",
            "terms": model.terms.names()}


def run_scene(scene, out_dir, progress: bool = False, extra_observers=()) -> dict:
    """Run a validated scene, writing its files into out_dir; returns the summary."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sim = build_simulation(scene, [ObservablesCSV(out / "observables.csv"), *extra_observers])
    t0 = time.perf_counter()
    snap = sim.run(progress=progress)
    write_final(out / "final.csv", snap.x)
    summary = {
        "scene": scene.model_dump(mode="json"),
        "model": describe(sim.model),
        "integrator": {"name": sim.integrator.name, "dt": sim.dt, "dt_max": sim.integrator.dt_max()},
        "final": rows(snap, sim.model),
        "steps": sim.state.steps,
        "t": sim.state.t,
        "wall_s": sim.wall_s,
        "compile_s": sim.compile_s,
        "total_s": time.perf_counter() - t0,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary
