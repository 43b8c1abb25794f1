"""Procedural models as GLB files (the library's unit cylinders and spheres): fixtures for
tests and examples that need a model without shipping one."""

from __future__ import annotations

import os
from typing import Union

from . import _facetlod

_Path = Union[str, "os.PathLike[str]"]


def cylinder(path: _Path, segments: int) -> str:
    """Writes a capped unit cylinder with ``segments`` sides to ``path`` (a ``.glb``)."""
    return _write(path, _facetlod.cylinder_glb(segments))


def uv_sphere(path: _Path, stacks: int, slices: int) -> str:
    """Writes a unit UV sphere of ``stacks`` × ``slices`` quads to ``path`` (a ``.glb``)."""
    return _write(path, _facetlod.uv_sphere_glb(stacks, slices))


def _write(path: _Path, data: bytes) -> str:
    path = os.fspath(path)
    with open(path, "wb") as f:
        f.write(data)
    return path
