"""The in-process API: bake, Table, plan, export, settings, errors, the GIL and progress."""

from __future__ import annotations

import json
import pickle
import threading

import pytest

import facetlod
from conftest import TINY, generated_library, run_cli, write_config


def test_import_and_version():
    assert facetlod.__version__
    assert issubclass(facetlod.LoadError, facetlod.BakeError)
    assert issubclass(facetlod.BakeError, facetlod.Error)
    assert issubclass(facetlod.ConfigError, facetlod.Error)
    assert issubclass(facetlod.TableError, facetlod.Error)


def test_demo_bake_table_and_skip(tmp_path):
    events = []
    out = tmp_path / "demo.facetlod"
    report = facetlod.bake(settings=TINY, output=out, jobs=2, progress=events.append)
    assert report.status == "baked" and report.output == str(out)
    assert [l["triangles"] for l in report.lods] == sorted(
        (l["triangles"] for l in report.lods), reverse=True
    )
    kinds = {e["kind"] for e in events}
    assert {"begin", "advance", "end", "estimated"} <= kinds
    assert events[-1]["kind"] == "end"

    table = facetlod.Table.open(out)
    same = facetlod.Table.open(out.read_bytes())
    assert table.to_bytes() == same.to_bytes() == out.read_bytes()
    assert table.content_hash == report.content_hash
    assert table.lod_count == 5 and len(table.triangle_counts) == 5
    near = table.select(light=100, observer=0.5, distance=2, threshold=0.25)
    far = table.select(light=100, observer=0.5, distance=256, threshold=0.25)
    assert 0 <= near.lod <= far.lod < 5
    d = table.switch_distances(light=100, observer=0.5, threshold=0.25)
    assert len(d) == 4 and d == sorted(d)
    assert len(table.probabilities(100, 0.5, 16)) == 5

    again = facetlod.bake(settings=TINY, output=out)
    assert again.status == "unchanged" and again.content_hash == report.content_hash


def test_bake_matches_the_cli(tmp_path, facetlod_bin):
    lib = tmp_path / "lib"
    generated_library(lib, count=1)
    ours = tmp_path / "ours.facetlod"
    r = facetlod.bake(
        lib / "cyl0.glb", lods=[lib / "cyl0_LOD1.glb", lib / "cyl0_LOD2.glb"], settings=TINY, output=ours
    )
    cli = tmp_path / "cli.facetlod"
    cfg = write_config(tmp_path / "tiny.toml")
    p = run_cli(
        facetlod_bin, "bake", lib / "cyl0.glb", "-l", lib / "cyl0_LOD1.glb", "-l", lib / "cyl0_LOD2.glb",
        "--config", cfg, "-o", cli, "--quiet",
    )
    assert p.returncode == 0, p.stderr
    assert ours.read_bytes() == cli.read_bytes()
    assert r.content_hash == facetlod.Table.open(cli).content_hash


def test_settings_keys_and_validation(tmp_path):
    text = facetlod.print_config({"preset": "preview"})
    assert "viewport_height = 360" in text
    s = facetlod.settings_of({"preset": "preview", "render.views": [1, 2]})
    assert s["render"]["views"] == [1, 2] and s["grid"]["lights"] == [1.0, 30.0, 300.0]
    with pytest.raises(facetlod.ConfigError, match="grid.lights") as e:
        facetlod.print_config({"grid": {"lights": [10, 5]}})
    assert e.value.kind == "Invalid"
    with pytest.raises(facetlod.ConfigError, match="colour") as e:
        facetlod.print_config({"render": {"colour": 1}})
    assert e.value.kind == "Toml"
    cfg = write_config(tmp_path / "c.toml")
    assert facetlod.print_config(cfg) == facetlod.print_config(TINY)
    with pytest.raises(TypeError):
        facetlod.print_config({"render": {"views": object()}})


def test_errors_are_typed(tmp_path):
    bad = tmp_path / "broken.glb"
    bad.write_bytes(b"glTF\x02\x00\x00\x00" + b"\x00" * 20)
    with pytest.raises(facetlod.LoadError) as e:
        facetlod.bake(bad, generate=[0.5], settings=TINY, output=tmp_path / "b.facetlod")
    assert "broken.glb" in str(e.value) and e.value.kind in ("Lod", "Hash")
    assert isinstance(e.value, facetlod.BakeError)
    with pytest.raises(facetlod.TableError):
        facetlod.Table.open(b"not a table")
    with pytest.raises(facetlod.TableError):
        facetlod.Table.open(tmp_path / "missing.facetlod")
    with pytest.raises(facetlod.InputError):
        facetlod.bake(tmp_path / "nowhere.glb", lods=[bad], settings=TINY)


def test_the_gil_is_released_during_a_bake(tmp_path):
    ticks = 0
    done = threading.Event()

    def spin():
        nonlocal ticks
        while not done.is_set():
            ticks += 1

    t = threading.Thread(target=spin)
    t.start()
    try:
        facetlod.bake(settings=TINY, output=tmp_path / "d.facetlod", jobs=1)
    finally:
        done.set()
        t.join()
    # A thread starved by a held GIL would count a few switch intervals' worth at most.
    assert ticks > 100_000


def test_a_failing_progress_callback_raises_after_the_bake(tmp_path):
    def boom(event):
        raise RuntimeError("callback failed")

    with pytest.raises(RuntimeError, match="callback failed"):
        facetlod.bake(settings=TINY, output=tmp_path / "d.facetlod", progress=boom)


def test_plan_is_the_cli_batch(tmp_path):
    lib = tmp_path / "lib"
    names = generated_library(lib, count=3)
    jobs = facetlod.plan(lib, TINY, tmp_path / "out")
    assert [j.name for j in jobs] == sorted(names)
    cyl = jobs[0]
    assert cyl.model == str(lib / "cyl0.glb")
    assert cyl.lods == [str(lib / "cyl0_LOD1.glb"), str(lib / "cyl0_LOD2.glb")]
    assert cyl.inputs == [cyl.model, *cyl.lods]
    assert cyl.output == str(tmp_path / "out" / "cyl0.facetlod")
    assert len(cyl.content_hash) == 64 and not cyl.up_to_date and cyl.error is None
    assert cyl.estimated_seconds > 0
    back = pickle.loads(pickle.dumps(cyl))
    assert back.to_json() == cyl.to_json() and back.content_hash == cyl.content_hash
    report = back.bake(jobs=1)
    assert report.content_hash == cyl.content_hash
    assert facetlod.plan(lib, TINY, tmp_path / "out")[0].up_to_date
    # Another setting is another hash; an input that is not there is a job with an error.
    other = facetlod.plan(lib, {"preset": "preview"}, tmp_path / "out")[0]
    assert other.content_hash != cyl.content_hash
    broken = facetlod.plan([lib, tmp_path / "nothing"], TINY, tmp_path / "out")
    assert broken[-1].error and broken[-1].output is None


def test_export_formats(tmp_path):
    out = tmp_path / "demo.facetlod"
    facetlod.bake(settings=TINY, output=out)
    files = facetlod.export(out, "json", threshold=0.25, name="demo")
    doc = json.loads(files[""])
    assert doc and isinstance(doc, dict)
    unity = facetlod.export(facetlod.Table.open(out), "unity", output=tmp_path / "lods.yaml")
    assert (tmp_path / "lods.yaml").read_bytes() == unity[""]
    with pytest.raises(facetlod.ExportError):
        facetlod.export(out, "gltf")
    with pytest.raises(facetlod.ExportError):
        facetlod.export(out, "godot")  # world distances need the radius
    with pytest.raises(ValueError):
        facetlod.export(out, "blender")


def test_the_tests_bake_on_the_preview_grid():
    tiny, preview = facetlod.settings_of(TINY), facetlod.settings_of({"preset": "preview"})
    assert tiny["grid"] == preview["grid"] and len(tiny["grid"]["camera_distances"]) == 8


def cyl0(lib):
    return lib / "cyl0.glb", [lib / "cyl0_LOD1.glb", lib / "cyl0_LOD2.glb"]


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_parts_merge_into_the_whole_bake(tmp_path, n):
    lib = tmp_path / "lib"
    generated_library(lib, count=1)
    model, lods = cyl0(lib)
    whole = facetlod.bake(model, lods=lods, settings=TINY, output=tmp_path / "whole.facetlod")
    out = tmp_path / "split" / "cyl0.facetlod"
    out.parent.mkdir()
    reports = [
        facetlod.bake(model, lods=lods, settings=TINY, output=out, part=(k, n))
        for k in reversed(range(1, n + 1))  # any order
    ]
    paths = [r.output for r in reports]
    assert paths == [facetlod.part_path(out, k, n) for k in reversed(range(1, n + 1))]
    assert all(r.status == "baked" and r.content_hash == whole.content_hash for r in reports)
    assert not out.exists()
    merged = facetlod.merge(paths, out)
    assert merged.status == "merged" and merged.content_hash == whole.content_hash
    assert out.read_bytes() == (tmp_path / "whole.facetlod").read_bytes()
    assert merged.bytes == out.stat().st_size
    # A part already baked with this content hash is skipped, as a whole table is.
    again = facetlod.bake(model, lods=lods, settings=TINY, output=out, part=f"1/{n}")
    assert again.status == "unchanged"


def test_parts_are_the_clis(tmp_path, facetlod_bin):
    lib = tmp_path / "lib"
    generated_library(lib, count=1)
    model, lods = cyl0(lib)
    cfg = write_config(tmp_path / "tiny.toml")
    ours, theirs = tmp_path / "ours" / "cyl0.facetlod", tmp_path / "cli" / "cyl0.facetlod"
    ours.parent.mkdir()
    theirs.parent.mkdir()
    lod_args = [a for l in lods for a in ("-l", l)]
    for k in (1, 2):
        facetlod.bake(model, lods=lods, settings=TINY, output=ours, part=(k, 2))
        p = run_cli(facetlod_bin, "bake", model, *lod_args, "--config", cfg, "-o", theirs,
                    "--part", f"{k}/2", "--quiet")
        assert p.returncode == 0, p.stderr
        a, b = facetlod.part_path(ours, k, 2), facetlod.part_path(theirs, k, 2)
        assert open(a, "rb").read() == open(b, "rb").read()
    # The CLI's parts merged by the package, the package's by the CLI.
    facetlod.merge([facetlod.part_path(theirs, k, 2) for k in (1, 2)], tmp_path / "a.facetlod")
    p = run_cli(facetlod_bin, "merge", *[facetlod.part_path(ours, k, 2) for k in (2, 1)],
                "-o", tmp_path / "b.facetlod")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "a.facetlod").read_bytes() == (tmp_path / "b.facetlod").read_bytes()


def test_part_errors(tmp_path):
    lib = tmp_path / "lib"
    generated_library(lib, count=1)
    job = facetlod.plan(lib, TINY, tmp_path / "out")[0]
    for bad in [(3, 2), (0, 2), "2", "a/b"]:
        with pytest.raises(facetlod.PartError) as e:
            job.bake(part=bad)
        assert e.value.kind == "Spec"
    with pytest.raises(facetlod.PartError, match="camera distances") as e:
        job.bake(part=(1, 9))  # the preview grid has 8
    assert e.value.kind == "TooMany"
    with pytest.raises(TypeError):
        job.bake(part=1.5)
    one = job.bake(part=(1, 2)).output
    with pytest.raises(facetlod.PartError) as e:
        facetlod.merge([one], tmp_path / "t.facetlod")  # part 2/2 missing
    assert e.value.kind == "Mismatch" and not (tmp_path / "t.facetlod").exists()
    with pytest.raises(facetlod.PartError) as e:
        facetlod.merge([], tmp_path / "t.facetlod")
    assert e.value.kind == "Empty"
    damaged = tmp_path / "out" / "damaged.facetlod-part"
    damaged.write_bytes(open(one, "rb").read()[:40])
    with pytest.raises(facetlod.PartError) as e:
        facetlod.merge([one, damaged], tmp_path / "t.facetlod")
    assert e.value.kind == "Malformed"
    with pytest.raises(facetlod.PartError) as e:
        facetlod.merge([one], one)
    assert e.value.kind == "OutputIsInput"
