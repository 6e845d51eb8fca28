"""The settled coil (integrators/settle.py): the incremental solver holds the beads at rest out
of its Newton system. The reference is the same feed with every bead solved at every step
(integrator.settle = false): the two must lay the same string."""
import numpy as np
import pytest

from taichirod.integrators import SELF_CREEP_LENGTH
from taichirod.integrators.settle import AUDIT
from taichirod.observers.base import Observer
from taichirod.observers.coiling import CoilingObserver, laid_end
from taichirod.protocols import make_feed
from taichirod.simulation import Simulation
from taichirod.studies.coiling import STEP_OVER_LG, STUDY, coil_model


def feed(settle, fed=14.0, H=2.0, beads_per_Lg=4, eps_self=SELF_CREEP_LENGTH, records=10, horizon=None,
         observers=(), **options):
    """A feed of fed L_g from H L_g (u = 1, Q = 10): the final positions, the integrator, the
    coiling observer and the model."""
    model = coil_model(fed=fed, beads_per_Lg=beads_per_Lg, Q=10.0, **options)
    L_g = float(model.L_g[0])
    coil = CoilingObserver()
    sim = Simulation(model, make_feed(model, H * L_g, model.L, samples=records), integrator="incremental",
                     observers=[coil, *observers],
                     integrator_options={"dt": STEP_OVER_LG * L_g, "settle": settle,
                                         "eps_self": eps_self, "horizon": horizon})
    x = sim.run().x[0]
    return x, sim.integrator, coil, model


@pytest.mark.slow
@pytest.mark.parametrize("options", [{"diameter_over_Lg": 0.25, "k_ex_ratio": 3.0},
                                     {"diameter_over_Lg": 0.05, "contact": "segments", "mu_self": 0.3}],
                         ids=["beads", "segments with friction"])
def test_settling_lays_the_string_that_solving_every_bead_lays(options):
    # A 14 L_g feed from H = 2 L_g (a line laid, then the first loop begins): beads sleep
    # (slept bead-steps > 0; measured: 1326 and 1235 in 2140 steps: the laid line is dragged
    # as the loop forms, its beads slip by more than CREEP eps and stay awake), an audit every
    # AUDIT steps, and every bead ends within 0.2% of L_g of where it ends with the whole string
    # solved at every step (measured 9.8e-5 and 9.4e-5 L_g; 0.13 and 0.26 L_g while beads on
    # the friction threshold, creeping below SETTLE_MOVE / SETTLE_STEPS a step, could rest), its
    # loops the same to 0.02 of a turn. The same with a record every step (~2140), which the
    # whole string does not notice (1.2e-5 L_g from its 10 records) and the settled one did
    # while a bead the line lifts off the floor could rest (0.225 L_g; 2.8e-3 L_g with 10
    # records): measured 9.4e-5 L_g for the segments.
    x_ref, _, coil_ref, model = feed(False, **options)
    L_g = float(model.L_g[0])
    for records in (10, 2140):
        x, integrator, coil, _ = feed(True, records=records, **options)
        stats = integrator.stats()
        assert stats["slept"][0] > 0
        assert stats["audits"][0] >= stats["accepted"][0] // (AUDIT + 1)
        assert np.abs(x - x_ref).max() < 2e-3 * L_g, records
        assert coil.rows[-1]["n_loops"] == pytest.approx(coil_ref.rows[-1]["n_loops"], abs=0.02)


@pytest.mark.slow
def test_settling_and_the_self_creep_length_hold_with_friction_between_strings():
    # The study's thin string (capsules of d = L_g / 20, 6 beads per L_g, mu_self = 1) fed
    # 24 L_g from H = 3 L_g: its first loop lands on the line laid before it, so pairs in
    # contact carry friction between strings (13-14 at the end; the feed above has none).
    # Reference: the whole string solved at every step. Settled, every bead ends within 0.2% of
    # L_g of it (measured 3.3e-4 L_g at eps_self = 1e-6 b0, 3.7e-4 at the default 1e-5); and
    # the whole string at the default eps_self ends within the same 0.2% of L_g of the whole
    # string at 1e-6 (measured 1.6e-3 L_g), the smoothing's change of the model.
    string = dict(fed=24.0, H=3.0, beads_per_Lg=6, diameter_over_Lg=0.05, contact="segments",
                  mu_self=1.0, k_ex_ratio=STUDY["k_ex_ratio"])
    x_ref, whole, _, model = feed(False, **string)
    x, settled, _, _ = feed(True, **string)
    x_fine, _, _, _ = feed(False, eps_self=1e-6, **string)
    pairs, stats, L_g = int(whole.pairs.m.to_numpy()[0]), settled.stats(), float(model.L_g[0])
    assert pairs > 0 and stats["slept"][0] > 0
    assert np.abs(x - x_ref).max() < 2e-3 * L_g
    assert np.abs(x_ref - x_fine).max() < 2e-3 * L_g


class Burial(Observer):
    """At each record: the positions, the buried beads and the touchdown (observers/coiling.py)."""

    def begin(self, sim):
        self.sim, self.x, self.buried, self.touchdown, self.n_free = sim, [], [], [], []

    def sample(self, snap):
        n_free = int(snap.n_free[0])
        self.x.append(snap.x[0].copy())
        self.buried.append(int(self.sim.integrator.settling.buried.to_numpy()[0]))
        self.touchdown.append(laid_end(snap.x[0], snap.contact[0], self.sim.model, n_free))
        self.n_free.append(n_free)


def test_the_horizon_buries_the_coil_behind_it_and_holds_it():
    # integrator.horizon = h (settle.py): the beads laid more than h before the touchdown rest for
    # good. The study's thin string (capsules of d = L_g / 20, 6 beads per L_g, mu_self = 1) fed
    # 14 L_g from H = 3 L_g with h = 3 L_g (18 beads), 28 records. Reference: the touchdown of the
    # coiling observer (the newest bead on the substrate or within 1.05 d of the string laid
    # before). Beads are buried, never unburied; none lies within h - 3 beads of the touchdown
    # (it falls back by up to 3 beads as the newest bond lifts off again: measured at 20 L_g fed;
    # burial keeps what it took); the 18 beads hanging from H to the floor never; once buried, a
    # bead stays where it was, bit for bit, to the end. (What h does to R_C: the README, Speed.)
    string = dict(fed=14.0, H=3.0, beads_per_Lg=6, diameter_over_Lg=0.05, contact="segments",
                  mu_self=1.0, k_ex_ratio=STUDY["k_ex_ratio"], records=28)
    burial = Burial()
    x, settled, _, _ = feed(True, horizon=3.0, observers=[burial], **string)
    buried, touchdown = np.array(burial.buried), np.array(burial.touchdown)
    assert buried[-1] > 10 and np.all(np.diff(buried) >= 0)
    assert np.all(buried <= np.maximum(touchdown - 18 + 3, 0))
    assert np.all(buried <= np.maximum(np.array(burial.n_free) - 18, 0))
    assert settled.stats()["buried"] == [buried[-1]]
    for k, n in enumerate(buried):
        assert np.array_equal(burial.x[k][:n], x[:n]), k
