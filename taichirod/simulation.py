"""The one loop: forces -> integrate -> constrain (the clamp, the feed) -> observers."""
from __future__ import annotations

import math
import signal
import sys
import threading
import time

import numpy as np
import taichi as ti

from . import checkpoint, guard
from .classify import classify
from .forces import Probe
from .integrators import DEFAULT, make_integrator
from .model import Model
from .observers.base import Snapshot
from .progress import Progress
from .protocols import Protocol, Segment
from .state import State


class Simulation:
    """Runs a Model through the segments of a protocol and feeds the observers."""

    def __init__(self, model: Model, protocol: Protocol | list[Segment], integrator: str = DEFAULT,
                 dt: float | None = None, observers=(), chunk: int = 200_000,
                 frame_every: float | None = None, integrator_options: dict | None = None,
                 reuse: bool = False):
        """protocol: a protocols.Protocol (its segments, first state and labels), or a plain
        list of segments run from the model's chain. frame_every: simulated time between movie
        frames (snapshots with record=False) handed to the observers besides the recorded
        instants; None: no frames. reuse: keep a copy of the fields as built, so that
        ``restart`` can run another protocol without compiling the kernels again."""
        self.model = model
        self.state = State(model)
        self.integrator = make_integrator(integrator, model, self.state, **(integrator_options or {}))
        self.dt = self.integrator.default_dt() if dt is None else dt
        if self.dt > self.integrator.dt_max():
            raise ValueError(f"integrator.dt: must be <= {self.integrator.dt_max():.3g}, the "
                             f"stability bound of {integrator} for these stiffnesses, got {self.dt:.3g}")
        self.chunk = chunk
        self.frame_steps = None if frame_every is None else max(1, int(round(frame_every / self.dt)))
        self._elastic = Probe(model, self.state, kind="elastic")
        self._fresh = checkpoint.capture(self) if reuse else None
        self._begin(protocol, observers)

    def _begin(self, protocol: Protocol | list[Segment], observers) -> None:
        """Take on protocol (its first state into the state) and observers, nothing run yet."""
        self.protocol = (protocol if isinstance(protocol, Protocol)
                         else Protocol(tuple(protocol), f"{len(protocol)} segments"))
        self.segments = list(self.protocol.segments)
        self.protocol.start(self.state)
        self.observers = list(observers)
        self.quanta = segment_quanta(self.segments, self.dt)
        self.compile_s = 0.0
        self.wall_s = 0.0

    def restart(self, protocol: Protocol | list[Segment], observers=()) -> None:
        """Make this a new run of another protocol of the same model (a feed from another
        height, say): every field and the clock as the constructor left them, then the
        protocol's first state. The compiled kernels are kept, so a sweep of protocols run
        one after another compiles once (the same run as a new Simulation, bit for bit:
        tests/test_feed.py). Needs reuse=True."""
        if self._fresh is None:
            raise ValueError("Simulation.restart: build the Simulation with reuse=True")
        checkpoint.restore(self, self._fresh)
        self._begin(protocol, observers)

    @property
    def fed_length(self) -> float:
        """The length of string fed below the clamp [2 b0]; NaN if the protocol feeds none."""
        fed = self.protocol.fed_length(self.state)
        return float("nan") if fed is None else fed

    @property
    def n_steps(self) -> int:
        return sum(self.quanta)

    def snapshot(self, leg: str, record: bool = True) -> Snapshot:
        """Evaluate forces at the current positions and copy the state to numpy."""
        m, st = self.model, self.state
        with st.whole():                              # every bead's forces, resting or not
            energy = self._elastic.evaluate()
            self.integrator.publish_forces()
        x = st.x.to_numpy()
        f = st.f.to_numpy()
        v = f / m.gamma
        n_free = st.n_free.to_numpy()
        prescribed = np.arange(m.N)[None, :] >= n_free[:, None]
        v[prescribed] = 0.0
        return Snapshot(t=st.t, eps_y=np.full(m.R, st.eps_y), x=x, v=v, force=f,
                        substrate=st.f_s.to_numpy(), friction=st.friction.to_numpy(),
                        curvature=curvature(x, m.b0), leg=leg, record=record,
                        energy=energy, states=classify(x, m.delta_x), n_free=n_free,
                        fed_length=self.protocol.fed_length(st))

    def _compile(self) -> None:
        """JIT-compile every kernel a run launches (steps, snapshots, the field copies),
        so that wall_s times the stepping alone."""
        t0 = time.perf_counter()
        self.integrator.advance(0, self.dt, 0.0)
        guard.check(self.model, self.state, self.state.t)
        self.snapshot("start", record=False)
        ti.sync()
        self.compile_s = time.perf_counter() - t0

    def run(self, progress: bool = False, checkpoints: checkpoint.Target | None = None,
            resume: checkpoint.Saved | None = None) -> Snapshot:
        """Run every segment; observers see each recorded instant. Returns the last snapshot.
        The progress bar shows t and the protocol's label.

        checkpoints: where and how often to write checkpoint.npz (at the end of the first window
        after each checkpoints.every of simulated time, and on SIGINT / SIGTERM, after which the
        run stops with Interrupted); resume: a loaded checkpoint of this scene to go on from,
        bit for bit."""
        self._compile()
        pos = checkpoint.Position()
        if resume is not None:
            checkpoint.restore(self, resume)
            pos = resume.position
            self.wall_s = resume.wall_s
            for obs in self.observers:
                obs.resume(self, resume.observers.get(type(obs).__name__, {}))
        else:
            for obs in self.observers:
                obs.begin(self)
        loop = _Loop(self, Progress(self.n_steps * self.dt, enabled=progress), checkpoints, pos)
        try:
            with loop.stop:
                if self.frame_steps and resume is None:
                    self._emit(self.snapshot("start", record=False))
                snap = loop.segments()
            return snap if snap is not None else self.snapshot("wait")
        finally:
            loop.bar.close()
            for obs in self.observers:
                obs.close()

    def _emit(self, snap: Snapshot) -> None:
        for obs in self.observers:
            obs.sample(snap)

    def _pin(self, pinned: bool) -> None:
        mu = np.full(self.model.R, np.inf) if pinned else np.asarray(self.model.mu, dtype=float)
        self.state.mu.from_numpy(mu)


def segment_quanta(segments, dt: float) -> list[int]:
    """The time quanta of each segment: segment i ends at round(T_i / dt), T_i the sum of the
    durations up to it, so the whole protocol lasts its total duration to one quantum however
    many segments cut it (rounding each segment on its own drifts by up to half a quantum each)."""
    ends = np.rint(np.cumsum([s.duration for s in segments]) / dt).astype(int)
    return np.diff(ends, prepend=0).tolist()


class _Loop:
    """One pass of a Simulation through its segments from a position: windows of time quanta
    (at most ``chunk``, cut at the movie frames), and after each kernel launch the guard, the
    progress bar and a stop request (``between``), after each window the frames and the
    checkpoints."""

    def __init__(self, sim: Simulation, bar: Progress, target: checkpoint.Target | None,
                 pos: checkpoint.Position):
        self.sim, self.bar, self.target, self.pos = sim, bar, target, pos
        self.stop = _StopRequest(target is not None)
        self.every = target.every if target is not None else None
        self.next_save = self._after(sim.state.t)
        self.si, self.n, self.k, self.done = pos.seg, 0, 0, pos.done   # where the loop is

    def _after(self, t: float) -> float:
        """The next time at which a checkpoint falls due."""
        return (math.floor(t / self.every) + 1) * self.every if self.every else math.inf

    def _save(self, at: checkpoint.Position) -> None:
        if self.stop.requested:                       # the answer to the signal, before the write
            print(f"taichirod: stopping at t = {self.sim.state.t:.6g}: writing "
                  f"{self.target.folder / checkpoint.NAME} (~{checkpoint.size(self.sim) / 1e6:.3g} MB)",
                  file=sys.stderr, flush=True)
        observers = {type(obs).__name__: obs.checkpoint() for obs in self.sim.observers}
        checkpoint.save(self.target.folder, self.sim, at, observers, self.target.stamp)

    def between(self, partial: float, token: int | None = None, iterate: bool = False) -> None:
        """After each kernel launch (partial: the time advanced in the current window, token:
        the integrator's place in it, for a checkpoint; iterate: the positions are a solver's
        iterate inside a step, not a state, which the guard leaves to the step's end)."""
        sim = self.sim
        t = sim.state.t + partial
        if not iterate:
            guard.check(sim.model, sim.state, t)
        self.bar.update(t, sim.protocol.label(sim.state))
        if self.stop.requested and token is not None:
            self._save(checkpoint.Position(self.si, self.n, self.done, self.k, token))
            raise Interrupted(t)

    def segments(self) -> Snapshot | None:
        """Every segment from the position on; returns the last recorded snapshot."""
        sim, pos, snap = self.sim, self.pos, None
        for si, seg in enumerate(sim.segments):
            if si < pos.seg:
                continue
            self.si, self.n = si, sim.quanta[si]                       # time quanta to go in it
            if si == pos.seg and pos.left is not None:
                self.n = pos.left
            sim._pin(seg.pinned)
            while self.n > 0:
                self._window(seg)
            if seg.record:
                snap = sim.snapshot(seg.leg)
                sim._emit(snap)
        return snap

    def _window(self, seg: Segment) -> None:
        """One window of time quanta, then its frame and checkpoint, if due."""
        sim, pos = self.sim, self.pos
        k, token = min(self.n, sim.chunk), None
        if sim.frame_steps:
            k = min(k, sim.frame_steps - self.done % sim.frame_steps)
        if pos.window is not None:                        # resumed inside this window
            k, token, pos.window = pos.window, pos.token, None
        self.k = k
        t0 = time.perf_counter()
        sim.integrator.advance(k, sim.dt, seg.clamp_v, self.between, resume=token)
        ti.sync()
        sim.wall_s += time.perf_counter() - t0
        self.n -= k
        self.done += k
        self.between(0.0)
        if sim.frame_steps and self.done % sim.frame_steps == 0:
            sim._emit(sim.snapshot(seg.leg, record=False))
        if sim.state.t >= self.next_save or self.stop.requested:
            self._save(checkpoint.Position(self.si, self.n, self.done))
            self.next_save = self._after(sim.state.t)
            if self.stop.requested:
                raise Interrupted(sim.state.t)


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped the run after writing a checkpoint (at simulated time t)."""

    def __init__(self, t: float):
        super().__init__(t)
        self.t = t


class _StopRequest:
    """While active (a with block in the main thread, and checkpoints on), SIGINT and SIGTERM
    only set ``requested``: the loop writes a checkpoint after the kernel launch in flight
    (~0.1 s) and stops. A second signal interrupts at once."""

    def __init__(self, active: bool):
        self.active = active and threading.current_thread() is threading.main_thread()
        self.requested = False
        self._old = {}

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self):
        if self.active:
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        return False


def curvature(x: np.ndarray, b0: float) -> np.ndarray:
    """[R, N] discrete curvature beta_i / b0 at the interior beads, 0 at the ends."""
    e = np.diff(x, axis=1)
    u = e / np.linalg.norm(e, axis=-1, keepdims=True)
    c = np.clip(np.sum(u[:, 1:] * u[:, :-1], axis=-1), -1.0, 1.0)
    k = np.zeros(x.shape[:2])
    k[:, 1:-1] = np.arccos(c) / b0
    return k
