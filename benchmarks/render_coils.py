"""The committed movies of the coiling study's coils (renders/coil_*.gif, .png), from the run
folders of benchmarks/bench_coiling_study.py (RUNS/coiling_study), bench_stacked_coil.py
(RUNS/stacked_coil) and scenes/coil_long.toml (RUNS/coil_long: `python -m taichirod.cli run
scenes/coil_long.toml --out RUNS/coil_long`): the camera on the coil (from above and to the side,
the clamp out of view), the tube at the string's contact radius, coloured by the friction mode
(free, stick, slip).

    python benchmarks/render_coils.py [--runs runs] [coil_steady] [coil_stacked] [coil_stacked_mu1] [coil_stacked_90] [coil_long]
"""
import argparse
from pathlib import Path

import numpy as np

from taichirod.observers.vtk import read_series
from taichirod.render import render_series
from taichirod.studies.coiling import coil_model, feed_folder

HERE = Path(__file__).parent
WINDOW = (480, 320)
L_G = float(coil_model(fed=1.0).L_g[0])                # the studies' L_g [2 b0]
MOVIES = {"coil_steady": ("coiling_study/laying", 3.0, 0.05, L_G, WINDOW),
          "coil_stacked": ("stacked_coil/seed1", 3.0, 0.05, L_G, WINDOW),
          "coil_stacked_mu1": ("stacked_coil/mu1_90", 3.0, 0.05, L_G, WINDOW),
          "coil_stacked_90": ("coiling_study/thin_mu_self1", 3.0, 0.05, L_G, (384, 256)),
          "coil_long": ("coil_long", None, 0.05, 3.0, (336, 224))}
"""movie -> (study folder under RUNS, H / L_g (None: the folder is a scene's run), d / L_g, L_g, window):
the laying alone, the stacked coil of a thin string with friction between string and string
(mu_self = 1, the feeder's noise of seed 1), the same string's stack on a substrate of mu = 1 =
mu_self (to 60 L_g, where it was stopped), the thin string with mu_self = 1 fed to 90 L_g
(bench_coiling_study.py --long, seed 0), steady and stacked from 68 L_g, and scenes/coil_long.toml,
the same string fed to 100 L_g with a horizon of 15 L_g (L_g = 3 there, 400 frames; smaller windows: 11 loops
made a gif over 2 MB at 480 x 320, the limit of tests/test_render.py)."""


def coil_camera(pvd: Path, L_g: float) -> dict:
    """From above and to the side of the last frame's coil (its beads below 0.5 L_g)."""
    import meshio
    x = meshio.read(read_series(pvd)[-1][1]).points
    laid = x[x[:, 1] < 0.5 * L_g]
    centre = 0.5 * (laid.min(axis=0) + laid.max(axis=0))
    size = float(np.ptp(laid[:, [0, 2]], axis=0).max())
    direction = np.array([0.0, 1.0, 1.1]) / np.linalg.norm([0.0, 1.0, 1.1])
    return dict(position=centre + 2.3 * size * direction, focal_point=centre, view_up=(0, 1, 0),
                parallel_projection=False)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", default="runs", help="folder of the benchmarks' studies")
    p.add_argument("movies", nargs="*", help=f"the movies to render, of {', '.join(MOVIES)} (default all)")
    args = p.parse_args()
    if set(args.movies) - set(MOVIES):
        p.error(f"unknown movie: {', '.join(sorted(set(args.movies) - set(MOVIES)))}")
    for name in args.movies or MOVIES:
        study, h, d, L_g, window = MOVIES[name]
        run = Path(args.runs) / study
        pvd = (run if h is None else feed_folder(run, h)) / "series.pvd"
        files = render_series(pvd, out_png=HERE.parent / "renders" / f"{name}.png",
                              movie=HERE.parent / "renders" / f"{name}.gif", field="friction",
                              tube_radius=0.5 * d * L_g, window_size=window, fps=20,
                              camera=coil_camera(pvd, L_g), dim=3)
        print(", ".join(str(f) for f in files))


if __name__ == "__main__":
    main()
