"""`facetlod.ray` on a real cluster: 3 nodes × 1 CPU on loopback (Ray's own
`ray.cluster_utils.Cluster`), tables byte-identical to `facetlod bake`, skips, edits, a corrupt
asset, and a node removed mid-run."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

# Node addresses stay on loopback: without this, Ray swaps 127.0.0.1 for the host's routed IP
# (`get_node_ip_address`), which the nodes started on 127.0.0.1 do not listen on. (Read when
# Ray is imported; Ray's own switch, named for the platforms where it is the default.)
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
ray = pytest.importorskip("ray")
from ray.cluster_utils import Cluster  # noqa: E402

import facetlod  # noqa: E402
import facetlod.ray  # noqa: E402
from facetlod.ray import bake_all  # noqa: E402
from conftest import TINY, generated_library, run_cli, tables_of, write_config  # noqa: E402

LOOPBACK = "127.0.0.1"
#: Heavier than TINY (12 views at the preview's 360 pixels), so that a task is still running
#: when its node goes.
SLOWER = {"preset": "preview", "render": {"views": list(range(0, 24, 2))}}
SLOWER_TOML = 'preset = "preview"\n\n[render]\nviews = [0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22]\n'


@pytest.fixture(scope="module")
def cluster():
    node = dict(num_cpus=1, node_ip_address=LOOPBACK, object_store_memory=80 * 2**20)
    c = Cluster(
        initialize_head=True,
        head_node_args=dict(
            node,
            include_dashboard=False,
            # A node that stops answering is dead after 1 s × 10 (Ray's default: 3 s × 5); no
            # fewer, for a busy 2-core machine's nodes miss beats of their own.
            _system_config={"health_check_period_ms": 1000, "health_check_failure_threshold": 10},
        ),
    )
    for _ in range(2):
        c.add_node(**node)
    ray.init(address=c.address, _node_ip_address=LOOPBACK, log_to_driver=False)
    yield c
    ray.shutdown()
    c.shutdown()


def cli_bake(binary, out: pathlib.Path, *source, config: pathlib.Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    summary = out / "summary.json"
    p = run_cli(binary, "bake", *source, "--output-dir", out, "--config", config, "--quiet",
                "--summary-json", summary)
    assert p.returncode in (0, 1), p.stderr
    doc = json.loads(summary.read_text())
    summary.unlink()
    return doc


def comparable(records):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in records]


def test_twelve_assets_are_byte_identical_to_the_cli(cluster, tmp_path, facetlod_bin, shared_models):
    lib = tmp_path / "lib"
    generated_library(lib, count=9)
    m = shared_models
    entries = [
        ("stanford-bunny.glb", ["stanford-bunny-0.5.glb", "stanford-bunny-0.25.glb", "stanford-bunny-0.1.glb"]),
        ("fandisk.glb", ["fandisk-0.25.glb", "fandisk-0.1.glb"]),
        ("spot.glb", ["spot-0.25.glb", "spot-0.1.glb"]),
    ]
    manifest = lib / "assets.toml"
    text = ""
    for model in sorted(p.name for p in lib.glob("*.glb")):
        stem = model[:-4]
        if "_LOD" in stem or "-0." in stem:
            continue
        lods = sorted(str(lib / p.name) for p in lib.glob(f"{stem}_LOD*.glb")) + [
            str(lib / p.name) for p in lib.glob(f"{stem}-0.*.glb")
        ]
        text += f'[[model]]\npath = "{model}"\nlods = {json.dumps(lods)}\n\n'
    for model, lods in entries:
        text += f'[[model]]\npath = "{m / model}"\nlods = {json.dumps([str(m / l) for l in lods])}\n\n'
    manifest.write_text(text)
    cfg = write_config(tmp_path / "tiny.toml")

    ours = tmp_path / "ray-out"
    summary = bake_all(manifest, ours, TINY, progress=False)
    assert summary.ok, summary.failed
    assert summary.tasks == 12 and len(summary.records) == 12

    theirs = tmp_path / "cli-out"
    doc = cli_bake(facetlod_bin, theirs, "--manifest", manifest, config=cfg)
    a, b = tables_of(ours), tables_of(theirs)
    assert len(a) == 12 and sorted(a) == sorted(b)
    assert a == b, [k for k in a if a[k] != b.get(k)]
    # The same records as `--summary-json`, but for the tables' folder and the timings.
    ours_records = comparable(summary.records)
    for r in ours_records:
        r["table"] = r["table"].replace(str(ours), str(theirs))
    assert ours_records == comparable(doc["assets"])
    assert summary.to_json()["counts"] == doc["counts"]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("folder")
    generated_library(root / "lib", count=5)
    return root


def test_folder_rerun_edit_and_corrupt_asset(cluster, folder, facetlod_bin):
    lib, out = folder / "lib", folder / "out"
    first = bake_all(lib, out, TINY, progress=False)
    assert first.ok and first.tasks == 5
    cfg = write_config(folder / "tiny.toml")
    cli_bake(facetlod_bin, folder / "cli", lib, config=cfg)
    assert tables_of(out) == tables_of(folder / "cli")

    again = bake_all(lib, out, TINY, progress=False)
    assert again.tasks == 0 and again.counts["unchanged"] == 5

    facetlod.procedural.uv_sphere(lib / "sphere1.glb", 14, 30)
    edited = bake_all(lib, out, TINY, progress=False)
    assert edited.tasks == 1
    assert {r["name"]: r["status"] for r in edited.records}["sphere1"] == "baked"
    assert edited.counts == {"baked": 1, "unchanged": 4, "no_lods_needed": 0, "failed": 0, "not_attempted": 0}

    (lib / "broken.glb").write_bytes(b"glTF\x02\x00\x00\x00\x40\x00\x00\x00" + b"\xff" * 52)
    broken = bake_all(lib, out, TINY, progress=False, summary_json=folder / "summary.json")
    assert [r["name"] for r in broken.failed] == ["broken"]
    assert "broken.glb" in broken.failed[0]["message"]
    assert broken.counts["unchanged"] == 5 and not broken.ok
    cli = cli_bake(facetlod_bin, folder / "cli", lib, config=cfg)
    assert comparable(cli["assets"])[0]["message"] == comparable(broken.records)[0]["message"]
    written = json.loads((folder / "summary.json").read_text())
    assert written["counts"]["failed"] == 1
    (lib / "broken.glb").unlink()


def test_a_node_removed_mid_run(cluster, tmp_path, facetlod_bin):
    lib = tmp_path / "lib"
    generated_library(lib, count=6)
    # The driver's node holds the tracker (and the driver: Ray refuses to remove it); on
    # loopback the driver may be attached to any of the three.
    head = ray.get_runtime_context().get_node_id()
    nodes = {n.node_id: n for n in cluster.worker_nodes if n.node_id != head}
    removed = []

    def on_event(event):
        if event["kind"] == "started" and not removed and event["node"] in nodes:
            removed.append((event["node"], event["asset"]))
            cluster.remove_node(nodes[event["node"]])  # its raylet and workers killed

    out = tmp_path / "out"
    summary = bake_all(lib, out, SLOWER, progress=False, on_event=on_event, max_retries=3)
    assert removed and removed[0][0] != head
    assert summary.ok, summary.failed
    # The asset whose task ran on the removed node ran again elsewhere.
    assert summary.retried.get(removed[0][1], 0) >= 2, summary.attempts
    cfg = write_config(tmp_path / "slower.toml", SLOWER_TOML)
    cli_bake(facetlod_bin, tmp_path / "cli", lib, config=cfg)
    ours, theirs = tables_of(out), tables_of(tmp_path / "cli")
    assert len(ours) == 6 and ours == theirs
    for name in ours:
        facetlod.Table.open(out / name)  # none partial
    assert not list(out.glob("*.tmp*"))
    cluster.add_node(num_cpus=1, node_ip_address=LOOPBACK, object_store_memory=80 * 2**20)


def test_a_two_part_bake(cluster, tmp_path, facetlod_bin):
    lib = tmp_path / "lib"
    generated_library(lib, count=1)
    big = facetlod.plan(lib, TINY, tmp_path / "out")[0]
    limit = big.estimated_seconds * 0.6  # over the limit: ⌈1 / 0.6⌉ = 2 parts
    assert facetlod.ray.parts_of(big, limit) == 2
    assert facetlod.ray.parts_of(big, big.estimated_seconds * 1.01) == 1
    summary = bake_all(lib, tmp_path / "out", TINY, progress=False, part_seconds=limit)
    assert summary.ok, summary.failed
    assert summary.tasks == 3  # two parts and their merge
    assert summary.attempts[f"{big.name} part 1/2"] == 1
    assert summary.attempts[f"{big.name} part 2/2"] == 1
    assert big.name not in summary.attempts
    doc = cli_bake(facetlod_bin, tmp_path / "cli", lib, config=write_config(tmp_path / "t.toml"))
    assert tables_of(tmp_path / "out") == tables_of(tmp_path / "cli")
    assert not list((tmp_path / "out").glob("*.facetlod-part"))  # the parts are removed
    ours = comparable(summary.records)
    for r in ours:
        r["table"] = r["table"].replace(str(tmp_path / "out"), str(tmp_path / "cli"))
    assert ours == comparable(doc["assets"])


def test_the_command_line(cluster, tmp_path):
    lib, out = tmp_path / "lib", tmp_path / "out"
    generated_library(lib, count=2)
    cfg = write_config(tmp_path / "tiny.toml")
    summary = tmp_path / "summary.json"
    args = [sys.executable, "-m", "facetlod.ray", lib, out, "--config", cfg, "--quiet",
            "--address", cluster.address, "--summary-json", summary]
    p = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "2 baked, 0 unchanged" in p.stdout and "2 tasks" in p.stdout
    doc = json.loads(summary.read_text())
    assert doc["counts"]["baked"] == 2 and doc["ray"]["tasks"] == 2
    ours = {r["name"]: r["content_hash"] for r in doc["assets"]}
    assert ours == {j.name: j.content_hash for j in facetlod.plan(lib, TINY, out)}
    (lib / "cyl0.glb").write_bytes(b"not a model")
    p = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300)
    assert p.returncode == 1 and "cyl0" in p.stderr
