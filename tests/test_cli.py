"""`taichirod run` writes the files it promises, and bad input is one line with exit 2."""
import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from taichirod.protocols import make_protocol

SHORT = ["--set", "protocol.eps_max=0.01", "--set", "protocol.d_eps=0.01",
         "--set", "protocol.wait_factor=0.1", "--set", "integrator.dt=2e-7"]


def taichirod(*args):
    return subprocess.run([sys.executable, "-m", "taichirod.cli", *args],
                          capture_output=True, text=True, timeout=300)


def test_run_writes_observables_final_and_summary(tmp_path):
    out = tmp_path / "run"
    p = taichirod("run", "scenes/pinned.toml", "--out", str(out), *SHORT)
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(open(out / "observables.csv")))
    assert len(rows) == 1
    for col in ["t", "eps_y", "mu", "Fx", "Fy", "fx", "fy", "x_end", "state"]:
        assert col in rows[0]
    assert float(rows[0]["eps_y"]) == pytest.approx(0.01)
    assert rows[0]["state"] == "P"
    final = np.genfromtxt(out / "final.csv", delimiter=",", names=True)
    assert final.dtype.names == ("rod", "bead", "x", "y") and len(final) == 30
    s = json.loads((out / "summary.json").read_text())
    assert s["steps"] == round((0.01 * 14 * 1.1) / 2e-7)
    assert s["model"]["EI"] == pytest.approx(2.25e4) and s["model"]["L"] == pytest.approx(14.0)
    assert s["wall_s"] > 0 and s["compile_s"] > 0
    # f = F L^2 / EI, as the summary says
    assert float(rows[0]["fy"]) == pytest.approx(float(rows[0]["Fy"]) * 14.0**2 / 2.25e4, rel=1e-8)


def test_batch_rows_per_rod(tmp_path):
    out = tmp_path / "batch"
    p = taichirod("run", "scenes/pinned.toml", "--out", str(out), *SHORT,
                  "--set", "sweep.mu=[0.5, 1.0]")
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(open(out / "observables.csv")))
    assert [float(r["mu"]) for r in rows] == [0.5, 1.0]
    final = np.genfromtxt(out / "final.csv", delimiter=",", names=True)
    assert sorted(set(final["rod"])) == [0, 1]


@pytest.mark.parametrize("sets, message", [
    (["protocol.eps_max=1.3"], "pinned.toml: protocol.eps_max: must be in (0, 1), got 1.3"),
    (["rod.N=2"], "rod.N: must be >= 3, got 2"),
    (["substrate.mu=-1"], "substrate.mu: must be >= 0, got -1"),
    (["protocol.kind=twist"], "protocol.kind:"),
    (["rod.colour=3"], "rod.colour: unknown key"),
    (["integrator.dt=1e-5"], "integrator.dt: 1e-05 is above the stability bound"),
])
def test_bad_input_is_one_line(tmp_path, sets, message):
    args = [a for s in sets for a in ("--set", s)]
    p = taichirod("run", "scenes/pinned.toml", "--out", str(tmp_path / "x"), *args)
    assert p.returncode == 2
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and message in err[0], p.stderr
    assert "Traceback" not in p.stderr


def test_protocol_segments():
    # SM: t_push = L d_eps / u, t_wait = 2 t_push, records after each wait, up to eps_max
    segs = make_protocol("push", L=14.0, u=1.0, eps_max=0.1, d_eps=0.025)
    assert len(segs) == 8 and [s.record for s in segs] == [False, True] * 4
    assert sum(s.duration for s in segs if s.leg == "push") == pytest.approx(14 * 0.1)
    assert all(s.duration == pytest.approx(0.7) for s in segs if s.leg == "wait")
    pull = make_protocol("pull", L=14.0, u=1.0, eps_max=0.1, d_eps=0.025)
    travel = sum(-s.clamp_v * s.duration for s in pull)
    assert travel == pytest.approx(0.0, abs=1e-12)                 # back to the start
    cyc = make_protocol("cycle", L=14.0, u=1.0, eps_max=0.25, d_eps=0.025)
    waits = [s.duration for s in cyc if s.leg == "wait"]
    assert waits == pytest.approx([14 * 0.25] * 2)                 # t_wait = t_push (SM)
