"""A scene, end to end: model -> simulation -> observers -> files in the output folder.

DIR/observables.csv  one row per recorded instant and rod (observers/observables.py)
DIR/final.csv        bead positions of the last state, chain order: rod, bead, x, y[, z]
DIR/summary.json     the scene, the model, the integrator; once the run ends also the final
                     rows, the step count, the integrator's stats and the timings, and for a
                     feed in 3D each rod's steady coil ("coil", observers/coiling.steady_loops)
                     (written first when the run starts, so that a killed run still says how
                     to render its frames)
DIR/loops.csv        a feed in 3D: its loops as they are laid, rod and observers/coiling.LOOP_COLUMNS
DIR/checkpoint.npz   the last checkpoint (run --checkpoint-every T, SIGINT, SIGTERM; checkpoint.py)
DIR/series.pvd       the VTK series of frames DIR/frames/frame_000000.vtu (observers/vtk.py);
                     a batch writes DIR/series_rod000.pvd + DIR/frames/rod000/, ... per rod
"""
from __future__ import annotations

import hashlib
import json
import math
import shutil
import time
from importlib import metadata
from pathlib import Path

import numpy as np

from . import checkpoint, folder, memory, protocols
from .files import read_summary, replace_text
from .model import Model, from_scene
from .observers import coiling
from .observers.observables import ObservablesCSV, rows
from .observers.vtk import VTKObserver
from .errors import SimulationError
from .simulation import Simulation


def build_protocol(scene, model: Model) -> protocols.Protocol:
    """The scene's protocol: a clamp schedule, or the feed (its schedule, initial string and
    clamp height)."""
    p = scene.protocol
    if p.kind == "feed":
        return protocols.make_feed(model, p.height, p.fed_length, n_hang=p.n_hang,
                                   samples=p.samples, wait=p.wait)
    return protocols.make_protocol(p.kind, model.L, model.u, p.eps_max, p.d_eps, p.wait_factor,
                                   p.eps_start, p.settle)


def is_coiling(sim: Simulation) -> bool:
    """A run of the gravity / coiling section (a feed, a 3D string, or gravity on): its
    observables.csv gets the coiling columns (observers/coiling.py)."""
    return sim.protocol.coiling or sim.model.dim == 3 or any(g > 0 for g in sim.model.L_over_Lg)


def build_simulation(scene, observers=()) -> Simulation:
    """Allocate the fields of a scene's simulation; nothing is compiled or stepped yet."""
    model = from_scene(scene)
    it = scene.integrator
    memory.check(model, it.name)                  # before any field is allocated
    options = {"implicit": {"tol": it.tol, "dt_init": it.dt_init, "event_tol": it.event_tol},
               "incremental": {"dt": it.dt, "drag": it.drag, "eps": it.eps, "eps_self": it.eps_self,
                               "passes": it.passes, "settle": it.settle, "horizon": it.horizon}}.get(it.name)
    return Simulation(model, build_protocol(scene, model), integrator=it.name, dt=it.dt,
                      observers=observers, chunk=it.chunk, frame_every=scene.output.every,
                      integrator_options=options)


def write_final(path: Path, x: np.ndarray, first_rod: int = 0) -> None:
    R, N, D = x.shape
    names = ["rod", "bead", "x", "y", "z"][: 2 + D]
    table = np.column_stack([np.repeat(np.arange(R) + first_rod, N), np.tile(np.arange(N), R),
                             x.reshape(R * N, D)])
    np.savetxt(path, table, delimiter=",", header=",".join(names), comments="",
               fmt=["%d", "%d"] + ["%.12g"] * D)


def describe(model: Model) -> dict:
    return {"N": model.N, "R": model.R, "dim": model.dim, "b0": model.b0, "sigma": model.sigma,
            "gamma": model.gamma, "k_st": model.k_st, "k_b": model.k_b, "k_ex": model.k_ex,
            "eps_LJ": model.eps_LJ, "EI": model.EI, "L": model.L, "contact": model.contact,
            "mu_self": model.mu_self, "mu_k_self": model.mu_k_self,
            "L_spans": "bead 1 (the tip) to bead N-1 (the lower clamp bead), 1-based: (N-2) b0",
            "terms": model.terms.names()}


def versions() -> dict:
    """The versions a run's numbers depend on (with the scene and its seed: reproducible), with
    a digest of taichirod's own source files (its version number does not change with them), so
    that a checkpoint is resumed only by the code that wrote it."""
    import taichi as ti
    root = Path(__file__).parent
    source = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        source.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return {"taichirod": metadata.version("taichirod"), "source": source.hexdigest()[:16],
            "taichi": ".".join(map(str, ti.__version__)), "numpy": np.__version__}


def write_summary(path: Path, summary: dict) -> None:
    replace_text(path, json.dumps(summary, indent=2, default=float))


def stamp(scene: dict) -> dict:
    """What a checkpoint of a run of ``scene`` (its JSON) by this code belongs to: the scene's
    digest and the versions (checkpoint.load refuses any other)."""
    digest = hashlib.sha256(json.dumps(scene, sort_keys=True).encode()).hexdigest()
    return {"scene": digest, "versions": versions()}


RUN_FILES = ("summary.json", "observables.csv", "final.csv", "loops.csv", "series.pvd", "series_rod*.pvd",
             "frames", checkpoint.NAME, "tasks")
"""What a run writes into its folder (the module docstring): a folder holding any of it holds a run."""


def prepare_output(out: Path, overwrite: bool) -> None:
    """Make out (a folder this process holds: folder.claim) ready for a new run: refuse one
    that holds another run's files, unless overwrite, which removes them first (so two runs
    never mix)."""
    found = sorted({p for pattern in RUN_FILES for p in out.glob(pattern)})
    if found and not overwrite:
        names = ", ".join(p.name for p in found[:3]) + (", ..." if len(found) > 3 else "")
        raise ValueError(f"--out: {out} holds another run ({names}); give --overwrite to replace it")
    for p in found:
        shutil.rmtree(p) if p.is_dir() else p.unlink()


def _observers(sim, scene, out: Path, extra_observers=(), rods: range | None = None) -> list:
    extra = [(coiling.COLUMNS, coiling.coiling_rows)] if is_coiling(sim) else []
    first = rods.start if rods is not None else 0
    observers = [ObservablesCSV(out / "observables.csv", extra=extra, first_rod=first), *extra_observers]
    if sim.protocol.coiling and sim.model.dim == 3:            # a feed in 3D: its loops
        observers.append(coiling.LoopsCSV(out / "loops.csv", first_rod=first))
    if scene.output.vtk:
        observers.append(VTKObserver(out, scene.output.fields, rods=rods))
    return observers


def run_scene(scene, out_dir, progress: bool = False, extra_observers=(), overwrite: bool = False,
              checkpoint_every: float | None = None, rods: range | None = None) -> dict:
    """Run a validated scene, writing its files into out_dir (made if missing and held for the
    run: folder.claim; refused if it holds another run, unless overwrite: prepare_output);
    returns the summary. checkpoint_every: simulated time between checkpoints
    (DIR/checkpoint.npz; one is also written on SIGINT / SIGTERM). rods: the numbers of the
    scene's rods when it is a slice of a batch (sweep.py), as its files name them."""
    with folder.claim(out_dir, "--out") as out:
        prepare_output(out, overwrite)
        sim = build_simulation(scene)
        records = sum(seg.record for seg in sim.segments)
        frames = (sim.n_steps // sim.frame_steps if sim.frame_steps else 0) + records + 1 if scene.output.vtk else 0
        memory.check_disk(out, sim.model, frames, records)
        sim.observers = _observers(sim, scene, out, extra_observers, rods)
        dt_max = sim.integrator.dt_max()
        summary = {
            "versions": versions(),
            "scene": scene.model_dump(mode="json"),
            "model": describe(sim.model),
            "integrator": {"name": sim.integrator.name, "dt": sim.dt,
                           "dt_max": dt_max if math.isfinite(dt_max) else None},
            "checkpoint_every": checkpoint_every,
            "rods": [rods.start, rods.stop] if rods is not None else None,   # a slice of a batch
        }
        return _execute(sim, out, summary, progress)


def resume_run(out_dir, progress: bool = False) -> dict:
    """Go on with the run in out_dir from its last checkpoint, bit for bit as if it had not
    stopped: observables.csv and the VTK series are cut back to the checkpoint and appended.
    Refused if another process holds the folder (a run still going), or if the checkpoint is
    not this run's (checkpoint.load)."""
    from .scene.loader import validate
    with folder.claim(out_dir, "--resume", create=False) as out:
        summary = read_summary(out / "summary.json", "--resume")
        saved = checkpoint.load(out, stamp(summary["scene"]))
        scene = validate(summary["scene"], str(out / "summary.json"))
        sim = build_simulation(scene)
        rods = summary.get("rods")
        sim.observers = _observers(sim, scene, out, rods=range(*rods) if rods else None)
        for obs in sim.observers:
            lost = obs.missing(saved.observers.get(type(obs).__name__, {}))
            if lost:
                raise ValueError(f"--resume: {out / checkpoint.NAME} is not this folder's: {lost}")
        for key in ("failure", "final", "label"):
            summary.pop(key, None)
        summary["resumed_at"] = summary.get("resumed_at", []) + [saved.clock["t"]]
        return _execute(sim, out, summary, progress, saved)


def _first_rod(summary: dict) -> int:
    return summary["rods"][0] if summary.get("rods") else 0


def _execute(sim, out: Path, summary: dict, progress: bool, resume=None) -> dict:
    write_summary(out / "summary.json", summary)
    t0 = time.perf_counter()
    try:
        target = checkpoint.Target(out, summary["checkpoint_every"], stamp(summary["scene"]))
        snap = sim.run(progress=progress, checkpoints=target, resume=resume)
    except SimulationError as e:                  # the guard stopped it: say why, keep the state
        write_final(out / "final.csv", sim.state.x.to_numpy(), _first_rod(summary))
        summary.update({"failure": e.record(), "steps": sim.state.steps, "t": sim.state.t, **_coils(sim)})
        write_summary(out / "summary.json", summary)
        raise
    write_final(out / "final.csv", snap.x, _first_rod(summary))
    summary.update({
        "final": [{**row, "rod": row["rod"] + _first_rod(summary)} for row in rows(snap, sim.model)],
        "label": sim.protocol.label(sim.state),
        "steps": sim.state.steps,
        "t": sim.state.t,
        "integrator_stats": sim.integrator.stats(),
        "wall_s": sim.wall_s,
        "compile_s": sim.compile_s,
        "total_s": time.perf_counter() - t0,
        **_coils(sim),
    })
    write_summary(out / "summary.json", summary)
    return summary


def _coils(sim) -> dict:
    """{"coil": each rod's steady coil} where the run keeps its loops (LoopsCSV), else {}."""
    loops = [obs for obs in sim.observers if isinstance(obs, coiling.LoopsCSV)]
    return {"coil": loops[0].coils()} if loops else {}
