"""Load a TOML scene: ``include`` (relative path, merged under this file's tables),
``--set key=value`` overrides, then strict validation. Every failure is one line."""
from __future__ import annotations

import tomllib
from pathlib import Path

from pydantic import ValidationError

from .schema import Scene


class SceneError(ValueError):
    """A scene that cannot be used; str() is the one-line message for the user."""


def _merge(base: dict, top: dict) -> dict:
    out = dict(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read(path: Path, seen: tuple = ()) -> dict:
    if path in seen:
        raise SceneError(f"{path}: include: circular include")
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file")
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{path}: not valid TOML: {e}")
    inc = data.pop("include", None)
    if inc is None:
        return data
    if not isinstance(inc, str):
        raise SceneError(f"{path}: include: must be a file name, got {inc!r}")
    return _merge(_read((path.parent / inc).resolve(), seen + (path,)), data)


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text                                   # a bare word: a string


def apply_sets(data: dict, sets: list[str], source: str) -> dict:
    """Apply ``key.sub=value`` overrides (values parsed as TOML, else as strings)."""
    data = _merge({}, data)
    for item in sets:
        key, eq, text = item.partition("=")
        if not eq or not key.strip():
            raise SceneError(f"{source}: --set {item!r}: expected key=value")
        parts = key.strip().split(".")
        node = data
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise SceneError(f"{source}: --set {key}: {p} is not a table")
        node[parts[-1]] = _parse_value(text.strip())
    return data


def _range(loc: tuple) -> str | None:
    """'must be in (0, 1)', '>= 0', ... from the bounds of the schema field at loc."""
    model, info = Scene, None
    for key in loc:
        info = model.model_fields.get(key) if hasattr(model, "model_fields") else None
        if info is None:
            return None
        model = info.annotation
    lo = hi = None
    for m in info.metadata:
        for attr, side in (("gt", "("), ("ge", "[")):
            if getattr(m, attr, None) is not None:
                lo = (side, getattr(m, attr))
        for attr, side in (("lt", ")"), ("le", "]")):
            if getattr(m, attr, None) is not None:
                hi = (side, getattr(m, attr))
    if lo and hi:
        return f"must be in {lo[0]}{lo[1]:g}, {hi[1]:g}{hi[0]}"
    if lo:
        return f"must be {'>' if lo[0] == '(' else '>='} {lo[1]:g}"
    if hi:
        return f"must be {'<' if hi[0] == ')' else '<='} {hi[1]:g}"
    return None


def _describe(err: dict) -> str:
    loc = tuple(p for p in err["loc"] if not isinstance(p, int))
    where = ".".join(map(str, loc)) or "scene"
    kind = err["type"]
    if kind == "extra_forbidden":
        return f"{where}: unknown key"
    msg = err["msg"].removeprefix("Value error, ")
    if kind == "value_error" and ":" in msg:
        return msg                                   # our own validators name the key already
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        msg = _range(loc) or msg
    return f"{where}: {msg}, got {err.get('input')!r}"


def validate(data: dict, source: str) -> Scene:
    try:
        return Scene.model_validate(data)
    except ValidationError as e:
        raise SceneError(f"{source}: {_describe(e.errors()[0])}")


def load_scene(path, sets: list[str] = ()) -> Scene:
    """Read, include, override and validate a scene file."""
    path = Path(path)
    return validate(apply_sets(_read(path.resolve()), list(sets), path.name), path.name)
