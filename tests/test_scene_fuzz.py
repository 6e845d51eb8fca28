"""Property-based test of the scene loader (hypothesis): random and mutated documents - wrong
types, missing and extra tables, NaN and +-inf, huge and negative numbers, unknown keys, bytes
that are not UTF-8, circular and missing includes, random --set overrides. The loader must either
return a valid Scene or raise its one documented error, SceneError, whose message is one line
naming the file; never anything else, and never hang (each case has a deadline)."""
import math
import re
import shutil
import tempfile
import tomllib
from pathlib import Path

from hypothesis import given, settings, strategies as st

from taichirod.scene import SceneError, load_scene
from taichirod.scene.schema import Scene

SCENES = sorted(Path("scenes").glob("*.toml"))
TABLES = {name: list(info.annotation.model_fields) for name, info in Scene.model_fields.items()
          if hasattr(info.annotation, "model_fields")}
KEYS = [f"{t}.{k}" for t, keys in TABLES.items() for k in keys] + ["seed", "include", "rod", "nope.x"]

numbers = st.one_of(st.integers(-10**30, 10**30), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0, -1, 1e308, -1e308, 1e-320, 2**63, math.nan, math.inf]))
values = st.recursive(
    st.one_of(numbers, st.booleans(), st.text(max_size=8), st.sampled_from(TABLES["integrator"])),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.sampled_from(KEYS + ["x"]), inner, max_size=3)),
    max_leaves=6)
TRIED = {"cases": 0, "accepted": 0}


def toml_value(v) -> str:
    """A TOML literal of v (inf / nan spelled as TOML does)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f'"{k}" = {toml_value(x)}' for k, x in v.items()) + "}"


def check(path: Path, sets=()) -> None:
    TRIED["cases"] += 1
    try:
        scene = load_scene(path, list(sets))
    except SceneError as e:
        message = str(e)
        assert "\n" not in message and re.match(r"[^:]+\.toml: \S", message), message
        return
    assert isinstance(scene, Scene)
    TRIED["accepted"] += 1


FUZZ = settings(max_examples=150, deadline=2000)


@FUZZ
@given(base=st.sampled_from(SCENES), edits=st.lists(st.tuples(st.sampled_from(KEYS), values), max_size=4))
def test_mutated_scenes_load_or_raise_one_line(base, edits):
    """A real scene with random keys set to random values, in the file and as --set overrides."""
    doc = tomllib.loads(base.read_text())
    for key, value in edits:
        *tables, leaf = key.split(".")
        node = doc
        for t in tables:
            node = node.setdefault(t, {}) if isinstance(node.get(t, {}), dict) else {}
        node[leaf] = value
    text = "".join(f"{k} = {toml_value(v)}\n" for k, v in doc.items())
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copytree(base.parent, tmp, dirs_exist_ok=True)     # its includes
        path = Path(tmp) / base.name
        path.write_text(text)
        check(path)
    check(base, [f"{k}={toml_value(v)}" for k, v in edits])


@FUZZ
@given(data=st.binary(max_size=200))
def test_random_bytes_load_or_raise_one_line(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bytes.toml"
        path.write_bytes(data)
        check(path)


@FUZZ
@given(doc=st.dictionaries(st.sampled_from(list(TABLES) + ["seed", "extra"]), values, max_size=5),
       include=st.sampled_from([None, "self", "loop", "missing", "bad_utf8", [1, 2]]))
def test_random_documents_and_includes_load_or_raise_one_line(doc, include):
    """Random documents, including themselves, each other in a loop, a missing file or one that
    is not UTF-8."""
    with tempfile.TemporaryDirectory() as tmp:
        write_and_check(Path(tmp), doc, include)


def write_and_check(tmp_path: Path, doc: dict, include) -> None:
    (tmp_path / "a.toml").write_text('include = "b.toml"\n')
    (tmp_path / "b.toml").write_text('include = "a.toml"\n')
    (tmp_path / "bad.toml").write_bytes(b"[rod]\nN = 3\xff\n")
    head = {None: "", "self": 'include = "doc.toml"\n', "loop": 'include = "a.toml"\n',
            "missing": 'include = "gone.toml"\n', "bad_utf8": 'include = "bad.toml"\n',
            }.get(include if isinstance(include, str) or include is None else "", "include = [1, 2]\n")
    body = "".join(f"{k} = {toml_value(v)}\n" for k, v in doc.items())
    path = tmp_path / "doc.toml"
    path.write_text(head + body)
    check(path)


def test_report_how_many_cases_were_tried():
    # runs after the fuzz tests of this module (pytest keeps the file's order)
    print(f"\nscene fuzz: {TRIED['cases']} documents tried, {TRIED['accepted']} accepted")
    assert TRIED["cases"] >= 3 * 150
    try:
        tomllib.loads("x = nan")
    except tomllib.TOMLDecodeError:                    # pragma: no cover
        raise AssertionError("TOML must spell nan for these cases")
