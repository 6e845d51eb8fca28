"""Every scene in scenes/ runs headless through the CLI, shortened with --set to a few seconds."""
import csv
import subprocess
import sys
from pathlib import Path

import pytest

from taichirod.integrators.ab2 import AdamsBashforth2
from taichirod.model import from_scene as build_model
from taichirod.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "scenes").glob("*.toml"))       # scenes/common/ holds included parts


def shortened(path: Path) -> list[str]:
    """--set overrides that keep a scene's tables but make its run a few thousand steps long:
    a push by 0.004 from eps_start with short waits, a short settle, a feed of 0.05, at most
    30 beads (L / L_g cut with them: L_g keeps its beads), and the AB2 time step just below its
    stability bound."""
    scene = load_scene(path)
    p = scene.protocol
    sets = [f"protocol.eps_max={p.eps_start + 0.004:.6g}", "protocol.d_eps=0.004",
            "protocol.wait_factor=0.1", f"protocol.settle={min(p.settle, 0.01):g}",
            "output.progress=false"]
    if p.kind == "feed":                   # feed 0.05 beyond the hanging start, twice recorded
        fed_0 = (p.n_hang - 0.5) * build_model(scene).b0
        sets += [f"protocol.fed_length={fed_0 + 0.05:.6g}", "protocol.samples=2",
                 f"protocol.wait={min(p.wait, 0.01):g}"]
    if scene.rod.N > 30:
        sets.append("rod.N=30")
        if scene.gravity.L_over_Lg > 0:
            sets.append(f"gravity.L_over_Lg={scene.gravity.L_over_Lg * 30 / scene.rod.N:.6g}")
    if scene.output.every is not None:
        sets.append("output.every=0.02")
    if scene.integrator.name == "ab2":
        bound = AdamsBashforth2.stability / build_model(load_scene(path, sets)).rate_max
        sets.append(f"integrator.dt={0.9 * bound:.4g}")
    return [a for s in sets for a in ("--set", s)]


HEAVY = {"coil_3d", "coil_3d_feed", "coil_slender", "coil_long", "fold_2d", "phase_push", "partial_slip", "sag_2d"}
"""In the slow tier: scenes of 100 beads, self-contact or a batch (20-60 s each), and two more
AB2 pushes of the fast-push kind that pinned and slip_cs already run in the quick one."""


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if p.stem in HEAVY else p
                                  for p in SCENES], ids=lambda p: p.stem)
def test_scene_runs_headless(path, tmp_path):
    out = tmp_path / path.stem
    p = subprocess.run([sys.executable, "-m", "taichirod.cli", "run", str(path), "--out", str(out),
                        *shortened(path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1].startswith(f"{out}: ")
    rows = list(csv.DictReader(open(out / "observables.csv")))
    assert rows and all(r["state"] in ("P", "PS", "CS") for r in rows)
    assert (out / "final.csv").exists() and (out / "summary.json").exists()
    scene = load_scene(path)
    if scene.protocol.kind == "feed" or scene.rod.dim == 3 or scene.gravity.L_over_Lg > 0:  # coiling columns
        assert {"contact_length", "n_loops", "coil_radius", "overlap_max"} <= set(rows[0])
    if scene.output.vtk:
        assert list(out.glob("series*.pvd"))
