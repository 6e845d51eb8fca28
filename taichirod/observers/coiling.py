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
overlap_max     deepest interpenetration of the string, max(2 sigma - g, 0) over its self-contact
                pairs (beads, or segments: forces/excluded_volume.py) [2 b0]

The coil radius of a run is the mean of coil_radius over its steady records, those with
n_loops >= STEADY_LOOPS, with their spread (steady_coil).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..files import write_csv
from .base import Observer, Snapshot

COLUMNS = ["contact_length", "n_loops", "coil_radius", "overlap_max"]
TWO_PI = 2.0 * np.pi


def _tree(points):
    """A k-d tree of the points (scipy.spatial, 0.4 s to import, only where a run has a coil to draw)."""
    from scipy.spatial import cKDTree
    return cKDTree(points)


def segment_distance(a0, a1, b0, b1) -> np.ndarray:
    """Distance of the segments [a0, a1] and [b0, b1], each [K, D] (Ericson, Real-Time
    Collision Detection, 5.1.9: the closest points, clamped to the segments)."""
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a, e = np.sum(d1 * d1, -1), np.sum(d2 * d2, -1)
    b, c, f = np.sum(d1 * d2, -1), np.sum(d1 * r, -1), np.sum(d2 * r, -1)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):        # a or e 0: a point, s or t 0
        s = np.where(denom > 1e-14 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > 0, (b * s + f) / e, 0.0)
        on_a = lambda v: np.where(a > 0, np.clip(v / a, 0.0, 1.0), 0.0)
        s = np.where(t < 0.0, on_a(-c), np.where(t > 1.0, on_a(b - c), s))
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(r + s[:, None] * d1 - t[:, None] * d2, axis=-1)


def max_interpenetration(x: np.ndarray, sigma: float, gap: int = 2, segments: bool = False) -> float:
    """max(2 sigma - g, 0) over the self-contact pairs of one rod's beads x [N, D]: beads
    |i - j| >= gap (g their distance), or segments j - i >= gap (g the distance of the bonds)."""
    if not np.isfinite(x).all():
        return float("nan")
    if segments:
        mid, bond = 0.5 * (x[1:] + x[:-1]), np.linalg.norm(np.diff(x, axis=0), axis=1)
        pairs = _tree(mid).query_pairs(2.0 * sigma + bond.max(), output_type="ndarray")
    else:
        pairs = _tree(x).query_pairs(2.0 * sigma, output_type="ndarray")
    pairs = pairs[np.abs(pairs[:, 0] - pairs[:, 1]) >= gap]
    if len(pairs) == 0:
        return 0.0
    i, j = pairs[:, 0], pairs[:, 1]
    r = (segment_distance(x[i], x[i + 1], x[j], x[j + 1]) if segments
         else np.linalg.norm(x[i] - x[j], axis=1))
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


def overlap(x: np.ndarray, model) -> float:
    """The deepest interpenetration of a rod's beads x [N, D] under model's self-contact."""
    return (max_interpenetration(x, model.sigma, model.segment_gap, segments=True) if model.segments
            else max_interpenetration(x, model.sigma, model.chain_gap))


def coiling_rows(snap: Snapshot, model) -> list[dict]:
    """The coiling observables (COLUMNS) of every rod of a snapshot. In 3D the loops and the
    radius are those of the contact points: the beads on the substrate and, with self-contact,
    those resting on the string laid before them (a loop on a stack touches no substrate)."""
    out = []
    for r in range(snap.n_rods):
        touching = snap.contact[r]
        x = snap.x[r]
        if model.dim == 3:
            points = touching
            if model.terms.self_contact:
                n_free = len(x) if snap.n_free is None else int(snap.n_free[r])
                points = np.zeros_like(touching)
                points[:n_free] = resting(x, touching, model, n_free)
            p = x[points][:, [0, 2]]
            loops, radius = winding(p), coil_radius(p)
        else:                                 # the prescribed beads are straight and vertical
            loops, radius = tangent_turns(x), float("nan")
        out.append({"contact_length": float(touching.sum() * model.b0), "n_loops": loops,
                    "coil_radius": radius, "overlap_max": overlap(x, model)})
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


LOOP_COLUMNS = ["loop", "fed_length", "first_bead", "last_bead", "radius", "centre_x", "centre_z",
                "height", "turning"]
"""loops.csv: one row per loop of the laid string, from the tip, as it was when it was laid (the
first record at which it was complete): its beads, radius (mean distance of its beads from their
centroid in the substrate plane x-z), centre, height (mean y of its beads) [2 b0], and the
tangent's turning over it [rad]."""

STEADY_WINDOW = 3
"""A coil is steady from the first STEADY_WINDOW successive loops whose radii lie within
RADIUS_TOL of their mean and whose centres lie within CENTRE_TOL R of their mean."""

RADIUS_TOL = 0.02
CENTRE_TOL = 0.1


def laid_end(x: np.ndarray, touching: np.ndarray, model, n_free: int) -> int:
    """The touchdown bead of one rod (x [N, D], touching [N] on the substrate): the newest free
    bead that rests on the substrate or on the string laid before it; -1 if none."""
    hits = np.nonzero(resting(x, touching, model, n_free))[0]
    return int(hits.max()) if len(hits) else -1


def resting(x: np.ndarray, touching: np.ndarray, model, n_free: int) -> np.ndarray:
    """[n_free] True on the free beads of one rod that rest on the substrate (touching) or on
    the string laid before them (within 1.05 d of a bead, or for segments a bond, at least a
    chain gap older)."""
    d = 2.0 * model.sigma
    out = touching[:n_free].copy()
    if model.segments:
        mid, bond = 0.5 * (x[1:n_free] + x[:n_free - 1]), np.linalg.norm(np.diff(x[:n_free], axis=0), axis=1)
        if len(mid):
            i, j = _near(_tree(mid), x[:n_free], 1.05 * d + 0.5 * bond.max())
            keep = j + 1 <= i - model.segment_gap
            i, j = i[keep], j[keep]
            out[i[segment_distance(x[i], x[i], x[j], x[j + 1]) < 1.05 * d]] = True
    else:
        i, j = _near(_tree(x[:n_free]), x[:n_free], 1.05 * d)
        out[i[j <= i - model.chain_gap]] = True
    return out


def _near(tree, points: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(i, j): every point i and tree entry j within radius of it, as two index arrays."""
    near = tree.query_ball_point(points, radius)
    return (np.repeat(np.arange(len(points)), [len(js) for js in near]),
            np.fromiter((j for js in near for j in js), dtype=int))


def loops_of(x: np.ndarray, end: int) -> list[tuple[int, int, float]]:
    """The complete loops of the laid string x[0 .. end] (x [N, 3]): (first bead, last bead,
    turning), cut where the cumulative turning of the tangent in the substrate plane passes each
    multiple of 2 pi (in the coil's sense, the sign of the total)."""
    if end < 3:
        return []
    e = np.diff(x[: end + 1][:, [0, 2]], axis=0)
    turn = np.angle(np.exp(1j * np.diff(np.arctan2(e[:, 1], e[:, 0]))))
    total = np.concatenate([[0.0], np.cumsum(turn)])          # at bond k (bead k .. k + 1)
    sense = 1.0 if total[-1] >= 0 else -1.0
    cuts = [0]
    for n in range(1, int(abs(total[-1]) // TWO_PI) + 1):
        cuts.append(int(np.argmax(sense * total >= n * TWO_PI)))
    return [(a, b, float(sense * (total[b] - total[a]))) for a, b in zip(cuts[:-1], cuts[1:])]


def loop_row(x: np.ndarray, first: int, last: int) -> dict:
    """Radius, centre and height of the loop of beads first .. last of x [N, 3]."""
    p = x[first: last + 1]
    c = p[:, [0, 2]].mean(axis=0)
    return {"first_bead": first, "last_bead": last,
            "radius": float(np.linalg.norm(p[:, [0, 2]] - c, axis=1).mean()),
            "centre_x": float(c[0]), "centre_z": float(c[1]), "height": float(p[:, 1].mean())}


def steady_loops(loops: list[dict], sigma: float, diameter: float) -> dict:
    """The steady coil of a run's loops (LOOP_COLUMNS rows, in order; STEADY_WINDOW):
    ``steady``; ``R_C`` the mean radius of the loops from the first steady window on, ``R_C_sd``
    their spread and ``R_C_err`` its standard error, ``n_steady`` their number, ``fed_steady``
    the fed length at which the window closed; ``layers`` the stack under the newest loop
    ((height - sigma) / d + 1) and ``pattern``, what the loops form: "steady coil", or else a
    line, an inward or outward spiral, wandering or irregular loops; "stacked" or "flat"."""
    out = {"steady": False, "R_C": float("nan"), "R_C_sd": float("nan"), "R_C_err": float("nan"),
           "n_steady": 0, "fed_steady": float("nan"), "layers": 0.0, "pattern": "line"}
    if not loops:
        return out
    R = np.array([lp["radius"] for lp in loops])
    c = np.array([[lp["centre_x"], lp["centre_z"]] for lp in loops])
    out["layers"] = float(max(0.0, loops[-1]["height"] - sigma) / diameter + 1.0)
    stack = "stacked" if out["layers"] >= 1.5 else "flat"
    k = STEADY_WINDOW
    for n in range(k, len(loops) + 1):
        w = slice(n - k, n)
        if (np.abs(R[w] - R[w].mean()).max() <= RADIUS_TOL * R[w].mean()
                and np.linalg.norm(c[w] - c[w].mean(axis=0), axis=1).max() <= CENTRE_TOL * R[w].mean()):
            tail = R[n - k:]
            out.update(steady=True, R_C=float(tail.mean()), R_C_sd=float(tail.std()),
                       R_C_err=float(tail.std() / np.sqrt(len(tail))), n_steady=len(tail),
                       fed_steady=float(loops[n - 1]["fed_length"]), pattern=f"{stack} steady coil")
            return out
    if len(loops) < k:
        out["pattern"] = f"{stack} line" if len(loops) < 2 else f"{stack}, {len(loops)} loops only"
        return out
    late = R[-k:]
    slope = np.polyfit(np.arange(k), late, 1)[0] / late.mean()
    drift = np.linalg.norm(c[-k:] - c[-k:].mean(axis=0), axis=1).max() / late.mean()
    shape = ("inward spiral" if slope < -RADIUS_TOL / 2 else "outward spiral" if slope > RADIUS_TOL / 2
             else "wandering loops" if drift > CENTRE_TOL else "irregular loops")
    out["pattern"] = f"{stack} {shape}"
    return out


class CoilingObserver(Observer):
    """Keeps the coiling rows of every recorded instant (t, leg, rod, fed_length, COLUMNS) and,
    in 3D, every rod's loops as they are laid (LOOP_COLUMNS, ``loops[rod]``)."""

    def __init__(self):
        self.rows: list[dict] = []
        self.loops: list[list[dict]] = []

    def begin(self, sim) -> None:
        self.sim = sim
        self.rows = []
        self.loops = [[] for _ in range(sim.model.R)]

    def sample(self, snap: Snapshot) -> None:
        if not snap.record:
            return
        m = self.sim.model
        for r, row in enumerate(coiling_rows(snap, m)):
            self.rows.append({"t": snap.t, "leg": snap.leg, "rod": r,
                              "fed_length": self.sim.fed_length, **row})
            if m.dim == 3:
                end = laid_end(snap.x[r], snap.contact[r], m, int(snap.n_free[r]))
                for n, (a, b, turning) in enumerate(loops_of(snap.x[r], end)):
                    if n >= len(self.loops[r]):               # a loop laid since the last record
                        self.loops[r].append({"loop": n + 1, "fed_length": self.sim.fed_length,
                                              **loop_row(snap.x[r], a, b), "turning": turning})

    def checkpoint(self) -> dict:
        """The rows and the loops so far: a loop is kept as it was laid, which the string at a
        resume no longer shows."""
        return {"rows": self.rows, "loops": self.loops}

    def resume(self, sim, saved: dict) -> None:
        self.begin(sim)
        self.rows = list(saved.get("rows", []))
        self.loops = [list(loops) for loops in saved.get("loops", self.loops)]

    def steady(self, rod: int = 0) -> dict:
        return steady_coil(self.rows, rod)

    def coil(self, rod: int = 0) -> dict:
        """The steady coil of rod's loops (steady_loops)."""
        m = self.sim.model
        return steady_loops(self.loops[rod], m.sigma, 2.0 * m.sigma)


class LoopsCSV(CoilingObserver):
    """A 3D run's loops as they are laid, in ``path`` (loops.csv: rod, LOOP_COLUMNS), rewritten
    whenever a loop is added (a run that dies keeps the loops it laid), and their steady coil
    (``coils()``, steady_loops) for its summary; first_rod: the number of rod 0 in the column rod."""

    def __init__(self, path: Path, first_rod: int = 0):
        super().__init__()
        self.path, self.first_rod = Path(path), first_rod

    def begin(self, sim) -> None:
        super().begin(sim)
        self._write()

    def resume(self, sim, saved: dict) -> None:
        super().resume(sim, saved)
        self._write()

    def sample(self, snap: Snapshot) -> None:
        laid = sum(map(len, self.loops))
        super().sample(snap)
        if sum(map(len, self.loops)) != laid:
            self._write()

    def _write(self) -> None:
        write_csv(self.path, [{"rod": r + self.first_rod, **lp} for r, loops in enumerate(self.loops) for lp in loops],
                  ["rod", *LOOP_COLUMNS])

    def coils(self) -> list[dict]:
        """Each rod's steady coil (steady_loops: R_C, its spread and error, the fed length at
        which it became steady, the layers, the pattern; lengths in 2 b0), with R_C and its
        error over L_g."""
        out = []
        for r in range(len(self.loops)):
            coil, L_g = self.coil(r), float(self.sim.model.L_g[r])
            L_g = L_g if np.isfinite(L_g) else float("nan")        # no gravity: no L_g
            out.append({"rod": r + self.first_rod, **coil, "R_C_over_Lg": coil["R_C"] / L_g,
                        "R_C_err_over_Lg": coil["R_C_err"] / L_g})
        return out
