"""Clamp schedules of the SM ("Detailed procedure to generate the phase diagram",
"Protocol for cycle processes"): segments of constant clamp velocity.

The quasi-static push moves the clamp down by d_eps L in t_push = L d_eps / u, then
waits t_wait = wait_factor t_push (the SM uses 2) and records; the pull does the same
upwards; the cycle pushes to eps_max in t_push = L eps_max / u, waits t_push, pulls
back in t_push and waits t_push.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Segment:
    duration: float      # [2 b0 / u]
    clamp_v: float       # clamp velocity along y [u]; negative pushes down
    leg: str             # push | pull | wait
    record: bool         # write an observables row when the segment ends
    pinned: bool = False # friction without limit (mu -> inf): the tip is held while a start settles


def _steps(lo: float, hi: float, d_eps: float) -> list[float]:
    """Strains lo + d_eps, lo + 2 d_eps, ... up to hi (inclusive, to round-off)."""
    n = int(round((hi - lo) / d_eps))
    return [lo + (k + 1) * (hi - lo) / n for k in range(n)] if n > 0 else []


def quasi_static(L: float, u: float, eps_from: float, eps_to: float, d_eps: float,
                 wait_factor: float = 2.0) -> list[Segment]:
    """Increments of d_eps from eps_from to eps_to (either direction), each followed
    by a recorded wait of wait_factor times the move time."""
    segs, eps = [], eps_from
    sign = 1.0 if eps_to >= eps_from else -1.0
    for target in _steps(eps_from, eps_to, sign * d_eps):
        t_move = L * abs(target - eps) / u
        segs.append(Segment(t_move, -sign * u, "push" if sign > 0 else "pull", False))
        segs.append(Segment(wait_factor * L * d_eps / u, 0.0, "wait", True))
        eps = target
    return segs


def make_protocol(kind: str, L: float, u: float, eps_max: float, d_eps: float,
                  wait_factor: float = 2.0, eps_start: float = 0.0, settle: float = 0.0) -> list[Segment]:
    """The segments of a protocol; ``eps_start`` is the strain the run starts at, and
    ``settle`` a first wait with the tip held, for a start that is not in equilibrium."""
    hold = [Segment(settle, 0.0, "wait", False, pinned=True)] if settle > 0 else []
    if eps_start > 0:
        hold.append(Segment(wait_factor * L * d_eps / u, 0.0, "wait", True))
    if kind == "push":
        return hold + quasi_static(L, u, eps_start, eps_max, d_eps, wait_factor)
    if kind == "pull":
        return (hold + quasi_static(L, u, eps_start, eps_max, d_eps, wait_factor)
                + quasi_static(L, u, eps_max, 0.0, d_eps, wait_factor))
    if kind == "cycle":
        t = L * (eps_max - eps_start) / u
        out = []
        for lo, hi, leg, v in ((eps_start, eps_max, "push", -u), (eps_max, 0.0, "pull", u)):
            chunks = _steps(lo, hi, d_eps if hi > lo else -d_eps)
            prev = lo
            for c in chunks:                      # record every d_eps of travel
                out.append(Segment(L * abs(c - prev) / u, v, leg, True))
                prev = c
            out.append(Segment(t, 0.0, "wait", True))
        return out
    raise ValueError(f"protocol.kind: unknown protocol {kind!r} (push | pull | cycle)")
