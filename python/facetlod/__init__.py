"""facetlod: perceptual LOD visibility tables, baked in-process by the Rust library.

    import facetlod
    report = facetlod.bake("bunny.glb", settings={"preset": "preview"})
    table = facetlod.Table.open(report.output)
    table.select(light=100, observer=0.5, distance=32, threshold=0.25).lod

``facetlod.plan(folder)`` lists the jobs ``facetlod bake FOLDER --output-dir OUT`` would run,
and ``facetlod.ray.bake_all(folder, out)`` runs them on a Ray cluster.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any, Callable, Mapping, Optional, Sequence, Union

from . import _facetlod, procedural
from ._facetlod import (
    BakeError,
    ConfigError,
    Error,
    ExportError,
    InputError,
    Job,
    LoadError,
    PartError,
    Report,
    Selection,
    Table,
    TableError,
    WriteError,
    __version__,
)

__all__ = [
    "BakeError",
    "ConfigError",
    "Error",
    "ExportError",
    "InputError",
    "Job",
    "LoadError",
    "PartError",
    "Report",
    "Selection",
    "Table",
    "TableError",
    "WriteError",
    "bake",
    "export",
    "merge",
    "part_path",
    "plan",
    "print_config",
    "procedural",
    "settings_of",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]
Settings = Union[None, Mapping[str, Any], PathLike, Any]


def _settings(settings: Settings) -> Any:
    """A dataclass as its dict; a dict, a path or None as they are."""
    if dataclasses.is_dataclass(settings) and not isinstance(settings, type):
        return dataclasses.asdict(settings)
    if isinstance(settings, Mapping) and not isinstance(settings, dict):
        return dict(settings)
    return settings


def bake(
    model: Optional[PathLike] = None,
    lods: Optional[Sequence[PathLike]] = None,
    generate: Optional[Sequence[float]] = None,
    settings: Settings = None,
    output: Optional[PathLike] = None,
    *,
    reference: Optional[PathLike] = None,
    output_dir: Optional[PathLike] = None,
    force: bool = False,
    jobs: int = 0,
    progress: Optional[Callable[[dict], Any]] = None,
    max_memory: Optional[str] = None,
    pack: Optional[str] = None,
    part: Union[None, tuple[int, int], str] = None,
    allow_external_uris: bool = False,
    max_image_size: Optional[int] = None,
) -> Report:
    """Bakes one model's table in this process, as ``facetlod bake MODEL`` does.

    ``model`` is LOD 0 (None: the built-in cylinder demo); ``lods`` its LOD files, finest
    first, or ``generate`` triangle ratios in (0, 1) for meshoptimizer LODs (neither: the LODs
    inside the file, or a perceptually generated chain). ``settings`` has the keys of the TOML
    config (``{"preset": "preview", "render": {"views": [0, 8]}}``, dotted keys too), or is the
    path of a config file. ``output`` defaults to ``OUTPUT_DIR/NAME.facetlod``. The GIL is
    released during the bake; ``progress(event)`` gets dicts with ``kind`` (begin, advance,
    estimated, warning, info, end), ``done``, ``total`` and ``message``.

    ``part=(k, n)`` (or ``"K/N"``) bakes only part k of n of the grid (a deterministic share
    of the camera distances) into ``NAME.part-K-of-N.facetlod-part`` beside ``output``, as
    ``facetlod bake --part K/N``; :func:`merge` joins the n parts into the table.

    Raises ``ConfigError``, ``InputError``, ``LoadError``, ``WriteError``, ``BakeError`` or
    ``PartError``.
    """
    return _facetlod.bake_model(
        model,
        lods,
        generate,
        _settings(settings),
        output,
        reference=reference,
        output_dir=output_dir,
        force=force,
        jobs=jobs,
        progress=progress,
        max_memory=max_memory,
        pack=pack,
        part=part,
        allow_external_uris=allow_external_uris,
        max_image_size=max_image_size,
    )


def plan(
    source: Union[PathLike, Sequence[PathLike]],
    settings: Settings = None,
    output_dir: Optional[PathLike] = None,
    *,
    generate: Optional[Sequence[float]] = None,
    allow_external_uris: bool = False,
    max_image_size: Optional[int] = None,
) -> list[Job]:
    """One ``Job`` per asset of ``source``, exactly as ``facetlod bake SOURCE --output-dir
    OUTPUT_DIR`` expands it: a folder (``NAME-0.5.glb`` and ``NAME_LOD1.glb`` are LODs of
    ``NAME.glb``), a manifest (``.toml``), a model file, or a list of them. Each job has its
    ``inputs``, ``content_hash``, ``estimated_seconds``, ``output`` and ``up_to_date``; an
    input that cannot become a job has ``error`` set instead of failing the plan.
    """
    return _facetlod.plan(
        source,
        _settings(settings),
        output_dir,
        generate=generate,
        allow_external_uris=allow_external_uris,
        max_image_size=max_image_size,
    )


def export(
    table: Union[Table, PathLike, bytes],
    format: str,
    *,
    threshold: float = 0.25,
    light: float = 100.0,
    observer: float = 0.5,
    margin: Optional[float] = None,
    fov: Optional[float] = None,
    viewport: Optional[float] = None,
    radius: Optional[float] = None,
    center: Optional[Sequence[float]] = None,
    name: str = "object",
    output: Optional[PathLike] = None,
) -> dict[str, bytes]:
    """The table's switch distances in an engine's file, as ``facetlod export``: ``format``
    is ``unity``, ``unreal``, ``godot``, ``bevy``, ``threejs``, ``json`` or ``csv`` (``gltf``
    needs the chain's meshes: use the CLI). Returns ``{suffix: bytes}`` (``""`` is the main
    file); with ``output`` the files are also written there (extra files beside it).
    """
    if not isinstance(table, Table):
        table = Table.open(table)
    return _facetlod.export(
        table,
        format,
        threshold=threshold,
        light=light,
        observer=observer,
        margin=margin,
        fov=fov,
        viewport=viewport,
        radius=radius,
        center=None if center is None else list(center),
        name=name,
        output=output,
    )


def merge(parts: Sequence[PathLike], output: PathLike) -> Report:
    """Joins the part files of one bake (all n of them, any order) into the table ``output``,
    written atomically, as ``facetlod merge PART... -o TABLE``: byte-identical to the whole
    bake's table, content hash included. The report's ``status`` is ``merged``. Raises
    ``PartError`` (missing, repeated, foreign or damaged parts) or ``WriteError``.
    """
    return _facetlod.merge([os.fspath(p) for p in parts], os.fspath(output))


def part_path(table: PathLike, k: int, n: int) -> str:
    """The part file of part ``k`` of ``n`` beside ``table``: ``bunny.facetlod`` ->
    ``bunny.part-2-of-3.facetlod-part``."""
    return _facetlod.part_path(os.fspath(table), k, n)


def print_config(settings: Settings = None) -> str:
    """The effective settings as a TOML config file (``facetlod bake --print-config``)."""
    return _facetlod.print_config(_settings(settings))


def settings_of(settings: Settings = None) -> dict:
    """The effective settings as a dict (every key, the preset applied and validated);
    needs Python 3.11's ``tomllib`` (or the ``tomli`` package on older Pythons)."""
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        import tomli as tomllib  # type: ignore[no-redef]

    return tomllib.loads(print_config(settings))
