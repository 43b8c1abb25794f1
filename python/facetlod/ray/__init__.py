"""Bake a whole library on a Ray cluster: ``bake_all(source, output_dir)``.

One Ray task per asset of ``facetlod.plan(source, settings, output_dir)``, on whatever cluster
``ray.init()`` connects to (a local one included). Assets whose table already exists with the
same content hash get no task. Each task bakes in-process and writes its table atomically into
``output_dir``, which every node must see at the same path (shared storage). Tasks lost with
their worker or node are retried (``max_retries``); a bad asset fails once, with the library's
error in its record, and the others go on. The tables and their file names are those of
``facetlod bake SOURCE --output-dir OUTPUT_DIR`` with the same settings, byte for byte, and the
summary has the same per-asset records as its ``--summary-json``.

``python -m facetlod.ray SOURCE OUT`` is the same from a shell (``ray job submit -- python -m
facetlod.ray ...`` on a running cluster).
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

import facetlod

from ._tasks import bake_task, merge_task, part_task, record_of_job, tracked, tracker_actor

__all__ = ["Summary", "bake_all", "parts_of"]

#: The status names of a record, as ``facetlod bake --summary-json`` writes them.
STATUSES = ("baked", "unchanged", "no-lods-needed", "failed", "not-attempted")


@dataclass
class Summary:
    """The run of ``bake_all``: one record per asset in the plan's order (the keys of ``facetlod
    bake --summary-json``: name, model, lods, table, generated_lods, content_hash, status,
    seconds, message, warnings), the Ray tasks submitted (an asset in n parts is n + 1), and
    each task's attempts (by asset name, or ``"NAME part K/N"``)."""

    records: list[dict] = field(default_factory=list)
    tasks: int = 0
    attempts: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def counts(self) -> dict[str, int]:
        """How many assets ended how (the ``counts`` of ``--summary-json``)."""
        c = {"baked": 0, "unchanged": 0, "no_lods_needed": 0, "failed": 0, "not_attempted": 0}
        for r in self.records:
            key = r["status"].replace("-", "_")
            c[key if key in c else "failed"] += 1
        return c

    @property
    def retried(self) -> dict[str, int]:
        """Assets whose task ran more than once, with their attempts."""
        return {k: v for k, v in self.attempts.items() if v > 1}

    @property
    def failed(self) -> list[dict]:
        """The records of the assets that failed."""
        return [r for r in self.records if r["status"] == "failed"]

    @property
    def ok(self) -> bool:
        """Whether no asset failed."""
        return not self.failed

    def words(self) -> str:
        """``2 baked, 1 unchanged, 0 no LODs needed, 1 failed`` as the CLI prints it."""
        c = self.counts
        out = (
            f"{c['baked']} baked, {c['unchanged']} unchanged, "
            f"{c['no_lods_needed']} no LODs needed, {c['failed']} failed"
        )
        if c["not_attempted"]:
            out += f", {c['not_attempted']} not attempted"
        return out

    def to_json(self) -> dict:
        """``--summary-json``'s document, with a ``ray`` section (tasks, retried attempts)."""
        return {
            "facetlod": facetlod.__version__,
            "counts": self.counts,
            "assets": self.records,
            "ray": {"tasks": self.tasks, "retried": self.retried, "seconds": self.seconds},
        }

    def write(self, path: "os.PathLike[str] | str") -> None:
        """Writes :meth:`to_json` atomically (a temporary file renamed over ``path``)."""
        path = os.fspath(path)
        tmp = f"{path}.tmp-{os.getpid()}"
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(self.to_json(), f, indent=2, ensure_ascii=False)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)


def parts_of(job: facetlod.Job, part_seconds: Optional[float]) -> int:
    """How many parts an asset is split into: ⌈estimated seconds / part_seconds⌉, at most one
    per camera distance; 1 without ``part_seconds``."""
    if not part_seconds or part_seconds <= 0:
        return 1
    n = math.ceil(job.estimated_seconds / float(part_seconds))
    distances = len(job.camera_distances)
    return max(1, min(n, distances))


def _init(address: Optional[str]) -> Any:
    import ray

    if not ray.is_initialized():
        ray.init(address=address)
    return ray


def bake_all(
    source: Any,
    output_dir: "os.PathLike[str] | str",
    settings: Any = None,
    *,
    max_retries: int = 3,
    part_seconds: Optional[float] = None,
    num_cpus: int = 1,
    force: bool = False,
    generate: Optional[list[float]] = None,
    progress: bool = True,
    summary_json: "os.PathLike[str] | str | None" = None,
    address: Optional[str] = None,
    on_event: Optional[Callable[[dict], Any]] = None,
) -> Summary:
    """Bakes every asset of ``source`` (a folder, a manifest ``.toml``, model files, or a list)
    into ``output_dir`` on the Ray cluster ``ray.init(address)`` reaches (the one already
    initialised, else a local one).

    ``settings``: the TOML config's keys (``{"preset": "preview"}`` when None), or a config
    file's path. ``max_retries``: how often a task lost with its worker or node (or failing to
    write) is run again. ``num_cpus``: CPUs (and bake threads) per task. ``part_seconds``:
    an asset whose estimated CPU seconds exceed it is split into ⌈estimate / part_seconds⌉
    parts (at most one per camera distance), baked by separate tasks (``part=(k, n)``) and
    merged by a last task into the same table byte for byte; the part files are removed.
    ``on_event(event)``: each task's start (``{"kind": "started", "asset", "node",
    "attempt"}``) and end (``{"kind": "finished", "asset", "status"}``), from the driver.
    Returns the :class:`Summary` (also written to ``summary_json``); failures do not raise.
    """
    started = time.monotonic()
    if settings is None:
        settings = {"preset": "preview"}
    output_dir = os.fspath(output_dir)
    jobs = facetlod.plan(source, settings, output_dir, generate=generate)
    records: list[Optional[dict]] = [None] * len(jobs)
    todo = []
    for i, job in enumerate(jobs):
        if job.output is None or job.content_hash is None:
            records[i] = record_of_job(job, "failed", message=job.error)
        elif job.up_to_date and not force:
            records[i] = record_of_job(job, "unchanged", content_hash=job.content_hash)
        else:
            todo.append(i)
    summary = Summary()
    if todo:  # with every table up to date, no task and no cluster call
        summary.tasks, summary.attempts = _run(
            _init(address), jobs, todo, records, progress, on_event,
            (max_retries, num_cpus, force, part_seconds),
        )
    summary.records = [r for r in records if r is not None]
    summary.seconds = round(time.monotonic() - started, 3)
    if summary_json is not None:
        summary.write(summary_json)
    return summary


def _run(ray, jobs, todo, records, progress, on_event, options) -> tuple[int, dict]:
    """Submits the assets `todo` and fills their records: the tasks submitted and the attempts."""
    tracker = tracker_actor(ray)
    pending: dict[Any, int] = {}
    tasks = 0
    for i in todo:
        ref, n = _submit(ray, jobs[i], tracker, *options)
        pending[ref] = i
        tasks += n
    bar = _bar(progress, len(jobs), len(jobs) - len(pending))
    try:
        _collect(ray, pending, jobs, records, tracker, bar, on_event)
    finally:
        if bar is not None:
            bar.close()
    attempts = tracked(tracker.attempts, default={})
    try:
        ray.kill(tracker)
    except ray.exceptions.RayError:  # gone with its node
        pass
    return tasks, attempts


def _submit(ray, job, tracker, max_retries, num_cpus, force, part_seconds):
    """The task (or the part tasks and their merge) of one asset: the record's ref, and how
    many tasks were submitted."""
    options = dict(num_cpus=num_cpus, max_retries=max_retries, retry_exceptions=[OSError, facetlod.WriteError])
    spec = job.to_json()
    n = parts_of(job, part_seconds)
    if n == 1:
        return bake_task.options(**options).remote(spec, tracker, num_cpus, force), 1
    parts = [part_task.options(**options).remote(spec, tracker, num_cpus, k, n) for k in range(1, n + 1)]
    merged = merge_task.options(num_cpus=0, max_retries=max_retries).remote(spec, *parts)
    return merged, n + 1


def _bar(progress: bool, total: int, done: int):
    if not progress:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # the progress bar is optional
        return None
    return tqdm(total=total, initial=done, unit="asset", desc="facetlod")


def _collect(ray, pending, jobs, records, tracker, bar, on_event):
    """Waits for the tasks, filling their records; a task that failed for good (its retries
    spent) becomes a failed record with Ray's reason."""
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
        for event in tracked(tracker.drain, default=[]):
            if on_event is not None:
                on_event(event)
            if bar is not None:
                bar.set_postfix_str(f"{event['asset']} on {event['node'][:8]}", refresh=True)
        for ref in ready:
            i = pending.pop(ref)
            try:
                record = ray.get(ref)
            except Exception as e:  # a task lost for good: the asset fails, the run goes on
                record = record_of_job(jobs[i], "failed", message=_reason(e))
            records[i] = record
            if on_event is not None:
                on_event({"kind": "finished", "asset": record["name"], "status": record["status"]})
            if bar is not None:
                bar.update(1)


def _reason(e: BaseException) -> str:
    """One line for a task's final failure (the library's error when it raised one)."""
    cause = getattr(e, "cause", None)
    if isinstance(cause, facetlod.Error):
        return str(cause)
    return f"{type(e).__name__}: {str(e).strip().splitlines()[0] if str(e).strip() else ''}"
