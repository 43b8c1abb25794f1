"""Shared fixtures: the `facetlod` binary built from this tree (for byte-identity checks), the
shared models beside the repository, small settings, and generated glTF assets."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess

import pytest

import facetlod

REPO = pathlib.Path(__file__).resolve().parents[2]

#: The preview grid (its lights, observer and camera distances unchanged), rendered from 3 of
#: the 24 views at 128 pixels high instead of 360, to keep the suite's time down.
TINY = {"preset": "preview", "render": {"views": [0, 9, 17], "viewport_height": 128}}
#: The same as a config file for `facetlod bake --config`.
TINY_TOML = 'preset = "preview"\n\n[render]\nviews = [0, 9, 17]\nviewport_height = 128\n'


def in_ci() -> bool:
    return os.environ.get("CI") == "true"


def missing(what: str) -> None:
    """A missing prerequisite: a notice and a skip, or a failure under CI=true."""
    if in_ci():
        pytest.fail(f"{what} (required when CI=true)")
    print(f"notice: {what}: test skipped")
    pytest.skip(what)


@pytest.fixture(scope="session")
def facetlod_bin() -> pathlib.Path:
    """`facetlod` from this tree: $FACETLOD_BIN, else the target dir's debug build (the one
    `cargo test --workspace` builds; the dev profile is optimised), else its release build."""
    if os.environ.get("FACETLOD_BIN"):
        path = pathlib.Path(os.environ["FACETLOD_BIN"])
    else:
        target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
        path = target / "debug" / "facetlod"
        if not path.is_file():
            path = target / "release" / "facetlod"
    if not path.is_file():
        missing(f"no facetlod binary at {path} (cargo build -p facetlod)")
    return path


@pytest.fixture(scope="session")
def shared_models() -> pathlib.Path:
    """../shared/models beside the repository ($FACETLOD_SHARED overrides ../shared)."""
    shared = pathlib.Path(os.environ.get("FACETLOD_SHARED", REPO.parent / "shared"))
    models = shared / "models"
    if not (models / "stanford-bunny.glb").is_file():
        missing(f"shared models not found in {models}")
    return models


def run_cli(binary: pathlib.Path, *args: object) -> subprocess.CompletedProcess:
    """Runs the binary; its output is kept for the assertion message."""
    return subprocess.run(
        [str(binary), *map(str, args)], capture_output=True, text=True, timeout=600
    )


def write_config(path: pathlib.Path, text: str = TINY_TOML) -> pathlib.Path:
    path.write_text(text, encoding="utf-8")
    return path


def generated_library(folder: pathlib.Path, count: int = 9) -> list[str]:
    """`count` assets of generated cylinders and spheres, each with LOD files named as a
    folder bake groups them (`NAME_LOD1.glb`, `NAME-0.5.glb`); returns the asset names."""
    folder.mkdir(parents=True, exist_ok=True)
    names = []
    for i in range(count):
        if i % 2 == 0:
            name = f"cyl{i}"
            base = 24 + 8 * i
            facetlod.procedural.cylinder(folder / f"{name}.glb", base)
            facetlod.procedural.cylinder(folder / f"{name}_LOD1.glb", base // 2)
            facetlod.procedural.cylinder(folder / f"{name}_LOD2.glb", base // 4)
        else:
            name = f"sphere{i}"
            facetlod.procedural.uv_sphere(folder / f"{name}.glb", 12 + i, 24 + 2 * i)
            facetlod.procedural.uv_sphere(folder / f"{name}-0.5.glb", 8, 16)
        names.append(name)
    return names


def tables_of(folder: pathlib.Path) -> dict[str, bytes]:
    """Every table in a folder, by file name."""
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.facetlod"))}


def copy_tree(src: pathlib.Path, dst: pathlib.Path) -> None:
    shutil.copytree(src, dst)
