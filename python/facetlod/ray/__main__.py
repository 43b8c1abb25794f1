"""``python -m facetlod.ray SOURCE… OUT``: bake a library on the Ray cluster ``ray.init()``
reaches (``--address``; inside ``ray job submit`` the job's own), then print the summary."""

from __future__ import annotations

import argparse
import sys

import facetlod
from facetlod.ray import bake_all


def _load_toml(path: str) -> dict:
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        import tomli as tomllib  # type: ignore[no-redef]
    with open(path, "rb") as f:
        return tomllib.load(f)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m facetlod.ray", description=__doc__)
    p.add_argument("source", nargs="+", help="folders, manifests (.toml) or model files")
    p.add_argument("output_dir", help="where the tables go (every node must see it)")
    p.add_argument("--config", help="a TOML config file (the keys of --print-config)")
    p.add_argument("--preset", choices=["default", "preview"], help="overrides the config's preset")
    p.add_argument("--address", help="the Ray cluster (default: RAY_ADDRESS, or a local one)")
    p.add_argument("--max-retries", type=int, default=3, help="retries of a lost task (default 3)")
    p.add_argument("--num-cpus", type=int, default=1, help="CPUs and bake threads per task")
    p.add_argument("--part-seconds", type=float, help="split assets estimated over this many CPU seconds")
    p.add_argument("--generate-lods", help="meshoptimizer LODs at these ratios (R,R,…)")
    p.add_argument("--force", action="store_true", help="rebake unchanged tables")
    p.add_argument("--summary-json", help="write the summary (the records of facetlod bake --summary-json)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    if a.config and a.preset:
        settings = {**_load_toml(a.config), "preset": a.preset}
    elif a.config:
        settings = a.config  # read by the library: errors name the file and line
    else:
        settings = {"preset": a.preset or "preview"}
    generate = [float(x) for x in a.generate_lods.split(",")] if a.generate_lods else None
    source = a.source[0] if len(a.source) == 1 else a.source
    try:
        summary = bake_all(
            source,
            a.output_dir,
            settings,
            max_retries=a.max_retries,
            num_cpus=a.num_cpus,
            part_seconds=a.part_seconds,
            generate=generate,
            force=a.force,
            progress=not a.quiet,
            summary_json=a.summary_json,
            address=a.address,
        )
    except facetlod.Error as e:
        print(f"facetlod: error: {e}", file=sys.stderr)
        return 1
    for r in summary.failed:
        print(f"facetlod: {r['name']}: {r['message']}", file=sys.stderr)
    retried = ", ".join(f"{k} ({v} attempts)" for k, v in summary.retried.items())
    print(
        f"summary: {summary.words()} ({len(summary.records)} models, {summary.tasks} tasks, "
        f"{summary.seconds:.1f} s){'; retried: ' + retried if retried else ''}"
    )
    return 0 if summary.ok else 1


if __name__ == "__main__":
    sys.exit(main())
