"""Shared fixtures: small chains and a probe of the force terms."""
import numpy as np
import pytest

from taichirod import runtime
from taichirod.forces import Probe
from taichirod.model import paper_model
from taichirod.state import State


def probe(model, names):
    """A State of ``model`` and a Probe of the named terms."""
    state = State(model)
    return state, Probe(model, state, names)


def check_minus_gradient(state, p, x):
    """Assert F = -grad U at positions x [1, N, D] by central differences (h = 1e-6)."""
    state.set_positions(x)
    p.evaluate()
    force = state.f.to_numpy()[0]
    h = 1e-6
    grad = np.zeros_like(force)
    for i in range(x.shape[1]):
        for a in range(x.shape[2]):
            for sgn in (1, -1):
                y = x.copy()
                y[0, i, a] += sgn * h
                state.set_positions(y)
                grad[i, a] += sgn * p.evaluate()[0] / (2 * h)
    scale = np.abs(force).max()
    assert scale > 0, "the configuration does not exercise the term"
    np.testing.assert_allclose(force, -grad, atol=2e-6 * scale)


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


@pytest.fixture
def small_chain():
    """A factory of a small paper chain (defaults: N = 8, 2D, no gravity)."""
    def make(**kw):
        kw.setdefault("N", 8)
        return paper_model(**kw)
    return make


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", help="also run the tests marked slow")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: a long run (minutes); skipped unless --runslow")


def pytest_collection_modifyitems(config, items):
    if not config.getoption("--runslow"):
        skip = pytest.mark.skip(reason="slow: run with --runslow")
        for item in items:
            if "slow" in item.keywords:
                item.add_marker(skip)


@pytest.fixture(autouse=True, scope="module")
def fresh_taichi():
    """Every test module ends by freeing Taichi's fields (runtime.reset): a whole session
    allocates more field trees than the CPU backend holds, and CI segfaulted inside Taichi at
    the ~180th test without it."""
    yield
    runtime.reset()
