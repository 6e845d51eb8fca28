"""The distance of two segments (capsule contact): the closest points p(s) = a0 + s (a1 - a0),
q(t) = b0 + t (b1 - b0), s, t in [0, 1] (Ericson, Real-Time Collision Detection, 5.1.9),
regularised so that the contact energy is smooth where the closest points are not unique:

    g^2 = min over [0, 1]^2 of  f(s, t) = |p(s) - q(t)|^2 + l^2 ((s - 1/2)^2 + (t - 1/2)^2).

f is a strictly convex quadratic in (s, t), so its minimiser is unique and moves continuously
with the beads, and by Danskin's theorem grad g^2 = grad f at the minimiser: 2 (1 - s) delta,
2 s delta, -2 (1 - t) delta, -2 t delta on a0, a1, b0, b1 (delta = p - q). Two parallel
overlapping segments touch at the middle of their overlap, not at an arbitrary end. The
regularisation lengthens g by at most l^2 / (4 g) (segments meeting at their ends), l = REG d.
"""
import taichi as ti

REG = 0.05
"""The regularisation length l over the contact diameter d: g exceeds the true distance by at
most l^2 / (4 d) = 0.06% of d at contact."""


def reg_squared(sigma: float) -> float:
    """l^2 of a contact diameter d = 2 sigma."""
    return (REG * 2.0 * sigma) ** 2


@ti.func
def closest(a0, a1, b0, b1, l2):
    """(s, t, delta, g^2) of the regularised closest points of [a0, a1] and [b0, b1] (l2 = l^2)."""
    A, B, r = a1 - a0, b1 - b0, a0 - b0
    aa, bb, c = A.dot(A) + l2, B.dot(B) + l2, A.dot(B)
    p, q = A.dot(r) - 0.5 * l2, B.dot(r) + 0.5 * l2      # grad f = 0: aa s - c t = -p, bb t - c s = q
    det = aa * bb - c * c                                 # > 0: strictly convex
    s, t = (c * q - bb * p) / det, (aa * q - c * p) / det
    if not (0.0 <= s <= 1.0 and 0.0 <= t <= 1.0):         # the minimum is on the boundary: the best
        best = 1e300                                      # of the four edges, each a 1D minimum
        s0, t0 = s, t
        for e in range(4):
            se, te = 0.0, 0.0
            if e < 2:
                se = ti.cast(e, ti.f64)
                te = ti.min(1.0, ti.max(0.0, (q + c * se) / bb))
            else:
                te = ti.cast(e - 2, ti.f64)
                se = ti.min(1.0, ti.max(0.0, (c * te - p) / aa))
            fe = (r + se * A - te * B).norm_sqr() + l2 * ((se - 0.5) ** 2 + (te - 0.5) ** 2)
            if fe < best:
                best, s0, t0 = fe, se, te
        s, t = s0, t0
    delta = r + s * A - t * B
    return s, t, delta, delta.norm_sqr() + l2 * ((s - 0.5) ** 2 + (t - 0.5) ** 2)


@ti.func
def closest_curvature(a0, a1, b0, b1, s, t, delta, l2):
    """The closest points' share of the Hessian of g^2 (the envelope theorem: grad^2 g^2 =
    grad^2_xx f - M H^-1 M^T at the minimiser, M = d grad_x f / d(s, t), H = grad^2_(s, t) f, over
    the parameters inside (0, 1); one at the end of its range does not move). Returns
    (w1, h1, w2, h2) with M H^-1 M^T / 2 = h1 w1 w1^T + h2 w2 w2^T (the LDL^T of H / 2 = [[aa, -c],
    [-c, bb]]), w1, w2 4 x D in the beads' order a0, b0, a1, b1. With the bead weights v = (1 - s,
    t - 1, s, -t), dv/ds = (-1, 0, 1, 0), dv/dt = (0, 1, 0, -1): row q of M_s / 2 is dv_q/ds delta
    + v_q A, of M_t / 2 dv_q/dt delta - v_q B. Between nearly parallel segments h2 ~ 1 / (2 l^2):
    the closest points slide far as the segments tilt."""
    A, B = a1 - a0, b1 - b0
    aa, bb, c = A.dot(A) + l2, B.dot(B) + l2, A.dot(B)
    v = ti.Vector([1.0 - s, t - 1.0, s, -t])
    dv_s = ti.Vector([-1.0, 0.0, 1.0, 0.0])
    dv_t = ti.Vector([0.0, 1.0, 0.0, -1.0])
    m_s = ti.Matrix.rows([dv_s[q] * delta + v[q] * A for q in ti.static(range(4))])
    m_t = ti.Matrix.rows([dv_t[q] * delta - v[q] * B for q in ti.static(range(4))])
    free_s, free_t = 0.0 < s < 1.0, 0.0 < t < 1.0
    h1, h2 = 0.0, 0.0
    w2 = m_t
    if free_s and free_t:
        h1, h2 = 1.0 / aa, aa / (aa * bb - c * c)
        w2 = m_t + (c / aa) * m_s
    elif free_s:
        h1 = 1.0 / aa
    elif free_t:
        h2 = 1.0 / bb
    return m_s, h1, w2, h2
