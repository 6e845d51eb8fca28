"""taichirod run | info: parse, call the API, print one-line errors (exit status 2)."""
from __future__ import annotations

import argparse
import sys


def _load(args):
    from .scene import load_scene
    return load_scene(args.scene, args.set or [])


def cmd_run(args) -> int:
    from .runner import run_scene
    scene = _load(args)
    s = run_scene(scene, args.out, progress=scene.output.progress and not args.quiet)
    last = s["final"]
    states = ", ".join(f"mu={r['mu']:.3g}:{r['state']}" for r in last)
    print(f"{args.out}: {s['steps']} steps in {s['wall_s']:.2f} s (+{s['compile_s']:.2f} s compile), "
          f"eps_y = {last[0]['eps_y']:.3f}, {states}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="taichirod",
        description="Taichi-accelerated elastic strips and strings on a frictional substrate "
                    "(Sano, Yamaguchi & Wada, slip morphology of elastic strips).")
    sub = parser.add_subparsers(dest="verb", required=True)
    run = sub.add_parser("run", help="run a scene file", description="Run a TOML scene and write "
                         "observables.csv, final.csv and summary.json into --out.")
    run.add_argument("scene", help="the scene file (TOML)")
    run.add_argument("--out", required=True, help="output folder (created if missing)")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override a scene key, e.g. --set substrate.mu=0.2 (repeatable)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)
    args = parser.parse_args(argv)
    from .scene import SceneError
    from .simulation import SimulationError
    try:
        return args.func(args)
    except (SceneError, SimulationError, ValueError) as e:
        print(f"taichirod: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("taichirod: interrupted; the files written so far are kept", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
