"""The measured figures of docs/scale-out.md: per-task overhead, 1 vs 3 local nodes, cache hits.

    python python/bench/ray_figures.py [--assets 12] [--binary target/release/facetlod]

Bakes a generated library (cylinders and spheres with LOD files) with the preview preset
(``--views 3``: from 3 of its 24 views), in-process one after another (the baseline), then
with ``bake_all`` on a local ``ray.cluster_utils.Cluster`` of 1 and of 3 nodes × 1 CPU, then
again with every table up to date (no task), and with ``facetlod bake`` for the same cache hit.
Prints one JSON object. Needs ray and the package (``pip install ./python``).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # nodes on loopback
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

import ray  # noqa: E402
from ray.cluster_utils import Cluster  # noqa: E402

import facetlod  # noqa: E402
from facetlod.ray import bake_all  # noqa: E402

SETTINGS = {"preset": "preview"}
TOML = 'preset = "preview"\n'
NODE = dict(num_cpus=1, node_ip_address="127.0.0.1", object_store_memory=80 * 2**20)


def library(folder: pathlib.Path, count: int) -> None:
    folder.mkdir(parents=True)
    for i in range(count):
        if i % 2 == 0:
            base = 24 + 8 * i
            facetlod.procedural.cylinder(folder / f"cyl{i}.glb", base)
            facetlod.procedural.cylinder(folder / f"cyl{i}_LOD1.glb", base // 2)
            facetlod.procedural.cylinder(folder / f"cyl{i}_LOD2.glb", base // 4)
        else:
            facetlod.procedural.uv_sphere(folder / f"sphere{i}.glb", 12 + i, 24 + 2 * i)
            facetlod.procedural.uv_sphere(folder / f"sphere{i}-0.5.glb", 8, 16)


def on_cluster(nodes: int, lib: pathlib.Path, out: pathlib.Path) -> dict:
    """Cluster start, the bake, and a rerun with every table up to date."""
    t0 = time.monotonic()
    c = Cluster(initialize_head=True, head_node_args=dict(NODE, include_dashboard=False))
    for _ in range(nodes - 1):
        c.add_node(**NODE)
    ray.init(address=c.address, log_to_driver=False)
    started = time.monotonic() - t0
    try:
        first = bake_all(lib, out, SETTINGS, progress=False)
        assert first.ok and first.tasks == first.counts["baked"], first.failed
        again = bake_all(lib, out, SETTINGS, progress=False)
        assert again.tasks == 0
    finally:
        ray.shutdown()
        c.shutdown()
    in_tasks = sum(r["seconds"] for r in first.records)
    return {
        "nodes": nodes,
        "cluster_start_s": round(started, 2),
        "bake_all_s": first.seconds,
        "task_bake_s_sum": round(in_tasks, 2),
        "tasks": first.tasks,
        "rerun_s": again.seconds,
    }


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--assets", type=int, default=12)
    p.add_argument("--binary", default="target/release/facetlod")
    p.add_argument("--views", type=int, default=24, help="of the 24 views, every 24/N-th")
    a = p.parse_args()
    if a.views != 24:
        views = list(range(0, 24, 24 // a.views))[: a.views]
        SETTINGS["render"] = {"views": views}
        global TOML
        TOML += f"\n[render]\nviews = {views}\n"
    root = pathlib.Path(tempfile.mkdtemp(prefix="facetlod-figures-"))
    try:
        lib = root / "lib"
        library(lib, a.assets)
        jobs = facetlod.plan(lib, SETTINGS, root / "local")
        t0 = time.monotonic()
        for job in jobs:
            job.bake(jobs=1)
        local = time.monotonic() - t0
        figures = {
            "assets": len(jobs),
            "estimated_cpu_s": round(sum(j.estimated_seconds for j in jobs), 2),
            "in_process_sequential_1_thread_s": round(local, 2),
            "cores": os.cpu_count(),
        }
        figures["ray"] = [on_cluster(n, lib, root / f"ray{n}") for n in (1, 3)]
        for r in figures["ray"]:
            r["overhead_per_task_s"] = round((r["bake_all_s"] - local) / r["tasks"], 3) if r["nodes"] == 1 else None
            r["identical_to_in_process"] = all(
                (root / f"ray{r['nodes']}" / f.name).read_bytes() == f.read_bytes()
                for f in (root / "local").glob("*.facetlod")
            )
        binary = pathlib.Path(a.binary)
        if binary.is_file():
            cfg = root / "c.toml"
            cfg.write_text(TOML)
            t0 = time.monotonic()
            subprocess.run([str(binary), "bake", str(lib), "--output-dir", str(root / "local"),
                            "--config", str(cfg), "--quiet"], check=True)
            figures["cli_rerun_all_unchanged_s"] = round(time.monotonic() - t0, 3)
        t0 = time.monotonic()
        stale = [j for j in facetlod.plan(lib, SETTINGS, root / "local") if not j.up_to_date]
        figures["plan_all_unchanged_s"] = round(time.monotonic() - t0, 3)
        assert not stale
        print(json.dumps(figures, indent=2))
    finally:
        shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
