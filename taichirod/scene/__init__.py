"""Scenes: strict TOML schema (``schema``) and its loader (``loader``)."""
from .loader import SceneError, load_scene

__all__ = ["SceneError", "load_scene"]
