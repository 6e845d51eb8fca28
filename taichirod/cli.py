"""taichirod run | info | render: parse, call the API, print one-line errors (exit status 2)."""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
from pathlib import Path


MAIN_HELP = """\
Elastic strips and strings on a frictional substrate, after Sano, Yamaguchi & Wada,
"Slip morphology of elastic strips on frictional rigid substrates". Scenes are TOML files
(see scenes/ and README.md, "Scene files"); units are the paper's: length 2 b0,
velocity u, force gamma u, time 2 b0 / u.

examples:
  taichirod info scenes/slip_cs.toml
  taichirod run scenes/slip_cs.toml --out runs/slip_cs --set substrate.mu=0.3
  taichirod render runs/slip_cs --movie runs/slip_cs/movie.gif --size 480x270
"""

RUN_HELP = """\
Run a scene and write into DIR: observables.csv (one row per recorded instant and rod),
final.csv (the last bead positions), summary.json (scene, model, timings) and, unless
output.vtk = false, the VTK series series.pvd + frames/frame_000000.vtu (one series per
rod for a sweep: series_rod000.pvd, ...). A progress bar (simulated time, eps_y or fed
length, ETA) is drawn on a terminal; the run ends with a one-line summary. Bad input
exits with status 2 and one line, e.g.
  scene.toml: protocol.eps_max: must be in (0, 1), got 1.3

examples:
  taichirod run scenes/pinned.toml --out runs/pinned
  taichirod run scenes/pinned.toml --out runs/mu --set 'sweep.mu=[0.2, 0.6, 1.0]'
"""

INFO_HELP = """\
Print the numbers derived from a scene without running it: the strip length L, EI,
L/L_g and L_g per rod, the time step and its stability bound, the number of steps,
the active force terms, the records and VTK frames the run would write.
"""

RENDER_HELP = """\
Render the VTK series of a run folder off-screen (pyvista): the chain as a tube of the
bead radius coloured by a point field, the substrate, a caption with t and eps_y. Reads
only DIR/series.pvd (or DIR/series_rod000.pvd, ... of a sweep: each is rendered, or the
one of --rod) and the render table of the scene in DIR/summary.json, if there is one.
Always writes a still of the last frame (default DIR/still.png; DIR/still_rod000.png,
... for a sweep).

examples:
  taichirod render runs/slip_cs
  taichirod render runs/slip_cs --movie runs/slip_cs/slip.mp4 --field curvature
  taichirod render runs/mu --rod 1 --frames --size 480x270
"""


def _scene_name(args) -> str:
    return Path(args.scene).name if getattr(args, "scene", None) else "taichirod"


def _size(text: str) -> list[int]:
    w, x, h = text.lower().partition("x")
    if not (x and w.isdigit() and h.isdigit()) or min(int(w), int(h)) < 16:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels (>= 16), got {text!r}")
    return [int(w), int(h)]


def _whole(text: str, low: int) -> int:
    if not text.isdigit() or int(text) < low:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {low}, got {text!r}")
    return int(text)


def _count(text: str) -> int:
    return _whole(text, 1)


def _seed(text: str) -> int:
    return _whole(text, 0)


def _finite(text: str, low: float, inclusive: bool) -> float:
    """A finite number above low (or at it, if inclusive), else an argparse error."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and (value >= low if inclusive else value > low)):
        wanted = f"a finite number >= {low:g}" if inclusive else "a positive finite number"
        raise argparse.ArgumentTypeError(f"expected {wanted}, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _finite(text, 0.0, inclusive=False)


def _nonnegative(text: str) -> float:
    return _finite(text, 0.0, inclusive=True)


def _floats(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        values = ()
    if not values or min(values) <= 0:
        raise argparse.ArgumentTypeError(f"expected positive numbers separated by commas, got {text!r}")
    return values


STUDY_HELP = """taichirod study NAME [--out DIR] [--quick]: regenerate a result of the paper, as
CSV data and a PNG figure in DIR (REPRODUCTION.md: the paper's claims against taichirod), or run
the coiling study.

examples:
  taichirod study phase-diagram --out renders/figures
  taichirod study phase-diagram --protocol pull --quick
  taichirod study coiling --out runs/coil --heights 2,4,6 --fed 40"""

STUDY_OPTIONS = {"coiling": ("heights", "L_over_Lg", "fed", "beads_per_Lg", "diameter_over_Lg", "mu", "Q",
                             "k_ex_ratio", "contact", "mu_self", "mu_k_self", "self_contact", "samples", "seed",
                             "integrator", "step"),
                 "phase-diagram": ("protocol",)}
"""The study options each study's subcommand passes on to api.study."""


def _executor(args) -> dict:
    return {"executor": args.executor, "jobs": args.jobs, "scheduler": args.scheduler}


def cmd_study(args) -> int:
    from . import api
    progress = not args.quiet and sys.stderr.isatty()
    options = {k: getattr(args, k) for k in STUDY_OPTIONS.get(args.study, ())}
    table = api.study(args.study, args.out, quick=getattr(args, "quick", False), progress=progress,
                      **_executor(args), **options)
    if args.study == "coiling":
        for r in (dict(zip(table, row)) for row in zip(*table.values())):
            coil = (f", R_C/L_g = {float(r['R_C_over_Lg']):.4g} +- {float(r['R_C_err_over_Lg']):.2g} "
                    f"({r['pattern']})" if r['kind'] == "feed" else "")
            print(f"{r['kind']}: H/L_g = {r['H_over_Lg']:.3g}, L/L_g = {r['L_over_Lg']:.3g}: "
                  f"R/L_g = {r['R_over_Lg']:.3g}, loops {r['n_loops']:.2f}, "
                  f"overlap {r['overlap_over_sigma']:.3f} sigma{coil}")
    for note in table.notes:
        print(f"note: {note}")
    print(_study_line(args.study + (" (quick)" if getattr(args, "quick", False) else ""), table))
    return 0


def _study_line(name: str, table) -> str:
    """A study's closing line: its table and figure, then what its summary reports."""
    s = dict(table.summary)
    wall = s.pop("wall_s", None)
    facts = "; ".join(f"{k.replace('_', ' ')} {_fmt(v)}" for k, v in s.items() if k not in ("csv", "png", "rows"))
    return (f"{name}: {len(table)} row{'s' * (len(table) != 1)} in {table.path}, "
            f"figure {table.path.with_suffix('.png')}"
            + (f"; {facts}" if facts else "") + (f"; {wall:.1f} s" if wall is not None else ""))


def _fmt(value) -> str:
    """A summary value in words: numbers to 4 digits, a dict as (key value, ...), a list by its
    words and numbers (not its nested lists: a panel's coordinates)."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return "(" + ", ".join(f"{k} {_fmt(v)}" for k, v in value.items()) + ")"
    if isinstance(value, (list, tuple)):
        return " ".join(_fmt(v) for v in value if not isinstance(v, (list, tuple)))
    return str(value)


def _summary_line(out, s: dict) -> str:
    states = " ".join(f"mu={r['mu']:.3g}" + (f",L/Lg={r['L_over_Lg']:.3g}" if r["L_over_Lg"] else "")
                      + f":{r['state']}" for r in s["final"])
    dropped = max(s["integrator_stats"].get("contact_pairs_dropped", [0]))
    note = (f"; up to {dropped} contact pairs were left out of the Newton matrix (its capacity: "
            f"they slow its convergence, the residual keeps them)" if dropped else "")
    return (f"{out}: {s['steps']} steps to t = {s['t']:.4g} in {s['wall_s']:.1f} s "
            f"(+{s['compile_s']:.1f} s compile), {s['label']}, {states}{note}")


def cmd_run(args) -> int:
    from . import api
    from .scene import SceneError, load_scene
    from .simulation import Interrupted
    if (args.scene is None) == (args.resume is None):
        raise ValueError("give a scene file, or --resume DIR (not both)")
    if args.resume is not None:
        if args.set or args.out or args.checkpoint_every or args.overwrite:
            raise ValueError("--resume: goes on with the run's own scene and folder; "
                             "no --set, --out, --checkpoint-every or --overwrite")
        out = args.resume
    else:
        scene = load_scene(args.scene, args.set or [])
        out = args.out or scene.output.dir
        if out is None:
            raise SceneError(f"{_scene_name(args)}: output.dir: give --out DIR or output.dir")
    try:
        if args.resume is not None:
            result = api.resume(out, progress=not args.quiet, **_executor(args))
        else:
            result = api.run(scene, out=out, overwrite=args.overwrite, progress=not args.quiet,
                             checkpoint_every=args.checkpoint_every, **_executor(args))
    except Interrupted as e:
        print(f"taichirod: interrupted at t = {e.t:.6g}; the files written so far are kept and a "
              f"checkpoint is in {out}: go on with taichirod run --resume {out}", file=sys.stderr)
        _forget_interrupt()
        return 130
    except KeyboardInterrupt as e:
        if e.args or args.resume is not None:            # a sweep's: it says how to go on
            raise
        left = Path(out) / "summary.json"
        raise KeyboardInterrupt("before the first step, so there is nothing to resume: run it again"
                                + (f" with --overwrite ({left} is there)" if left.exists() else "")) from None
    print(_summary_line(out, result.summary))
    return 0


def cmd_info(args) -> int:
    from .runner import build_simulation
    from .scene import load_scene
    scene = load_scene(args.scene, args.set or [])
    sim = build_simulation(scene)
    m = sim.model
    records = sum(seg.record for seg in sim.segments)
    t_total = sum(seg.duration for seg in sim.segments)
    print(f"{_scene_name(args)}: {m.dim}D, N = {m.N} beads, {m.R} rod{'s' * (m.R > 1)}")
    print(f"  strip      L = {m.L:.6g}, b0 = {m.b0:.6g} [2 b0], EI = {m.EI:.6g} [gamma u (2 b0)^2]")
    for r in range(m.R):
        print(f"  rod {r:<6} mu = {m.mu[r]:.4g}, mu_k = {m.mu_k[r]:.4g}, "
              f"L/L_g = {m.L_over_Lg[r]:.4g}, L_g = {m.L_g[r]:.6g} [2 b0]")
    print(f"  terms      {', '.join(m.terms.names())}")
    print(f"  integrator {sim.integrator.name}: {_step_line(sim, scene)[0]}")
    print(f"  protocol   {sim.protocol.summary}: t = {t_total:.6g} [2 b0 / u], {_step_line(sim, scene)[1]}, "
          f"{records} records")
    if not scene.output.vtk:
        print("  output     no VTK series")
    elif sim.frame_steps:
        print(f"  output     a VTK frame every {sim.frame_steps * sim.dt:.4g} [2 b0 / u] "
              f"(~{sim.n_steps // sim.frame_steps + 1} frames) and at the records")
    else:
        print(f"  output     a VTK frame at each of the {records} records")
    return 0


def _step_line(sim, scene) -> tuple[str, str]:
    """info: (the time step, the number of steps) in words."""
    m = sim.model
    dt_max = sim.integrator.dt_max()
    if math.isfinite(dt_max):
        return f"dt = {sim.dt:.4g}, stability bound {dt_max:.4g} [2 b0 / u]", f"{sim.n_steps} steps"
    if sim.integrator.name == "incremental":
        return (f"dt = {sim.dt:.4g} [2 b0 / u] (u dt = {sim.dt * m.u / m.b0:.3g} b0), "
                f"drag {scene.integrator.drag:g}, creep eps = {scene.integrator.eps:g} b0", f"{sim.n_steps} steps")
    it = scene.integrator
    events = f", friction switches located within {it.event_tol:g} [2 b0 / u]" if it.event_tol > 0 else ""
    return f"adaptive step, tol = {it.tol:g} L{events}", "adaptive steps"


def _say_replaced(field: str, old: list[str]) -> None:
    """render: one line on stderr naming the earlier outputs (maybe of another field) replaced."""
    if old:
        print(f"taichirod: replacing {', '.join(old)} (now coloured by {field})", file=sys.stderr)


def cmd_render(args) -> int:
    from . import api
    written = api.render(args.dir, still=args.still, movie=args.movie, frames=args.frames, rod=args.rod,
                         field=args.field, fps=args.fps, size=args.size, on_replace=_say_replaced)
    frames = [p for p in written if p.name.startswith("frame_") and p.suffix == ".png"]
    shown = [str(p) for p in written if p not in frames]
    print(", ".join(shown) + (f", {len(frames)} frames in {frames[0].parent}" if frames else ""))
    return 0


ARCH = dict(choices=("cpu", "cuda", "vulkan", "metal"), default=None,
            help="Taichi's backend (default cpu; float64 where the device has it)")
"""The --arch flag of run, info and every study (runtime.py)."""


def _executor_flags(p) -> None:
    """--executor, --jobs, --scheduler: how the independent tasks run (executor.py)."""
    from .executor import EXECUTORS, SMALL_BATCH, cores
    p.add_argument("--executor", choices=EXECUTORS, default="local", help="local: worker processes "
                   "on this machine (default); dask: dask.distributed (pip install -e \".[dask]\")")
    p.add_argument("--jobs", type=_count, default=None, help=f"worker processes (default: one "
                   f"process for a sweep of up to {SMALL_BATCH} rods, which it spreads over the cores "
                   f"itself, else the cores, {cores()} here; a study: the cores; 1: all in this process, "
                   f"with a progress bar)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="dask: join the cluster of this "
                   "scheduler, e.g. tcp://10.0.0.1:8786 (default: a LocalCluster of --jobs workers)")


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors in one line that points to --help (exit status 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    from .scene.schema import POINT_FIELDS
    fmt = argparse.RawDescriptionHelpFormatter
    top = _Parser(prog="taichirod", description=MAIN_HELP, formatter_class=fmt)
    sub = top.add_subparsers(dest="verb", required=True, metavar="{run,info,render,study}")
    sets = dict(action="append", metavar="KEY=VALUE",
                help="override a scene key, value in TOML syntax, e.g. --set substrate.mu=0.2 "
                     "or --set 'sweep.mu=[0.2, 0.6]' (repeatable)")

    run = sub.add_parser("run", help="run a scene file", description=RUN_HELP, formatter_class=fmt)
    run.add_argument("scene", nargs="?", help="the scene file (TOML)")
    run.add_argument("--out", metavar="DIR", help="output folder, created if missing "
                     "(default: the scene's output.dir)")
    run.add_argument("--set", **sets)
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--overwrite", action="store_true", help="replace the run already in the "
                     "output folder (without it such a folder is refused, so two runs never mix)")
    run.add_argument("--checkpoint-every", dest="checkpoint_every", type=_positive, metavar="T",
                     help="write DIR/checkpoint.npz after each T of simulated time [2 b0 / u] (at "
                     "the end of the window of steps that passes it); SIGINT and SIGTERM write one too")
    run.add_argument("--resume", metavar="DIR", help="go on with the run in DIR from its last "
                     "checkpoint, bit for bit as if it had not stopped (no scene, no --set); an "
                     "interrupted sweep: run its unfinished slices and merge")
    _executor_flags(run)
    run.add_argument("--arch", **ARCH)
    run.set_defaults(func=cmd_run)

    info = sub.add_parser("info", help="print the derived numbers of a scene, without running it",
                          description=INFO_HELP, formatter_class=fmt)
    info.add_argument("scene", help="the scene file (TOML)")
    info.add_argument("--set", **sets)
    info.add_argument("--arch", **ARCH)
    info.set_defaults(func=cmd_info)

    ren = sub.add_parser("render", help="render the VTK series of a run: stills, movies",
                         description=RENDER_HELP, formatter_class=fmt)
    ren.add_argument("dir", metavar="DIR", help="a run folder written by taichirod run")
    ren.add_argument("--movie", metavar="FILE", help="write a movie, .mp4 (ffmpeg) or .gif, one "
                     "video frame per VTK frame")
    ren.add_argument("--frames", action="store_true", help="write every frame as a PNG into DIR/png/")
    ren.add_argument("--still", metavar="PNG", help="the still of the last frame (default DIR/still.png)")
    ren.add_argument("--rod", type=int, metavar="K", help="render only rod K of a sweep")
    ren.add_argument("--field", choices=POINT_FIELDS, help="point field that colours the tube: velocity, force, contact, "
                     "friction, curvature (default: the scene's render.field)")
    ren.add_argument("--fps", type=_positive, help="movie frames per second (default: render.fps)")
    ren.add_argument("--size", type=_size, metavar="WxH", help="image size in pixels, e.g. 480x270 "
                     "(default: render.window_size)")
    ren.set_defaults(func=cmd_render)
    _study_parser(sub, fmt)
    return top


def _study_parser(sub, fmt) -> None:
    """The study verb: one subcommand per study (studies.STUDIES): coiling and the paper's figures."""
    from .integrators import INTEGRATORS
    from .studies import STUDIES
    top = sub.add_parser("study", help="parameter studies: coiling and the paper's figures",
                         formatter_class=fmt, description=STUDY_HELP)
    studies = top.add_subparsers(dest="study", required=True, metavar="{" + ",".join(STUDIES) + "}")
    for name, (help_text, _) in STUDIES.items():
        if name == "coiling":
            continue
        fig = studies.add_parser(name, help=help_text, description=help_text, formatter_class=fmt)
        fig.add_argument("--out", default=f"runs/{name}", help=f"output folder (default runs/{name})")
        fig.add_argument("--quick", action="store_true", help="a coarse version, under a minute")
        fig.add_argument("--quiet", action="store_true", help="no progress bar")
        fig.add_argument("--arch", **ARCH)
        if name == "phase-diagram":
            fig.add_argument("--protocol", choices=["push", "pull"], default="push",
                             help="push (Fig. 2) or pull back (Fig. 4(e)); default push")
        _executor_flags(fig)
        fig.set_defaults(func=cmd_study)
    st = studies.add_parser("coiling", help="coil radius against feeding height", formatter_class=fmt,
                            description="taichirod study coiling: feed a 3D string onto the substrate "
                            "from each height H (in L_g) to a fed length, and push the paper's 3D case "
                            "at each L/L_g; writes OUT/coiling.csv (the steady coil radius / L_g, loops, "
                            "contact length, deepest interpenetration) and OUT/coiling.png. A feed too "
                            "short for a steady coil (R = nan) is told in a note with the fed length it "
                            "needs.\n\n"
                            "example: taichirod study coiling --out runs/coil --heights 2,4,6 --fed 40")
    st.add_argument("--out", required=True, help="output folder")
    st.add_argument("--heights", type=_floats, default=(1.0, 2.0, 3.0, 4.0, 6.0),
                    help="feeding heights H / L_g, comma-separated (default 1,2,3,4,6)")
    st.add_argument("--L-over-Lg", dest="L_over_Lg", type=_floats,
                    help="L / L_g of pushed 3D strips (N = 100), comma-separated (default none)")
    st.add_argument("--fed", type=_positive, default=40.0, help="fed length / L_g (default 40)")
    st.add_argument("--beads-per-Lg", type=_count, help="resolution (default 6)")
    st.add_argument("--mu", type=_nonnegative, default=0.2, help="static friction (default 0.2)")
    st.add_argument("--k-ex-ratio", dest="k_ex_ratio", type=_positive,
                    help="contact stiffness k_ex b0^2 / k_b (default 3, as coil_3d_feed; coil_3d has 1: "
                    "stiffer contacts overlap less and shorten the AB2 step)")
    st.add_argument("--samples", type=_count, default=100, help="recorded instants per run (default 100)")
    st.add_argument("--integrator", choices=sorted(INTEGRATORS), default="incremental",
                    help="time integrator (default incremental: each step an energy minimum)")
    st.add_argument("--step", type=_positive, default=None,
                    help="incremental: the step u dt / b0 (default: u dt = L_g / 160)")
    st.add_argument("--diameter-over-Lg", dest="diameter_over_Lg", type=_nonnegative,
                    help="contact diameter of the string / L_g, held as --beads-per-Lg refines "
                    "(default 0.25; 0: one bond b0, so refining also thins the string)")
    _self_contact_flags(st)
    st.add_argument("--Q", type=_positive, default=10.0,
                    help="Q = m g / (gamma u), weight-driven over feed speed (default 10)")
    st.add_argument("--seed", type=_seed, default=0,
                    help="seed of the feeder's noise (default 0): studies with other seeds give "
                    "R's run-to-run spread")
    _executor_flags(st)
    st.add_argument("--arch", **ARCH)
    st.add_argument("--quiet", action="store_true", help="no progress bar")
    st.set_defaults(func=cmd_study)


def _self_contact_flags(st) -> None:
    """The coiling study's flags of the contact between string and string."""
    st.add_argument("--contact", choices=("beads", "segments"), default=None,
                    help="self-contact between spheres at the beads or capsules around the bonds "
                    "(default beads; segments: any diameter at any resolution)")
    st.add_argument("--mu-self", dest="mu_self", type=_nonnegative, default=None,
                    help="static friction between string and string (default 0)")
    st.add_argument("--mu-k-self", dest="mu_k_self", type=_nonnegative, default=None,
                    help="kinetic friction between string and string, <= --mu-self (default: --mu-self)")
    st.add_argument("--no-self-contact", dest="self_contact", action="store_false",
                    help="the loops pass through each other: the laying mechanics alone")


def main(argv=None) -> int:
    """The command line: SIGINT and SIGTERM raise KeyboardInterrupt from here on (even where the
    shell that started it ignores SIGINT, as for a background job), before anything heavy is
    imported, and end it with exit status 130 and one line."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.default_int_handler)
    try:
        args = parser().parse_args(argv)
        if getattr(args, "arch", None):
            os.environ["TAICHIROD_ARCH"] = args.arch               # runtime.py, and the workers
        if args.verb in ("run", "study"):
            _import_held()
        return _dispatch(args)
    except KeyboardInterrupt as e:
        print(f"taichirod: interrupted; {e.args[0] if e.args else 'the files written so far are kept'}",
              file=sys.stderr)
        _forget_interrupt()
        return 130


def _import_held() -> None:
    """Import Taichi with SIGINT and SIGTERM held: one that arrived while its C++ core was being
    initialised broke the import (ImportError: initialization failed, a traceback instead of our
    line and 130). Held, it is raised as KeyboardInterrupt just after."""
    held = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        import taichi  # noqa: F401
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)


def _forget_interrupt() -> None:
    """CPython ends by SIGINT (status -2, not ours) once a KeyboardInterrupt has left code that a C
    extension ran through PyRun_String (pybind11's and PyO3's exec, in the imports of Taichi,
    pydantic, scipy), even when it was caught later; running code that way again resets that."""
    import ctypes
    ctypes.pythonapi.PyRun_SimpleString(b"pass")


def _dispatch(args) -> int:
    """Run the verb; its errors as one line and an exit status (2: bad input, 3: the run left its
    model)."""
    from .errors import SimulationError
    from .scene import SceneError
    try:
        return args.func(args)
    except SceneError as e:
        print(e, file=sys.stderr)
    except ValueError as e:                       # from building the run: names a scene key
        print(f"{_scene_name(args)}: {e}", file=sys.stderr)
    except KeyError as e:                         # render: a point field the series lacks
        print(f"taichirod: {e.args[0]}", file=sys.stderr)
    except SimulationError as e:                  # the run went wrong: its files say so too
        print(f"taichirod: {e}", file=sys.stderr)
        return 3
    except OSError as e:
        print(f"taichirod: {e}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
