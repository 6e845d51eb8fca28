"""taichirod's Python API; the command line (cli.py) is a thin layer over it.

    import taichirod
    r = taichirod.run("scenes/pinned.toml", set={"substrate.mu": 0.3}, out="runs/mu03")
    r.observables["fy"]        # numpy arrays by column: one entry per recorded instant and rod
    r.final                    # [R, N, D] bead positions at the end
    r.summary["label"]         # summary.json as a dict
    r.render(movie="runs/mu03/movie.gif")

    table = taichirod.study("phase-diagram", quick=True, out="runs/pd")
    table["state"], table["mu"], table.path

Bad input, a folder in use, a chain that would not fit in memory raise ValueError with the
one-line message that the command line prints; a run that leaves its model raises
taichirod.errors.SimulationError (its files say so too); Ctrl-C raises KeyboardInterrupt
(simulation.Interrupted, with a checkpoint written, once stepping has begun).
"""
from __future__ import annotations

import csv
import tempfile
from contextlib import contextmanager
from functools import cached_property, partial
from pathlib import Path

import numpy as np

from . import folder
from .files import read_summary
from .scene import load_scene
from .studies import STUDIES, table_name


class Table(dict):
    """The columns of a CSV file as numpy arrays, in the file's order (numbers as int or float,
    words as str); ``path`` is the file. ``pandas.DataFrame(table)`` makes a DataFrame of it."""

    def __init__(self, path):
        self.path = Path(path)
        with open(self.path, newline="") as f:
            rows = list(csv.reader(f))
        header, body = rows[0], rows[1:]
        super().__init__((name, _column([r[k] for r in body])) for k, name in enumerate(header))

    def __len__(self) -> int:
        return len(next(iter(self.values()))) if dict.__len__(self) else 0

    @property
    def columns(self) -> list[str]:
        return list(self.keys())

    def __repr__(self) -> str:
        return f"Table({self.path}: {len(self)} rows, columns {', '.join(self.columns)})"


def _column(values: list[str]) -> np.ndarray:
    for kind in (int, float):
        try:
            return np.array([kind(v) for v in values], dtype=kind)
        except ValueError:
            pass
    return np.array(values, dtype=str)


class Result:
    """A run folder: its summary, observables and final state, read when first asked for."""

    def __init__(self, out):
        self.out = Path(out)
        self.summary = read_summary(self.out / "summary.json", "out")

    @cached_property
    def observables(self) -> Table:
        """observables.csv: rod, leg, t, eps_y, mu, ..., state (README "Output")."""
        return Table(self.out / "observables.csv")

    @cached_property
    def final(self) -> np.ndarray:
        """[R, N, D] the bead positions of the last state (final.csv), in chain order."""
        t = Table(self.out / "final.csv")
        xyz = np.column_stack([t[c] for c in ("x", "y", "z") if c in t])
        return xyz.reshape(len(set(t["rod"].tolist())), -1, xyz.shape[1])

    @cached_property
    def loops(self) -> Table:
        """loops.csv of a feed in 3D: rod, loop, fed_length, ..., radius, ... (README "Output");
        each rod's steady coil of them is ``summary["coil"]``."""
        path = self.out / "loops.csv"
        if not path.exists():
            raise ValueError(f"out: {self.out} has no loops.csv (a feed in 3D writes it)")
        return Table(path)

    def render(self, **options) -> list[Path]:
        """Draw the run's VTK series (render()); returns the files written."""
        return render(self.out, **options)

    def __repr__(self) -> str:
        return f"Result({self.out}: {self.summary.get('label', 'unfinished')})"


def load(out) -> Result:
    """The run in folder out (finished or not)."""
    return Result(out)


def scene_of(scene, sets=()):
    """A validated Scene from a scene file's path, a Scene, or a dict of its tables, with the
    overrides ``sets`` ("key=value" strings or (key, value) pairs)."""
    from .scene.loader import apply_sets, validate
    from .scene.schema import Scene
    if isinstance(scene, (str, Path)):
        return load_scene(scene, sets)
    data = scene.model_dump(mode="json") if isinstance(scene, Scene) else dict(scene)
    return validate(apply_sets(data, list(sets), "scene"), "scene")


def _pairs(set) -> list:
    return list(set.items()) if isinstance(set, dict) else list(set or ())


def run(scene, set=None, out=None, overwrite: bool = False, progress: bool = False,
        checkpoint_every: float | None = None, executor: str = "local", jobs: int | None = 1,
        scheduler: str | None = None) -> Result:
    """Run a scene into the folder out and return its Result.

    scene: a scene file's path, a Scene or a dict of tables; set: overrides, {"substrate.mu":
    0.3} or ["substrate.mu=0.3"]; out: the output folder (default the scene's output.dir,
    else a new temporary folder); overwrite: replace a run already there; checkpoint_every:
    simulated time between checkpoints. A sweep's batch runs on the executor (executor.py:
    executor, jobs, scheduler; jobs=None: executor.default_jobs), unless jobs=1 or
    checkpoint_every is set."""
    from .runner import run_scene
    from .sweep import n_rods, run_sweep
    scene = scene_of(scene, _pairs(set))
    out = Path(out or scene.output.dir or tempfile.mkdtemp(prefix="taichirod-"))
    parallel = _parallel(executor, jobs, scheduler, n_rods(scene))
    progress = progress and scene.output.progress
    if parallel and not checkpoint_every:
        with _sweep_kept(out):
            run_sweep(scene, out, overwrite=overwrite, progress=progress, **parallel)
    else:
        run_scene(scene, out, progress=progress, overwrite=overwrite, checkpoint_every=checkpoint_every)
    return Result(out)


def resume(out, progress: bool = False, executor: str = "local", jobs: int | None = 1,
           scheduler: str | None = None) -> Result:
    """Go on with the run in out from its checkpoint (or the interrupted sweep in out: its
    unfinished slices) and return its Result."""
    from .runner import resume_run
    from .sweep import is_sweep, resume_sweep
    if is_sweep(out):
        with _sweep_kept(out):
            resume_sweep(out, progress=progress, **(_parallel(executor, jobs, scheduler, None) or {"jobs": 1}))
    else:
        resume_run(out, progress=progress)
    return Result(out)


def _parallel(executor: str, jobs: int | None, scheduler: str | None, rods: int | None) -> dict | None:
    """The executor options for a sweep of ``rods`` rods (None: a study's tasks); None: run in
    this process."""
    from .executor import EXECUTORS, default_jobs
    if executor not in EXECUTORS:
        raise ValueError(f"--executor: must be one of {EXECUTORS}, got {executor!r}")
    if scheduler and executor != "dask":
        raise ValueError("--scheduler: only with --executor dask")
    if jobs is not None and not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"--jobs: must be a whole number >= 1, got {jobs!r}")
    jobs = default_jobs(rods) if jobs is None and executor == "local" else jobs
    if (rods is not None and rods < 2) or (executor == "local" and jobs == 1):
        return None
    return {"executor": executor, "jobs": jobs, "scheduler": scheduler}


@contextmanager
def _sweep_kept(out: Path):
    """A sweep over the executor (sweep.py); interrupted, it says how to go on."""
    try:
        yield
    except KeyboardInterrupt:
        raise KeyboardInterrupt(f"the finished slices are kept in {out}/tasks: go on with "
                                f"taichirod run --resume {out}") from None


def render(out, still=None, movie=None, frames: bool = False, rod: int | None = None,
           field: str | None = None, fps: float | None = None, size=None, on_replace=None) -> list[Path]:
    """Draw the VTK series of the run in out (render.py): a still of the last frame (default
    out/still.png), a movie (.mp4 or .gif) and with frames every frame as out/png/*.png; one of
    each per rod of a sweep (or only rod's). field, fps, size ((width, height)): overrides of
    the scene's render table. on_replace(field, outputs): told, before drawing, which earlier
    outputs (perhaps of another field) it replaces. Returns the files written."""
    from .render import render_series
    out = Path(out)
    settings = _render_settings(out)
    settings.update({k: v for k, v in (("field", field), ("fps", fps), ("window_size", size)) if v is not None})
    still = Path(still) if still else out / "still.png"
    written = []
    for pvd in _series(out, rod):
        suffix = pvd.stem.removeprefix("series")              # "" or "_rod003"
        frames_dir = out / "png" / suffix.lstrip("_") if frames else None
        written += render_series(pvd, out_png=_with_suffix(still, suffix),
                                 movie=_with_suffix(Path(movie) if movie else None, suffix),
                                 frames_dir=frames_dir, **settings,
                                 on_replace=on_replace and partial(on_replace, settings["field"]))
    return written


def _render_settings(run_dir: Path) -> dict:
    """render_series keywords from the scene in run_dir/summary.json (defaults without one)."""
    from .scene.loader import validate
    from .scene.schema import Scene
    path = run_dir / "summary.json"
    scene = validate(read_summary(path, "render")["scene"], str(path)) if path.exists() else Scene()
    r = scene.render
    camera = {k: v for k, v in r.camera.model_dump().items() if v is not None}
    return dict(field=r.field, fps=r.fps, window_size=r.window_size, tube_radius=r.tube_radius,
                camera=camera or None, dim=scene.rod.dim if path.exists() else None)


def _series(run_dir: Path, rod: int | None) -> list[Path]:
    single = run_dir / "series.pvd"
    batch = sorted(run_dir.glob("series_rod[0-9][0-9][0-9].pvd"))
    if rod is not None:
        want = single if single.exists() and rod == 0 else run_dir / f"series_rod{rod:03d}.pvd"
        if not want.exists():
            raise ValueError(f"{run_dir}: no series for --rod {rod}")
        return [want]
    if single.exists():
        return [single]
    if not batch:
        raise ValueError(f"{run_dir}: no series.pvd (run the scene with output.vtk = true)")
    return batch


def _with_suffix(path: Path | None, suffix: str) -> Path | None:
    return None if path is None else path.with_name(path.stem + suffix + path.suffix)


def study(name: str, out=None, quick: bool = False, progress: bool = False, executor: str = "local",
          jobs: int | None = None, scheduler: str | None = None, **options) -> Table:
    """Run the study ``name`` (studies.STUDIES: "coiling", "phase-diagram", ...) into out
    (default runs/NAME) and return its table (out/<name>.csv as a Table; ``table.summary``:
    what the study reports, and for coiling ``table.notes``: what the rows need said). quick: a
    coarse version of a figure study; options: the study's own (phase-diagram: protocol; coiling:
    heights, L_over_Lg, fed, beads_per_Lg, diameter_over_Lg, mu, Q, k_ex_ratio, samples, seed,
    integrator, step). jobs=None: executor.default_jobs."""
    if name not in STUDIES:
        raise ValueError(f"study: unknown study {name!r}; choose from {', '.join(STUDIES)}")
    out = Path(out or f"runs/{name}")
    parallel = _parallel(executor, jobs, scheduler, None) or {"jobs": 1}
    with folder.claim(out, "--out"):
        if name == "coiling":
            summary, notes = _study_function(name)(out, progress, {**parallel, "progress": progress},
                                                   **options)
        else:
            summary, notes = _figure(name, out, quick, progress, parallel, options), []
    table = Table(out / table_name(name, options))
    table.summary, table.notes = summary, notes
    return table


def _study_function(name: str):
    from importlib import import_module
    module, function = STUDIES[name][1].split(":")
    return getattr(import_module(module), function)


def _figure(name, out, quick, progress, parallel, options) -> dict:
    if set(options) - ({"protocol"} if name == "phase-diagram" else set()):
        raise ValueError(f"study {name}: unknown options {sorted(set(options))}")
    try:
        return _study_function(name)(out, quick=quick, progress=progress,
                                     parallel={**parallel, "progress": progress}, **options)
    except KeyboardInterrupt:
        raise KeyboardInterrupt(f"the finished tasks are kept in {out}/tasks: run the same "
                                f"study again to go on") from None
