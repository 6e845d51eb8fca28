"""Coiling observables of a string laid on the substrate (the paper's last figure and the SM's
"planar coiling states"), one row per rod of a snapshot:

contact_length  (beads touching the substrate, y < y_c) x b0 [2 b0]
n_loops         winding number of the contact points, in chain order, around their centre
                (the angle of p - c in the substrate plane x-z, unwrapped) / 2 pi [-]; in 2D,
                where the loops stand in the x-y plane, the turning of the free chain's
                tangent / 2 pi
coil_radius     mean distance of the newest loop's contact points (the newest contacts that
                wind once, 2 pi, around their centre) from their centre [2 b0]; NaN before a
                loop is complete, and in 2D
overlap_max     deepest interpenetration of the beads, max(2 sigma - r_ij, 0) over |i-j| >= 2 [2 b0]

The coil radius of a run is the mean of coil_radius over its steady records, those with
n_loops >= STEADY_LOOPS, with their spread (steady_coil).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .base import Observer, Snapshot

COLUMNS = ["contact_length", "n_loops", "coil_radius", "overlap_max"]
TWO_PI = 2.0 * np.pi


def max_interpenetration(x: np.ndarray, sigma: float, gap: int = 2) -> float:
    """max(2 sigma - |r_i - r_j|, 0) over the pairs |i - j| >= gap of one rod's beads x [N, D]."""
    if not np.isfinite(x).all():
        return float("nan")
    pairs = cKDTree(x).query_pairs(2.0 * sigma, output_type="ndarray")
    pairs = pairs[np.abs(pairs[:, 0] - pairs[:, 1]) >= gap]
    if len(pairs) == 0:
        return 0.0
    r = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    return float(max(0.0, 2.0 * sigma - r.min()))


def _turns(p: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Signed angle increments of p_k - c between successive points p [K, 2], each in (-pi, pi]."""
    a = np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0])
    return np.angle(np.exp(1j * np.diff(a)))


def winding(p: np.ndarray) -> float:
    """Winding number of the points p [K, 2], in order, around their centroid."""
    return float(abs(_turns(p, p.mean(axis=0)).sum()) / TWO_PI) if len(p) >= 3 else 0.0


def newest_loop(p: np.ndarray) -> np.ndarray | None:
    """The newest points of p [K, 2] (its end) that wind once around their centre, or None.

    The centre is first the centroid of all points, then that of the loop found (one
    refinement, for a coil whose centre has drifted)."""
    c = p.mean(axis=0)
    loop = None
    for _ in range(2):
        acc = np.cumsum(_turns(p, c)[::-1])              # from the newest point backwards
        done = np.nonzero(np.abs(acc) >= TWO_PI)[0]
        if len(done) == 0:
            return loop
        loop = p[len(p) - 2 - done[0]:]
        c = loop.mean(axis=0)
    return loop


def coil_radius(p: np.ndarray) -> float:
    """Mean distance of the newest loop of contact points p [K, 2] from its centre; NaN if none."""
    loop = newest_loop(p) if len(p) >= 3 else None
    if loop is None:
        return float("nan")
    return float(np.linalg.norm(loop - loop.mean(axis=0), axis=1).mean())


def tangent_turns(x: np.ndarray) -> float:
    """|total turning of the tangent of a planar chain x [N, 2]| / 2 pi."""
    e = np.diff(x, axis=0)
    a = np.arctan2(e[:, 1], e[:, 0])
    return float(abs(np.angle(np.exp(1j * np.diff(a))).sum()) / TWO_PI)


def coiling_rows(snap: Snapshot, model) -> list[dict]:
    """The coiling observables (COLUMNS) of every rod of a snapshot."""
    out = []
    for r in range(snap.n_rods):
        touching = snap.contact[r]
        x = snap.x[r]
        if model.dim == 3:
            p = x[touching][:, [0, 2]]
            loops, radius = winding(p), coil_radius(p)
        else:                                 # the prescribed beads are straight and vertical
            loops, radius = tangent_turns(x), float("nan")
        out.append({"contact_length": float(touching.sum() * model.b0), "n_loops": loops,
                    "coil_radius": radius, "overlap_max": max_interpenetration(x, model.sigma, model.chain_gap)})
    return out


STEADY_LOOPS = 2
"""A coil is steady once its contact points wind this many times: the records from then on
are its steady part (the first loop is laid by the line's initial curvature, a transient)."""


def steady_coil(rows: list[dict], rod: int = 0) -> dict:
    """The coil radius of rod's steady records (n_loops >= STEADY_LOOPS, coil_radius finite):
    their mean ``R``, standard deviation ``sd`` (the loop-to-loop spread, not an error bar of
    the mean) and number ``n``; R and sd NaN if there are none."""
    radii = np.array([row["coil_radius"] for row in rows
                      if row["rod"] == rod and row["n_loops"] >= STEADY_LOOPS], dtype=float)
    radii = radii[np.isfinite(radii)]
    if len(radii) == 0:
        return {"R": float("nan"), "sd": float("nan"), "n": 0}
    return {"R": float(radii.mean()), "sd": float(radii.std()), "n": int(len(radii))}


class CoilingObserver(Observer):
    """Keeps the coiling rows of every recorded instant (t, leg, rod, fed_length, COLUMNS)."""

    def __init__(self):
        self.rows: list[dict] = []

    def begin(self, sim) -> None:
        self.sim = sim
        self.rows = []

    def sample(self, snap: Snapshot) -> None:
        if not snap.record:
            return
        for r, row in enumerate(coiling_rows(snap, self.sim.model)):
            self.rows.append({"t": snap.t, "leg": snap.leg, "rod": r,
                              "fed_length": self.sim.fed_length, **row})

    def steady(self, rod: int = 0) -> dict:
        return steady_coil(self.rows, rod)
