"""Segment (capsule) self-contact, forces/capsules.py and forces/excluded_volume.py:
U = k_ex/2 sum_{j - i >= segment_gap} (g_ij - d)^2 Theta(d - g_ij), g_ij the regularised
closest distance of bonds i and j,

    g^2 = min_{s, t in [0, 1]} |p_i(s) - q_j(t)|^2 + l^2 ((s - 1/2)^2 + (t - 1/2)^2),  l = REG d,

checked against an independent minimisation, against the exact segment distance, against
F = -grad U, against the bead contact (SM Eq. 4) where the closest points are beads, and for
the pair list that must hold every pair in contact."""
import numpy as np
import pytest
import taichi as ti
from scipy.optimize import minimize

from helpers import Recorder, check_minus_gradient, probe
from shapes import crumpled
from taichirod.forces.capsules import REG, closest, closest_curvature
from taichirod.model import paper_model
from taichirod.observers.coiling import segment_distance
from taichirod.state import State


def regularised(a0, a1, b0, b1, l2):
    """(s, t, g^2) by bounded quasi-Newton from many starts: a reference independent of the
    closed-form edges of capsules.closest."""
    def f(st):
        s, t = st
        return np.sum((a0 + s * (a1 - a0) - b0 - t * (b1 - b0)) ** 2) + l2 * ((s - .5) ** 2 + (t - .5) ** 2)
    best = min((minimize(f, x0, bounds=[(0, 1), (0, 1)], method="L-BFGS-B", tol=1e-14)
                for x0 in [(.5, .5), (0, 0), (1, 1), (0, 1), (1, 0)]), key=lambda r: r.fun)
    return best.x[0], best.x[1], best.fun


@ti.func
def _point(a: ti.template(), k, e):
    """Point e (a0, a1, b0, b1) of segment pair k of the (pairs, 4, 3) array a."""
    return ti.Vector([a[k, e, 0], a[k, e, 1], a[k, e, 2]])


@ti.kernel
def _closest(a: ti.types.ndarray(), out: ti.types.ndarray(), l2: ti.f64):
    for k in range(a.shape[0]):
        A0, A1, B0, B1 = _point(a, k, 0), _point(a, k, 1), _point(a, k, 2), _point(a, k, 3)
        s, t, _d, g2 = closest(A0, A1, B0, B1, l2)
        out[k, 0], out[k, 1], out[k, 2] = s, t, g2


def segment_pairs(rng, n=60):
    """Random segment pairs in 3D: generic, near-parallel (overlapping and not), crossing,
    meeting end to end."""
    out = []
    for k in range(n):
        a0, a1 = rng.normal(size=3), rng.normal(size=3)
        if k % 4 == 0:                      # near-parallel, offset by ~0.1
            b0 = a0 + 0.1 * rng.normal(size=3) + rng.uniform(-1, 1) * (a1 - a0)
            b1 = b0 + (a1 - a0) * rng.uniform(0.5, 1.5) + 1e-4 * rng.normal(size=3)
        elif k % 4 == 1:                    # beyond each other's ends
            b0 = a1 + 0.2 * rng.normal(size=3) + 0.3 * (a1 - a0)
            b1 = b0 + rng.normal(size=3)
        else:
            b0, b1 = rng.normal(size=3), rng.normal(size=3)
        out.append([a0, a1, b0, b1])
    return np.array(out)


def test_closest_points_are_the_regularised_minimum(rng):
    # The Taichi routine against bounded quasi-Newton minimisation of the same convex quadratic
    # (which it may only beat, by the reference's own tolerance), and its distance against the
    # exact one (Ericson 5.1.9): g >= the exact distance, and g^2 <= dist^2 + l^2 / 2 (the
    # regularisation at the exact closest points), so g - dist <= l^2 / (2 max(dist, l)).
    runtime_init()
    segs = segment_pairs(rng)
    l = REG * 0.3
    out = np.zeros((len(segs), 3))
    _closest(segs, out, l * l)
    exact = segment_distance(segs[:, 0], segs[:, 1], segs[:, 2], segs[:, 3])
    for k, (a0, a1, b0, b1) in enumerate(segs):
        _s, _t, f = regularised(a0, a1, b0, b1, l * l)
        assert f * (1 - 1e-7) - 1e-14 <= out[k, 2] <= f * (1 + 1e-12) + 1e-14, k   # no lower point
        assert np.sqrt(out[k, 2]) >= exact[k] - 1e-12
        assert np.sqrt(out[k, 2]) - exact[k] <= l * l / (2 * max(exact[k], l)) + 1e-9, k



@ti.kernel
def _half_g2(a: ti.types.ndarray(), grad: ti.types.ndarray(), hess: ti.types.ndarray(), l2: ti.f64):
    """grad (g^2 / 2) = v (x) delta (Danskin) and its Hessian v v^T (x) I - h1 w1 w1^T - h2 w2 w2^T
    (capsules.closest_curvature), rows in the beads' order a0, a1, b0, b1."""
    for k in range(a.shape[0]):
        A0, A1, B0, B1 = _point(a, k, 0), _point(a, k, 1), _point(a, k, 2), _point(a, k, 3)
        s, t, delta, _g2 = closest(A0, A1, B0, B1, l2)
        w1, h1, w2, h2 = closest_curvature(A0, A1, B0, B1, s, t, delta, l2)
        v = ti.Vector([1.0 - s, t - 1.0, s, -t])
        order = ti.Vector([0, 2, 1, 3])            # member q -> bead a0, a1, b0, b1
        for q in ti.static(range(4)):
            for c in ti.static(range(3)):
                grad[k, order[q] * 3 + c] = v[q] * delta[c]
                for e in ti.static(range(4)):
                    for d in ti.static(range(3)):
                        hess[k, order[q] * 3 + c, order[e] * 3 + d] = (
                            (v[q] * v[e] if c == d else 0.0)
                            - h1 * w1[q, c] * w1[e, d] - h2 * w2[q, c] * w2[e, d])


def test_closest_point_curvature_is_the_gradients_derivative(rng):
    # The Hessian of g^2 / 2 with the closest points' share (the envelope theorem:
    # grad^2 g^2 = grad^2_xx f - M H^-1 M^T) against central differences of its exact gradient
    # v (x) delta, on generic, crossing and nearly parallel pairs, to 1e-6 of its largest entry.
    # Without that share the nearly parallel pairs miss most of it (the Newton matrix of
    # contact_jacobian.py did so before).
    runtime_init()
    segs = segment_pairs(rng)
    l2 = (REG * 0.3) ** 2
    n = len(segs)
    grad, hess = np.zeros((n, 12)), np.zeros((n, 12, 12))
    _half_g2(segs, grad, hess, l2)
    st = np.zeros((n, 3))
    _closest(segs, st, l2)
    h = 1e-6
    fd = np.zeros((n, 12, 12))
    for col in range(12):
        plus, minus = segs.copy(), segs.copy()
        plus.reshape(n, 12)[:, col] += h
        minus.reshape(n, 12)[:, col] -= h
        gp, gm, H = np.zeros((n, 12)), np.zeros((n, 12)), np.zeros((n, 12, 12))
        _half_g2(plus, gp, H, l2)
        _half_g2(minus, gm, H, l2)
        fd[:, :, col] = (gp - gm) / (2 * h)
    inside = (st[:, :2] > 0) & (st[:, :2] < 1)
    kinked = np.any(inside & (np.minimum(st[:, :2], 1 - st[:, :2]) < 1e-4), axis=1)   # about to reach an end
    checked = 0
    for k in range(n):
        if kinked[k]:
            continue
        scale = np.abs(fd[k]).max()
        assert np.abs(hess[k] - fd[k]).max() <= 1e-6 * scale, k
        checked += 1
    assert checked >= 40
    for k in range(0, n, 4):                     # nearly parallel: v v^T (x) I alone is far off
        if not kinked[k] and 0 < st[k, 0] < 1 and 0 < st[k, 1] < 1:
            s_, t_ = st[k, :2]
            v = np.array([1 - s_, s_, t_ - 1, -t_])
            assert np.abs(np.kron(np.outer(v, v), np.eye(3)) - fd[k]).max() > 10 * np.abs(fd[k]).max() / 11, k


def runtime_init():
    from taichirod import runtime
    runtime.init()


def thin_model(dim, N=40, **kw):
    """The paper's chain with capsules of diameter b0 / 4 (k_ex as stiff as bending)."""
    return paper_model(N=N, dim=dim, contact="segments", diameter=0.125, k_ex=9.0e4,
                       substrate=False, **kw)


def tangle(N, dim, rng, radius, b0=0.5):
    """A walk of N - 1 random steps b0 kept inside a ball of the given radius (a step that would
    leave it is redrawn): a chain that crosses itself often, bonds at their rest length."""
    x = np.zeros((N, dim))
    for k in range(1, N):
        while True:
            step = rng.normal(size=dim)
            y = x[k - 1] + b0 * step / np.linalg.norm(step)
            if np.linalg.norm(y) < radius:
                break
        x[k] = y
    return x


@pytest.mark.parametrize("dim", [2, 3])
def test_segment_force_is_minus_energy_gradient(dim, rng):
    # F = -dU/dx by central differences, for a tangle of overlapping thin capsules.
    model = thin_model(dim)
    state, p = probe(model, ["excluded_volume"])
    x = tangle(model.N, dim, rng, 1.0)
    state.set_positions(x[None])
    assert p.evaluate()[0] > 0, "no pair in contact"
    check_minus_gradient(state, p, x[None])


@pytest.mark.parametrize("dim", [2, 3])
def test_segment_list_holds_every_pair_in_contact(dim, rng):
    # Every bond pair j - i >= segment_gap whose exact distance is below d is listed, at the
    # build and after moves below the Verlet allowance (skin / 4) that do not rebuild it.
    model = thin_model(dim, N=300)
    state = State(model)
    nl = state.neighbours
    x = tangle(model.N, dim, rng, 2.0 if dim == 3 else 4.0)
    d, gap = 2 * model.sigma, model.segment_gap

    def contacts(y):
        i, j = np.triu_indices(model.N - 1, gap)
        g = segment_distance(y[i], y[i + 1], y[j], y[j + 1])
        return set(zip(i[g < d].tolist(), j[g < d].tolist()))

    state.set_positions(x[None])
    listed = nl.pairs()
    builds = nl.builds.to_numpy()[0]
    assert contacts(x) and contacts(x) <= listed
    assert nl.overflow.to_numpy()[0] == 0
    for _ in range(4):
        step = rng.normal(size=x.shape)
        step *= rng.uniform(0, 0.999 * nl.allowance, (model.N, 1)) / np.linalg.norm(step, axis=1, keepdims=True)
        y = x + step
        state.set_positions(y[None])
        assert contacts(y) <= nl.pairs()
        assert nl.builds.to_numpy()[0] == builds


@pytest.mark.parametrize("dim", [2, 3])
def test_segment_contact_is_the_bead_contact_where_the_closest_points_are_beads(dim):
    # The two ends of a chain, end to end across a gap g < d, the rest far apart: the only pair
    # in contact is the first bond with the last, whose closest points are beads 0 and N - 1,
    # so U = k_ex/2 (d - g)^2 of SM Eq. (4) for that bead pair, with g lengthened by the
    # regularisation, g^2 = r^2 + l^2 / 2 (s = 0, t = 1).
    model = paper_model(N=12, dim=dim, contact="segments", diameter=0.125, k_ex=9.0e4, substrate=False)
    b0, d = model.b0, 2 * model.sigma
    ring = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0.0, 1.6 * np.pi, model.N)])
    x = np.zeros((model.N, dim))
    x[:, :2] = ring * b0 * model.N / (1.6 * np.pi)                  # an open ring: bonds ~b0
    gap = 0.6 * d
    u = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
    x[-1] = x[0] - gap * u                                           # bead N-1 just before bead 0,
    x[-2] = x[-1] - b0 * u                                           # its bond along the same line
    state, p = probe(model, ["excluded_volume"])
    state.set_positions(x[None])
    e = p.evaluate()[0]
    l2 = (REG * d) ** 2
    assert e == pytest.approx(0.5 * model.k_ex * (d - np.sqrt(gap**2 + l2 / 2)) ** 2, rel=1e-10)
    # against SM Eq. (4) itself: g - r <= l^2 / (4 r), so U is low by at most l^2 / (2 r (d - r))
    assert e == pytest.approx(0.5 * model.k_ex * (d - gap) ** 2, rel=l2 / (2 * gap * (d - gap)))


def test_thin_beads_leave_gaps_that_capsules_close():
    # Two bonds crossing at right angles at a distance 0.5 d, d = b0 / 4: every bead is farther
    # than d from every other (SM Eq. 4 sees nothing, the strings would pass through each other),
    # while the capsules overlap by 0.5 d. So a bead contact thinner than b0 is refused in one
    # line that names the key and the remedy.
    model = paper_model(N=6, dim=3, contact="segments", diameter=0.125, k_ex=9.0e4, substrate=False)
    d = 2 * model.sigma
    x = np.array([[-0.25, 0, 0], [0.25, 0, 0], [0.25, 0, 3.0], [0.0, 0.5 * d, 3.0],
                  [0.0, 0.5 * d, 0.25], [0.0, 0.5 * d, -0.25]])
    r = np.linalg.norm(x[:, None] - x[None], axis=-1)[np.triu_indices(6, 2)]
    assert r.min() > d
    state, p = probe(model, ["excluded_volume"])
    state.set_positions(x[None])
    assert p.evaluate()[0] == pytest.approx(0.5 * model.k_ex * (0.5 * d) ** 2, rel=1e-2)
    with pytest.raises(ValueError, match=r"^rod.diameter: .*segments.*N >= "):
        paper_model(N=6, dim=3, contact="beads", diameter=0.125)


@pytest.mark.slow
@pytest.mark.parametrize("self_contact", [True, False])
def test_thin_strings_pressed_across_each_other_never_cross(self_contact):
    # A heavy string (d = b0 / 4, capsules, weight 50 per bead) laid across a fixed string (a
    # post along z: the clamp pair, rod.clamp = "post") and pulled onto it by its weight, no
    # substrate: at every record its bonds stay outside the post by at least d / 2, the bead
    # over the post stays above it, and at the end the string hangs on it. Without self-contact
    # it falls through (the check fails).
    from taichirod.protocols import Segment
    from taichirod.simulation import Simulation
    from test_self_friction import string_model
    n = 21
    x = np.zeros((n + 2, 3))
    x[:n, 0] = 0.5 * (np.arange(n) - (n - 1) / 2)
    x[:n, 1] = 0.13
    x[n], x[n + 1] = (0.0, 0.0, -2.0), (0.0, 0.0, 2.0)
    model = string_model(n + 2, 3, (0.0,), diameter=0.125, k_b=50.0, weight=50.0, k_ex=2.0e4)
    if not self_contact:
        import dataclasses
        model = dataclasses.replace(model, terms=dataclasses.replace(model.terms, self_contact=False))
    sim = Simulation(model, [Segment(0.1, 0.0, "wait", True) for _ in range(5)], integrator="incremental")
    sim.state.set_positions(x[None])
    post = x[n:]

    def gap_and_height(snap):
        y = snap.x[0]
        return (segment_distance(y[:n - 1], y[1:n], np.repeat(post[:1], n - 1, 0),
                                 np.repeat(post[1:], n - 1, 0)).min(), y[n // 2, 1])

    record = Recorder(gap_and_height)
    sim.observers.append(record)
    sim.run()
    gaps, heights = zip(*record.rows)
    d = 2 * model.sigma
    crossed = min(gaps) < 0.5 * d or min(heights) < 0.0
    assert crossed != self_contact
    if self_contact:
        assert gaps[-1] < 1.01 * d                         # it hangs on the post, pressed onto it
