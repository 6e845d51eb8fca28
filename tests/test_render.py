"""Off-screen rendering of a VTK series: stills are not blank, movies have one frame per VTK frame."""
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from taichirod.observers.vtk import SeriesWriter
from taichirod.render import SUBSTRATE_COLOR, render_series
from shapes import arc, helix

SIZE = (320, 240)
N_FRAMES = 5


def write_series(out_dir, shape):
    """N_FRAMES frames of a chain: first third stick (blue), middle sixth slip (red), rest free."""
    writer = SeriesWriter(out_dir)
    for k in range(N_FRAMES):
        x = shape(k=k)
        n = len(x)
        friction = np.zeros(n, dtype=np.int32)
        friction[: n // 3], friction[n // 3 : n // 2] = 1, 2
        writer.write(0.5 * k, x, {"friction": friction, "velocity": np.full((n, 3), 0.1 * k),
                                  "curvature": np.linspace(0.0, 1.0, n)}, {"eps_y": 0.01 * k})
    return writer.pvd_path


@pytest.fixture(scope="module", params=[arc, helix], ids=["2d", "3d"])
def series(request, tmp_path_factory):
    return write_series(tmp_path_factory.mktemp(request.param.__name__), request.param)


def masks(img):
    """Boolean masks of the stick (blue) and slip (red) tube colours in an RGB image."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (b > 120) & (b - r > 60), (r > 120) & (r - b > 80) & (r - g > 50)


def substrate_mask(img):
    """Pixels of the (shaded) substrate colour: its chromaticity, whatever the brightness."""
    rgb = img.astype(float)
    total = rgb.sum(axis=2, keepdims=True)
    target = np.array(to_rgb(SUBSTRATE_COLOR))
    chroma = np.divide(rgb, total, out=np.zeros_like(rgb), where=total > 0)
    return (np.abs(chroma - target / target.sum()).max(axis=2) < 0.02) & (total[..., 0] > 30)


def test_still_not_blank_with_tube_colours(series, tmp_path):
    png = tmp_path / "still.png"
    assert render_series(series, out_png=png, window_size=SIZE) == [png]
    img = np.asarray(Image.open(png).convert("RGB"))
    assert img.shape == (SIZE[1], SIZE[0], 3)
    assert img.std() > 20
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50
    # The tube, below the band of caption and scalar bar, shows both states.
    blue, red = masks(img[int(0.25 * SIZE[1]):])
    assert blue.sum() > 100 and red.sum() > 20
    # Framing: the chain spans a good part of the view and is not cut at the sides.
    cols = np.flatnonzero((blue | red).any(axis=0))
    assert cols.min() > 0 and cols.max() < SIZE[0] - 1 and cols.max() - cols.min() > 0.15 * SIZE[0]


def test_gif_mp4_and_frames_one_per_vtk_frame(series, tmp_path):
    gif, mp4 = tmp_path / "movie.gif", tmp_path / "movie.mp4"
    written = render_series(series, movie=gif, frames_dir=tmp_path / "png", window_size=SIZE)
    assert written[-1] == gif and len(written) == N_FRAMES + 1
    with Image.open(gif) as im:
        assert im.n_frames == N_FRAMES and im.size == SIZE
    assert render_series(series, movie=mp4, field="velocity", window_size=SIZE, fps=10) == [mp4]
    n_frames, secs = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    assert n_frames == N_FRAMES and secs == pytest.approx(N_FRAMES / 10, abs=0.15)

    # Fixed camera: the substrate (never moving) has the same extent on screen in every frame.
    frames = [np.asarray(Image.open(p).convert("RGB")).astype(int) for p in written[:-1]]
    ground = [substrate_mask(f) for f in frames]
    boxes = [np.array([rows.min(), rows.max(), cols.min(), cols.max()])   # ignoring stray pixels
             for rows, cols in ((np.flatnonzero(g.sum(1) > 10), np.flatnonzero(g.sum(0) > 3))
                                for g in ground)]
    assert ground[0].sum() > 500
    assert all(np.abs(b - boxes[0]).max() <= 2 for b in boxes)
    # ... while the chain moves: every frame redraws the tube, not only the caption.
    tubes = [np.logical_or(*masks(f[int(0.25 * SIZE[1]):])) for f in frames]
    assert all((a != b).sum() > 30 for a, b in zip(tubes, tubes[1:]))


def test_camera_override_and_errors(series, tmp_path):
    auto, custom = tmp_path / "auto.png", tmp_path / "custom.png"
    render_series(series, out_png=auto, window_size=SIZE)
    render_series(series, out_png=custom, window_size=SIZE, field="curvature",
                  camera=dict(position=(0, 40, 0.1), focal_point=(0, 0, 0), view_up=(0, 0, -1),
                              parallel_projection=False))
    assert not np.array_equal(np.asarray(Image.open(auto)), np.asarray(Image.open(custom)))
    with pytest.raises(KeyError):
        render_series(series, out_png=auto, field="no_such_field")
    with pytest.raises(ValueError):
        render_series(series, movie=tmp_path / "movie.avi")
    with pytest.raises(ValueError):
        render_series(series, out_png=auto, camera=dict(zoom=2))


def test_committed_renders_are_small_and_shown():
    root = Path(__file__).resolve().parents[1]
    files = sorted((root / "renders").glob("*.png")) + sorted((root / "renders").glob("*.gif"))
    assert len(files) >= 4
    readme = (root / "README.md").read_text()
    for path in files:
        assert path.stat().st_size < 2 * 2**20, f"{path.name} is over 2 MB"
        assert f"(renders/{path.name})" in readme, f"README.md does not show {path.name}"


def test_feed_string_not_yet_fed_is_left_out(tmp_path):
    """A frame with field data n_free draws beads 0..n_free+1 (the free ones and the clamp pair):
    a feed's stack of unfed beads, here 60 beads up the vertical, changes nothing on screen."""
    x = helix()
    n = len(x)
    stack = np.column_stack([np.zeros(60), x[-1, 1] + 0.5 * np.arange(1, 61), np.zeros(60)])
    for name, points, extra in (("cut", x, {}), ("fed", np.vstack([x, stack]), {"n_free": n - 2})):
        writer = SeriesWriter(tmp_path / name)
        k = len(points)
        writer.write(0.0, points, {"friction": np.r_[np.ones(n // 2), np.zeros(k - n // 2)].astype(np.int32)},
                     {"eps_y": 0.0, **extra})
        render_series(writer.pvd_path, out_png=tmp_path / f"{name}.png", window_size=SIZE)
    cut, fed = (np.asarray(Image.open(tmp_path / f"{n}.png").convert("RGB")) for n in ("cut", "fed"))
    assert np.array_equal(cut, fed)


def test_caption_shows_eps_y_or_the_fed_length(tmp_path):
    import pyvista as pv

    from taichirod.render import _caption
    writer = SeriesWriter(tmp_path)
    push = writer.write(1.5, arc(), {}, {"eps_y": 0.125})
    feed = writer.write(2.0, arc(), {}, {"eps_y": 0.9, "n_free": 10, "fed_length": 7.25})
    assert _caption(pv.read(push), 1.5) == "t = 1.5, eps_y = 0.125"
    assert _caption(pv.read(feed), 2.0) == "t = 2, fed 7.25"
