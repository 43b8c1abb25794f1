"""Type stubs of the extension module (Rust, PyO3): see ``facetlod`` for the documented API."""

from os import PathLike
from typing import Any, Callable, Optional, Sequence, Union

_Path = Union[str, PathLike[str]]
_Settings = Union[None, dict[str, Any], _Path]
_Progress = Optional[Callable[[dict[str, Any]], Any]]
_Part = Union[None, tuple[int, int], str]

__version__: str

class Error(Exception):
    kind: str

class ConfigError(Error): ...
class InputError(Error): ...
class BakeError(Error): ...
class LoadError(BakeError): ...
class WriteError(BakeError): ...
class TableError(Error): ...
class ExportError(Error): ...
class PartError(Error): ...

class Report:
    status: str
    name: str
    output: str
    content_hash: str
    bytes: int
    lods: list[dict[str, Any]]
    cells: int
    views: int
    rays: int
    seconds: float
    estimated_seconds: float
    timings: dict[str, float]
    memory_estimate: int
    lod_files: list[str]
    generated: Optional[str]
    no_lods_needed: Optional[str]
    warnings: list[str]
    @property
    def message(self) -> Optional[str]: ...

class Job:
    @property
    def name(self) -> str: ...
    @property
    def model(self) -> Optional[str]: ...
    @property
    def lods(self) -> list[str]: ...
    @property
    def inputs(self) -> list[str]: ...
    @property
    def output(self) -> Optional[str]: ...
    @property
    def content_hash(self) -> Optional[str]: ...
    @property
    def error(self) -> Optional[str]: ...
    @property
    def up_to_date(self) -> bool: ...
    @property
    def estimated_seconds(self) -> float: ...
    @property
    def camera_distances(self) -> list[float]: ...
    @property
    def settings_toml(self) -> str: ...
    def bake(
        self,
        *,
        force: bool = False,
        jobs: int = 0,
        progress: _Progress = None,
        max_memory: Optional[str] = None,
        pack: Optional[str] = None,
        part: _Part = None,
    ) -> Report: ...
    def to_json(self) -> str: ...
    @classmethod
    def from_json(cls, text: str) -> Job: ...

class Selection:
    lod: int
    probability: float
    outside_grid: bool

class Table:
    @classmethod
    def open(cls, source: Union[_Path, bytes]) -> Table: ...
    def select(
        self, light: float = 100.0, observer: float = 0.5, distance: float = 8.0, threshold: float = 0.25
    ) -> Selection: ...
    def probabilities(self, light: float = 100.0, observer: float = 0.5, distance: float = 8.0) -> list[float]: ...
    def switch_distances(self, light: float = 100.0, observer: float = 0.5, threshold: float = 0.25) -> list[float]: ...
    @property
    def lod_count(self) -> int: ...
    @property
    def triangle_counts(self) -> list[int]: ...
    @property
    def lights(self) -> list[float]: ...
    @property
    def observer_distances(self) -> list[float]: ...
    @property
    def camera_distances(self) -> list[float]: ...
    @property
    def content_hash(self) -> str: ...
    @property
    def path(self) -> Optional[str]: ...
    def to_bytes(self) -> bytes: ...

def plan(
    source: Union[_Path, Sequence[_Path]],
    settings: _Settings = None,
    output_dir: Optional[_Path] = None,
    *,
    generate: Optional[Sequence[float]] = None,
    allow_external_uris: bool = False,
    max_image_size: Optional[int] = None,
) -> list[Job]: ...
def bake_model(
    model: Optional[_Path] = None,
    lods: Optional[Sequence[_Path]] = None,
    generate: Optional[Sequence[float]] = None,
    settings: _Settings = None,
    output: Optional[_Path] = None,
    *,
    reference: Optional[_Path] = None,
    output_dir: Optional[_Path] = None,
    force: bool = False,
    jobs: int = 0,
    progress: _Progress = None,
    max_memory: Optional[str] = None,
    pack: Optional[str] = None,
    part: _Part = None,
    allow_external_uris: bool = False,
    max_image_size: Optional[int] = None,
) -> Report: ...
def merge(parts: Sequence[_Path], output: _Path) -> Report: ...
def part_path(table: _Path, k: int, n: int) -> str: ...
def export(
    table: Table,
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
    output: Optional[_Path] = None,
) -> dict[str, bytes]: ...
def print_config(settings: _Settings = None) -> str: ...
def cylinder_glb(segments: int) -> bytes: ...
def uv_sphere_glb(stacks: int, slices: int) -> bytes: ...
