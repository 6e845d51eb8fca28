"""The Woodbury store of the implicit solvers' Newton matrix (integrators/contact_jacobian.py)."""
import numpy as np
import pytest
import taichi as ti

from taichirod.integrators import make_integrator
from taichirod.integrators.implicit import BackwardEuler
from taichirod.model import paper_model
from taichirod.state import State


@ti.kernel
def _factor_and_correct(contact: ti.template(), b: ti.template()):
    contact.factor(0)
    contact.correct(0, b)


@pytest.mark.parametrize("m", [5, 16, 37, 70])
def test_woodbury_correction_is_the_dense_capacitance_solve(m, rng, monkeypatch):
    """correct gives b - Z w with (I + V^T Z) w = V^T b: the Woodbury identity's capacitance
    system, S = I + V^T Z (factor: its blocked LU with partial pivoting), against numpy's dense
    solve. m terms below, at and across the LU's panels (BLOCK = 16), each on a random segment
    pair (beads i, j, i + 1, j + 1), with a random Z whose S needs row swaps."""
    from taichirod.integrators import contact_jacobian
    from taichirod.integrators.contact_jacobian import BLOCK
    monkeypatch.setattr(contact_jacobian, "NEAR", 10)     # a chain longer than NEAR has the store
    N, D = 30, 3
    model = paper_model(N=N, dim=D, contact="segments", diameter=0.125)
    state = State(model)
    be = make_integrator("implicit", model, state)
    contact = be.contact
    assert contact.capacity >= m and BLOCK == 16
    n_dof = N * D
    i = rng.integers(0, N - 1, size=m)
    j = (i + rng.integers(3, N - 4, size=m)) % (N - 1)
    col = rng.standard_normal((m, 4, D))
    Z = 2.0 * rng.standard_normal((m, n_dof))        # S far from I: its LU swaps rows
    b = rng.standard_normal(n_dof)
    M = contact.capacity

    def padded(a, shape):
        out = np.zeros(shape)
        out[tuple(slice(0, s) for s in a.shape)] = a
        return out[None]

    contact.p_i.from_numpy(padded(i, (M,)).astype(np.int32))
    contact.p_j.from_numpy(padded(j, (M,)).astype(np.int32))
    contact.col.from_numpy(padded(col, (M, 4, D)))
    contact.Z.from_numpy(padded(Z, (M, n_dof)))
    contact.m.from_numpy(np.array([m], dtype=np.int32))
    be.b.from_numpy(b[None])
    _factor_and_correct(contact, be.b)

    V = np.zeros((m, n_dof))
    for p in range(m):
        for q, bead in enumerate((i[p], j[p], i[p] + 1, j[p] + 1)):
            V[p, bead * D:(bead + 1) * D] += col[p, q]
    S = np.eye(m) + V @ Z.T
    w = np.linalg.solve(S, V @ b)
    expected = b - Z.T @ w
    got = be.b.to_numpy()[0]
    assert np.abs(got - expected).max() < 1e-9 * np.abs(expected).max()
    if m > 5:
        assert (contact.piv.to_numpy()[0, :m] != np.arange(m)).any()   # it did pivot


@ti.kernel
def _assemble(be: ti.template(), pi: ti.types.ndarray(), pj: ti.types.ndarray(),
              cols: ti.types.ndarray(), ks: ti.types.ndarray(), diag: ti.f64):
    for _ in range(1):                                  # one serial pass
        be._band_start(0, diag)
        be.contact.begin(0)
        for p in range(pi.shape[0]):
            col = ti.Matrix.zero(ti.f64, 4, 3)
            for q in ti.static(range(4)):
                for a in ti.static(range(3)):
                    col[q, a] = cols[p, q, a]
            be._pair_term(0, pi[p], pj[p], col, ks[p])
        be._factor_matrix(0)                            # (its Woodbury columns use b)


@ti.kernel
def _solve(be: ti.template()):
    for _ in range(1):
        be._solve(0)


@ti.data_oriented
class _Resting(BackwardEuler):
    """Beads 2, 7, 12, ... at rest (as settle.py's asleep beads): no Newton row."""

    @ti.func
    def _asleep(self, r, i) -> ti.i32:
        return ti.cast(i % 5 == 2, ti.i32)


@pytest.mark.parametrize("symmetric", [False, True])
@pytest.mark.parametrize("resting", [False, True])
def test_envelope_and_woodbury_solve_the_assembled_matrix(resting, symmetric, rng, monkeypatch):
    """The Newton matrix diag I + sum_p k_p (P v_p) (P v_p)^T (SM Eq. 4's pair terms, v_p on the
    segment pair's four beads, P keeping the rows of the moving beads) solved by the band's
    envelope LU (pairs within NEAR beads along the chain, implicit._pair_term and _factor) and
    the Woodbury identity (the others) equals numpy's dense solve on the moving rows, and is 0 on
    the others; twice in the same fields with other pairs, so that fill left by the first
    factorisation outside the second's envelope would show. With beads at rest in between, the
    LU visits the moving rows only (implicit._order); factored as L D L^T (symmetric, as the
    incremental solver's Hessian), from the lower triangle only."""
    from taichirod.integrators import contact_jacobian
    monkeypatch.setattr(contact_jacobian, "NEAR", 10)
    N, D, diag = 40, 3, 3.0
    model = paper_model(N=N, dim=D, contact="segments", diameter=0.125)
    state = State(model)
    x = np.zeros((1, N, D))
    x[0, :, 0] = np.arange(N) * model.b0
    state.set_positions(x)
    solver = _Resting if resting else BackwardEuler
    monkeypatch.setattr(solver, "symmetric", symmetric)
    be = solver(model, state)
    assert be.near == 10 and be.W == D * 11 - 1
    moving = N - 2                                      # the clamp pair is prescribed
    moves = np.repeat([k < moving and not (resting and k % 5 == 2) for k in range(N)], D)
    for draw in range(2):
        m = 30
        i = rng.integers(0, moving - 1, size=m)
        j = rng.integers(0, moving - 1, size=m)
        keep = np.abs(i - j) >= 2
        i, j = i[keep].astype(np.int32), j[keep].astype(np.int32)
        cols = rng.standard_normal((len(i), 4, D))
        ks = rng.uniform(0.5, 2.0, size=len(i))
        b = np.where(moves, rng.standard_normal(N * D), 0.0)
        _assemble(be, i, j, cols, ks, diag)
        be.b.from_numpy(b[None])
        _solve(be)
        A = diag * np.eye(N * D)
        for p in range(len(i)):
            v = np.zeros(N * D)
            for q, bead in enumerate((i[p], j[p], i[p] + 1, j[p] + 1)):
                v[bead * D:(bead + 1) * D] += cols[p, q]
            A += ks[p] * np.outer(v * moves, v * moves)
        expected = np.zeros(N * D)
        expected[moves] = np.linalg.solve(A[np.ix_(moves, moves)], b[moves])
        got = be.b.to_numpy()[0]
        assert np.abs(got - expected).max() < 1e-9 * np.abs(expected).max()
        if resting:
            assert be.n_rows.to_numpy()[0, 0] == moves.sum()          # the LU's moving rows
        far = np.abs(i - j) + 1 > 10
        assert be.contact.m.to_numpy()[0] == far.sum() > 0       # the far pairs: Woodbury terms
        lo = be.env_lo.to_numpy()[0, :moving * D]
        assert (lo < np.arange(moving * D) - be.w).any()         # the near ones: the envelope
