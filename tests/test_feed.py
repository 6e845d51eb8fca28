"""The feed (protocols.make_feed): the prescribed beads k >= n_free move down the vertical line
(each off it by its noise, < delta_x, which it keeps) at u, y_k(t) = H + (k - n_hang + 1/2) b0 - u t, a bead is freed once y_k < H, so the clamp
stays at H (its lowest bead in [H - u dt, H + b0), dt the longest time step) and the fed length
grows at u:
fed_length(t) = (n_hang - 1/2) b0 + u t."""
import numpy as np
import pytest

from taichirod.observers.base import Observer
from taichirod.protocols import make_feed
from taichirod.simulation import Simulation
from taichirod.studies.coiling import STEP_OVER_LG, coil_model


class Trace(Observer):
    """Copies what the test checks at every recorded instant."""

    def begin(self, sim):
        self.sim, self.rows = sim, []

    def sample(self, snap):
        self.rows.append((snap.t, self.sim.fed_length, int(self.sim.state.n_free.to_numpy()[0]),
                          snap.x[0].copy(), snap.v[0].copy()))


@pytest.mark.parametrize("dim,integrator", [(2, "ab2"), (3, "ab2"), (3, "implicit"), (3, "incremental")])
@pytest.mark.slow
def test_feed_grows_at_u_with_the_clamp_at_H(dim, integrator):
    model = coil_model(fed=3.0, beads_per_Lg=4, dim=dim)            # N = 14, b0 = 1, L_g = 4
    H, n_hang, b0, u = 6.0, 3, model.b0, model.u
    feed = make_feed(model, H, model.L, n_hang=n_hang, samples=8)
    x0 = feed.positions[0]
    trace = Trace()
    sim = Simulation(model, feed, integrator=integrator, observers=[trace])
    sim.run()
    dt = sim.dt if integrator == "ab2" else sim.integrator.max_step   # the longest step taken
    assert len(trace.rows) == 8
    k = np.arange(model.N)
    for t, fed, n_free, x, v in trace.rows:
        assert fed == pytest.approx((n_hang - 0.5) * b0 + u * t, rel=1e-12)
        y_k = H + (k - n_hang + 0.5) * b0 - u * t                     # the prescribed schedule
        assert n_free == min(n_hang + np.count_nonzero(y_k[n_hang:] < H), model.N - 2)
        held = k >= n_free
        np.testing.assert_allclose(x[held, 1], y_k[held], rtol=0, atol=1e-9)
        lateral = [a for a in range(dim) if a != 1]
        np.testing.assert_array_equal(x[held][:, lateral], x0[held][:, lateral])  # on their line,
        assert np.all((x0[1:, lateral] >= 0.0) & (x0[1:, lateral] < model.delta_x))  # off it by
                                                                     # the noise
        assert H - u * dt - u * sim.dt <= x[n_free, 1] < H + b0      # the clamp stays at H (to
                                                                     # a time quantum)
        assert np.all(v[held] == 0.0) and np.abs(v[:n_free]).max() > 0.0    # released beads are free
    assert abs(trace.rows[-1][1] - model.L) <= 0.5 * u * sim.dt       # fed to the whole string,
                                                                     # to half a time quantum


def test_feed_rejects_a_bad_height_or_length():
    model = coil_model(fed=3.0, beads_per_Lg=4, dim=2)
    with pytest.raises(ValueError, match="^protocol.height"):
        make_feed(model, 1.0, model.L)                               # the tip would start in the wall
    with pytest.raises(ValueError, match="^protocol.fed_length"):
        make_feed(model, 6.0, model.L + 1.0)                         # longer than (N - 2) b0


def feed6(integrator, options=None, mu_k_ratio=0.8):
    """A 3D string fed from H = 3 L_g to 6 L_g (4 beads per L_g, b0 = 1): it lands on its tip,
    buckles and lays a line. Returns the model and the Trace rows."""
    model = coil_model(fed=6.0, beads_per_Lg=4, k_ex_ratio=3.0, mu_k_ratio=mu_k_ratio)
    trace = Trace()
    Simulation(model, make_feed(model, 12.0, model.L, samples=12), integrator=integrator,
               observers=[trace], integrator_options=options).run()
    return model, trace.rows


AB2_FEEDS = {}


@pytest.mark.parametrize("integrator,options,mu_k_ratio,tip", [
    ("implicit", {"tol": 1e-4}, 0.8, 0.25),
    ("incremental", {"dt": 0.01}, 1.0, 0.05)])
@pytest.mark.slow
def test_feed_lays_the_string_as_ab2_does(integrator, options, mu_k_ratio, tip):
    # Reference: AB2 at the same resolution (its error O(dt^2), dt 400x below the implicit
    # steps). Backward Euler damps a mode growing at a rate lambda by 1 / |1 - lambda dt|, so
    # with steps above 1 / lambda the string would stand compressed on its tip (it did: 1 bead
    # in contact against AB2's 11); the implicit integrator rejects steps whose Newton matrix
    # has a negative pivot, the incremental one descends past the saddle (a minimum of Phi).
    # The incremental solver is held to mu_k = mu: with mu_k = 0.8 mu a bead on the threshold
    # |T~| = mu N chatters under AB2's rule, and the laid line's tip ends 0.6 b0 (5%) short of
    # AB2's (README, "Coiling"); with mu_k = mu the two agree to 0.02 b0.
    if mu_k_ratio not in AB2_FEEDS:
        AB2_FEEDS[mu_k_ratio] = feed6("ab2", mu_k_ratio=mu_k_ratio)
    model, ref = AB2_FEEDS[mu_k_ratio]
    _, rows = feed6(integrator, options, mu_k_ratio)
    touching = [[np.count_nonzero(x[:, 1] < model.y_c) for *_, x, _ in r] for r in (ref, rows)]
    assert touching[0][-1] >= 8                                       # the line is laid
    np.testing.assert_allclose(touching[1], touching[0], atol=1)      # within a bead
    xa, xi = ref[-1][3], rows[-1][3]
    axis = lambda x: np.hypot(x[:, 0], x[:, 2])                       # noqa: E731 (random azimuth)
    np.testing.assert_allclose(axis(xi), axis(xa), atol=tip * model.b0)
    np.testing.assert_allclose(xi[:, 1], xa[:, 1], atol=0.1 * model.b0)


def test_the_feed_lasts_what_fed_length_asks_whatever_the_records():
    # The feed lasts t_feed = (fed_length - fed_length(0)) / u (the docstring's fed_length(t)),
    # so the run takes round(t_feed / dt) time quanta, however many records cut it into windows
    # (300 records of this 45 L_g feed are 23.78 quanta each: rounded one by one they made 7,200
    # quanta for 7,133, +0.42 L_g fed).
    model = coil_model(fed=45.0, beads_per_Lg=6)
    L_g = float(model.L_g[0])
    dt = STEP_OVER_LG * L_g / model.u
    for records in (10, 300):
        feed = make_feed(model, 3.0 * L_g, model.L, samples=records)
        sim = Simulation(model, feed, integrator="incremental", dt=dt, integrator_options={"dt": dt})
        t_feed = (model.L - feed.fed_length_0) / model.u
        assert sim.n_steps == round(t_feed / dt), records


@pytest.mark.parametrize("options", [
    dict(self_contact=False),                             # the coiling study's laying
    pytest.param(dict(mu_self=0.5), marks=pytest.mark.slow)])   # with its contact store
def test_a_restarted_simulation_runs_a_feed_bit_for_bit_as_a_new_one(options):
    """Simulation.restart: a feed from H = 3 L_g run in a Simulation that first fed from H = 2 L_g
    (its friction modes, settled beads, contact store and clock then all used) records the same
    positions, to the bit, and the same solver counts as in a new Simulation. Without reuse=True,
    restart is refused."""
    from helpers import Recorder
    model = coil_model(fed=6.0, beads_per_Lg=4, **options)
    L_g = float(model.L_g[0])
    dt = STEP_OVER_LG * L_g / model.u
    options = {"dt": dt}

    def feed(h):
        return make_feed(model, h * L_g, model.L, samples=10)

    fresh = Recorder(lambda snap: snap.x[0].copy())
    new = Simulation(model, feed(3.0), integrator="incremental", dt=dt, observers=[fresh],
                     integrator_options=options)
    new.run()
    with pytest.raises(ValueError, match="reuse=True"):
        new.restart(feed(2.0))
    first, again = Recorder(lambda snap: snap.x[0].copy()), Recorder(lambda snap: snap.x[0].copy())
    sim = Simulation(model, feed(2.0), integrator="incremental", dt=dt, observers=[first],
                     integrator_options=options, reuse=True)
    sim.run()
    assert not np.array_equal(first.rows[-1], fresh.rows[-1])
    sim.restart(feed(3.0), [again])
    sim.run()
    assert len(again.rows) == len(fresh.rows) == 10
    assert all(np.array_equal(a, b) for a, b in zip(again.rows, fresh.rows))
    assert sim.integrator.stats() == new.integrator.stats()
    assert sim.state.t == new.state.t and sim.state.steps == new.state.steps
