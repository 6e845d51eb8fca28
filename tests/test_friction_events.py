"""Friction events located by the implicit integrator (integrators/friction_events.py): the
instant a stuck bead starts to slip under a load that grows in time, against its closed form,
and the phase diagram's states and tips where the step control at tol 1e-5 missed AB2's."""
import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from taichirod.model import paper_model
from taichirod.protocols import Protocol, Segment
from taichirod.simulation import Simulation
from taichirod.studies.phase_diagram import STEP_CONTROL
from taichirod.studies.pushes import push_sweep

ROOT = Path(__file__).resolve().parents[1]
AB2 = ROOT / "benchmarks" / "results" / "kinetic_friction_ab2.json"


@dataclass(frozen=True, eq=False)
class Held(Protocol):
    """The clamp protocol's segments, run from the given positions [R, N, D]."""

    positions: np.ndarray = None

    def start(self, state) -> None:
        state.set_positions(self.positions)


def lj_normal(y, eps, sig):
    """SM Eq. 8: N(y) = -dU_LJ/dy = eps sigma^12 / y^13 (12 - 6 y^6 / sigma^6)."""
    return eps * (sig / y) ** 6 * (12.0 * (sig / y) ** 6 - 6.0) / y


def test_slip_starts_when_the_load_reaches_mu_n():
    # One free bead (N = 3: bead 0, under the clamp pair 1, 2) stuck at x = 0 on the substrate,
    # bond 0-1 vertical, bond 1-2 tilted by phi. The clamp is pulled up at v: bead 0 follows it
    # on its stiff bond, so its normal force N(y0) falls, while the in-plane load stays the
    # bending force of the vertex at bead 1 (SM Eq. 5): T~ = k_b phi / |d| along x, |d| = y1 - y0
    # (beta = phi between the unit bonds, and the force on the end bead is k_b beta / sin(beta)
    # (u_c - cos(beta) u_a) / |d|). Bead 0 moves up at v, so gamma v = k_st (|d| - b0) + N(y0)
    # (SM Eqs. 1, 2; its start from rest relaxes in ~gamma / k_st ~ 2e-6, and its speed differs
    # from v by d|d|/dt = -(dN/dt) / k_st ~ 2e-3 v, which moves |d| by ~5e-9). It starts to slip (SM Eq. 9) where k_b phi / |d| = mu N(y0): closed form
    # but for this one root in y0; the instant is t* = (y1* - y1(0)) / v.
    event_tol, phi, v, y0 = 1e-6, 1.8e-4, 1.0, 0.2
    model = paper_model(N=3, mu=(1.0,), self_contact=False)
    eps, sig, b0, k_st, k_b, mu = model.eps_LJ, model.sigma, model.b0, model.k_st, model.k_b, model.mu[0]
    d0 = b0 - lj_normal(y0, eps, sig) / k_st                 # at rest: the bond holds N(y0)
    x = np.array([[0.0, y0], [0.0, y0 + d0], [b0 * np.sin(phi), y0 + d0 + b0 * np.cos(phi)]])

    def bond(y):                                             # |d| of the bead moving up at v
        return b0 + (model.gamma * v - lj_normal(y, eps, sig)) / k_st

    y_star = brentq(lambda y: k_b * phi / bond(y) - mu * lj_normal(y, eps, sig), y0, model.y_c * 0.999,
                    xtol=1e-15)
    t_star = (y_star + bond(y_star) - x[1, 1]) / v
    assert 0.003 < t_star < 0.017                            # inside the run, well after its start
    segments = (Segment(0.02, v, "pull", True),)
    sim = Simulation(model, Held(segments, "pull", positions=x[None]),
                     integrator_options={"event_tol": event_tol, "dt_cap": 1e-3})
    snap = sim.run()
    stats = sim.integrator.stats()
    assert stats["events"] == [1] and snap.x[0, 0, 0] != 0.0     # it slipped, once
    assert abs(stats["last_event_t"][0] - t_star) <= event_tol
    # Bracketed (friction_events: the attempt that switched is the upper end), the instant is
    # found in a few attempts: 5 here, where approaching it from the accepted state alone took 9
    # (and ~80 a switch on the push diagram's rows, its interpolated instant 4x short).
    assert stats["event_steps"][0] <= 6


@pytest.mark.parametrize("case", ["mu0.325_none_to0.35",
                                  pytest.param("mu0.30_v5_to0.30", marks=pytest.mark.slow),
                                  pytest.param("mu0.40_v5_to0.35", marks=pytest.mark.slow)])
def test_located_switches_give_ab2s_states_where_tol_1e5_did_not(case):
    # The paper's push (N = 30, d_eps = 0.025, t_wait = 2 t_push; v_th = 5 u where named) on
    # pushes where the old control at tol 1e-5 slipped to another state than AB2 at dt = 1e-7
    # (the row mu = 0.325 to PS where AB2 goes CS; with v_th, mu = 0.30 and 0.40 to CS where AB2
    # holds P or PS): AB2's rows as its benchmark stored them (bench_kinetic_friction.py). The
    # phase diagram's control (tol 1e-5, switches located within 1e-6) gives AB2's state at every
    # record and its tip within 2e-4 L.
    data = json.loads(AB2.read_text())
    mu, eps_max, d_eps, v_th = data["cases"][case]
    ab2 = data["runs"][f"{case}-ab2"]["rows"]
    rows, _, _ = push_sweep(tuple(mu), eps_max=eps_max, d_eps=d_eps, integrator_options=STEP_CONTROL,
                            **({} if v_th is None else {"v_th": v_th}))
    assert [r["state"] for r in rows] == [r["state"] for r in ab2]
    assert max(abs(a["x_end_over_L"] - b["x_end_over_L"]) for a, b in zip(rows, ab2)) < 2e-4


def test_tips_stay_where_ab2_keeps_them_after_the_clamp_stops_and_starts():
    # The push diagram's rows mu = 0.35 and 0.40 (N = 30, d_eps = 0.025, t_wait = 2 t_push) to
    # eps_y = 0.40, against AB2 at dt = 2e-7 (benchmarks/data/phase_ab2_c.csv, from
    # benchmarks/phase_reference.py): the tip creeps forward by < 4e-4 L. Stepping across the
    # transient at each change of the clamp's speed, the control at tol 1e-5 picked another
    # friction set there (the set depends on the path), and the tips slid back by 0.03-0.04 L;
    # the step now restarts at each leg (BackwardEuler.advance). States and x_end within 2e-4 L.
    ab2 = {}
    for r in csv.DictReader(open(ROOT / "benchmarks" / "data" / "phase_ab2_c.csv")):
        ab2[(round(float(r["mu"]), 4), round(float(r["eps_y"]), 4))] = (r["state"], float(r["x_end"]) / 14.0)
    rows, model, _ = push_sweep((0.35, 0.40), eps_max=0.40, d_eps=0.025, integrator_options=STEP_CONTROL)
    assert model.L == 14.0
    for r in rows:
        state, x_end = ab2[(round(r["mu"], 4), round(r["eps_y"], 4))]
        assert r["state"] == state
        assert abs(r["x_end_over_L"] - x_end) < 2e-4, (r["mu"], r["eps_y"], r["x_end_over_L"], x_end)
