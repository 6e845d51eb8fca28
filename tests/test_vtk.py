"""VTK series output: frames readable by meshio and pyvista, a .pvd that survives a killed run."""
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest
import pyvista as pv

from taichirod.friction import FREE, SLIP, STICK
from taichirod.observers.base import Snapshot
from taichirod.observers.vtk import SeriesWriter, VTKObserver, read_series
from shapes import arc, helix

FIELDS = ("velocity", "force", "contact", "friction", "curvature")


def snapshot(x, t, eps_y):
    """A Snapshot of the rods x [R, N, D] with recognisable synthetic fields."""
    r, n, d = x.shape
    friction = np.full((r, n), FREE)
    friction[:, : n // 3], friction[:, n // 3 : n // 2] = STICK, SLIP
    return Snapshot(t=t, eps_y=np.asarray(eps_y, dtype=float), x=x,
                    v=np.full((r, n, d), 0.5), force=np.arange(r * n * d, dtype=float).reshape(r, n, d),
                    substrate=np.zeros((r, n, d)), friction=friction,
                    curvature=np.tile(np.linspace(0.0, 1.0, n), (r, 1)))


@pytest.mark.parametrize("shape", [arc, helix], ids=["2d", "3d"])
def test_observer_frames_read_back(tmp_path, shape):
    obs = VTKObserver(tmp_path)
    snaps = [snapshot(shape(k=k)[None], t=0.25 * k, eps_y=[0.01 * k]) for k in range(3)]
    for snap in snaps:
        obs.sample(snap)
    obs.close()
    series = read_series(tmp_path / "series.pvd")
    assert [t for t, _ in series] == [0.0, 0.25, 0.5]
    assert [p.name for _, p in series] == [f"frame_{k:06d}.vtu" for k in range(3)]
    assert all(p.parent == (tmp_path / "frames").resolve() for _, p in series)

    snap, path = snaps[-1], series[-1][1]
    n, d = snap.x.shape[1:]
    m = meshio.read(path)
    assert m.points.shape == (n, 3)
    np.testing.assert_allclose(m.points[:, :d], snap.x[0])
    if d == 2:
        assert np.all(m.points[:, 2] == 0)
    assert sum(len(c.data) for c in m.cells) == n - 1
    assert set(FIELDS) <= set(m.point_data)
    assert m.point_data["velocity"].shape == m.point_data["force"].shape == (n, 3)
    np.testing.assert_allclose(m.point_data["force"][:, :d], snap.force[0])
    np.testing.assert_array_equal(m.point_data["friction"], snap.friction[0])
    np.testing.assert_array_equal(m.point_data["contact"], snap.contact[0].astype(int))
    np.testing.assert_allclose(m.point_data["curvature"], snap.curvature[0])
    assert m.field_data["t"][0] == 0.5 and m.field_data["eps_y"][0] == pytest.approx(0.02)
    assert m.field_data["rod"][0] == 0 and "n_free" not in m.field_data and "fed_length" not in m.field_data

    g = pv.read(path)
    assert g.n_points == n and g.n_cells == n - 1
    assert set(FIELDS) <= set(g.point_data.keys())
    assert g.point_data["velocity"].shape == (n, 3)
    assert g.field_data["t"][0] == 0.5 and g.field_data["eps_y"][0] == pytest.approx(0.02)


def test_pvd_lists_every_frame_with_time(tmp_path):
    writer = SeriesWriter(tmp_path, name="run")
    times = [0.0, 0.1, 0.30000000000000004, 2.5]
    for k, t in enumerate(times):
        writer.write(t, arc(k=k), {"curvature": np.zeros(30)}, {"eps_y": 0.0})
    root = ET.parse(tmp_path / "run.pvd").getroot()
    assert root.get("type") == "Collection"
    rows = root.findall("./Collection/DataSet")
    assert [float(r.get("timestep")) for r in rows] == times      # exact round trip
    assert [r.get("file") for r in rows] == [f"frames/frame_{k:06d}.vtu" for k in range(4)]
    assert pv.get_reader(tmp_path / "run.pvd").time_values == times


def test_abandoned_writer_leaves_readable_series(tmp_path):
    writer = SeriesWriter(tmp_path)
    for k in range(3):
        writer.write(0.5 * k, helix(k=k), {"curvature": np.ones(40)}, {"eps_y": 0.1 * k})
    # No close, no flush: the pvd on disk must already be complete.
    series = read_series(tmp_path / "series.pvd")
    assert [t for t, _ in series] == [0.0, 0.5, 1.0]
    assert [pv.read(p).field_data["eps_y"][0] for _, p in series] == pytest.approx([0.0, 0.1, 0.2])
    assert not list(tmp_path.rglob("*.tmp"))


def test_batch_of_three_rods_gives_three_series(tmp_path):
    obs = VTKObserver(tmp_path)
    x = np.stack([arc(k=k) for k in range(3)])
    for k in range(2):
        obs.sample(snapshot(x, t=float(k), eps_y=[0.0, 0.1, 0.2]))
    assert sorted(p.name for p in tmp_path.glob("*.pvd")) == [f"series_rod{r:03d}.pvd" for r in range(3)]
    for r in range(3):
        series = read_series(tmp_path / f"series_rod{r:03d}.pvd")
        assert [t for t, _ in series] == [0.0, 1.0]
        assert series[1][1] == (tmp_path / f"frames/rod{r:03d}/frame_000001.vtu").resolve()
        m = meshio.read(series[1][1])
        np.testing.assert_allclose(m.points[:, :2], x[r])
        assert m.field_data["rod"][0] == r and m.field_data["eps_y"][0] == pytest.approx(0.1 * r)


def test_chosen_fields_and_no_frame_twice_at_one_time(tmp_path):
    obs = VTKObserver(tmp_path, fields=["friction", "curvature"])
    for t in (0.0, 1.0, 1.0, 2.0):             # a record that falls on a movie frame: once
        obs.sample(snapshot(arc()[None], t=t, eps_y=[0.0]))
    series = read_series(tmp_path / "series.pvd")
    assert [t for t, _ in series] == [0.0, 1.0, 2.0]
    assert set(meshio.read(series[0][1]).point_data) == {"friction", "curvature"}
    with pytest.raises(ValueError):
        VTKObserver(tmp_path, fields=["speed"])


def test_n_free_written_as_field_data(tmp_path):
    """A snapshot of a feed stores its free beads and fed length in every frame."""
    obs = VTKObserver(tmp_path)
    snap = snapshot(arc()[None], t=0.0, eps_y=[0.0])
    obs.sample(Snapshot(**{**snap.__dict__, "n_free": np.array([7]), "fed_length": 2.5}))
    m = meshio.read(read_series(tmp_path / "series.pvd")[0][1])
    assert m.field_data["n_free"][0] == 7 and m.field_data["fed_length"][0] == 2.5
