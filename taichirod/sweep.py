"""A batch cut into slices of rods, run as independent tasks by the executor (executor.py), and
merged back into exactly the files one process writes: observables.csv (its rows interleaved
record by record, rod by rod), final.csv, the VTK series of each rod (series_rodNNN.pvd and
frames/rodNNN/, which each slice names by the rods' numbers in the batch) and summary.json
(the final rows of every rod; steps: the most any slice took; wall_s: the slices' sum).

Rods of a batch never interact and each keeps its own step, so a slice of it gives its rods'
numbers bit for bit (tests/test_executor.py).

A sweep that is interrupted keeps DIR/tasks/: the scene and its slices (sweep.json), each
finished slice's folder and its summary (done/); ``taichirod run --resume DIR`` runs the
unfinished slices only (from their start) and merges, as if it had not stopped.
"""
from __future__ import annotations

import json
import shutil
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

from . import folder
from .executor import cores, run_tasks
from .files import replace_text
from .model import from_scene
from .runner import describe, prepare_output, run_scene, versions, write_summary

TASKS = "tasks"        # DIR/tasks/rods000-004/: a slice's own run folder, removed once merged
SWEEP = "sweep.json"   # DIR/tasks/sweep.json: the scene and the slices' bounds, for --resume


def n_rods(scene) -> int:
    sweep = scene.sweep
    return len(sweep.mu or sweep.L_over_Lg or [None])


def slice_scene(scene, a: int, b: int):
    """The scene of rods a .. b-1 of its sweep."""
    cut = {k: v[a:b] for k, v in scene.sweep.model_dump().items() if v}
    return scene.model_copy(update={"sweep": scene.sweep.model_copy(update=cut)})


def slices(R: int, jobs: int | None) -> list[tuple[int, int]]:
    """(a, b) bounds of at most jobs (default: the cores) contiguous slices of R rods."""
    parts = np.array_split(np.arange(R), min(R, jobs or cores()))
    return [(int(p[0]), int(p[-1]) + 1) for p in parts if len(p)]


def run_slice(scene_json: dict, slice_dir: str, a: int, b: int) -> dict:
    """A task: rods a .. b-1 of the scene, into their own run folder (made afresh: a slice
    whose worker died is run again from its start)."""
    from .scene.loader import validate
    scene = slice_scene(validate(scene_json, "scene"), a, b)
    return run_scene(scene, Path(slice_dir), overwrite=True, rods=range(a, b))


def run_sweep(scene, out_dir, executor: str = "local", jobs: int | None = None,
              scheduler: str | None = None, overwrite: bool = False, progress: bool = False,
              bounds: list[tuple[int, int]] | None = None) -> dict:
    """Run a scene's batch as slices on the executor and merge them into out_dir; returns the
    summary. With progress, one line on stderr as each slice ends. bounds: the slices of an
    interrupted sweep (resume_sweep), whose finished ones are taken from DIR/tasks/done/."""
    with folder.claim(out_dir, "--out") as out:
        if bounds is None:
            prepare_output(out, overwrite)
            bounds = slices(n_rods(scene), jobs)
            (out / TASKS).mkdir()
            replace_text(out / TASKS / SWEEP, json.dumps({"scene": scene.model_dump(mode="json"),
                                                          "slices": bounds}))
        return _run_slices(scene, out, bounds, executor, jobs, scheduler, progress)


def _run_slices(scene, out: Path, bounds, executor, jobs, scheduler, progress) -> dict:
    """The slices of run_sweep on the executor, merged into out."""
    scene_json = scene.model_dump(mode="json")
    shutil.rmtree(out / TASKS / "attempts", ignore_errors=True)   # rerun: a worker died in this run
    tasks = [(f"rods{a:03d}-{b - 1:03d}", (scene_json, str(out / TASKS / f"rods{a:03d}-{b - 1:03d}"), a, b))
             for a, b in bounds]
    t0 = time.perf_counter()
    summaries, rerun, reused = run_tasks(run_slice, tasks, executor, jobs, scheduler, out / TASKS / "attempts",
                                         partial(report, progress), out / TASKS / "done", progress)
    summary = merge(out, scene, [Path(t[1][1]) for t in tasks], summaries)
    summary.update({"executor": {"name": executor, "jobs": jobs or cores(), "tasks": [t[0] for t in tasks],
                                 "rerun": rerun, "resumed": reused}, "total_s": time.perf_counter() - t0})
    write_summary(out / "summary.json", summary)
    shutil.rmtree(out / TASKS)
    return summary


def report(progress: bool, key: str, summary: dict) -> None:
    """As a slice ends (its summary already kept in DIR/tasks/done/): one line on stderr."""
    if progress:
        print(f"{key} done: t = {summary['t']:.4g}", file=sys.stderr, flush=True)


def is_sweep(out_dir) -> bool:
    """Whether out_dir holds an interrupted sweep (resume_sweep)."""
    return (Path(out_dir) / TASKS / SWEEP).exists()


def resume_sweep(out_dir, **options) -> dict:
    """Go on with the interrupted sweep in out_dir: its unfinished slices, then the merge.
    options: run_sweep's executor and progress options."""
    from .scene.loader import validate
    with folder.claim(out_dir, "--resume", create=False) as out:
        path = out / TASKS / SWEEP
        try:
            saved = json.loads(path.read_text())
            bounds = [(int(a), int(b)) for a, b in saved["slices"]]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ValueError(f"--resume: {path} is damaged ({type(e).__name__}); run the sweep again") from None
        scene = validate(saved["scene"], str(path))
        return run_sweep(scene, out, bounds=bounds, **options)


def interleave(parts: list[list[str]], counts: list[int]) -> list[str]:
    """Rows of each record, slice by slice: parts[k] holds counts[k] rows per record."""
    records = len(parts[0]) // counts[0]
    return [row for j in range(records) for part, c in zip(parts, counts) for row in part[j * c:(j + 1) * c]]


def merge(out: Path, scene, folders: list[Path], summaries: list[dict]) -> dict:
    """The slices' files, in out as one process would write them."""
    counts = [s["model"]["R"] for s in summaries]
    loops = [("loops.csv", False)] if (folders[0] / "loops.csv").exists() else []   # a feed in 3D
    for name, by_record in [("observables.csv", True), ("final.csv", False), *loops]:
        texts = []
        for f in folders:
            with open(f / name, newline="") as file:       # keep the CSV's own line ends
                texts.append(file.readlines())
        rows = interleave([t[1:] for t in texts], counts) if by_record else [r for t in texts for r in t[1:]]
        replace_text(out / name, texts[0][0] + "".join(rows))
    for f in folders:
        for pvd in f.glob("series_rod*.pvd"):
            shutil.move(pvd, out / pvd.name)
        if (f / "frames").is_dir():
            (out / "frames").mkdir(exist_ok=True)
            for rod in (f / "frames").iterdir():
                shutil.move(rod, out / "frames" / rod.name)
    stats = [s.get("integrator_stats", {}) for s in summaries]
    merged = {k: [v for st in stats for v in st[k]] for k in stats[0]}
    first = summaries[0]
    return {"versions": versions(), "scene": scene.model_dump(mode="json"),
            "model": describe(from_scene(scene)), "integrator": first["integrator"],
            "checkpoint_every": None, "rods": None,
            "final": [row for s in summaries for row in s["final"]],
            "label": first["label"], "steps": max(s["steps"] for s in summaries), "t": first["t"],
            "integrator_stats": merged, "wall_s": sum(s["wall_s"] for s in summaries),
            "compile_s": max(s["compile_s"] for s in summaries),
            **({"coil": [c for s in summaries for c in s["coil"]]} if "coil" in first else {})}
