"""Tests of taichirod.theory against the paper's equations (slip-morphology.tex).

Notation as in the module: tau = s/L from the clamp, f = F L^2/EI, tangent (sin th, -cos th).
"""
import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, simpson, trapezoid

from taichirod import theory as T


def test_linear_root_and_coefficient():
    # Main text / SM: tan(sqrt f_y) = sqrt f_y, sqrt f_y ~= 4.4934, f_y ~= 20.19;
    # Eq. (3): mu_c = sqrt(4 eps/f_y) = (2/sqrt f_y) sqrt(eps) ~= 0.4451 sqrt(eps).
    q = T.LINEAR_SQRT_FY
    assert np.pi < q < 1.5 * np.pi
    assert abs(np.tan(q) - q) < 1e-9
    assert round(q, 4) == 4.4934
    assert round(T.linear_fy(), 2) == 20.19
    assert round(2.0 / q, 4) == 0.4451
    eps = np.array([1e-3, 0.01, 0.1])
    np.testing.assert_allclose(T.linear_mu_c(eps), 2.0 / q * np.sqrt(eps), rtol=1e-14)
    assert T.EPS_MAX_SEMICIRCLE == pytest.approx(0.363, abs=5e-4)


def test_linear_theta_satisfies_linearised_problem():
    # SM Eq. (sol0) solves theta'' = -f_x - f_y theta, theta(0)=0, theta'(1)=0, int theta = 0,
    # and (1/2) int theta^2 = eps (SM y-constraint, which gives Eq. 3).
    eps, tau = 0.01, np.linspace(0.0, 1.0, 20001)
    th, h = T.linear_theta(tau, eps), tau[1]
    fy = T.linear_fy()
    fx = fy * T.linear_mu_c(eps)
    assert th[0] == pytest.approx(0.0, abs=1e-15)
    assert (3 * th[-1] - 4 * th[-2] + th[-3]) / (2 * h) == pytest.approx(0.0, abs=1e-6)
    d2 = (th[2:] - 2 * th[1:-1] + th[:-2]) / h**2
    assert np.max(np.abs(d2 + fx + fy * th[1:-1])) < 1e-5
    assert trapezoid(th, tau) == pytest.approx(0.0, abs=1e-9)
    assert 0.5 * trapezoid(th**2, tau) == pytest.approx(eps, rel=1e-7)


@pytest.mark.parametrize("eps", [1e-4, 0.1, 0.3])
def test_exact_solution_satisfies_equations(eps):
    # Shape equation theta'' = -f_x cos th - f_y sin th, theta(0)=0, theta'(1)=0,
    # int_0^1 sin th = 0 (x(L)=0), int_0^1 cos th = 1 - eps (y(L)=0); checked with
    # finite differences and the trapezoid rule, independently of the ODE solver.
    el = T.solve_pinned(eps)
    assert el.kappa0 > 0 and el.fx > 0 and el.fy > 0 and el.eps_y == eps
    n = 20001
    tau = np.linspace(0.0, 1.0, n)
    th, h = el.theta(tau), tau[1]
    assert th[0] == 0.0
    assert el.theta(1.0) == pytest.approx(el.theta_tip, abs=1e-12)
    assert (3 * th[-1] - 4 * th[-2] + th[-3]) / (2 * h) == pytest.approx(0.0, abs=1e-6)
    d2 = (th[2:] - 2 * th[1:-1] + th[:-2]) / h**2
    assert np.max(np.abs(d2 + el.fx * np.cos(th[1:-1]) + el.fy * np.sin(th[1:-1]))) < 1e-5
    a = np.sqrt(eps)
    assert abs(trapezoid(np.sin(th), tau)) < 1e-7 * a
    assert trapezoid(1.0 - np.cos(th), tau) == pytest.approx(eps, rel=1e-7)
    # shape(): tip first at (0,0), clamp last at (0, 1-eps), unit speed, agrees with the
    # trapezoid reconstruction r(tau) = (0, 1-eps) + int_0^tau (sin th, -cos th).
    x, y = el.shape(n)
    assert abs(x[0]) < 1e-9 and abs(y[0]) < 1e-9
    assert abs(x[-1]) < 1e-15 and y[-1] == pytest.approx(1.0 - eps, abs=1e-15)
    assert np.sum(np.hypot(np.diff(x), np.diff(y))) == pytest.approx(1.0, abs=1e-8)
    xr = cumulative_trapezoid(np.sin(th), tau, initial=0.0)
    yr = 1.0 - eps - cumulative_trapezoid(np.cos(th), tau, initial=0.0)
    assert np.max(np.hypot(xr - x[::-1], yr - y[::-1])) < 1e-8
    assert np.min(y) > -1e-9  # never below the substrate


def test_small_strain_limit():
    # Eq. (3): f_y -> LINEAR_SQRT_FY^2 ~= 20.19 and mu_c/sqrt(eps) -> 0.4451 as eps -> 0;
    # the errors are O(eps), so they shrink ~10x per decade.
    errs = []
    for eps in (1e-2, 1e-3, 1e-4):
        el = T.solve_pinned(eps)
        errs.append((abs(el.fy - T.linear_fy()), abs(el.mu_c / np.sqrt(eps) - 2 / T.LINEAR_SQRT_FY)))
    errs = np.array(errs)
    assert np.all(errs[1:] < 0.15 * errs[:-1])
    assert errs[-1, 0] < 1e-3 and errs[-1, 1] < 1e-4
    assert T.solve_pinned(1e-4).fy == pytest.approx(20.19, abs=5e-3)
    assert T.solve_pinned(1e-4).mu_c / 1e-2 == pytest.approx(0.4451, abs=1e-4)


@pytest.mark.parametrize("eps", [1e-4, 1e-3, 1e-2])
def test_exact_vs_linear_shape(eps):
    # SM Eq. (sol0) is the leading order: theta_exact - theta_lin = O(eps^{3/2}) while
    # theta = O(eps^{1/2}) (found: max|diff| ~= 0.57 eps^{3/2}); same for the centreline.
    el = T.solve_pinned(eps)
    tau = np.linspace(0.0, 1.0, 4001)
    th_lin = T.linear_theta(tau, eps)
    assert np.max(np.abs(el.theta(tau) - th_lin)) < 1.0 * eps**1.5
    assert np.max(np.abs(th_lin)) > 2.0 * np.sqrt(eps)  # the comparison is not trivial
    xl = cumulative_trapezoid(np.sin(th_lin), tau, initial=0.0)
    yl = 1.0 - eps - cumulative_trapezoid(np.cos(th_lin), tau, initial=0.0)
    exact = np.column_stack(el.shape(4001))
    assert np.max(T.distance_to_curve(np.column_stack([xl, yl]), exact)) < 1.0 * eps**1.5


def test_energy_equals_work_of_clamp():
    # Virtual work: the tip does not move, the clamp moves down by L d(eps) against F_y, so
    # dE/d eps = f_y with E = int_0^1 theta'^2/2 dtau (units EI/L), and E(eps) = int_0^eps f_y.
    for eps in (0.05, 0.2, 0.3):
        h = 1e-3
        el = T.solve_pinned(eps)
        tau = np.linspace(0.0, 1.0, 20001)
        assert el.energy == pytest.approx(trapezoid(0.5 * el.kappa(tau) ** 2, tau), rel=1e-7)
        dE = (T.solve_pinned(eps + h).energy - T.solve_pinned(eps - h).energy) / (2 * h)
        assert dE == pytest.approx(el.fy, rel=1e-5)
    e_grid = np.linspace(0.0, 0.2, 21)
    fy = np.array([T.linear_fy()] + [T.solve_pinned(e).fy for e in e_grid[1:]])
    assert simpson(fy, x=e_grid) == pytest.approx(T.solve_pinned(0.2).energy, rel=1e-6)


def test_areal_contact_limit():
    # Main text: areal contact once |theta(L)| = pi/2 (our branch: theta_tip = -pi/2);
    # semicircle estimate eps_max ~= 1 - 2/pi ~= 0.363.  Found: eps_areal_contact() ~= 0.33029,
    # mu_c there ~= 0.3564 (linear Eq. 3 would give 0.2558).
    ea = T.eps_areal_contact()
    # independent secant root of theta_tip(eps) + pi/2 from two pinned solutions just below
    e1, e2 = ea - 2e-4, ea - 1e-4
    g1, g2 = (T.solve_pinned(e).theta_tip + np.pi / 2 for e in (e1, e2))
    assert g1 > g2 > 0
    assert e2 - g2 * (e2 - e1) / (g2 - g1) == pytest.approx(ea, abs=1e-6)
    assert 0.8 * T.EPS_MAX_SEMICIRCLE < ea < T.EPS_MAX_SEMICIRCLE
    # theta_tip decreases monotonically towards -pi/2 below the limit
    tips = [T.solve_pinned(e).theta_tip for e in np.linspace(0.01, ea - 1e-6, 8)]
    assert np.all(np.diff(tips) < 0) and tips[-1] > -np.pi / 2
    for bad in (0.0, -0.1, ea, ea + 1e-3, 0.5):
        with pytest.raises(ValueError):
            T.solve_pinned(bad)


def test_mu_c_curve():
    # Exact mu_c(eps) = f_x/f_y: the closed form (elliptic integrals) agrees with the shooting
    # solves (solve_pinned, DOP853 at rtol 1e-11); 0 at eps=0, NaN
    # outside the pinned range; ~ Eq. (3) at small eps.
    ea = T.eps_areal_contact()
    eps = np.array([0.3, 0.0, 1e-4, 0.1, ea + 0.01, 0.2, -0.1, 0.05])
    m = T.mu_c_curve(eps)
    assert m.shape == eps.shape and m[1] == 0.0
    assert np.isnan(m[4]) and np.isnan(m[6])
    for e, mu in zip(eps, m):
        if 0 < e < ea:
            assert mu == pytest.approx(T.solve_pinned(e).mu_c, rel=1e-8)
    assert m[2] == pytest.approx(float(T.linear_mu_c(1e-4)), rel=1e-3)
    grid = T.mu_c_curve(np.linspace(0.01, ea - 1e-4, 12))
    assert np.all(np.diff(grid) > 0)


def test_distance_to_curve():
    # Point-to-segment distance, hand-made: segment (0,0)-(1,0) and an L-shaped polyline.
    seg = np.array([[0.0, 0.0], [1.0, 0.0]])
    pts = np.array([[0.5, 2.0], [-3.0, 4.0], [2.0, 0.0], [0.3, 0.0]])
    np.testing.assert_allclose(T.distance_to_curve(pts, seg), [2.0, 5.0, 1.0, 0.0], atol=1e-15)
    ell = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 1.0]])  # with a repeated vertex
    np.testing.assert_allclose(T.distance_to_curve([[2.0, 0.5], [0.5, 0.4], [1.5, -1.0]], ell),
                               [1.0, 0.4, np.sqrt(1.25)], atol=1e-15)
