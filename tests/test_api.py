"""The Python API (api.py): the README's example runs as written and prints what its comments
say; a Result reads back exactly the files the run wrote; a Table types its columns; bad
arguments are the same one-line ValueErrors as the command line's."""
import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import taichirod

ROOT = Path(__file__).resolve().parents[1]


def readme_example() -> str:
    """The first python block of the README's "Python API" section."""
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Python API", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.mark.slow
def test_the_readme_example_runs_and_prints_what_it_says(tmp_path):
    (tmp_path / "scenes").symlink_to(ROOT / "scenes")
    p = subprocess.run([sys.executable, "-c", readme_example()], cwd=tmp_path, capture_output=True,
                       text=True, timeout=600, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    # each print's comment in the README starts with what it prints
    assert lines[0] == "eps_y 0.100 ['P' 'P' 'P' 'P']"
    assert lines[1].startswith("[0.025 0.05  0.075 0.1  ] [19.7")
    assert lines[2] == "CS (1, 30, 2)"
    assert lines[3].startswith("runs/hysteresis/slip_hysteresis.csv 14 ['P' 'P' 'P']")
    assert (tmp_path / "runs" / "mu01" / "still.png").stat().st_size > 1000


def test_a_result_is_the_files_of_its_run(tmp_path):
    r = taichirod.run("scenes/pinned.toml", set=["protocol.eps_max=0.05", "sweep.mu=[0.3, 1.0]"],
                      out=tmp_path / "sweep", jobs=1)
    with open(tmp_path / "sweep" / "observables.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    o = r.observables
    assert len(o) == len(rows) == 4 and o.columns == list(rows[0])
    assert o["rod"].dtype.kind == "i" and o["fy"].dtype.kind == "f" and o["state"].dtype.kind == "U"
    np.testing.assert_array_equal(o["fy"], [float(row["fy"]) for row in rows])
    final = np.loadtxt(tmp_path / "sweep" / "final.csv", delimiter=",", skiprows=1)
    assert r.final.shape == (2, 30, 2)
    np.testing.assert_array_equal(r.final.reshape(-1, 2), final[:, 2:])
    again = taichirod.load(tmp_path / "sweep")
    assert again.summary == r.summary and again.summary["label"] == "eps_y 0.050"
    with pytest.raises(ValueError, match="has no loops.csv"):         # a push, not a feed
        r.loops


@pytest.mark.slow
def test_a_feeds_result_has_its_loops_and_their_steady_coil(tmp_path):
    # coil_3d_feed (20 L_g from H = 3 L_g: 1.62 loops, README): loops.csv as a Table, one row a
    # loop as laid, and summary["coil"] its steady coil (one loop: no steady coil yet, a line)
    from taichirod.observers.coiling import LOOP_COLUMNS
    r = taichirod.run("scenes/coil_3d_feed.toml", set={"output.vtk": False}, out=tmp_path / "feed")
    loops = r.loops
    assert loops.columns == ["rod", *LOOP_COLUMNS] and len(loops) == 1 and loops["radius"][0] > 0
    (coil,) = r.summary["coil"]
    assert coil["rod"] == 0 and not coil["steady"] and coil["pattern"] == "flat line"


@pytest.mark.slow
def test_a_scene_as_a_dict_with_python_values_is_the_scene_file(tmp_path):
    data = {"seed": 0, "rod": {"N": 30}, "substrate": {"mu": 1.0, "mu_k_ratio": 0.8},
            "self_contact": {"enabled": False}, "protocol": {"kind": "push", "eps_max": 0.05, "d_eps": 0.025},
            "integrator": {"name": "implicit", "tol": 1e-5}}      # scenes/pinned.toml, as Python
    a = taichirod.run(data, out=tmp_path / "a")
    b = taichirod.run("scenes/pinned.toml", set={"protocol.eps_max": 0.05}, out=tmp_path / "b")
    assert (tmp_path / "a" / "observables.csv").read_bytes() == (tmp_path / "b" / "observables.csv").read_bytes()
    assert a.summary["scene"] == b.summary["scene"]


@pytest.mark.parametrize("call, message", [
    (lambda out: taichirod.run("scenes/pinned.toml", set={"rod.N": 2}, out=out), "rod.N: must be >= 3, got 2"),
    (lambda out: taichirod.run("scenes/pinned.toml", out=out, jobs=0), "--jobs: must be a whole number >= 1"),
    (lambda out: taichirod.study("no-such", out=out), "study: unknown study 'no-such'; choose from coiling,"),
    (lambda out: taichirod.study("shapes", out=out, protocol="pull"), "study shapes: unknown options ['protocol']"),
    (lambda out: taichirod.study("coiling", out=out, heights=[0.1]), "--heights: H / L_g = 0.1 is too low"),
])
def test_bad_arguments_are_one_line_value_errors(tmp_path, call, message):
    with pytest.raises(ValueError) as e:
        call(tmp_path / "x")
    assert message in str(e.value) and "\n" not in str(e.value)
    assert not (tmp_path / "x").exists()
