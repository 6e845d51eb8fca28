"""Signals always answer (cli.main, executor.py, simulation.py): SIGINT or SIGTERM to the main
process stops a run, a sweep or a study on every executor within ~2 s, keeping what has
finished, and exits 130 with one line on how to go on; so does a signal during start-up or
compilation. Every process is started with SIGINT ignored, as a shell starts a background job
(once, such a sweep ignored `kill -INT PID` and ran to its end, and so did a run signalled
before its first kernel launch)."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SLOW_SWEEP = ["scenes/pinned.toml", "--set", "sweep.mu=[0.6, 1.0, 0.8]", "--set", "protocol.eps_max=0.1",
              "--quiet", "--set", "rod.N=120", "--set", "integrator.tol=1e-8"]   # seconds per rod
ANSWER_S = 2.0      # the "within ~2 s"


def start(*args):
    return subprocess.Popen([sys.executable, "-m", "taichirod.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))


def wait_for(folder: Path, pattern: str, timeout: float = 300) -> None:
    deadline = time.monotonic() + timeout
    while not list(folder.glob(pattern)) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert list(folder.glob(pattern)), f"{folder / pattern} never appeared"


def answer(proc, sig=signal.SIGINT) -> tuple[float, str]:
    """Send sig to proc; (seconds until it exited, its stderr), asserting exit status 130."""
    sent = time.monotonic()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    took = time.monotonic() - sent
    assert proc.returncode == 130, err
    assert "Traceback" not in err, err
    return took, err


def children_of(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(stat.parent.name))
        except (OSError, ValueError):
            pass
    return found


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["local", "dask"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_sweep_on_workers_stops_within_seconds_and_keeps_its_finished_slices(tmp_path, executor, sig):
    if executor == "dask":
        pytest.importorskip("distributed")
    out = tmp_path / "sweep"
    proc = start("run", *SLOW_SWEEP, "--out", str(out), "--jobs", "2", "--executor", executor)
    wait_for(out, "tasks/done/*.json")               # one slice has finished
    took, err = answer(proc, sig)
    assert took < ANSWER_S, (took, err)
    assert f"go on with taichirod run --resume {out}" in err
    assert len(list((out / "tasks" / "done").glob("*.json"))) >= 1      # kept
    time.sleep(0.5)
    assert children_of(proc.pid) == []                       # no worker left stepping


@pytest.mark.slow
def test_a_coiling_study_stops_within_seconds_on_either_jobs(tmp_path):
    feeds = ["--heights", "1.6,1.8,2.0", "--fed", "3", "--beads-per-Lg", "4", "--samples", "4", "--quiet"]
    for jobs in ("1", "2"):
        out = tmp_path / f"coil{jobs}"
        proc = start("study", "coiling", "--out", str(out), *feeds, "--jobs", jobs)
        wait_for(out, "feeds/H_*/observables.csv")  # a feed is stepping
        took, err = answer(proc)
        assert took < ANSWER_S, (jobs, took, err)
        assert "run the same study again to go on" in err


@pytest.mark.parametrize("when", ["start-up", "compilation"])
def test_a_signal_during_start_up_or_compilation_is_honoured(tmp_path, when):
    out = tmp_path / "run"
    proc = start("run", "scenes/pinned.toml", "--out", str(out), "--quiet", "--set", "integrator.tol=1e-9")
    if when == "start-up":
        time.sleep(0.3)                                     # importing
    else:
        wait_for(out, "summary.json")                      # written just before compiling
    took, err = answer(proc)
    assert took < ANSWER_S, (when, took, err)
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    assert "final" not in summary                           # it did not run to its end


@pytest.mark.slow
def test_ctrl_c_answers_within_seconds_on_a_million_beads(tmp_path):
    # A kernel launch is bounded by work (implicit.LAUNCH_WORK: about one sweep over the beads at
    # N = 1e6), not by steps: once one launch held a whole step attempt, 1.5-5 s at N = 1e6, and
    # Ctrl-C took 14 s. The run says it is stopping once the launch in flight ends, then writes
    # its checkpoint (~584 MB here, the kept band implicit.J and the friction events' bracket
    # included) and exits 130.
    out = tmp_path / "long"
    proc = start("run", "scenes/pinned.toml", "--set", "rod.N=1000000", "--set", "output.vtk=false",
                 "--out", str(out), "--quiet")
    wait_for(out, "observables.csv")
    time.sleep(3.0)                                          # stepping
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    first = proc.stderr.readline()
    answered = time.monotonic() - sent
    _, rest = proc.communicate(timeout=300)
    assert proc.returncode == 130, first + rest
    assert first.startswith("taichirod: stopping at t = ") and "checkpoint.npz (~584 MB)" in first, first
    assert answered < ANSWER_S, answered
    assert (out / "checkpoint.npz").stat().st_size > 300e6
