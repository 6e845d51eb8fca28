"""The coiling study: the coil radius R / L_g of a twist-free string laid on the substrate,
against the feeding height H / L_g (the feed protocol) and against L / L_g (the paper's 3D
case: a strip of N beads pushed to eps_y, its last figure and the SM's "planar coiling states").

L_g = (EI / rho g)^(1/3) is a material length. A coiling string is set by three groups:
L_g / b0 (the resolution), Q = rho g L_g / (gamma' u) = EI / (gamma' u L_g^3) (the weight-
driven speed over the feed speed: Q >> 1 is quasi-static; gamma' = gamma / b0 the drag per
length) and mu; a string fed to ``fed`` L_g has N = fed L_g / b0 + 2 beads and L = fed L_g,
so its Model has L_over_Lg = fed.
"""
from __future__ import annotations

import csv
import json
import shutil
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

from ..executor import run_tasks
from ..files import replace_text, write_csv
from ..integrators import CREEP_LENGTH, SELF_CREEP_LENGTH
from ..model import B0_PAPER, Model, paper_model
from ..observers.coiling import COLUMNS as COILING_COLUMNS, CoilingObserver, LoopsCSV, coiling_rows
from ..observers.observables import ObservablesCSV
from ..observers.vtk import VTKObserver
from ..protocols import make_feed, make_protocol
from ..simulation import Simulation

K_EX_RATIO = 1.0
"""The coiling scenes' excluded-volume stiffness k_ex b0^2 / k_b: contacts as stiff as bending
at the bead scale (the paper's ratio, 0.0056, lets beads pass through each other in a pile).
A coil stack collapsing under its weight then interpenetrates by 5.8% of sigma at most (9.6%
at 0.5; tests/test_hard_cases.py); the stability bound grows by 2 z k_ex (z = 6 in 2D, 12 in
3D), in 3D by 24 k_b / b0^2, about the bound of stretch and bend (26 k_b / b0^2)."""

EA_OVER_EI = 160.0
"""EA L_g^2 / EI of the coiling string, held at every resolution and every L_g: the paper's
EA / EI (2.5 / B0_PAPER^2) at the default L_g = 4 = 8 B0_PAPER. A hanging string stretches by
(L / L_g) / EA_OVER_EI."""

COLUMNS = ["kind", "H_over_Lg", "L_over_Lg", "R_over_Lg", "n_loops", "contact_over_Lg",
           "overlap_over_sigma", "steps", "wall_s", "R_sd_over_Lg", "steady_records",
           "R_C_over_Lg", "R_C_err_over_Lg", "R_C_sd_over_Lg", "loops", "steady_loops",
           "fed_steady_over_Lg", "layers", "pattern"]
"""coiling.csv: R_over_Lg is the newest loop's radius averaged over the records with at least
STEADY_LOOPS loops (observers/coiling.steady_coil: the pattern's radius at the end of the feed,
steady or not); R_C_over_Lg is the steady coil's radius (observers/coiling.steady_loops: the
mean radius of the loops laid once STEADY_WINDOW of them agree), with its standard error and
spread, over steady_loops of the loops laid; fed_steady_over_Lg the fed length at which it was
steady; layers the stack under the newest loop; pattern what the loops formed."""
STRINGS = ("kind", "pattern")
INTEGERS = ("steps", "steady_records", "loops", "steady_loops")


NOISE_OVER_LG = 2.5e-5
"""The feeder's imperfection delta_x / L_g (protocols.make_feed: each bead enters off the clamp
line by up to this): the paper's 1e-4 b0 at 4 beads per L_g, held in L_g as the string is
refined. The onset of coiling grows from it; without it, from the solver's round-off, and R
then moved by 3% with the Newton tolerance (README "Coiling")."""


def coil_model(fed: float = 20.0, L_g: float = 4.0, beads_per_Lg: int = 8, Q: float = 10.0,
               mu: float = 0.2, mu_k_ratio: float = 0.8, dim: int = 3,
               k_ex_ratio: float = K_EX_RATIO, seed: int = 0, diameter_over_Lg: float = 0.0,
               noise_over_Lg: float = NOISE_OVER_LG, contact: str = "beads", mu_self: float = 0.0,
               mu_k_self: float | None = None, self_contact: bool = True,
               EA_over_EI: float = EA_OVER_EI) -> Model:
    """A string of length fed L_g for a feed: L_g [2 b0], b0 = L_g / beads_per_Lg, the bending
    stiffness from Q (EI = Q gamma' u L_g^3), EA = EA_over_EI EI / L_g^2, k_ex = k_ex_ratio k_b / b0^2,
    the noise delta_x = noise_over_Lg L_g; contact: "beads" or "segments", mu_self (mu_k_self,
    default mu_self): the friction between string and string; self_contact False: the loops
    pass through each other (the laying without a pile); EA_over_EI: EA L_g^2 / EI. Every length
    scales with L_g: R / L_g depends on Q, mu, beads_per_Lg and the ratios only."""
    b0 = L_g / beads_per_Lg
    N = int(round(fed * beads_per_Lg)) + 2
    gamma_per_length = 1.0 / B0_PAPER                   # paper_model holds the paper's drag per length
    EI = Q * gamma_per_length * L_g**3
    k_b = EI / B0_PAPER**2                              # paper_model's units: EI = k_b B0^2
    k_st = EA_over_EI * EI / L_g**2                     # paper_model's EA
    k_ex = k_ex_ratio * k_b * (B0_PAPER / b0) ** 3      # model k_ex b0^2 / k_b = k_ex_ratio
    return paper_model(N=N, length=(N - 2) * b0, dim=dim, mu=(mu,), mu_k_ratio=mu_k_ratio,
                       L_over_Lg=((N - 2) * b0 / L_g,), k_b=k_b, k_st=k_st, k_ex=k_ex, seed=seed,
                       diameter=diameter_over_Lg * L_g, noise=noise_over_Lg * beads_per_Lg,
                       contact=contact, mu_self=mu_self, mu_k_self=mu_k_self,
                       self_contact=self_contact)


STEP_OVER_LG = 1.0 / 160.0
"""The incremental solver's step u dt / L_g in the study (u dt / b0 = beads per L_g / 160): from
u dt = L_g / 40 to L_g / 320 R stays within one run's spread at 6 beads per L_g
(benchmarks/results/coiling.json, README "Coiling")."""

STUDY = {"beads_per_Lg": 6, "diameter_over_Lg": 0.25, "k_ex_ratio": 3.0}
"""The study's string: 6 beads per L_g, its contact diameter held at L_g / 4, k_ex b0^2 = 3 k_b;
a 40 L_g feed from H = 3 L_g then gives R 0.9% below its converged value in 24 s on one core
(README "Coiling", benchmarks/results/coiling_work_precision.json)."""


def _point_observers(point_dir) -> list:
    """A study point's own run folder (observables.csv with the coiling columns, the VTK
    series), which ``taichirod render`` draws; made afresh, so a point cut short is redone."""
    if point_dir is None:
        return []
    point = Path(point_dir)
    shutil.rmtree(point, ignore_errors=True)
    point.mkdir(parents=True)
    return [ObservablesCSV(point / "observables.csv", extra=[(COILING_COLUMNS, coiling_rows)]),
            VTKObserver(point)]


class Feeds:
    """Feeds of one string, coil_model(fed, **model_options), from one height after another. dt:
    the time step of ab2 / the quantum of implicit (default theirs); step: u dt / b0 of the
    incremental solver (default u dt = STEP_OVER_LG L_g); settle: its beads at rest leave the
    Newton system (integrators/settle.py), and with a horizon [L_g] the coil laid more than that
    before the touchdown rests for good (None: none does). reuse: one Simulation restarted for each feed
    (Simulation.restart), so that its kernels compile once (else one feed only)."""

    def __init__(self, fed: float = 20.0, samples: int = 100, integrator: str = "incremental",
                 dt: float | None = None, step: float | None = None, settle: bool = True,
                 reuse: bool = False, horizon: float | None = None, **model_options):
        self.model = coil_model(fed=fed, **model_options)
        self.L_g = float(self.model.L_g[0])
        self.fed, self.samples, self.integrator, self.reuse = fed, samples, integrator, reuse
        self.dt, self.options = dt, None
        if integrator == "incremental":
            self.dt = (STEP_OVER_LG * self.L_g if step is None else step * self.model.b0) / self.model.u
            self.options = {"dt": self.dt, "settle": settle, "horizon": horizon}
        self.sim = None

    def run(self, H_over_Lg: float, progress: bool = False, point_dir=None) -> dict:
        """The feed from H = H_over_Lg L_g to ``fed`` L_g: its steady coil (observers/coiling.py);
        point_dir: a run folder for its records (_point_observers)."""
        feed = make_feed(self.model, H_over_Lg * self.L_g, self.model.L, samples=self.samples)
        coil = CoilingObserver() if point_dir is None else LoopsCSV(Path(point_dir) / "loops.csv")
        observers = [coil, *_point_observers(point_dir)]
        if self.sim is None:
            self.sim = Simulation(self.model, feed, integrator=self.integrator, dt=self.dt,
                                  observers=observers, integrator_options=self.options, reuse=self.reuse)
        else:
            self.sim.restart(feed, observers)
        t0 = time.perf_counter()
        self.sim.run(progress=progress)
        return _row(coil, 0, "feed", H_over_Lg, self.fed, self.L_g, self.sim, time.perf_counter() - t0)


def feed_run(H_over_Lg: float, fed: float = 20.0, samples: int = 100,
             integrator: str = "incremental", dt: float | None = None, step: float | None = None,
             settle: bool = True, progress: bool = False, point_dir=None, horizon: float | None = None,
             **model_options) -> dict:
    """One feed from H = H_over_Lg L_g to ``fed`` L_g (Feeds: the options)."""
    return Feeds(fed, samples, integrator, dt, step, settle, horizon=horizon, **model_options).run(
        H_over_Lg, progress=progress, point_dir=point_dir)


def push_run(L_over_Lg, N: int = 100, eps_y: float = 0.15, mu: float = 0.2,
             d_eps: float = 0.025, wait_factor: float = 2.0, integrator: str = "incremental",
             dt: float | None = None, k_ex_ratio: float = K_EX_RATIO,
             progress: bool = False, point_dir=None) -> list[dict]:
    """The paper's 3D case: its strip of N beads (k_b, k_st the paper's) with gravity
    L / L_g, pushed to eps_y in steps of d_eps; one batch, one result per L / L_g (point_dir:
    their run folder, a series per rod)."""
    G = tuple(float(g) for g in np.atleast_1d(L_over_Lg))
    k_b = 9.0e4
    model = paper_model(N=N, dim=3, mu=[mu] * len(G), L_over_Lg=G, k_b=k_b,
                        k_ex=k_ex_ratio * k_b)
    coil = CoilingObserver()
    segments = make_protocol("push", model.L, model.u, eps_y, d_eps, wait_factor)
    sim = Simulation(model, segments, integrator=integrator, dt=dt,
                     observers=[coil, *_point_observers(point_dir)])
    t0 = time.perf_counter()
    sim.run(progress=progress)
    wall = time.perf_counter() - t0
    return [_row(coil, r, "push", float("nan"), g, float(model.L_g[r]), sim, wall)
            for r, g in enumerate(G)]


def _row(coil, r, kind, H_over_Lg, G, L_g, sim, wall) -> dict:
    """The study's row of rod r of a finished run (COLUMNS)."""
    rows = [row for row in coil.rows if row["rod"] == r]
    last = rows[-1]
    steady = coil.steady(r)
    laid = coil.coil(r)
    return {"kind": kind, "H_over_Lg": H_over_Lg, "L_over_Lg": G,
            "R_over_Lg": steady["R"] / L_g, "n_loops": last["n_loops"],
            "contact_over_Lg": last["contact_length"] / L_g,
            "overlap_over_sigma": max(row["overlap_max"] for row in rows) / sim.model.sigma,
            "steps": sim.state.steps, "wall_s": wall, "R_sd_over_Lg": steady["sd"] / L_g,
            "steady_records": steady["n"], "R_C_over_Lg": laid["R_C"] / L_g,
            "R_C_err_over_Lg": laid["R_C_err"] / L_g, "R_C_sd_over_Lg": laid["R_C_sd"] / L_g,
            "loops": len(coil.loops[r]) if coil.loops else 0, "steady_loops": laid["n_steady"],
            "fed_steady_over_Lg": laid["fed_steady"] / L_g, "layers": laid["layers"],
            "pattern": laid["pattern"]}


def coiling_study(out_dir, heights=(1.0, 2.0, 3.0, 4.0, 6.0), L_over_Lg=(), fed: float = 40.0,
                  push_N: int = 100, integrator: str = "incremental", dt: float | None = None,
                  step: float | None = None, settle: bool = True,
                  samples: int = 100, progress: bool = False, parallel: dict | None = None,
                  horizon: float | None = None, **model_options) -> list[dict]:
    """Sweep the feeding height H / L_g (one feed each, to ``fed`` L_g; model_options go to
    coil_model, by default STUDY's) and L / L_g (one batched push of the paper's 3D case with
    push_N beads), and write out_dir/coiling.csv (one row per run, COLUMNS: R_over_Lg the
    newest loop's radius over the steady records (steady_coil), R_C_over_Lg ... pattern the
    steady coil of the loops as laid (steady_loops)), out_dir/coiling.png, and each run's own
    folder out_dir/feeds/H_<H/L_g>/ (observables.csv with the coiling columns, loops.csv, the
    VTK series) or out_dir/pushes/. coiling.csv is rewritten as each feed ends; a rerun with the
    same parameters (out/study.json; the incremental solver's creep lengths among them) skips the
    finished feeds (one cut short runs again).
    settle, horizon: the incremental solver's settling (integrators/settle.py; Feeds). parallel: executor
    options (executor.run_tasks), the feeds its tasks, one core each; in this process (jobs 1)
    the feeds share one Simulation, restarted for each, so its kernels compile once. Returns
    the rows.
    """
    model_options = {**STUDY, **model_options}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    done = _finished_feeds(out, {"fed": fed, "samples": samples, "integrator": integrator, "dt": dt,
                                 "step": step, **({} if settle else {"settle": False}),
                                 **({} if horizon is None else {"horizon": horizon}),
                                 **({"creep_length": CREEP_LENGTH, "creep_length_self": SELF_CREEP_LENGTH}
                                    if integrator == "incremental" else {}),
                                 **model_options})
    todo = [h for h in heights if h not in done]
    parallel = parallel or {"jobs": 1}
    many = parallel.get("jobs") != 1
    shared = not many and parallel.get("executor", "local") == "local" and len(todo) > 1
    if shared:                                      # in this process: one Simulation restarted
        run = Feeds(fed, samples, integrator, dt, step, settle, reuse=True, horizon=horizon, **model_options).run
    else:                                           # a new one per feed (a worker's task)
        run = partial(feed_run, fed=fed, samples=samples, integrator=integrator, dt=dt, step=step,
                      settle=settle, horizon=horizon, **model_options)

    def finished(row):                                   # each feed is on disk once it ends
        done[row["H_over_Lg"]] = row
        write_csv(out / "coiling.csv", [done[h] for h in heights if h in done], COLUMNS)

    tasks = [(f"H_{h:g}", (h,)) for h in todo]
    keys = dict(zip((k for k, _ in tasks), todo))

    def ended(key, row):
        finished(row)
        if progress and many:
            print(f"feed from H/L_g = {keys[key]:g} done", file=sys.stderr, flush=True)

    _, rerun, _ = run_tasks(partial(_feed_task, partial(run, progress=progress and not many), out),
                            tasks, marks=out / "attempts", on_done=ended, reset=not shared, **parallel)
    shutil.rmtree(out / "attempts", ignore_errors=True)
    if rerun:
        print(f"run again after a worker died: {', '.join(rerun)}", file=sys.stderr, flush=True)
    rows = [done[h] for h in heights]
    if len(L_over_Lg):
        rows += push_run(L_over_Lg, N=push_N, integrator=integrator, dt=dt, progress=progress,
                         point_dir=out / "pushes")
    write_csv(out / "coiling.csv", rows, COLUMNS)
    plot(rows, out / "coiling.png")
    return rows


def feed_folder(out: Path, h: float) -> Path:
    """The run folder of the feed from H / L_g = h."""
    return out / "feeds" / f"H_{h:g}"


def _feed_task(run, out: Path, h: float) -> dict:
    """A task of the executor: the feed from H / L_g = h into its run folder."""
    return run(h, point_dir=feed_folder(out, h))


def _finished_feeds(out: Path, parameters: dict) -> dict:
    """{H_over_Lg: row} of the feeds already in out/coiling.csv from a study with the same
    parameters (out/study.json), which a rerun skips; a folder of another study is refused."""
    meta = out / "study.json"
    parameters = json.loads(json.dumps(parameters, default=float))
    if meta.exists() and json.loads(meta.read_text()) != parameters:
        raise ValueError(f"--out: {out} holds a coiling study with other parameters "
                         f"({meta.name}); use another folder")
    replace_text(meta, json.dumps(parameters, indent=1))
    if not (out / "coiling.csv").exists():
        return {}
    with open(out / "coiling.csv", newline="") as f:
        rows = [{k: (v if k in STRINGS else int(v) if k in INTEGERS else float(v))
                 for k, v in row.items()} for row in csv.DictReader(f)]
    return {row["H_over_Lg"]: row for row in rows if row["kind"] == "feed"}


def plot(rows: list[dict], path: Path) -> None:
    """The feeds' steady coil radius R_C / L_g against H / L_g (filled, bars: its standard
    error), and where no steady coil formed the newest loop's radius at the end (open, named by
    its pattern); the pushes' R / L_g against L / L_g. One panel per sweep that has rows."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(kind, key, label) for kind, key, label in
              (("feed", "H_over_Lg", "feeding height $H/L_g$"),
               ("push", "L_over_Lg", "$L/L_g$ (pushed, $\\epsilon_y$ fixed)"))
              if any(r["kind"] == kind for r in rows)]
    fig, axes = plt.subplots(1, max(1, len(panels)), figsize=(5.0 * max(1, len(panels)), 3.8),
                             constrained_layout=True, squeeze=False)
    for ax, (kind, key, label) in zip(axes[0], panels):
        runs = sorted((r for r in rows if r["kind"] == kind), key=lambda r: r[key])
        x = np.array([r[key] for r in runs], dtype=float)
        steady = np.array([np.isfinite(r["R_C_over_Lg"]) for r in runs])
        R_C = np.array([r["R_C_over_Lg"] for r in runs], dtype=float)
        err = np.array([r["R_C_err_over_Lg"] for r in runs], dtype=float)
        R = np.array([r["R_over_Lg"] for r in runs], dtype=float)
        ax.errorbar(x[steady], R_C[steady], yerr=err[steady], fmt="o-", color="C0", capsize=3,
                    label="steady coil $R_C$")
        ax.plot(x[~steady], R[~steady], "o", mfc="white", color="C0", label="no steady coil: newest loop")
        for r, xi, Ri in zip(runs, x, R):
            if not np.isfinite(r["R_C_over_Lg"]) and np.isfinite(Ri):
                ax.annotate(r["pattern"], (xi, Ri), fontsize=6, rotation=30, xytext=(3, 3),
                            textcoords="offset points")
        ax.set_xscale("log" if kind == "feed" and x.max() / max(x.min(), 1e-9) > 8 else "linear")
        ax.set_xlabel(label)
        ax.set_ylabel("coil radius $R/L_g$")
        ax.set_title(kind)
        ax.legend(frameon=False, fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
