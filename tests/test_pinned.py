"""The planar pinned shape at (eps_y, mu) = (0.10, 1.0), the paper's Fig. 4(a), against the
exact clamped-pinned elastica theta'' = -f_x cos theta - f_y sin theta, theta(0) = 0,
theta'(1) = 0, int sin theta = 0, int cos theta = 1 - eps (taichirod.theory).

To stay within seconds, the runs do not push from eps_y = 0 with dt = 1e-7 (1e8 steps):
they start from the linear-theory shape at the final clamp height (rod.initial = buckled),
settle with the tip held, then relax under the real friction law with dt = 2e-7, which is
below the AB2 bound (2.1e-7). The tip must then stay put (P) under mu = 1.
"""
import pytest

from taichirod.compare import compare_pinned
from taichirod.runner import build_simulation
from taichirod.scene import load_scene
from taichirod.theory import linear_fy

SCENE = "scenes/pinned.toml"


def relaxed_pinned(N, eps=0.10, settle=0.02, wait_factor=0.1):
    sets = [f"rod.N={N}", "rod.initial=buckled", f"protocol.eps_start={eps}",
            f"protocol.eps_max={eps}", f"protocol.settle={settle}",
            f"protocol.wait_factor={wait_factor}", "integrator.dt=2e-7"]
    sim = build_simulation(load_scene(SCENE, sets))
    snap = sim.run()
    return snap, compare_pinned(snap.x[0], snap.substrate[0].sum(axis=0), sim.model.EI)


@pytest.fixture(scope="module")
def pinned30():
    return relaxed_pinned(30)


@pytest.fixture(scope="module")
def pinned60():
    # L doubles at fixed b0, so the slowest bending mode relaxes 16x slower
    return relaxed_pinned(60, settle=0.1, wait_factor=0.4)


def test_pinned_shape_n30_matches_elastica(pinned30):
    snap, c = pinned30
    assert snap.states == ["P"]
    assert c.shape_error <= 0.01          # largest distance <= 1% of L
    assert c.mu_error <= 0.03             # f_x / f_y within 3%
    assert c.fy_error <= 0.05             # f_y within 5%


def test_pinned_n60_at_least_as_accurate(pinned30, pinned60):
    # The clamp acts at bead N-2 with a vertical bond above it: an O(b0/L) offset of the
    # effective clamp, so the errors fall about 2x from N = 30 to N = 60 (first order).
    snap, c60 = pinned60
    _, c30 = pinned30
    assert snap.states == ["P"]
    assert c60.shape_error <= c30.shape_error
    assert c60.mu_error <= c30.mu_error
    assert c60.fy_error <= c30.fy_error
    assert c60.fy_error < 0.7 * c30.fy_error          # it converges, not just stays level


def test_onset_load_approaches_euler_value(pinned30):
    # First buckling of the clamped-pinned strip: f_y -> q^2 = 20.19, tan q = q, as eps -> 0.
    # At small strain the chain's f_y must lie near 20.19 and below its value at eps = 0.1,
    # as the exact elastica's f_y(eps) ~ 20.19 + 7.6 eps grows.
    snap, c_small = relaxed_pinned(30, eps=0.03)
    _, c10 = pinned30
    assert snap.states == ["P"]
    assert c_small.eps_real < 0.02
    assert c_small.fy == pytest.approx(linear_fy(), rel=0.06)
    assert c_small.fy_error <= 0.05
    assert c_small.fy < c10.fy
