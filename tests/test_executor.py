"""The executor (executor.py, sweep.py): a batch cut into slices run by worker processes, on the
local pool or a dask LocalCluster, merges into exactly the files of one process (cmp: the
observables, the final state, every VTK frame and series), because rods of a batch never
interact and each keeps its own step. A worker killed under its task has the task run again,
and the merged output is still whole."""
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from taichirod.executor import SMALL_BATCH, cores, default_jobs, run_tasks

SWEEP = ["scenes/pinned.toml", "--set", "sweep.mu=[0.2, 0.4, 0.6, 1.0]", "--set", "protocol.eps_max=0.1",
         "--quiet"]
SLOW = ["scenes/pinned.toml", "--set", "sweep.mu=[0.6, 1.0, 0.8]", "--set", "protocol.eps_max=0.1",
        "--quiet", "--set", "rod.N=120", "--set", "integrator.tol=1e-8"]   # seconds per rod; two
# slices over two workers: rods 0-1 and rod 2, which ends first


def taichirod(*args):
    return subprocess.run([sys.executable, "-m", "taichirod.cli", *args], capture_output=True,
                          text=True, timeout=600)


def files(out: Path) -> dict:
    names = ["observables.csv", "final.csv"] + [str(p.relative_to(out)) for p in out.rglob("*.vtu")]
    names += [p.name for p in out.glob("*.pvd")]
    return {name: (out / name).read_bytes() for name in sorted(names)}


def one_process(tmp_path_factory, args) -> dict:
    """The files of the sweep args run in one process."""
    out = tmp_path_factory.mktemp("one") / "run"
    p = taichirod("run", *args, "--out", str(out), "--jobs", "1")
    assert p.returncode == 0, p.stderr
    return files(out)


def start(args, out: Path, until: str, **popen):
    """A sweep over two workers started in the background, once out holds a file matching
    until (the workers are stepping, or a slice has ended)."""
    proc = subprocess.Popen([sys.executable, "-m", "taichirod.cli", "run", *args, "--out", str(out),
                             "--jobs", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, **popen)
    deadline = time.monotonic() + 300
    while not list(out.glob(until)) and time.monotonic() < deadline:
        time.sleep(0.02)
    return proc


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    return one_process(tmp_path_factory, SWEEP)


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["local", "dask"])
def test_a_sweep_split_over_two_workers_is_the_single_run(tmp_path, single, executor):
    if executor == "dask":
        pytest.importorskip("distributed")
    out = tmp_path / executor
    p = taichirod("run", *SWEEP, "--out", str(out), "--jobs", "2", "--executor", executor)
    assert p.returncode == 0, p.stderr
    assert files(out) == single
    summary = json.loads((out / "summary.json").read_text())
    assert summary["executor"]["tasks"] == ["rods000-001", "rods002-003"]
    assert [r["rod"] for r in summary["final"]] == [0, 1, 2, 3] and not (out / "tasks").exists()


def _workers(parent: int) -> list[int]:
    """The pool's worker processes under parent (not its resource tracker)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmd = (stat.parent / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[1]) == parent and b"resource_tracker" not in cmd:
            found.append(int(stat.parent.name))
    return found


@pytest.fixture(scope="module")
def slow_single(tmp_path_factory):
    return one_process(tmp_path_factory, SLOW)


@pytest.mark.slow
def test_a_killed_worker_has_its_task_run_again(tmp_path, slow_single):
    out = tmp_path / "killed"
    proc = start(SLOW, out, "tasks/rods*/observables.csv")
    workers = _workers(proc.pid)
    assert workers
    os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    assert files(out) == slow_single
    assert json.loads((out / "summary.json").read_text())["executor"]["rerun"]


@pytest.mark.slow
def test_the_workers_die_with_the_process_that_started_them(tmp_path):
    # kill -9 of the sweep's own process: its workers do not go on as orphans
    proc = start(SLOW, tmp_path / "orphans", "tasks/rods*/observables.csv")
    workers = _workers(proc.pid)
    assert len(workers) == 2
    proc.kill()
    proc.communicate(timeout=60)
    deadline = time.monotonic() + 30
    while any(Path(f"/proc/{w}").exists() for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(Path(f"/proc/{w}/stat").exists() and Path(f"/proc/{w}/stat").read_text().split()[2] != "Z"
                   for w in workers)


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_its_unfinished_slices(tmp_path, slow_single):
    # Ctrl-C (SIGINT to the process group) once a slice has ended (mostly the one-rod slice; on
    # a loaded machine, once, the other): the sweep keeps it in DIR/tasks/, and run --resume runs
    # only the other slice, merging into the files of a run never stopped
    out = tmp_path / "stopped"
    proc = start(SLOW, out, "tasks/done/*.json", start_new_session=True)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 130, err
    assert err.decode().strip().splitlines()[-1].endswith(f"go on with taichirod run --resume {out}")
    kept = [p.stem for p in out.glob("tasks/done/*.json")]
    assert len(kept) == 1 and kept[0] in ("rods000-001", "rods002-002"), kept
    p = taichirod("run", "--resume", str(out), "--jobs", "2", "--quiet")
    assert p.returncode == 0, p.stderr
    assert files(out) == slow_single
    executor = json.loads((out / "summary.json").read_text())["executor"]
    assert executor["resumed"] == kept and executor["rerun"] == []


def test_a_small_sweep_runs_in_one_process_by_default():
    # bench_jobs.py: on this machine one process (its rods spread over the cores) beat --jobs 2 on
    # sweeps of 8 and 32 rods (13.3 s against 16.1 s, 21.7 s against 22.9 s), not at 64 (33.8 s
    # against 27.7 s); the 6-rod sweep took 17 s with the old default, --jobs 2, and 7 s
    # with --jobs 1
    assert default_jobs(6) == default_jobs(SMALL_BATCH) == 1 and SMALL_BATCH == 32
    assert default_jobs(SMALL_BATCH + 1) == default_jobs(None) == cores()   # a large sweep, a study


@pytest.mark.slow
def test_a_six_rod_sweep_runs_in_one_process(tmp_path):
    out = tmp_path / "six"
    mu = "[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]"
    p = taichirod("run", "scenes/pinned.toml", "--set", f"sweep.mu={mu}", "--set", "protocol.eps_max=0.025",
                  "--out", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    assert "executor" not in json.loads((out / "summary.json").read_text())    # no workers


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_tasks_on_workers_draw_a_bar_of_tasks_done(monkeypatch):
    # once a study on worker processes showed nothing until its end
    screen = Terminal()
    monkeypatch.setattr(sys, "stderr", screen)
    results, _, _ = run_tasks(math.hypot, [(f"t{k}", (3.0, 4.0 * k)) for k in range(3)], jobs=2, progress=True)
    assert results == [3.0, 5.0, math.hypot(3.0, 8.0)]
    lines = screen.getvalue().split("\r")
    assert any("tasks 0 / 3" in line for line in lines) and "tasks 3 / 3" in lines[-1] and "ETA" in lines[-1]


def test_a_missing_device_is_refused_in_one_line():
    p = taichirod("info", "scenes/pinned.toml", "--arch", "cuda")
    if p.returncode == 0:
        pytest.skip("this machine has a CUDA device")
    assert p.returncode == 2
    assert p.stderr.strip().splitlines()[-1] == ("pinned.toml: --arch cuda: this machine has no cuda "
                                                 "device (Taichi would run on the CPU)")


@pytest.mark.slow
def test_the_phase_diagram_batch_over_two_workers_is_the_batch():
    # every other rod to each worker (the slow, slipping rods shared): the rows, merged record by
    # record and rod by rod, are those of one batch
    from taichirod.studies.pushes import push_sweep
    mu = (0.1, 0.25, 0.4, 0.55, 0.7)
    one, _, _ = push_sweep(mu, eps_max=0.3, d_eps=0.05)
    two, _, _ = push_sweep(mu, eps_max=0.3, d_eps=0.05, parallel={"executor": "local", "jobs": 2})
    assert two == one and [r["rod"] for r in two[:5]] == [0, 1, 2, 3, 4]


@pytest.mark.slow
def test_a_study_started_again_takes_its_finished_tasks_from_the_store(tmp_path):
    # push_sweep keeps each finished task (its rows and the digest of its arguments) in the
    # store: a rerun takes it from there (shown by a mark put into the stored rows), and
    # a task of other arguments is run again
    from taichirod.studies.pushes import push_sweep
    mu, store = (0.2, 0.6, 1.0), tmp_path / "store"
    first, _, _ = push_sweep(mu, eps_max=0.05, d_eps=0.05, store=store)
    saved = json.loads((store / "mu0000.json").read_text())
    saved["result"][0]["state"] = "taken from the store"
    (store / "mu0000.json").write_text(json.dumps(saved))
    again, _, _ = push_sweep(mu, eps_max=0.05, d_eps=0.05, store=store)
    assert again[0]["state"] == "taken from the store" and again[1:] == first[1:]
    other, _, _ = push_sweep(mu, eps_max=0.1, d_eps=0.05, store=store)
    assert other[0]["state"] in ("P", "PS", "CS") and len(other) == 2 * len(first)


@pytest.mark.slow
def test_a_figure_study_over_two_workers_writes_the_one_process_csv(tmp_path):
    # the shapes study's rods dealt to two tasks: every panel's beads and states, byte for byte
    from taichirod.studies import shapes
    one, two = tmp_path / "one", tmp_path / "two"
    shapes.shapes(one, quick=True)
    shapes.shapes(two, quick=True, parallel={"jobs": 2})
    assert (one / "shapes.csv").read_bytes() == (two / "shapes.csv").read_bytes()
    assert not (two / "tasks").exists()
