"""Coiling observables (observers/coiling.py) on strings of known geometry, their columns in
observables.csv, and a small run of the coiling study."""
import csv
import json
from types import SimpleNamespace

import numpy as np
import pytest

from taichirod.model import paper_model
from taichirod.observers import coiling
from taichirod.friction import FREE, STICK
from taichirod.observers.base import Snapshot
from taichirod.observers.observables import COLUMNS, ObservablesCSV
from taichirod.integrators import CREEP_LENGTH, SELF_CREEP_LENGTH
from taichirod.studies.coiling import coiling_study


def snapshot(x, touching):
    """A one-rod snapshot of positions x [N, D] with the beads ``touching`` on the substrate."""
    N, D = x.shape
    friction = np.where(touching, STICK, FREE)[None]
    zeros = np.zeros((1, N, D))
    return Snapshot(t=1.0, eps_y=np.zeros(1), x=x[None], v=zeros, force=zeros, substrate=zeros,
                    friction=friction, curvature=np.zeros((1, N)), energy=np.zeros(1),
                    states=("P",))


def coil(turns, radius, b0, drift=0.0):
    """A flat coil on the substrate: `turns` loops of `radius`, beads b0 apart, its centre
    drifting by `drift` per loop along x; then a vertical piece up to a clamp."""
    n = int(round(turns * 2 * np.pi * radius / b0))
    phi = b0 / radius * np.arange(n)
    x = np.zeros((n + 10, 3))
    x[:n, 0] = radius * np.cos(phi) + drift * phi / (2 * np.pi)
    x[:n, 2] = radius * np.sin(phi)
    x[:n, 1] = 0.25
    x[n:] = x[n - 1] + np.outer(np.arange(1, 11), [0.0, b0, 0.0])
    return x, np.arange(n + 10) < n


@pytest.mark.parametrize("turns", [2, 3])
def test_a_flat_coil_has_its_loops_and_radius(turns):
    # n ~ turns 2 pi R / b0 contact points b0 apart on a circle of radius R: the winding
    # around their centre is (n - 1) b0 / (2 pi R), the newest loop's radius is R, and the
    # contact length is n b0. (Loops laid on each other pass through: no self-contact.)
    model = paper_model(N=10, dim=3, self_contact=False)
    R = 3.0
    x, touching = coil(turns, R, model.b0)
    row, = coiling.coiling_rows(snapshot(x, touching), model)
    n = touching.sum()
    assert row["n_loops"] == pytest.approx((n - 1) * model.b0 / (2 * np.pi * R), abs=1e-3)
    assert row["coil_radius"] == pytest.approx(R, rel=1e-3)
    assert row["contact_length"] == n * model.b0


def test_a_drifting_coil_measures_its_newest_loop():
    # The centre moves by 2 R / 3 per loop: the radius of the newest loop is still R, while
    # the centroid of all contacts lies off the newest loop's centre.
    model = paper_model(N=10, dim=3, self_contact=False)
    x, touching = coil(4.0, 3.0, model.b0, drift=2.0)
    row, = coiling.coiling_rows(snapshot(x, touching), model)
    assert row["coil_radius"] == pytest.approx(3.0, rel=0.05)


def test_a_straight_line_of_contacts_is_half_a_loop_and_no_coil():
    # A line winds by pi around its midpoint; no loop is complete, so no radius.
    model = paper_model(N=20, dim=3)
    x = np.zeros((20, 3))
    x[:, 0] = model.b0 * np.arange(20)
    x[:, 1] = 0.25
    row, = coiling.coiling_rows(snapshot(x, np.ones(20, bool)), model)
    assert row["n_loops"] == pytest.approx(0.5)
    assert np.isnan(row["coil_radius"])


def test_interpenetration_counts_only_pairs_two_apart():
    # max(2 sigma - r_ij) over |i - j| >= 2; bonded neighbours (|i - j| = 1) never count.
    sigma = 0.25
    x = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.05, 0.45]])
    # the only pair closer than 2 sigma = 0.5 is (0, 3): r = hypot(0.05, 0.45)
    assert coiling.max_interpenetration(x, sigma) == pytest.approx(0.5 - np.hypot(0.05, 0.45))
    x[1] = [0.3, 0.0]                                                # bonded, 0.3 < 2 sigma
    assert coiling.max_interpenetration(x[:2], sigma) == 0.0


def test_planar_loops_count_the_tangent_turning():
    # In 2D the loops stand in the x-y plane: n_loops = |total turning of the tangent| / 2 pi.
    model = paper_model(N=40, dim=2)
    phi = np.linspace(0, 2 * np.pi * 1.25, 40)
    x = np.column_stack([np.cos(phi), 1.0 + np.sin(phi)])
    row, = coiling.coiling_rows(snapshot(x, np.zeros(40, bool)), model)
    assert row["n_loops"] == pytest.approx(1.25 * 38 / 39, rel=1e-9)     # bonds at phi_0.5 .. phi_38.5
    assert np.isnan(row["coil_radius"])


def test_observables_csv_takes_the_coiling_columns(tmp_path):
    model = paper_model(N=10, dim=3)
    x, touching = coil(1.5, 3.0, model.b0)
    model = paper_model(N=len(x), dim=3, self_contact=False)      # (loops laid through each other)
    obs = ObservablesCSV(tmp_path / "observables.csv", extra=[(coiling.COLUMNS, coiling.coiling_rows)])
    obs.begin(SimpleNamespace(model=model))
    obs.sample(snapshot(x, touching))
    obs.close()
    with open(tmp_path / "observables.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == COLUMNS + coiling.COLUMNS
    assert float(rows[0]["coil_radius"]) == pytest.approx(3.0, rel=1e-3)


@pytest.mark.slow
def test_coiling_study_writes_its_table_and_plot(tmp_path):
    # A tiny feed (10 beads, fed 2 L_g): the files, one row per height, finite contact data.
    rows = coiling_study(tmp_path, heights=(1.6, 1.8), fed=2.0, beads_per_Lg=4, samples=4)
    assert [r["H_over_Lg"] for r in rows] == [1.6, 1.8]
    with open(tmp_path / "coiling.csv") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 2 and float(table[0]["contact_over_Lg"]) > 0
    assert (tmp_path / "coiling.png").stat().st_size > 1000
    # two worker processes (executor.py): the same feeds give the same rows, in the order of heights
    parallel = coiling_study(tmp_path / "jobs", heights=(1.6, 1.8), fed=2.0, beads_per_Lg=4,
                             samples=4, parallel={"executor": "local", "jobs": 2})
    drop = lambda r: {k: repr(v) for k, v in r.items() if k != "wall_s"}   # noqa: E731 (nan == nan)
    assert [drop(r) for r in parallel] == [drop(r) for r in rows]


def test_steady_coil_takes_the_records_from_two_loops_on():
    # The records with n_loops >= STEADY_LOOPS = 2 and a finite radius: their mean and
    # (population) standard deviation, here mean(4, 3, 5) = 4 and sqrt(2/3).
    loops = [0.5, 1.5, 2.0, 2.5, 3.0, 3.5]
    radii = [np.nan, 5.0, 4.0, 3.0, 5.0, np.nan]
    rows = [{"rod": 0, "n_loops": n, "coil_radius": R} for n, R in zip(loops, radii)]
    rows.append({"rod": 1, "n_loops": 9.0, "coil_radius": 100.0})          # another rod
    s = coiling.steady_coil(rows, rod=0)
    assert s == {"R": pytest.approx(4.0), "sd": pytest.approx(np.sqrt(2 / 3)), "n": 3}
    assert coiling.steady_coil(rows[:2], rod=0)["n"] == 0 and np.isnan(coiling.steady_coil(rows[:2])["R"])


@pytest.mark.slow
def test_a_study_keeps_each_finished_feed_and_a_rerun_skips_it(tmp_path):
    # coiling.csv is rewritten as each feed ends (once it was written only at the end, so
    # Ctrl-C lost every finished feed); a rerun with the same parameters skips those feeds.
    first = coiling_study(tmp_path, heights=(1.6,), fed=2.0, beads_per_Lg=4, samples=4)
    with open(tmp_path / "coiling.csv") as f:
        assert [r["H_over_Lg"] for r in csv.DictReader(f)] == ["1.6"]
    again = coiling_study(tmp_path, heights=(1.6, 1.8), fed=2.0, beads_per_Lg=4, samples=4)
    assert again[0]["wall_s"] == pytest.approx(first[0]["wall_s"], rel=1e-5)   # read back, not rerun
    assert again[0]["contact_over_Lg"] == pytest.approx(first[0]["contact_over_Lg"], rel=1e-5)
    assert [r["H_over_Lg"] for r in again] == [1.6, 1.8]
    with pytest.raises(ValueError, match="other parameters"):
        coiling_study(tmp_path, heights=(1.6,), fed=3.0, beads_per_Lg=4, samples=4)


@pytest.mark.parametrize("key, value", [("creep_length", CREEP_LENGTH), ("creep_length_self", SELF_CREEP_LENGTH)])
def test_a_study_folder_of_another_creep_length_is_not_reused(tmp_path, key, value):
    # The incremental solver's creep lengths change every feed (integrators.CREEP_LENGTH on
    # the substrate, SELF_CREEP_LENGTH between strings), so they are parameters in study.json:
    # feeds made with other values are refused, not skipped as finished. (No heights: nothing
    # runs, study.json is written.)
    coiling_study(tmp_path, heights=(), beads_per_Lg=4)
    meta = json.loads((tmp_path / "study.json").read_text())
    assert meta[key] == value
    coiling_study(tmp_path, heights=(), beads_per_Lg=4)                # the same: accepted
    (tmp_path / "study.json").write_text(json.dumps({**meta, key: 10 * value}))
    with pytest.raises(ValueError, match="other parameters"):
        coiling_study(tmp_path, heights=(), beads_per_Lg=4)


@pytest.mark.slow
def test_a_feed_scales_with_L_g():
    """Units: at fixed H / L_g, Q, mu and beads per L_g a feed is one dimensionless problem,
    so x / L_g(t u / L_g) is the same for every L_g. Doubling L_g multiplies every length by
    2, every energy by 4 and every time by 2, exact in binary floating point: the tip's
    landing (contact, friction) then repeats to rounding (1e-9 L_g), and any term whose
    units break the scaling (as EA did, held absolute) moves the hanging string by ~1e-3 L_g."""
    from taichirod.protocols import make_feed
    from taichirod.simulation import Simulation
    from taichirod.studies.coiling import coil_model

    shapes, contacts = [], []
    for L_g in (4.0, 8.0):
        model = coil_model(fed=4.0, L_g=L_g, beads_per_Lg=4, diameter_over_Lg=0.25)
        sim = Simulation(model, make_feed(model, 3.0 * L_g, model.L, samples=2),
                         integrator="incremental",
                         integrator_options={"dt": 0.025 * model.b0 / model.u})
        sim.run()
        shapes.append(sim.state.x.to_numpy()[0] / L_g)
        contacts.append(int((sim.state.friction.to_numpy()[0] != FREE).sum()))
    assert contacts[0] >= 2, "the tip never landed: the test does not exercise the substrate"
    assert contacts[0] == contacts[1]
    np.testing.assert_allclose(shapes[0], shapes[1], rtol=0, atol=1e-9)


def test_the_feed_scene_is_the_studys_string():
    # scenes/coil_3d_feed.toml spells out in Model units what the coiling study builds: its
    # header's arithmetic (k_b = EI / b0^2 with EI = Q gamma' u L_g^3, ...) is checked here
    from taichirod.runner import build_simulation
    from taichirod.scene import load_scene
    from taichirod.studies.coiling import STUDY, coil_model

    scene = build_simulation(load_scene("scenes/coil_3d_feed.toml")).model
    study = coil_model(fed=20.0, L_g=3.0, **STUDY)
    for key in ("N", "b0", "k_b", "k_st", "k_ex", "diameter", "L", "delta_x", "gamma", "dim", "seed"):
        assert getattr(scene, key) == pytest.approx(getattr(study, key), rel=1e-12), key
    assert scene.mg == pytest.approx(study.mg, rel=1e-12)


def test_the_strings_stretch_stiffness_is_its_option():
    # EA = EA_over_EI EI / L_g^2 (coil_model): 10x EA_over_EI is 10x k_st, and nothing else changes
    from taichirod.studies.coiling import EA_OVER_EI, STUDY, coil_model

    soft, stiff = coil_model(fed=5.0, **STUDY), coil_model(fed=5.0, EA_over_EI=10 * EA_OVER_EI, **STUDY)
    assert stiff.k_st == pytest.approx(10 * soft.k_st, rel=1e-12)
    for key in ("N", "b0", "k_b", "k_ex", "L", "gamma", "mg"):
        assert getattr(stiff, key) == pytest.approx(getattr(soft, key), rel=1e-12), key


def laid(turns, radius, b0, rise=0.0, shrink=0.0, line=0):
    """A string laid from its tip on the substrate (beads of radius 0.125 at y = 0.125):
    `line` beads in a straight line, then `turns` loops of `radius` (minus `shrink` per loop),
    each `rise` above the last (a stack: rise = d), beads b0 apart, then 10 beads up to the
    clamp."""
    n = int(round(turns * 2 * np.pi * radius / b0))
    phi = b0 / radius * np.arange(n)
    rad = radius - shrink * phi / (2 * np.pi)
    coil = np.column_stack([rad * np.cos(phi), 0.125 + rise * phi / (2 * np.pi), rad * np.sin(phi)])
    head = np.column_stack([np.full(line, radius), np.full(line, 0.125), -b0 * np.arange(line, 0, -1)])
    x = np.vstack([head, coil])
    return np.vstack([x, x[-1] + np.outer(np.arange(1, 11), [0.0, b0, 0.0])]), len(x)


def loop_rows(x, end, fed=1.0):
    return [{"loop": k + 1, "fed_length": fed * (k + 1), "turning": turn, **coiling.loop_row(x, a, b)}
            for k, (a, b, turn) in enumerate(coiling.loops_of(x, end))]


@pytest.mark.parametrize("rise", [0.0, 0.25])
def test_loops_of_a_steady_coil_and_its_stack(rise):
    # 5.5 turns of radius R after a straight line, laid flat (rise 0: each loop on the last,
    # passing through) or stacked (each one diameter d = 2 sigma above the last): 5 loops,
    # each one turn of the tangent (2 pi, to the angle of one bond, b0 / R) and, but for the
    # first (the line's), of radius R about the axis; the coil is steady from the window of
    # loops 2-4 (STEADY_WINDOW = 3) with R_C = R, and the stack under the newest loop (its
    # mean height 4.5 rises up) is 1 layer, or 5.5.
    model = paper_model(N=10, dim=3)
    sigma, R = 0.125, 3.0
    x, end = laid(5.5, R, model.b0, rise=rise, line=20)
    rows = loop_rows(x, end - 1)
    assert len(rows) == 5
    for row in rows[1:]:
        assert row["turning"] == pytest.approx(2 * np.pi, abs=model.b0 / R)
        assert row["radius"] == pytest.approx(R, rel=2e-3)
        assert np.hypot(row["centre_x"], row["centre_z"]) < 0.5 * model.b0   # cut to a bond
    coil = coiling.steady_loops(rows, sigma, 2 * sigma)
    assert coil["steady"] and coil["R_C"] == pytest.approx(R, rel=2e-3) and coil["fed_steady"] == 4.0
    assert coil["n_steady"] == 4 and coil["R_C_err"] < 1e-3 * R
    assert coil["pattern"] == ("stacked steady coil" if rise else "flat steady coil")
    assert coil["layers"] == pytest.approx(1 + 4.5 * rise / (2 * sigma), abs=0.15)


def test_a_spiral_and_a_line_are_no_steady_coil():
    # Loops shrinking by 0.2 R each (an inward spiral, as the flat coils of a thick string), and
    # a line with half a loop: neither is steady, and each is named.
    model = paper_model(N=10, dim=3)
    x, end = laid(5.5, 3.0, model.b0, shrink=0.6)
    spiral = coiling.steady_loops(loop_rows(x, end - 1), 0.125, 0.25)
    assert not spiral["steady"] and np.isnan(spiral["R_C"]) and spiral["pattern"] == "flat inward spiral"
    x, end = laid(0.5, 3.0, model.b0, line=40)
    assert coiling.steady_loops(loop_rows(x, end - 1), 0.125, 0.25)["pattern"] == "line"


@pytest.mark.parametrize("self_contact", [True, False])
def test_the_newest_loop_of_a_stack_is_measured_on_the_pile(self_contact):
    # A stack: 3 turns of 36 beads (capsules of d = 0.25), each one d above the last and
    # shrinking by s = d / 4 a turn (radius R - s phi / 2 pi), so that only the first turn
    # touches the substrate and each bead rests on the one a turn below (sqrt(1 + 1/16) d <
    # 1.05 d away); the first 40 beads are on the substrate. With self-contact the beads resting
    # on the string are contact points too: they wind ~3 times and the newest loop is the last
    # turn (beads 72-107), of mean radius R - 2.5 s. Without self-contact nothing rests on the
    # string: the substrate's beads alone, ~40/36 windings, the newest loop beads 4-39, of mean
    # radius R - 0.6 s. Each within s / 5.
    d = 0.25
    model = paper_model(N=10, dim=3, contact="segments", diameter=d, self_contact=self_contact)
    R, s = 36 * model.b0 / (2 * np.pi), d / 4
    x, end = laid(3, R, model.b0, rise=d, shrink=s)
    on_substrate = np.arange(len(x)) < 40
    row, = coiling.coiling_rows(snapshot(x, on_substrate), model)
    if self_contact:
        assert row["coil_radius"] == pytest.approx(R - 2.5 * s, abs=s / 5)
        assert row["n_loops"] == pytest.approx(3.0, abs=0.1)
    else:
        assert row["coil_radius"] == pytest.approx(R - 0.6 * s, abs=s / 5)
        assert row["n_loops"] == pytest.approx(40 / 36, abs=0.1)
    assert row["contact_length"] == 40 * model.b0                       # the substrate's


@pytest.mark.parametrize("contact, d", [("beads", 0.5), ("segments", 0.25)])
def test_the_touchdown_is_the_newest_bead_that_rests(contact, d):
    # A stacked coil (each loop, 36 beads, one diameter d above the last) hanging from a vertical
    # piece: the newest resting bead is the last of the coil, on the loop below (not on the
    # substrate), for bead (d = b0) and for capsule contact (d = b0 / 2).
    model = paper_model(N=10, dim=3, contact=contact, diameter=d)
    x, end = laid(3, 36 * model.b0 / (2 * np.pi), model.b0, rise=d)
    on_substrate = x[:, 1] < 0.125 + 1e-9
    assert coiling.laid_end(x, on_substrate, model, len(x) - 2) == end - 1
    assert not on_substrate[end - 1]


def test_loops_csv_keeps_each_loop_as_laid_across_a_resume(tmp_path):
    # LoopsCSV (a feed in 3D: DIR/loops.csv, the summary's "coil"): a stacked coil of radius R
    # laid in two records (3.5 turns, then 5.5), each loop kept as it was when first complete;
    # its steady coil R_C = R (steady_loops), over L_g = L / (L / L_g). Its checkpoint (JSON, as
    # checkpoint.npz stores it) carries the loops: resumed on a string whose coil has since moved
    # by 0.5 along x, it keeps them as laid, where an observer begun there records them moved.
    model = paper_model(N=10, dim=3, L_over_Lg=(2.0,))
    R, sigma = 3.0, model.sigma
    sim = SimpleNamespace(model=model, fed_length=0.0)

    def snap(turns, shift=0.0):
        x, end = laid(turns, R, model.b0, rise=2 * sigma, line=20)
        x[:end, 0] += shift
        touching = np.arange(len(x)) < end
        s = snapshot(x, touching)
        return Snapshot(**{**s.__dict__, "n_free": np.array([len(x)])})

    path = tmp_path / "loops.csv"
    obs = coiling.LoopsCSV(path)
    obs.begin(sim)
    for fed, turns in ((1.0, 3.5), (2.0, 5.5)):
        sim.fed_length = fed
        obs.sample(snap(turns))
    rows = list(csv.DictReader(open(path)))
    assert [r["loop"] for r in rows] == ["1", "2", "3", "4", "5"] and set(rows[0]) == {"rod", *coiling.LOOP_COLUMNS}
    assert [float(r["fed_length"]) for r in rows] == [1.0, 1.0, 1.0, 2.0, 2.0]
    (c,) = obs.coils()
    assert c["steady"] and c["R_C"] == pytest.approx(R, rel=2e-3)
    assert c["R_C_over_Lg"] == pytest.approx(R / float(model.L_g[0]), rel=2e-3)
    saved = json.loads(json.dumps(obs.checkpoint()))
    resumed, fresh = coiling.LoopsCSV(path), coiling.LoopsCSV(tmp_path / "fresh.csv")
    resumed.resume(sim, saved)
    fresh.begin(sim)
    for o in (resumed, fresh):
        o.sample(snap(5.5, shift=0.5))
    assert list(csv.DictReader(open(path))) == rows
    moved = [float(r["centre_x"]) - float(a["centre_x"]) for r, a in zip(csv.DictReader(open(tmp_path / "fresh.csv")), rows)]
    assert moved == pytest.approx([0.5] * 5, abs=1e-5)
