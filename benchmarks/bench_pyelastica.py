"""PyElastica on the paper's pinned problem: wall time against accuracy.

Problem (the paper, slip-morphology.tex, SM "Detailed derivation
of Eq. (3)"): a planar elastic strip of length L clamped at the top, at
(0, (1 - eps) L) with its tangent pointing straight down, and pinned (hinge:
position fixed, no moment) at its tip at (0, 0); eps = 0.10.  The exact
solution is ``taichirod.theory.solve_pinned(eps)`` (branch buckling towards +x).

We solve it with PyElastica's CosseratRod (a 3D code, used here in the x-y
plane), damped to rest, and measure, for n_elem in {15, 30, 60, 120} with two
time steps each (PyElastica's usual clamp) and once more with the clamped
element centred on the clamp ("half", second order; see Modelling):

* shape_error: max over the centreline nodes (at or below the clamp) of the
  distance to the exact curve, in units of L;
* mu_error:    | fx/fy - mu_c | / mu_c (relative), with (fx, fy) the internal
  force of the last element, i.e. the reaction of the pin on the tip (see below);
* fy_error:    | fy - fy_exact | / fy_exact (relative);
* wall_s:      wall time of the time-stepping loop only (rod set-up, numba JIT
  warm-up and the exact solution excluded), with steps, dt and t_end.

Units: L = 1, EI = 1 and rho A = 1 (mass per length), so forces are in EI/L^2
(the theory's f = F L^2/EI), lengths in L and times in the bending time
T = L^2 sqrt(rho A / EI).  The rod has a circular cross-section of radius
r = L/SLENDERNESS (I = pi r^4/4, E = 1/I, shear modulus G = E/3, i.e. the
default Poisson ratio 0.5), so its stretch stiffness is EA = 4 (L/r)^2 EI/L^2
(1.6e5 for the default L/r = 200): the axial strain ~ fy/EA ~ 1.3e-4 is the
"inextensible-ish" floor of the comparison (it shifts the effective strain by
~1e-4; the printed estimate: ~1e-4 L in shape, ~7e-4 in mu, ~2e-4 in fy).
The explicit step is limited by the axial wave, dt < dx/c with c = 2L/r per T,
and by the shear-rotation mode of each element, dt < ~sqrt(rho I/(G A)) ~ r^2/L
in T; for these thin rods the latter wins (dt ~ r^2/2, independent of n_elem).
Both time steps give the same errors to 3 digits: the errors are spatial.

Modelling:
* clamp: OneEndFixedBC on node 0 (position) and element 0 (director), the
  first element being initialised exactly vertical.  "node" (PyElastica's usual
  set-up): node 0 at the clamp, n_elem elements of length L/n_elem; the clamped
  element's centre then acts as the clamp, shortening the free strip by dx/2
  (first-order errors).  "half": n_elem elements of length L/(n_elem - 1/2),
  node 0 half an element above the clamp so that element 0 is centred on it
  (free length exactly L; second-order errors);
* pin:   GeneralConstraint on the last node, position only (all three
  translations fixed, no rotational constraint): a hinge;
* damping: AnalyticalLinearDamper with a uniform damping constant (1/T);
* start: the linear-theory shape (taichirod.theory.linear_theta) with two
  amplitudes adjusted so the tip is exactly at (0, 0) with unstretched
  elements; integration with PositionVerlet until the largest nodal
  displacement over a check interval of 0.02 T is below 1e-9 L (or t_max);
* force: at rest the internal force n (the force that the s+ side exerts on
  the s- side, lab frame) is uniform and equals the pin's reaction on the tip;
  we take n of the last element, Q^T S (sigma - sigma0) / e, recomputed from
  the final state with rod.compute_internal_forces_and_torques (it is minus
  rod.internal_forces at the tip node).  In the theory's convention this is
  (fx, fy) directly (m' + t x n = 0 gives theta'' = -fx cos - fy sin).

Run:  python benchmarks/bench_pyelastica.py [--quick] [--out PATH]
Writes benchmarks/results/pyelastica_pinned.json (a list of records) and
prints a table.  Needs the optional dependency ``pyelastica`` (bench extra).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from importlib import metadata
from pathlib import Path

import numpy as np

try:
    import elastica as ea
except ImportError:
    sys.exit("bench_pyelastica.py needs PyElastica: pip install pyelastica (or pip install -e '.[bench]')")

from scipy.optimize import fsolve

from taichirod.theory import distance_to_curve, linear_mu_c, linear_theta, solve_pinned

EPS = 0.10
SLENDERNESS = 200.0          # L / r
DAMPING = 20.0               # uniform damping constant, 1/T
CHECK_T = 0.02               # convergence check interval, T
TOL = 1e-9                   # max nodal displacement over CHECK_T at rest, L
T_MAX = 6.0                  # give up after this time, T
RESULTS = Path(__file__).resolve().parent / "results" / "pyelastica_pinned.json"


class _Sim(ea.BaseSystemCollection, ea.Constraints, ea.Damping):
    pass


def element_length(n_elem: int, clamp: str) -> float:
    """Element length in L: L/n for the "node" clamp, L/(n - 1/2) for the "half" clamp."""
    return 1.0 / (n_elem - 0.5) if clamp == "half" else 1.0 / n_elem


def initial_angles(n_elem: int, eps: float, clamp: str) -> np.ndarray:
    """Element angles theta_e (tangent (sin, -cos)) of the initial shape, theta_0 = 0.

    The linear-theory shape plus a tau^2 correction, amplitudes fixed so that the
    unstretched chain ends exactly at the tip (0, 0): sum dx sin = 0 and
    sum dx cos = y(node 0)."""
    dx = element_length(n_elem, clamp)
    shift = 0.5 if clamp == "half" else 0.0
    tau = np.maximum(np.arange(n_elem) - shift, 0.0) * dx   # arc length from the clamp, theta_0 = 0
    g = linear_theta(tau, eps) / linear_mu_c(eps)
    h = tau**2
    y0 = 1.0 - eps + shift * dx

    def th(p):
        return p[0] * g + p[1] * h

    def res(p):
        t = th(p)
        return [np.sum(np.sin(t)) * dx, np.sum(np.cos(t)) * dx - y0]

    with warnings.catch_warnings():     # fsolve may stop on "xtol too small": residual checked
        warnings.simplefilter("ignore", RuntimeWarning)
        p = fsolve(res, [float(linear_mu_c(eps)), 0.0], xtol=1e-14)
    if np.max(np.abs(res(p))) > 1e-12:
        raise RuntimeError("could not build the initial shape")
    return th(p)


def build(n_elem: int, dt: float, clamp: str = "node", eps: float = EPS,
          slenderness: float = SLENDERNESS, damping: float = DAMPING):
    """The PyElastica simulator and rod, in units L = EI = rho A = 1.

    clamp "node": node 0 at the clamp, element 0 clamped (PyElastica's usual way);
    "half": the clamped element 0 is centred on the clamp (rod of n_elem elements of
    length L/(n_elem - 1/2), node 0 half an element above the clamp)."""
    r = 1.0 / slenderness
    area, inertia = np.pi * r * r, np.pi * r**4 / 4.0
    E = 1.0 / inertia
    th = initial_angles(n_elem, eps, clamp)
    dx = element_length(n_elem, clamp)
    t3 = np.stack([np.sin(th), -np.cos(th), np.zeros_like(th)])      # d3 = tangent
    pos = np.zeros((3, n_elem + 1))
    pos[1, 0] = 1.0 - eps + (0.5 * dx if clamp == "half" else 0.0)
    pos[:, 1:] = pos[:, :1] + np.cumsum(dx * t3, axis=1)
    pos[:2, -1] = 0.0                                                  # exact to ~1e-15 anyway
    d1 = np.zeros_like(t3)
    d1[2] = 1.0                                                        # normal = z
    directors = np.stack([d1, np.cross(t3, d1, axis=0), t3])           # rows d1, d2, d3
    rod = ea.CosseratRod.straight_rod(
        n_elem, pos[:, 0].copy(), np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 1.0]),
        n_elem * dx, r, 1.0 / area, youngs_modulus=E, shear_modulus=E / 3.0,
        position=pos, directors=directors)
    sim = _Sim()
    sim.append(rod)
    sim.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,),
                             constrained_director_idx=(0,))
    sim.constrain(rod).using(ea.GeneralConstraint, constrained_position_idx=(n_elem,),
                             translational_constraint_selector=np.array([True, True, True]))
    sim.dampen(rod).using(ea.AnalyticalLinearDamper, uniform_damping_constant=damping,
                          time_step=dt)
    sim.finalize()
    return sim, rod


def stable_dt(n_elem: int, clamp: str = "node", slenderness: float = SLENDERNESS) -> float:
    """Reference step in T: (r/2) min(dx, r) = min(axial-wave dx/c, shear-rotation
    sqrt(rho I/(G A)) / sqrt(3)).  For L/r = 200 (r^2/2 = 1.25e-5 T for every n_elem
    here) 1.44x was stable and 1.76x blew up at n_elem 15; 1.0x was stable and
    1.2x blew up at n_elem 120."""
    r = 1.0 / slenderness
    return 0.5 * r * min(element_length(n_elem, clamp), r)


def relax(n_elem: int, dt_factor: float, clamp: str = "node", t_max: float = T_MAX) -> tuple:
    """(rod, t, record): the rod damped to rest with PositionVerlet, the record holding the
    timing of the stepping loop alone (errors not yet filled in)."""
    dt = dt_factor * stable_dt(n_elem, clamp)
    sim, rod = build(n_elem, dt, clamp)
    stepper = ea.PositionVerlet()
    per_check = max(1, int(round(CHECK_T / dt)))
    max_steps = int(np.ceil(t_max / dt))
    t, steps, converged, change = np.float64(0.0), 0, False, np.inf
    prev = rod.position_collection.copy()
    t0 = time.perf_counter()
    while steps < max_steps:
        for _ in range(per_check):
            t = stepper.step(sim, t, dt)
        steps += per_check
        cur = rod.position_collection
        if not np.all(np.isfinite(cur)) or np.max(np.abs(cur)) > 10.0:
            break
        change = float(np.max(np.abs(cur - prev)))
        if change < TOL:
            converged = True
            break
        prev = cur.copy()
    wall = time.perf_counter() - t0
    rec = {"code": "pyelastica", "version": metadata.version("pyelastica"), "clamp": clamp,
           "n_elem": n_elem, "dt": dt, "dt_factor": dt_factor, "steps": steps, "t_end": float(t),
           "wall_s": wall, "us_per_step": 1e6 * wall / steps, "converged": converged,
           "last_change": change, "shape_error": None, "mu_error": None, "fy_error": None}
    return rod, t, rec


def run_case(n_elem: int, dt_factor: float, exact, curve, clamp: str = "node",
             t_max: float = T_MAX) -> dict:
    """Damp the rod to rest with PositionVerlet; timings and errors of one run."""
    rod, t, rec = relax(n_elem, dt_factor, clamp, t_max)
    pos = rod.position_collection
    if not np.all(np.isfinite(pos)) or np.max(np.abs(pos)) > 10.0:
        rec["status"] = "unstable"
        return rec
    rec["status"] = "ok" if rec["converged"] else "not converged"
    below = pos[1] <= 1.0 - EPS + 1e-12      # "half" clamp: node 0 lies above the clamp
    rec["shape_error"] = float(np.max(distance_to_curve(pos[:2, below].T, curve)))
    rod.compute_internal_forces_and_torques(t)
    n_tip = -rod.internal_forces[:2, -1]     # n of the last element = the pin's reaction on the tip
    n_clamp = rod.internal_forces[:2, 0]     # n of the first element
    fx, fy = float(n_tip[0]), float(n_tip[1])
    rec.update(fx=fx, fy=fy, mu_error=abs(fx / fy - exact.mu_c) / exact.mu_c,
               fy_error=abs(fy - exact.fy) / exact.fy,
               force_tip_minus_clamp=float(np.max(np.abs(n_tip - n_clamp))),
               max_axial_strain=float(np.max(np.abs(rod.sigma[2]))),
               max_abs_z=float(np.max(np.abs(pos[2]))))
    return rec


def extensibility_floor(exact) -> dict:
    """Errors of an exact inextensible elastica at the strain the extensible rod sees.

    The mean axial strain ~ -fy/EA shortens the strip; the inextensible solution at
    eps' = 1 - (1 - eps)/(1 - fy/EA), with forces in units of EI/L^2 (L the rest length),
    estimates the part of the error that no refinement removes."""
    e = 1.0 - exact.fy / (4.0 * SLENDERNESS**2)   # stretch e = 1 - fy/EA, EA = 4 L^2/r^2 EI/L^2
    eps_eff = 1.0 - (1.0 - EPS) / e
    p = solve_pinned(eps_eff)
    fy = p.fy / e**2                       # f scales with 1/(deformed length)^2
    x, y = p.shape(4001)
    shape = np.column_stack([x * e, y * e])
    return {"eps_eff": eps_eff,
            "shape_error": float(np.max(distance_to_curve(shape, np.column_stack(exact.shape(20001))))),
            "mu_error": abs(p.mu_c - exact.mu_c) / exact.mu_c, "fy_error": abs(fy - exact.fy) / exact.fy}


def warm_up() -> float:
    """numba's JIT compilation of the kernels (one step of a small rod); returns its wall time."""
    t0 = time.perf_counter()
    warm_sim, _ = build(15, 1e-6)
    ea.PositionVerlet().step(warm_sim, np.float64(0.0), np.float64(1e-6))
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="about a minute: n_elem 15, 30, one time step, node clamp only")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    exact = solve_pinned(EPS)
    curve = np.column_stack(exact.shape(20001))
    if args.quick:
        cases = [("node", n, 1.0) for n in (15, 30)]
    else:
        cases = [("node", n, f) for n in (15, 30, 60, 120) for f in (1.0, 0.5)]
        cases += [("half", n, 1.0) for n in (15, 30, 60, 120)]

    print(f"numba warm-up {warm_up():.1f} s (not timed)", flush=True)

    records = []
    for clamp, n, f in cases:
        rec = run_case(n, f, exact, curve, clamp)
        records.append(rec)
        print(f"  clamp={clamp} n_elem={n:4d} dt={rec['dt']:.3g} -> {rec['status']}, "
              f"{rec['wall_s']:.1f} s", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(records, indent=1) + "\n")

    floor = extensibility_floor(exact)
    ver = metadata.version("pyelastica")
    print(f"\nPyElastica {ver}: clamped-pinned elastica, eps={EPS}, L/r={SLENDERNESS:g} "
          f"(EA={4 * SLENDERNESS**2:.3g}, GA={4 * SLENDERNESS**2 / 3:.3g} EI/L^2), damping {DAMPING:g}/T")
    print(f"exact: fx={exact.fx:.6f} fy={exact.fy:.6f} mu_c={exact.mu_c:.6f} [EI/L^2]; "
          f"units L, EI/L^2, T = L^2 sqrt(rho A/EI)")
    print(f"extensibility floor (estimate): shape {floor['shape_error']:.1e} L, "
          f"mu {floor['mu_error']:.1e}, fy {floor['fy_error']:.1e} (relative)")
    hdr = (f"{'clamp':>5} {'n_elem':>6} {'dt [T]':>9} {'steps':>7} {'t_end':>5} {'wall_s':>6} "
           f"{'us/step':>7} {'shape_err':>9} {'mu_err':>9} {'fy_err':>9}  status")
    print(hdr)
    print("-" * len(hdr))

    def f9(v):
        return f"{v:9.2e}" if v is not None else f"{'-':>9}"

    for r in records:
        print(f"{r['clamp']:>5} {r['n_elem']:6d} {r['dt']:9.3e} {r['steps']:7d} {r['t_end']:5.2f} "
              f"{r['wall_s']:6.2f} {r['us_per_step']:7.1f} {f9(r['shape_error'])} {f9(r['mu_error'])} "
              f"{f9(r['fy_error'])}  {r['status']}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
