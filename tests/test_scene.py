"""The scene schema: strict, round-trips, include and --set, one-line errors naming the key."""
import json
import re
from pathlib import Path

import pytest

from taichirod.model import from_scene as build_model
from taichirod.scene import SceneError, load_scene
from taichirod.scene.schema import Scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "scenes").rglob("*.toml"))

FULL = """\
# every table, no default left
seed = 3
[rod]
dim = 3
N = 12
length = 6.5
k_b = 8.0e4
k_st = 2.0e5
eps_LJ = 0.1
initial = "buckled"
clamp = "second_order"
noise = 2e-4
diameter = 0.8
[substrate]
enabled = false
mu = 0.4
mu_k = 0.3
v_th = 0.5
[self_contact]
enabled = false
k_ex = 400.0
geometry = "segments"
mu = 0.5
mu_k = 0.4
[gravity]
L_over_Lg = 2.0
[protocol]
kind = "cycle"
eps_max = 0.3
d_eps = 0.05
wait_factor = 1.0
eps_start = 0.1
settle = 0.5
height = 4.0
fed_length = 10.0
n_hang = 4
samples = 20
wait = 2.0
[integrator]
name = "ab2"
dt = 1e-7
chunk = 1000
tol = 1e-4
dt_init = 1e-7
event_tol = 1e-6
drag = 0.5
eps = 1e-5
eps_self = 1e-4
passes = 2
settle = false
[sweep]
L_over_Lg = [0.0, 1.0, 2.0]
[output]
dir = "runs/full"
vtk = false
every = 0.25
fields = ["friction", "curvature"]
progress = false
[render]
window_size = [320, 200]
fps = 12.0
field = "curvature"
tube_radius = 0.2
[render.camera]
position = [0.0, 5.0, 30.0]
focal_point = [0.0, 5.0, 0.0]
view_up = [0.0, 1.0, 0.0]
parallel_projection = true
parallel_scale = 8.0
"""


def write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def keys(model, prefix=""):
    """Every dotted key of the schema, tables first."""
    out = []
    for name, info in model.model_fields.items():
        sub = info.annotation
        if hasattr(sub, "model_fields"):
            out += keys(sub, f"{prefix}{name}.")
        else:
            out.append(prefix + name)
    return out


def value(scene, key):
    for name in key.split("."):
        scene = getattr(scene, name)
    return scene


def test_full_scene_round_trips(tmp_path):
    scene = load_scene(write(tmp_path, FULL))
    data = scene.model_dump(mode="json")
    assert Scene.model_validate(data) == scene
    assert Scene.model_validate(json.loads(json.dumps(data))) == scene
    # the text sets every key of the schema away from its default but the two that exclude mu_k
    # and the horizon, which needs settle = true
    default = Scene()
    same = [k for k in keys(Scene) if value(scene, k) == value(default, k)]
    assert same == ["substrate.mu_k_ratio", "integrator.horizon", "sweep.mu"]
    assert scene.render.camera.parallel_scale == 8.0 and scene.output.fields == ["friction", "curvature"]


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.relative_to(ROOT / "scenes").as_posix())
def test_scene_files_round_trip_and_say_what_they_show(path):
    assert path.read_text().startswith("# "), f"{path.name} must open with a comment"
    scene = load_scene(path)
    assert Scene.model_validate(scene.model_dump(mode="json")) == scene


def test_include_and_set(tmp_path):
    write(tmp_path, "[rod]\nN = 12\n[substrate]\nmu = 0.3\nmu_k_ratio = 0.5\n", "base.toml")
    write(tmp_path, "[render]\nfps = 7.0\n", "look.toml")
    path = write(tmp_path, 'include = ["base.toml", "look.toml"]\n[substrate]\nmu = 0.4\n')
    scene = load_scene(path, ["protocol.kind=pull", "sweep.mu=[0.1, 0.2]", "output.dir=runs/a b"])
    assert scene.rod.N == 12 and scene.render.fps == 7.0                     # from the includes
    assert scene.substrate.mu == 0.4 and scene.substrate.mu_k_ratio == 0.5   # this file on top
    assert scene.protocol.kind == "pull" and scene.sweep.mu == [0.1, 0.2]
    assert scene.output.dir == "runs/a b"                                    # a bare word: a string


def test_sweep_lists_zip_or_stand_alone():
    model = build_model(Scene.model_validate({"sweep": {"mu": [0.2, 0.6], "L_over_Lg": [0.0, 3.0]}}))
    assert model.mu == (0.2, 0.6) and model.L_over_Lg == (0.0, 3.0)          # zipped
    model = build_model(Scene.model_validate({"substrate": {"mu": 0.3}, "sweep": {"L_over_Lg": [1.0, 2.0, 4.0]}}))
    assert model.mu == (0.3,) * 3 and model.L_over_Lg == (1.0, 2.0, 4.0)     # alone, mu from its table
    assert model.terms.gravity


def test_mu_k_and_noise_reach_the_model():
    model = build_model(Scene.model_validate({"substrate": {"mu": 0.5, "mu_k": 0.2}, "rod": {"noise": 1e-3}}))
    assert model.mu_k == pytest.approx((0.2,)) and model.delta_x == pytest.approx(1e-3 * model.b0)
    assert build_model(Scene.model_validate({"rod": {"clamp": "second_order"}})).clamp_factor == 2.0
    assert build_model(Scene()).mu_k == pytest.approx((0.8,))                 # the SM's mu_k / mu


@pytest.mark.parametrize("sets, message", [
    (["protocol.eps_max=1.3"], "scene.toml: protocol.eps_max: must be in (0, 1), got 1.3"),
    (["rod.N=2"], "scene.toml: rod.N: must be >= 3, got 2"),
    (["substrate.mu=-0.1"], "scene.toml: substrate.mu: must be >= 0, got -0.1"),
    (["rod.length=-1.5"], "scene.toml: rod.length: must be > 0, got -1.5"),
    (["integrator.dt=0"], "scene.toml: integrator.dt: must be > 0, got 0"),
    (["rod.N=12.5"], "scene.toml: rod.N: must be a valid integer, got 12.5"),
    (["substrate.mu=high"], "scene.toml: substrate.mu: must be a valid number, got 'high'"),
    (["self_contact.enabled=1"], "scene.toml: self_contact.enabled: must be a valid boolean, got 1"),
    (["rod=3"], "scene.toml: rod: must be a table, got 3"),
    (["protocol.kind=twist"], "scene.toml: protocol.kind: must be 'push', 'pull', 'cycle' or 'feed', got 'twist'"),
    (["rod.colour=3"], "scene.toml: rod.colour: unknown key"),
    (["substrate.mu_kk=3"], "scene.toml: substrate.mu_kk: unknown key; did you mean mu_k?"),
    (["render.camera.zoom=2"], "scene.toml: render.camera.zoom: unknown key"),
    (["render.window_size=[8, 100]"], "scene.toml: render.window_size: must be >= 16, got 8"),
    (["rod.k_ex=500"], "scene.toml: rod.k_ex: unknown key"),                   # moved to self_contact
    (["sweep.mu=[0.2, -1]"], "scene.toml: sweep.mu: every value must be >= 0, got -1"),
    (["sweep.mu=[0.2]", "sweep.L_over_Lg=[1, 2]"],
     "scene.toml: sweep: mu and L_over_Lg are zipped and must have the same length, got 1 and 2"),
    (["substrate.mu_k=0.9"], "scene.toml: substrate.mu_k: must be <= mu = 0.5, got 0.9"),
    (["substrate.mu_k=0.2", "substrate.mu_k_ratio=0.5"], "scene.toml: substrate.mu_k: give mu_k or mu_k_ratio, not both"),
    (["protocol.kind=feed", "protocol.height=4"], "scene.toml: protocol.fed_length: the feed protocol needs it [2 b0]"),
    (["protocol.eps_start=0.5"], "scene.toml: protocol.eps_start: must be <= eps_max = 0.2, got 0.5"),
    (["integrator.horizon=-2"], "scene.toml: integrator.horizon: must be > 0, got -2"),
    (["integrator.horizon=10", "integrator.settle=false"],
     "scene.toml: integrator.horizon: buries the settled coil, so it needs integrator.settle = true"),
    (["output.fields=['speed']"], "scene.toml: output.fields: must be 'velocity', 'force', 'contact', 'friction' or 'curvature', got 'speed'"),
    (["rod.N"], "scene.toml: --set 'rod.N': expected key=value"),
    (["substrate.mu.x=3"], "scene.toml: --set substrate.mu.x: mu is not a table"),
])
def test_every_error_is_one_line_naming_the_key(tmp_path, sets, message):
    path = write(tmp_path, "[substrate]\nmu = 0.5\n[protocol]\neps_max = 0.2\n")
    with pytest.raises(SceneError) as e:
        load_scene(path, sets)
    assert str(e.value) == message


@pytest.mark.parametrize("text, pattern", [
    ("[rod\nN = 3\n", r"^scene\.toml: not valid TOML: .*line 1"),
    ('include = "missing.toml"\n', r"^scene\.toml: include: 'missing\.toml' is not a file beside it$"),
    ('include = ""\n', r"^scene\.toml: include: '' is not a file beside it$"),   # found by the fuzz test
    ('include = "scene.toml"\n', r"^scene\.toml: include: circular include$"),
    ("include = 3\n", r"^scene\.toml: include: must be a file name or a list of them, got 3$"),
])
def test_file_errors_are_one_line(tmp_path, text, pattern):
    with pytest.raises(SceneError) as e:
        load_scene(write(tmp_path, text))
    assert re.match(pattern, str(e.value)) and "\n" not in str(e.value), str(e.value)


def test_readme_documents_every_key():
    readme = (ROOT / "README.md").read_text()
    missing = [k for k in keys(Scene) if f"`{k}`" not in readme]
    assert not missing, f"README.md does not document {missing}"


@pytest.mark.parametrize("key, value", [
    ("integrator.dt", "inf"), ("sweep.mu", "[nan]"), ("rod.length", "inf"), ("rod.k_b", "inf"),
    ("protocol.wait_factor", "inf"), ("protocol.settle", "inf"), ("output.every", "inf"),
    ("gravity.L_over_Lg", "-inf"), ("render.camera.position", "[nan, 0, 0]"), ("integrator.drag", "inf"),
    ("integrator.eps_self", "nan"), ("integrator.horizon", "inf"),
])
def test_inf_and_nan_are_refused_naming_the_key(key, value):
    # once: dt = inf ran 0 steps and exited 0, mu = nan ran and reported P, rod.length = inf
    # raised an OverflowError traceback, a NaN camera wrote a blank PNG
    with pytest.raises(SceneError) as e:
        load_scene(ROOT / "scenes" / "pinned.toml", [f"{key}={value}"])
    msg = str(e.value)
    assert "\n" not in msg and f"{key}: must be a finite number" in msg, msg


def test_a_non_utf8_include_is_reported_against_itself(tmp_path):
    # once reported against the including file
    (tmp_path / "bad.toml").write_bytes(b"[rod]\nN = 30 # \xff\n")
    main = write(tmp_path, 'include = "bad.toml"\n')
    with pytest.raises(SceneError, match=r"^bad.toml: not UTF-8 text \(byte 15\)"):
        load_scene(main, [])
