"""One executor for every sweep and study: independent tasks (slices of a batch, single feeds,
the rods of a figure's push) run in worker processes, each of which lives for many tasks and
frees Taichi after each (runtime.reset; the next task's ti.init takes its kernels from Taichi's
offline cache): a simulation built beside earlier ones compiles ~2x slower.

local  the embedded default: a pool of ``jobs`` processes on this machine (default: every core);
       a worker that dies breaks the pool, which is made again and given the unfinished tasks.
dask   dask.distributed (pip install -e ".[dask]"): a LocalCluster of ``jobs`` single-threaded
       worker processes, or the cluster of the scheduler at ``scheduler``; a task whose worker
       dies is rerun by the scheduler.

``run_tasks`` returns the results in task order, the keys of the tasks that were run more
than once (a worker died under them) and those taken from the store (finished before an
interruption), which the callers record in summary.json.

Interrupted (KeyboardInterrupt in this process: Ctrl-C, or SIGINT / SIGTERM, which the command
line turns into one), it stops the workers at once, instead of letting them finish their tasks:
local workers are sent SIGTERM, and after GRACE seconds SIGKILL; dask's futures are cancelled
and a LocalCluster's workers killed (closing it would wait for their tasks; a remote cluster's
workers finish the task they run: dask cannot stop a running task). The results that came back before are kept (``on_done``, ``store``).
"""
from __future__ import annotations

import hashlib
import json
import logging
import multiprocessing
import os
import signal
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from .files import replace_text
from .progress import Progress

EXECUTORS = ("local", "dask")
ROUNDS = 3           # local: pools made again after a worker died, before giving up
GRACE = 0.5          # local, interrupted: seconds between SIGTERM and SIGKILL to the workers


def cores() -> int:
    """The cores this process may use (the default of --jobs)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:                            # not on Linux
        return os.cpu_count() or 1


SMALL_BATCH = 32
"""A sweep of at most this many rods runs in one process by default (default_jobs): one process
spreads a batch's rods over the cores (integrators/threads.py), and worker processes add a
start-up and a compilation each. Measured (benchmarks/bench_jobs.py, results/jobs.json, a push
of the pinned scene to eps_y = 0.3 at tol 1e-8, one run each on the shared 2-core machine): one
process against --jobs 2, 13.3 s against 16.1 s at 8 rods, 21.7 s against 22.9 s at 32, and
33.8 s against 27.7 s at 64 (the threads of one process wait at each launch for its slowest
rod, two processes do not wait for each other)."""


def default_jobs(rods: int | None = None) -> int:
    """The default of --jobs: one process for a sweep of at most SMALL_BATCH rods, else every
    core; a study (rods None) every core: its tasks are long and unequal (README: the phase
    diagram 1.68x, the coiling study 1.62x on two workers)."""
    return 1 if rods is not None and rods <= SMALL_BATCH else cores()


def _run(fn, task, marks: str | None, reset: bool = True):
    """In a worker: count the attempt (a file per try under marks), run the task, free Taichi
    (unless reset is False)."""
    from . import runtime
    if marks is not None:
        Path(marks).mkdir(parents=True, exist_ok=True)
        (Path(marks) / f"{task[0]}.{os.getpid()}").touch()
    try:
        return fn(*task[1])
    finally:
        if reset:
            runtime.reset()


def run_tasks(fn, tasks: list[tuple[str, tuple]], executor: str = "local", jobs: int | None = None,
              scheduler: str | None = None, marks: Path | None = None, on_done=None,
              store: Path | None = None, progress: bool = False, reset: bool = True):
    """Run fn(*args) for each (key, args) of tasks; on_done(key, result) as each ends (in this
    process). marks: a folder in which each attempt leaves a file, so that a task run twice
    (its worker died) is known. store: a folder in which each result is written (JSON,
    atomically) as its task ends, with the digest of its arguments, and from which a task of the
    same key and arguments is taken instead of run again (a study interrupted and started
    again). progress: a bar on stderr of the tasks done and the ETA, where they run on worker
    processes (in this process, each simulation draws its own). reset False: where the tasks run
    in this process, Taichi is freed after the last, not after each (tasks that share a
    Simulation: studies/coiling.Feeds). Returns ([result per task], [keys run more than once],
    [keys taken from the store])."""
    if executor not in EXECUTORS:
        raise ValueError(f"--executor: must be one of {EXECUTORS}, got {executor!r}")
    jobs = jobs or cores()
    marks_s = None if marks is None else str(marks)
    digests = {key: _digest(args) for key, args in tasks}
    results = _stored(tasks, digests, store)
    reused = [key for key, _ in tasks if key in results]
    todo = [t for t in tasks if t[0] not in results]
    in_process = executor == "local" and (jobs == 1 or len(todo) == 1)
    bar = Progress(len(todo), enabled=progress and not in_process and bool(todo), unit="tasks")

    def done(key, result):
        results[key] = result
        if store is not None:
            replace_text(Path(store) / f"{key}.json", json.dumps({"digest": digests[key], "result": result}))
        bar.clear()
        if on_done is not None:
            on_done(key, result)
        bar.update(len(results) - len(reused), f"({key} done)", force=True)

    try:
        bar.update(0, "", force=True)
        if executor == "dask" and todo:
            _dask(fn, todo, jobs, scheduler, marks_s, done)
        elif in_process:
            try:
                for task in todo:
                    done(task[0], _run(fn, task, marks_s, reset))
            finally:
                if not reset:
                    from . import runtime
                    runtime.reset()
        else:
            _local(fn, todo, jobs, marks_s, done, results)
    finally:
        bar.close()
    tries = Counter(p.name.rsplit(".", 1)[0] for p in Path(marks).glob("*.*")) if marks else Counter()
    return [results[key] for key, _ in tasks], sorted(k for k, n in tries.items() if n > 1), reused


def _stored(tasks, digests: dict, store: Path | None) -> dict:
    """{key: result} of the tasks whose result the store holds for the same arguments."""
    results = {}
    if store is not None:
        Path(store).mkdir(parents=True, exist_ok=True)
        for key, _ in tasks:
            try:
                saved = json.loads((Path(store) / f"{key}.json").read_text())
            except (OSError, ValueError):              # none, or cut short: run the task
                continue
            if isinstance(saved, dict) and saved.get("digest") == digests[key]:
                results[key] = saved["result"]
    return results


def _digest(args) -> str:
    """A digest of a task's arguments (their repr: numbers, strings, tuples, dicts)."""
    return hashlib.sha256(repr(args).encode()).hexdigest()


def _worker_start() -> None:
    """A local worker's start: Ctrl-C (SIGINT to the terminal's process group) ends an idle
    worker without a traceback (a running simulation handles it itself: simulation.py), and on
    Linux the worker is killed when the process that started it dies (kill PID, a crash), where
    it would otherwise go on with its task as an orphan."""
    signal.signal(signal.SIGINT, lambda *_: sys.exit(130))
    if sys.platform.startswith("linux"):
        import ctypes
        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != multiprocessing.parent_process().pid:   # it died before this ran
            os._exit(1)


def _local(fn, tasks, jobs, marks, done, results) -> None:
    context = multiprocessing.get_context("spawn")   # a fresh Taichi runtime per worker
    for _ in range(ROUNDS):
        todo = [t for t in tasks if t[0] not in results]
        if not todo:
            return
        pool = ProcessPoolExecutor(min(jobs, len(todo)), mp_context=context, initializer=_worker_start)
        try:
            futures = {pool.submit(_run, fn, t, marks): t[0] for t in todo}
            for f in as_completed(futures):
                done(futures[f], f.result())
        except BrokenProcessPool:                     # a worker died: again, the unfinished tasks
            continue
        except BaseException:                         # interrupted: stop the workers now
            _stop_workers(pool)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    if len(results) < len(tasks):
        raise RuntimeError(f"the workers died {ROUNDS} times; unfinished tasks: "
                           + ", ".join(k for k, _ in tasks if k not in results))


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """SIGTERM to every worker of pool (a running simulation stops after its kernel launch), then
    SIGKILL to those still alive after GRACE seconds."""
    workers = list((pool._processes or {}).values())
    for p in workers:
        p.terminate()
    deadline = time.monotonic() + GRACE
    for p in workers:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join()


def _dask(fn, tasks, jobs, scheduler, marks, done) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed as dask_completed
    except ImportError:
        raise ValueError('--executor dask: dask.distributed is not installed (pip install -e ".[dask]")')
    cluster = None if scheduler else LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                                  dashboard_address=None)
    try:
        with Client(scheduler or cluster) as client:
            futures = {client.submit(_run, fn, t, marks, key=f"taichirod-{t[0]}-{os.getpid()}",
                                     pure=False, retries=2): t[0] for t in tasks}
            try:
                for f in dask_completed(futures):
                    done(futures[f], f.result())
            except BaseException:                     # interrupted: drop the tasks not done, and
                logging.getLogger("distributed").setLevel(logging.CRITICAL)   # the shutdown's noise
                client.cancel(list(futures))
                if cluster is not None:               # kill the LocalCluster's workers: close()
                    for p in multiprocessing.active_children():   # would wait for their tasks
                        p.kill()
                raise
    finally:
        if cluster is not None:
            cluster.close()
