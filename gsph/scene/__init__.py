"""Scenes: the initial particles of a case (fluid lattices, wall layers, solid boxes)."""

from .build import Scene, build_scene

__all__ = ["Scene", "build_scene"]
