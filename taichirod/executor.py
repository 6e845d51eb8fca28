"""One executor for every sweep and study: independent tasks (slices of a batch, single feeds,
the rods of a figure's push) run in worker processes, each of which initialises Taichi once and
runs many tasks (freeing its fields after each: runtime.reset).

local  the embedded default: a pool of ``jobs`` processes on this machine (default: every core);
       a worker that dies breaks the pool, which is made again and given the unfinished tasks.
dask   dask.distributed (pip install -e ".[dask]"): a LocalCluster of ``jobs`` single-threaded
       worker processes, or the cluster of the scheduler at ``scheduler``; a task whose worker
       dies is rerun by the scheduler.

``run_tasks`` returns the results in task order and the keys of the tasks that were run more
than once (a worker died under them), which the callers record in summary.json.
"""
from __future__ import annotations

import multiprocessing
import os
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

EXECUTORS = ("local", "dask")
ROUNDS = 3           # local: pools made again after a worker died, before giving up


def cores() -> int:
    """The cores this process may use (the default of --jobs)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:                            # not on Linux
        return os.cpu_count() or 1


def _run(fn, task, marks: str | None):
    """In a worker: count the attempt (a file per try under marks), run the task, free Taichi."""
    from . import runtime
    if marks is not None:
        Path(marks).mkdir(parents=True, exist_ok=True)
        (Path(marks) / f"{task[0]}.{os.getpid()}").touch()
    try:
        return fn(*task[1])
    finally:
        runtime.reset()


def run_tasks(fn, tasks: list[tuple[str, tuple]], executor: str = "local", jobs: int | None = None,
              scheduler: str | None = None, marks: Path | None = None, on_done=None):
    """Run fn(*args) for each (key, args) of tasks; on_done(key, result) as each ends (in this
    process). marks: a folder in which each attempt leaves a file, so that a task run twice
    (its worker died) is known. Returns ([result per task], [keys run more than once])."""
    if executor not in EXECUTORS:
        raise ValueError(f"--executor: must be one of {EXECUTORS}, got {executor!r}")
    jobs = jobs or cores()
    marks_s = None if marks is None else str(marks)
    results: dict[str, object] = {}

    def done(key, result):
        results[key] = result
        if on_done is not None:
            on_done(key, result)

    if executor == "dask":
        _dask(fn, tasks, jobs, scheduler, marks_s, done)
    elif jobs == 1 or len(tasks) == 1:
        for task in tasks:
            done(task[0], _run(fn, task, marks_s))
    else:
        _local(fn, tasks, jobs, marks_s, done, results)
    tries = Counter(p.name.rsplit(".", 1)[0] for p in Path(marks).glob("*.*")) if marks else Counter()
    return [results[key] for key, _ in tasks], sorted(k for k, n in tries.items() if n > 1)


def _local(fn, tasks, jobs, marks, done, results) -> None:
    context = multiprocessing.get_context("spawn")   # a fresh Taichi runtime per worker
    for _ in range(ROUNDS):
        todo = [t for t in tasks if t[0] not in results]
        if not todo:
            return
        try:
            with ProcessPoolExecutor(min(jobs, len(todo)), mp_context=context) as pool:
                futures = {pool.submit(_run, fn, t, marks): t[0] for t in todo}
                for f in as_completed(futures):
                    done(futures[f], f.result())
        except BrokenProcessPool:                     # a worker died: again, the unfinished tasks
            continue
    if len(results) < len(tasks):
        raise RuntimeError(f"the workers died {ROUNDS} times; unfinished tasks: "
                           + ", ".join(k for k, _ in tasks if k not in results))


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
            for f in dask_completed(futures):
                done(futures[f], f.result())
    finally:
        if cluster is not None:
            cluster.close()
