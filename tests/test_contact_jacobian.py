"""The Woodbury store of the implicit solvers' Newton matrix (integrators/contact_jacobian.py)."""
import numpy as np
import pytest
import taichi as ti

from taichirod.integrators import make_integrator
from taichirod.model import paper_model
from taichirod.state import State


@ti.kernel
def _factor_and_correct(contact: ti.template(), b: ti.template()):
    contact.factor(0)
    contact.correct(0, b)


@pytest.mark.parametrize("m", [5, 16, 37, 70])
def test_woodbury_correction_is_the_dense_capacitance_solve(m, rng):
    """correct gives b - Z w with (I + V^T Z) w = V^T b: the Woodbury identity's capacitance
    system, S = I + V^T Z (factor: its blocked LU with partial pivoting), against numpy's dense
    solve. m terms below, at and across the LU's panels (BLOCK = 16), each on a random segment
    pair (beads i, j, i + 1, j + 1), with a random Z whose S needs row swaps."""
    from taichirod.integrators.contact_jacobian import BLOCK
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
