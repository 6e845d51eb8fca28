"""Checkpoints and resume: a run killed part way through (SIGKILL: nothing is flushed on the way
out) and resumed with `taichirod run --resume DIR` writes the same bytes as a run that was never
stopped: observables.csv, final.csv, the VTK series and a feed's loops.csv. Equality is exact (cmp), for AB2, the
implicit integrator (SIGTERM inside a window: the checkpoint holds how far into it each rod
got) and a feed on the incremental solver."""
import json
import signal
import subprocess
import sys
import time

import pytest

CASES = {
    "ab2": ("scenes/slip_cs.toml", ["--set", "protocol.eps_max=0.025", "--set", "protocol.wait_factor=0.5",
                                    "--checkpoint-every", "0.1"], signal.SIGKILL),
    "implicit": ("scenes/pinned.toml", ["--set", "rod.N=400", "--set", "integrator.tol=1e-8",
                                        "--set", "protocol.eps_max=0.05", "--checkpoint-every", "0.5"],
                 signal.SIGTERM),
    "feed": ("scenes/coil_3d_feed.toml", ["--set", "protocol.fed_length=60", "--checkpoint-every", "5"],
             signal.SIGKILL),
}


def taichirod(*args):
    return subprocess.run([sys.executable, "-m", "taichirod.cli", *args, "--quiet"],
                          capture_output=True, text=True, timeout=600)


def files(out):
    names = ["observables.csv", "final.csv"] + sorted(str(p.relative_to(out)) for p in out.rglob("*.vtu"))
    names += ["loops.csv"] if (out / "loops.csv").exists() else []          # a feed in 3D
    names += [p.name for p in out.glob("*.pvd")]
    return {name: (out / name).read_bytes() for name in names}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_a_killed_run_resumes_bit_for_bit(tmp_path, case):
    scene, args, sig = CASES[case]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    p = taichirod("run", scene, *args, "--out", str(whole))
    assert p.returncode == 0, p.stderr
    proc = subprocess.Popen([sys.executable, "-m", "taichirod.cli", "run", scene, *args, "--out",
                             str(killed), "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while not (killed / "checkpoint.npz").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == (-9 if sig == signal.SIGKILL else 130), err
    assert not (killed / "summary.json").read_text().count('"final"')     # it did not finish
    p = taichirod("run", "--resume", str(killed))
    assert p.returncode == 0, p.stderr
    assert files(killed) == files(whole)
    summary = json.loads((killed / "summary.json").read_text())
    assert len(summary["resumed_at"]) == 1 and 0 < summary["resumed_at"][0] < summary["t"]
    assert summary["steps"] == json.loads((whole / "summary.json").read_text())["steps"]
    if case == "feed":                          # a feed in 3D: its loops and their steady coil
        assert len((whole / "loops.csv").read_text().splitlines()) > 1
        assert summary["coil"] == json.loads((whole / "summary.json").read_text())["coil"]


@pytest.mark.slow
def test_resume_refuses_a_folder_without_a_checkpoint(tmp_path):
    out = tmp_path / "run"
    assert taichirod("run", "scenes/pinned.toml", "--out", str(out), "--set", "protocol.eps_max=0.025").returncode == 0
    assert not (out / "checkpoint.npz").exists()        # no --checkpoint-every, no SIGINT
    p = taichirod("run", "--resume", str(out))
    assert p.returncode == 2 and "has no checkpoint.npz" in p.stderr and "Traceback" not in p.stderr
    p = taichirod("run", "--resume", str(out), "--set", "substrate.mu=0.1")
    assert p.returncode == 2 and "no --set" in p.stderr
