"""Checkpoints: everything a run needs to go on bit for bit, in one file DIR/checkpoint.npz,
written atomically (a temporary file, fsync, rename), so a run killed at any moment leaves the
last whole one.

It holds every Taichi field of the state, the integrator and what they own (the positions, AB2's
last force, the implicit step size, friction modes and slip directions, the feed's released
beads, the contact lists), the state's clock (t, steps, the clamp's travel), the loop's position
(segment, time quanta left, the window in progress and how far into it), and what each observer
has written (rows of observables.csv, VTK frames). The seed only sets the initial noise: nothing
random is drawn later, so no RNG state is needed.

It also carries a stamp, the digest of the run's scene and the versions of the code (runner.stamp):
``load`` refuses a checkpoint of another scene or version, and one that is truncated, empty or
not a checkpoint at all, in one line, and never unpickles anything.
"""
from __future__ import annotations

import json
import os
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from taichi.lang.field import Field

NAME = "checkpoint.npz"
CLOCK = ("t", "steps", "clamp_drop", "history")     # the State's plain attributes


@dataclass
class Position:
    """Where the loop is: segment ``seg`` with ``left`` time quanta to go (None: all of it),
    ``done`` quanta since the start; mid-window, its length ``window`` and the integrator's
    ``token`` (how far into it: ``advance(..., resume=token)``)."""
    seg: int = 0
    left: int | None = None
    done: int = 0
    window: int | None = None
    token: int | None = None


@dataclass
class Target:
    """Where a run writes its checkpoints: ``folder``, ``every`` (simulated time between two;
    None: only on SIGINT / SIGTERM) and the ``stamp`` they carry (runner.stamp)."""
    folder: Path
    every: float | None
    stamp: dict


def _fields(sim) -> dict[str, object]:
    """Every Taichi field of sim's state and integrator, and of the data-oriented objects they
    hold, by a stable path name (the first path that reaches it): state.x, integrator.h, ..."""
    found, seen = {}, set()

    def walk(obj, prefix):
        if id(obj) in seen:
            return
        seen.add(id(obj))
        for name, value in sorted(vars(obj).items()):
            if isinstance(value, Field):
                if id(value) not in seen:
                    seen.add(id(value))
                    found[prefix + name] = value
            elif getattr(type(value), "_data_oriented", False):
                walk(value, prefix + name + ".")

    walk(sim.state, "state.")
    walk(sim.integrator, "integrator.")
    return found


def size(sim) -> int:
    """About the bytes of sim's checkpoint: its fields' entries, 8 bytes each."""
    return sum(8 * int(np.prod(f.shape)) * getattr(f, "n", 1) * getattr(f, "m", 1)
               for f in _fields(sim).values())


def save(out: Path, sim, position: Position, observers: dict, stamp: dict) -> Path:
    """Write DIR/checkpoint.npz of sim at position; observers: name -> its checkpoint() dict;
    stamp: what it belongs to (runner.stamp: the scene's digest, the versions)."""
    now = capture(sim)
    arrays = {f"field:{k}": a for k, a in now.arrays.items()}
    meta = {"clock": now.clock, "position": asdict(position),
            "observers": observers, "wall_s": sim.wall_s, "stamp": stamp}
    path = Path(out) / NAME
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


@dataclass
class Saved:
    """A checkpoint, loaded (load) or taken in memory (capture)."""
    arrays: dict
    clock: dict
    position: Position
    observers: dict
    wall_s: float


def capture(sim) -> Saved:
    """sim's fields and clock now, in memory (restore puts them back)."""
    return Saved({k: f.to_numpy() for k, f in _fields(sim).items()},
                 {k: getattr(sim.state, k) for k in CLOCK}, Position(), {}, 0.0)


def load(out: Path, stamp: dict) -> Saved:
    """The checkpoint in out, if it belongs to the run of ``stamp``; a foreign, truncated or
    unreadable one is refused in one line (ValueError)."""
    path = Path(out) / NAME
    if not path.exists():
        raise ValueError(f"--resume: {out} has no {NAME} (run it with --checkpoint-every T)")
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(data["meta"].tobytes())
            arrays = {k.removeprefix("field:"): data[k] for k in data.files if k.startswith("field:")}
        saved = Saved(arrays, meta["clock"], Position(**meta["position"]), meta["observers"], meta["wall_s"])
        theirs = meta.get("stamp")
    except (OSError, EOFError, ValueError, KeyError, TypeError, zipfile.BadZipFile) as e:
        raise ValueError(f"--resume: {path} is not a readable checkpoint (truncated or damaged: "
                         f"{type(e).__name__}); run the scene again") from None
    if theirs != stamp:
        what = ("another scene" if not isinstance(theirs, dict) or theirs.get("scene") != stamp["scene"]
                else "other versions of the code")
        raise ValueError(f"--resume: {path} belongs to {what} than the run in {out} "
                         f"(summary.json); run the scene again")
    return saved


def restore(sim, saved: Saved) -> None:
    """Load a checkpoint's fields and clock into sim (built from the same scene)."""
    fields = _fields(sim)
    missing = set(saved.arrays) ^ set(fields)
    if missing:
        raise ValueError(f"--resume: the checkpoint does not match this scene's fields ({sorted(missing)[0]})")
    for k, f in fields.items():
        f.from_numpy(saved.arrays[k])
    for k, v in saved.clock.items():
        setattr(sim.state, k, v)
