# Elastica theory of a strip clamped at the top and pinned (by static friction)
# at its tip on a flat substrate -- the paper (slip-morphology.tex),
# main text "Phase boundaries" and SM "Detailed derivation of Eq. (3)".
#
# Nondimensional variables: tau = s/L in [0, 1] (s from the clamp), f = F L^2/(EI).
#   shape equation (SM, first line):  theta'' = -f_x cos(theta) - f_y sin(theta)
#   boundary conditions:              theta(0) = 0,  theta'(1) = 0
#   pinned-tip constraints:           int_0^1 sin(theta) = 0,  int_0^1 cos(theta) = 1 - eps_y
#   unit tangent t = (sin theta, -cos theta): clamp at (0, 1 - eps_y), tip at (0, 0).
# Linear theory (|theta| << 1): theta(tau) = (f_x/f_y){tan(sqrt f_y) sin(sqrt f_y tau)
#   + cos(sqrt f_y tau) - 1} (SM "sol0"), tan(sqrt f_y) = sqrt f_y, and Eq. (3):
#   mu_c = f_x/f_y = sqrt(4 eps_y / f_y) ~= 0.4451 sqrt(eps_y).
# Areal contact (main text): once |theta(1)| reaches pi/2 the tip lies flat on the
#   substrate; the semicircle estimate gives eps_max ~= 1 - 2/pi ~= 0.363.
# Sign convention: we take the branch buckling towards +x (theta'(0) > 0); then
#   f_x > 0, f_y > 0 and theta(1) < 0, i.e. the paper's "theta(L) = pi/2" is our
#   theta_tip = -pi/2 (mirror image).
from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc


def _bisect(fun, lo, hi, steps: int = 60, bracket: bool = False):
    """Elementwise root of an increasing fun between lo (fun < 0) and hi (fun > 0), or with
    bracket its last (lo, hi)."""
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        up = fun(mid) > 0.0
        lo, hi = np.where(up, lo, mid), np.where(up, mid, hi)
    return (lo, hi) if bracket else 0.5 * (lo + hi)


# ---------------------------------------------------------------- linear theory
#: root of tan(q) = q in (pi, 3 pi/2): q = sqrt(f_y) of the linear theory (~4.4934)
LINEAR_SQRT_FY = float(_bisect(lambda q: np.tan(q) - q, np.pi, 1.5 * np.pi))   # increasing there
#: semicircle estimate of the areal-contact strain, 1 - 2/pi (main text)
EPS_MAX_SEMICIRCLE = 1.0 - 2.0 / np.pi


def linear_fy() -> float:
    """Linear-theory normal force f_y = F_y L^2/EI = LINEAR_SQRT_FY**2 (~20.19)."""
    return LINEAR_SQRT_FY**2


def linear_mu_c(eps_y):
    """Eq. (3): mu_c = f_x/f_y = sqrt(4 eps_y/f_y) ~= 0.4451 sqrt(eps_y) (array-friendly)."""
    return np.sqrt(4.0 * np.asarray(eps_y, dtype=float) / linear_fy())


def linear_theta(tau, eps_y):
    """Linear-theory angle theta(tau) [rad] (SM Eq. sol0), tau = s/L, with f_x/f_y = mu_c."""
    q, tau = LINEAR_SQRT_FY, np.asarray(tau, dtype=float)
    return linear_mu_c(eps_y) * (np.tan(q) * np.sin(q * tau) + np.cos(q * tau) - 1.0)


# ------------------------------------------------------------------ exact theory
_RTOL, _ATOL = 1e-11, 1e-13


def _rhs(tau, u, fx, fy):
    # u = (theta, theta', int sin theta, int (1 - cos theta), int theta'^2/2)
    th, k = u[0], u[1]
    return [k, -fx * np.cos(th) - fy * np.sin(th), np.sin(th), 2.0 * np.sin(0.5 * th) ** 2, 0.5 * k * k]


def _shoot(kappa0, fx, fy, dense=False):
    """Integrate the shape equation from the clamp (tau=0) to the tip (tau=1)."""
    from scipy.integrate import solve_ivp             # here: the closed forms need only special
    return solve_ivp(_rhs, (0.0, 1.0), [0.0, kappa0, 0.0, 0.0, 0.0], args=(fx, fy),
                     method="DOP853", rtol=_RTOL, atol=_ATOL, dense_output=dense)


def _residual(p, eps):
    th, k, sx, oc, _ = _shoot(*p).y[:, -1]
    a = np.sqrt(eps)  # theta ~ sqrt(eps): scale residuals to O(1)
    return [k / a, sx / a, (oc - eps) / eps]


def _linear_guess(eps):
    mu = float(linear_mu_c(eps))
    return np.array([mu * LINEAR_SQRT_FY * np.tan(LINEAR_SQRT_FY), mu * linear_fy(), linear_fy()])


def _newton(eps, guess):
    """Solve (theta'(0), f_x, f_y) at strain eps from guess; None if it fails."""
    from scipy.optimize import fsolve
    with warnings.catch_warnings():  # a failed try falls back to continuation
        warnings.simplefilter("ignore", RuntimeWarning)
        p = fsolve(_residual, guess, args=(eps,), xtol=1e-13)
    ok = np.max(np.abs(_residual(p, eps))) < 1e-8 and np.all(p > 0)
    return p if ok else None


def _solve_params(eps, guess=None):
    p = _newton(eps, _linear_guess(eps) if guess is None else guess)
    if p is None:  # fallback: continuation from small strain in small steps
        p = _linear_guess(1e-3)
        for e in np.linspace(1e-3, eps, max(2, int(np.ceil(eps / 0.005)) + 1))[1:]:
            p = _newton(e, p)
            if p is None:
                raise RuntimeError(f"pinned elastica did not converge at eps_y={e:.6g}")
    return p


@dataclass(frozen=True)
class PinnedElastica:
    """Exact clamped-pinned elastica at vertical strain eps_y = 1 - y0/L.

    fx, fy: tip (substrate) forces in units EI/L^2; kappa0 = theta'(0) and the
    tip angle theta_tip = theta(1) [rad]; lengths in units of L.
    """

    eps_y: float
    fx: float
    fy: float
    kappa0: float
    theta_tip: float

    @property
    def mu_c(self) -> float:
        """Critical static friction coefficient f_x/f_y (Eq. 3, exact)."""
        return self.fx / self.fy

    @cached_property
    def _sol(self):
        return _shoot(self.kappa0, self.fx, self.fy, dense=True).sol

    def theta(self, tau):
        """Tangent angle theta(tau) [rad], tau = s/L in [0, 1] from the clamp."""
        return self._sol(np.asarray(tau, dtype=float))[0]

    def kappa(self, tau):
        """Curvature theta'(tau) in units 1/L."""
        return self._sol(np.asarray(tau, dtype=float))[1]

    @property
    def energy(self) -> float:
        """Bending energy int_0^1 theta'^2/2 dtau, in units EI/L."""
        return float(self._sol(1.0)[4])

    def shape(self, n: int = 2001):
        """Centreline (x, y) in units of L, n points ordered from the tip (0, 0) to the clamp."""
        tau = np.linspace(1.0, 0.0, n)
        u = self._sol(tau)
        return u[2], 1.0 - self.eps_y - tau + u[3]


def _make(eps, p):
    th_tip = float(_shoot(*p).y[0, -1])
    return PinnedElastica(float(eps), float(p[1]), float(p[2]), float(p[0]), th_tip)


@lru_cache(maxsize=None)
def eps_areal_contact() -> float:
    """Strain at which the tip angle reaches |theta(1)| = pi/2 (areal contact begins): in the
    closed form below, theta(1) = -a - beta = -pi/2 with the amplitude a = 2 asin(k)."""
    k = _bisect(lambda k: 2.0 * np.arcsin(k) + _beta(k) - 0.5 * np.pi, np.array(1e-9), np.array(0.9))
    return float(_strain(k)[0])


def _check_eps(eps):
    if not 0.0 < eps < eps_areal_contact():
        raise ValueError(f"eps_y={eps!r} outside (0, eps_areal_contact()={eps_areal_contact():.6f}): "
                         "no pinned elastica (straight strip, or areal contact with the substrate)")


def solve_pinned(eps_y: float) -> PinnedElastica:
    """Exact pinned elastica at strain 0 < eps_y < eps_areal_contact() (ValueError otherwise)."""
    eps = float(eps_y)
    _check_eps(eps)
    return _make(eps, _solve_params(eps))


def mu_c_curve(eps_values):
    """Exact mu_c = f_x/f_y for an array of strains (same shape), in closed form (below).

    0 at eps_y = 0 (straight strip), NaN for eps_y < 0 or eps_y >= eps_areal_contact().
    """
    eps = np.asarray(eps_values, dtype=float)
    out = np.where(eps == 0.0, 0.0, np.nan)
    inside = (eps > 0.0) & (eps < eps_areal_contact())
    target = eps[inside]
    k = _bisect(lambda k: _strain(k)[0] - target, np.full(target.shape, 1e-9), np.full(target.shape, 0.9))
    out[inside] = np.tan(_strain(k)[1])
    return out


# The pinned elastica in closed form. With beta = atan(f_x / f_y) and psi = theta + beta the
# shape equation is a pendulum, psi'' = -F sin(psi), F = |f|; the moment-free tip is a turning
# point, and the branch rises from psi(0) = beta to the amplitude a and falls to psi(1) = -a:
# sin(psi / 2) = k sn(u, k), k = sin(a / 2), u = sqrt(F) tau + u0 running from
# u0 = F(phi0, k) (sin phi0 = sin(beta / 2) / k) to 3K(k), so sqrt(F) = 3K - u0. Over it
# int cos(psi) du = [2 E(am u, k) - u] and int sin(psi) du = 2k [-cn u] (Byrd & Friedman
# 1971), and the pinned tip's int sin(theta) = 0, int cos(theta) = 1 - eps_y give
# tan(beta) = I_s / I_c and eps_y = 1 - (I_c cos(beta) + I_s sin(beta)) / sqrt(F).
def _pendulum(beta, k):
    """(I_c, I_s, sqrt(F)): int cos(psi) du and int sin(psi) du over the branch, and its length in u."""
    m = k * k
    phi0 = np.arcsin(np.clip(np.sin(0.5 * beta) / k, -1.0, 1.0))
    u0 = ellipkinc(phi0, m)
    i_c = 6.0 * ellipe(m) - 3.0 * ellipk(m) - 2.0 * ellipeinc(phi0, m) + u0
    return i_c, 2.0 * k * np.cos(phi0), 3.0 * ellipk(m) - u0


def _beta(k):
    """The force angle beta(k) in (0, 2 asin k) at which int sin(theta) = 0: bisection to a
    bracket of 2^-8 of the range, then secant steps from its ends (the gap is smooth there)."""
    def gap(b):
        i_c, i_s, _ = _pendulum(b, k)
        return b - np.arctan2(i_s, i_c)
    lo, hi = _bisect(gap, np.zeros_like(k), 2.0 * np.arcsin(k), steps=8, bracket=True)
    g_lo, g_hi = gap(lo), gap(hi)
    for _ in range(4):
        b = hi - g_hi * (hi - lo) / np.where(g_hi != g_lo, g_hi - g_lo, np.inf)
        lo, g_lo, hi, g_hi = hi, g_hi, b, gap(b)
    return hi


def _strain(k):
    """(eps_y, beta) of the branch of modulus k."""
    beta = _beta(k)
    i_c, i_s, root_f = _pendulum(beta, k)
    return 1.0 - (i_c * np.cos(beta) + i_s * np.sin(beta)) / root_f, beta


def distance_to_curve(points_xy, curve_xy):
    """Least Euclidean distance from each point (K, 2) to the polyline curve (M, 2).

    Point-to-segment distances, vectorised (chunked over points); returns shape (K,).
    """
    P = np.atleast_2d(np.asarray(points_xy, dtype=float))
    C = np.atleast_2d(np.asarray(curve_xy, dtype=float))
    if len(C) == 1:
        return np.linalg.norm(P - C[0], axis=1)
    A, D = C[:-1], np.diff(C, axis=0)
    dd = np.einsum("ij,ij->i", D, D)
    dd_safe = np.where(dd > 0.0, dd, 1.0)
    out = np.empty(len(P))
    chunk = max(1, 2_000_000 // len(A))
    for j in range(0, len(P), chunk):
        R = P[j:j + chunk, None, :] - A[None]  # (k, M-1, 2)
        t = np.clip(np.einsum("kmi,mi->km", R, D) / dd_safe, 0.0, 1.0) * (dd > 0.0)
        out[j:j + chunk] = np.sqrt(np.min(np.sum((R - t[..., None] * D) ** 2, axis=-1), axis=1))
    return out


# ------------------------------------------------------- the sliding tip (Fig. 4(c))
def _sliding_residual(p, eps, mu):
    th, k, sx, oc, _ = _shoot(p[0], mu * p[1], p[1]).y[:, -1]
    return [k / np.sqrt(eps), (oc - eps) / eps]


def eps_slip(mu: float) -> float:
    """The strain at which the pinned tip reaches the friction threshold, mu_c(eps) = mu
    (exact Eq. 3); NaN if mu_c stays below mu up to areal contact."""
    e_max = eps_areal_contact()
    top = solve_pinned(0.999 * e_max).mu_c
    if mu >= top:
        return float("nan")
    from scipy.optimize import brentq
    return float(brentq(lambda e: solve_pinned(e).mu_c - mu, 1e-6, 0.999 * e_max, xtol=1e-12))


def sliding_x_end(mu: float, eps_values) -> np.ndarray:
    """The slip distance |x_end| / L of the quasi-static push with the tip on the friction
    threshold: pinned (0) up to eps_slip(mu), then sliding with f_x = mu f_y (the elastica
    with a free tip position, theta'(1) = 0 and int (1 - cos theta) = eps_y; the tip at
    x = int sin theta), by continuation in eps_y. NaN past areal contact."""
    eps = np.asarray(eps_values, dtype=float)
    out = np.full(eps.shape, np.nan)
    e_star = eps_slip(mu)
    flat, res = eps.ravel(), out.reshape(-1)
    res[(flat >= 0.0) & ~(flat > e_star)] = 0.0          # pinned (everything if e_star is NaN)
    if np.isnan(e_star):
        return out
    from scipy.optimize import fsolve
    pin = solve_pinned(e_star)
    p = np.array([pin.kappa0, pin.fy])
    e_prev = e_star
    for i in np.argsort(flat):
        e = flat[i]
        if not e > e_star:
            continue
        for sub in np.linspace(e_prev, e, max(2, int(np.ceil((e - e_prev) / 0.005)) + 1))[1:]:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                p = fsolve(_sliding_residual, p, args=(sub, mu), xtol=1e-13)
        e_prev = e
        th = _shoot(p[0], mu * p[1], p[1]).y[:, -1]
        if np.max(np.abs(_sliding_residual(p, e, mu))) > 1e-8 or abs(th[0]) >= 0.5 * np.pi:
            break                                          # no sliding elastica (areal contact)
        res[i] = abs(th[2])
    return out
