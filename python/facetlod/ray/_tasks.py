"""The Ray side of ``bake_all``: the tasks (one asset, one part, a merge), the tracker actor
that counts attempts, and the per-asset record of ``facetlod bake --summary-json``."""

from __future__ import annotations

import os
import time
from typing import Any, Optional

import ray

import facetlod


def record_of_job(
    job: facetlod.Job,
    status: str,
    *,
    content_hash: Optional[str] = None,
    message: Optional[str] = None,
    seconds: float = 0.0,
    warnings: Optional[list] = None,
    generated_lods: Optional[list] = None,
) -> dict:
    """One asset's record, with the keys and order of ``--summary-json``'s ``assets``. A job
    that could not be described has no model, LODs or table (as the CLI's)."""
    described = job.output is not None
    return {
        "name": job.name,
        "model": job.model if described else None,
        "lods": job.lods if described else [],
        "table": job.output,
        "generated_lods": generated_lods or [],
        "content_hash": content_hash,
        "status": status,
        "seconds": round(seconds, 3),
        "message": message,
        "warnings": warnings or [],
    }


def record_of_report(job: facetlod.Job, report: facetlod.Report, seconds: float) -> dict:
    """The record of a bake that wrote or kept the table."""
    return record_of_job(
        job,
        report.status,
        content_hash=report.content_hash,
        message=report.message,
        seconds=seconds,
        warnings=report.warnings,
        generated_lods=report.lod_files,
    )


@ray.remote(num_cpus=0)
class _Tracker:
    """Each task attempt reports here when it starts, so the driver sees retries."""

    def __init__(self) -> None:
        self._events: list = []
        self._attempts: dict = {}

    def started(self, asset: str, node: str) -> int:
        n = self._attempts.get(asset, 0) + 1
        self._attempts[asset] = n
        self._events.append({"kind": "started", "asset": asset, "node": node, "attempt": n})
        return n

    def drain(self) -> list:
        events, self._events = self._events, []
        return events

    def attempts(self) -> dict:
        return dict(self._attempts)


def tracker_actor(ray_module: Any):
    """A tracker on the driver's node, so that it outlives any other node (pinned: a soft
    affinity lets Ray place it elsewhere)."""
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    here = ray_module.get_runtime_context().get_node_id()
    return _Tracker.options(
        scheduling_strategy=NodeAffinitySchedulingStrategy(node_id=here, soft=False)
    ).remote()


def tracked(method, *args, default=None):
    """A call of the tracker, tried again while it is briefly unreachable (as when a node
    goes); ``default`` when the tracker is gone: the counts are lost, the bake goes on."""
    unavailable = getattr(ray.exceptions, "ActorUnavailableError", ())
    for _ in range(10):
        try:
            return ray.get(method.remote(*args), timeout=30)
        except unavailable:
            time.sleep(0.5)
        except (ray.exceptions.RayError, TimeoutError):
            break
    return default


def _started(tracker, asset: str) -> None:
    """Reports an attempt to the tracker."""
    tracked(tracker.started, asset, ray.get_runtime_context().get_node_id())


@ray.remote
def bake_task(spec: str, tracker, threads: int, force: bool) -> dict:
    """Bakes one asset; a bad asset gives a failed record (not retried), a write that failed
    raises (retried by Ray)."""
    job = facetlod.Job.from_json(spec)
    _started(tracker, job.name)
    t0 = time.monotonic()
    try:
        report = job.bake(force=force, jobs=threads)
    except facetlod.WriteError:
        raise
    except facetlod.Error as e:
        return record_of_job(job, "failed", message=str(e), seconds=time.monotonic() - t0)
    return record_of_report(job, report, time.monotonic() - t0)


@ray.remote
def part_task(spec: str, tracker, threads: int, k: int, n: int) -> dict:
    """Bakes part ``k`` of ``n`` of one asset into its part file beside the table: ``{"part",
    "status", "message", "warnings", "generated_lods", "seconds"}``, or ``{"error"}`` for a
    bad asset (not retried); a write that failed raises (retried by Ray)."""
    job = facetlod.Job.from_json(spec)
    _started(tracker, f"{job.name} part {k}/{n}")
    t0 = time.monotonic()
    try:
        r = job.bake(jobs=threads, part=(k, n))
    except facetlod.WriteError:
        raise
    except facetlod.Error as e:
        return {"error": str(e), "seconds": time.monotonic() - t0}
    return {
        "part": r.output,
        "status": r.status,
        "message": r.message,
        "warnings": list(r.warnings),
        "generated_lods": list(r.lod_files),
        "seconds": time.monotonic() - t0,
    }


@ray.remote
def merge_task(spec: str, *parts: dict) -> dict:
    """Joins the parts into the table (byte-identical to the whole bake) and removes them; the
    record is the whole bake's (status, message and generated LODs of part 1, each warning
    once). A failed part fails the asset, with its error, once."""
    job = facetlod.Job.from_json(spec)
    t0 = time.monotonic()
    seconds = sum(p["seconds"] for p in parts)
    failed = next((p for p in parts if "error" in p), None)
    if failed is not None:
        return record_of_job(job, "failed", message=failed["error"], seconds=seconds)
    try:
        report = facetlod.merge([p["part"] for p in parts], job.output)
    except facetlod.WriteError:
        raise
    except facetlod.Error as e:
        return record_of_job(job, "failed", message=str(e), seconds=seconds)
    for p in parts:
        try:
            os.remove(p["part"])
        except FileNotFoundError:  # a retried merge removed it already
            pass
    warnings = list(dict.fromkeys(w for p in parts for w in p["warnings"]))
    first = parts[0]
    return record_of_job(
        job,
        "no-lods-needed" if first["status"] == "no-lods-needed" else "baked",
        content_hash=report.content_hash,
        message=first["message"],
        seconds=seconds + time.monotonic() - t0,
        warnings=warnings,
        generated_lods=first["generated_lods"],
    )
