#!/usr/bin/env python3
"""Engine check for `facetlod export --format unity|unreal` (tests/engines/CASES.md).

    python3 tests/engines/unity_unreal.py CASES_JSON

Standard library + PyYAML 6 only. Per case of the cases file:

* Unity: the `unity` file is parsed by PyYAML with a Loader that understands Unity's
  `%TAG !u! tag:unity3d.com,2011:` / `--- !u!CLASS &FILEID` documents (a multi-constructor for the
  Unity tag prefix), checked to be one class-205 `LODGroup`, and the `unity_meta` importer fragment
  (`lODScreenPercentages`) is checked against it. Then Unity's LODGroup selection is simulated
  along every camera path of the case:
      h = size * 0.5 / (dist * tan(fieldOfView / 2)) * QualitySettings.lodBias     (lodBias 1)
      LOD = first i with  h >= m_LODs[i].screenRelativeHeight,  none: culled
  (Unity-Technologies/AutoLOD Scripts/Extensions/LODGroupExtensions.cs: DistanceToRelativeHeight,
  GetRelativeHeight, GetCurrentLOD; UnityCsReference Editor/Mono/Inspector/LODGUI.cs draws the
  range below the last LOD's value as "Culled"), `dist` from the camera to the group's
  `m_LocalReferencePoint`, `size` = `m_Size` (identity transform, lossyScale 1).
* Unreal: the `unreal` script is byte-compiled (py_compile), its comments are read with `tokenize`
  (the usage line must name the script's own file), and it is executed (runpy, `__name__` not
  `"__main__"`) against a fake `unreal` module; `apply(asset_path)` must hand
  `StaticMeshEditorSubsystem.set_lod_screen_sizes(mesh, sizes)` the sizes of the `unreal_json` file
  and save the asset. Then UE's ComputeStaticMeshLOD (Engine/Source/Runtime/Engine/Private/
  SceneManagement.cpp) is simulated:
      ScreenMultiple      = max(0.5 * P[0][0], 0.5 * P[1][1])     P[1][1] = 1/tan(fov_y/2),
                                                                   P[0][0] = P[1][1] / aspect
      ScreenRadiusSquared = (ScreenMultiple * R)^2 / max(1, dist^2)
      for i = MAX_STATIC_MESH_LODS-1 .. 0:  if (ScreenSize[i] * 0.5)^2 > ScreenRadiusSquared: LOD i
      none: MinLOD (0)
  with ScreenSize[] zero beyond the mesh's LODs (FStaticMeshRenderData's constructor and
  ResolveSectionInfo), R = the case's radius, FactorScale = LODDistanceFactor = 1. The renderer's
  per-frame twin ComputeLODForMeshes (same file) compares with `>=`; both are run and must agree.

Asserted per frame (CASES.md): exactly one exported level is drawn; its table LOD is never coarser
than the runtime's `select` (`lod <= select[i]`), and equals it when the case is `monotone`; on
`out_and_back` paths the drawn level only steps between adjacent exported levels. Exit status 1 on
any failure (the first failing frames are printed), 2 on a bad invocation or cases file.
"""

import io
import json
import math
import os
import py_compile
import runpy
import sys
import tempfile
import time
import tokenize
import types

try:
    import yaml
except ImportError:  # run-python.sh decides whether that is a failure
    sys.stderr.write("unity_unreal.py: PyYAML is not installed (pip install pyyaml)\n")
    sys.exit(3)

UNITY_TAG_PREFIX = "tag:unity3d.com,2011:"
UNITY_LODGROUP_CLASS = 205
UNITY_MAX_LODS = 8  # LODGroup holds at most 8 levels
UE_MAX_STATIC_MESH_LODS = 8  # MAX_STATIC_MESH_LODS (Engine/Public/StaticMeshResources.h)
SWITCH_RTOL = 1e-4  # docs/export.md: the numbers go back to the switch distances within 1e-4
MAX_FRAME_REPORTS = 8  # failing frames printed per case and engine
# Camera directions around the centre (unit vectors); frame i uses DIRECTIONS[i % len]. The
# distance to the centre is the path's; the engines measure to their own reference point.
DIRECTIONS = [
    (0.0, 0.0, 1.0),
    (1.0, 0.0, 0.0),
    (0.0, -1.0, 0.0),
    (0.6, 0.0, -0.8),
    (-0.48, 0.6, 0.64),
]


class CheckError(Exception):
    """A structural problem with an export file (not a frame)."""


# --------------------------------------------------------------------------------------------
# Unity YAML


class UnityObject:
    """One `--- !u!CLASS &FILEID` document: Unity's class id, its file id and its mapping."""

    def __init__(self, class_id, file_id, body):
        self.class_id = class_id
        self.file_id = file_id
        self.body = body

    def __repr__(self):
        return f"UnityObject(!u!{self.class_id} &{self.file_id}, {list(self.body)})"


class UnityLoader(yaml.SafeLoader):
    """SafeLoader for Unity's serialized YAML (prefabs, scenes, .meta files).

    * `!u!N` (with `%TAG !u! tag:unity3d.com,2011:`) becomes a `UnityObject` through a
      multi-constructor for the `tag:unity3d.com,2011:` prefix; the document's anchor (`&FILEID`)
      is kept as its file id.
    * Unity writes the `%TAG` directive once at the top of a multi-document file; YAML scopes a
      directive to the next document only, so a document without directives keeps the previous
      document's tag handles (what Unity's own reader does).
    """

    def process_directives(self):
        previous = getattr(self, "_unity_tag_handles", None)
        value = super().process_directives()
        if value[1] is not None:
            self._unity_tag_handles = dict(value[1])
        elif previous:
            for handle, prefix in previous.items():
                self.tag_handles.setdefault(handle, prefix)
        return value

    def compose_node(self, parent, index):
        anchor = None
        if parent is None and not self.check_event(yaml.AliasEvent):
            anchor = self.peek_event().anchor
        node = super().compose_node(parent, index)
        if parent is None:
            node.unity_file_id = anchor
        return node


def _construct_unity_object(loader, suffix, node):
    try:
        class_id = int(suffix)
    except ValueError:
        raise yaml.constructor.ConstructorError(
            None, None, f"Unity tag !u!{suffix} is not a class id", node.start_mark
        )
    if not isinstance(node, yaml.MappingNode):
        raise yaml.constructor.ConstructorError(
            None, None, f"!u!{suffix} is not a mapping", node.start_mark
        )
    body = loader.construct_mapping(node, deep=True)
    return UnityObject(class_id, getattr(node, "unity_file_id", None), body)


UnityLoader.add_multi_constructor(UNITY_TAG_PREFIX, _construct_unity_object)


def load_unity_yaml(path):
    with open(path, "r", encoding="utf-8") as f:
        return list(yaml.load_all(f, Loader=UnityLoader))


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _num(v, what):
    if not _is_num(v):
        hint = " (YAML 1.1 reads an exponent without a '.' as a string)" if isinstance(v, str) else ""
        raise CheckError(f"{what} is {v!r}, not a number{hint}")
    if not math.isfinite(v):
        raise CheckError(f"{what} is {v!r}")
    return float(v)


def parse_unity_lodgroup(path):
    """The exported LODGroup: size, reference point, fade mode, per-LOD (height, fade width)."""
    docs = load_unity_yaml(path)
    objs = [d for d in docs if d is not None]
    if len(objs) != 1:
        raise CheckError(f"{len(objs)} YAML documents, expected one LODGroup document")
    obj = objs[0]
    if not isinstance(obj, UnityObject):
        raise CheckError(f"the document has no Unity tag (!u!{UNITY_LODGROUP_CLASS}): {type(obj).__name__}")
    if obj.class_id != UNITY_LODGROUP_CLASS:
        raise CheckError(f"the document is class !u!{obj.class_id}, expected !u!205 (LODGroup)")
    if obj.file_id is None or not str(obj.file_id).lstrip("-").isdigit():
        raise CheckError(f"the document's anchor (file id) is {obj.file_id!r}, expected &<number>")
    if list(obj.body) != ["LODGroup"]:
        raise CheckError(f"the !u!205 document's key is {list(obj.body)}, expected ['LODGroup']")
    g = obj.body["LODGroup"]
    if not isinstance(g, dict):
        raise CheckError("LODGroup is not a mapping")
    for key in ("m_Size", "m_LocalReferencePoint", "m_FadeMode", "m_LODs"):
        if key not in g:
            raise CheckError(f"LODGroup has no {key}")
    size = _num(g["m_Size"], "m_Size")
    ref = g["m_LocalReferencePoint"]
    if not isinstance(ref, dict) or sorted(ref) != ["x", "y", "z"]:
        raise CheckError(f"m_LocalReferencePoint is {ref!r}, expected {{x, y, z}}")
    ref = tuple(_num(ref[k], f"m_LocalReferencePoint.{k}") for k in ("x", "y", "z"))
    fade_mode = g["m_FadeMode"]
    if not isinstance(fade_mode, int) or isinstance(fade_mode, bool):
        raise CheckError(f"m_FadeMode is {fade_mode!r}, not an integer")
    animate = g.get("m_AnimateCrossFading", 0)
    enabled = g.get("m_Enabled", 1)
    lods = g["m_LODs"]
    if not isinstance(lods, list) or not lods:
        raise CheckError(f"m_LODs is {lods!r}, expected a non-empty list")
    levels = []
    for i, lod in enumerate(lods):
        if not isinstance(lod, dict):
            raise CheckError(f"m_LODs[{i}] is not a mapping")
        for key in ("screenRelativeHeight", "fadeTransitionWidth", "renderers"):
            if key not in lod:
                raise CheckError(f"m_LODs[{i}] has no {key}")
        if not isinstance(lod["renderers"], list):
            raise CheckError(f"m_LODs[{i}].renderers is {lod['renderers']!r}, not a list")
        h = _num(lod["screenRelativeHeight"], f"m_LODs[{i}].screenRelativeHeight")
        w = _num(lod["fadeTransitionWidth"], f"m_LODs[{i}].fadeTransitionWidth")
        levels.append((h, w))
    return {
        "size": size,
        "ref": ref,
        "fade_mode": fade_mode,
        "animate": animate,
        "enabled": enabled,
        "heights": [h for h, _ in levels],
        "widths": [w for _, w in levels],
    }


def parse_unity_meta(path):
    """`lODScreenPercentages` of the importer fragment (`meshes:` at the top, or under
    `ModelImporter:` as in a whole .meta file)."""
    docs = [d for d in load_unity_yaml(path) if d is not None]
    if len(docs) != 1:
        raise CheckError(f"meta: {len(docs)} YAML documents, expected one")
    doc = docs[0]
    if isinstance(doc, UnityObject):
        doc = doc.body
    if isinstance(doc, dict) and "ModelImporter" in doc:
        doc = doc["ModelImporter"]
    if not isinstance(doc, dict) or not isinstance(doc.get("meshes"), dict):
        raise CheckError("meta: no `meshes:` mapping")
    pct = doc["meshes"].get("lODScreenPercentages")
    if not isinstance(pct, list):
        raise CheckError(f"meta: meshes.lODScreenPercentages is {pct!r}, not a list")
    return [_num(v, f"meta: lODScreenPercentages[{i}]") for i, v in enumerate(pct)]


def unity_relative_height(size, dist, fov_y_deg, lod_bias=1.0):
    # AutoLOD LODGroupExtensions.DistanceToRelativeHeight (perspective) * QualitySettings.lodBias
    half_angle = math.tan(math.radians(fov_y_deg) * 0.5)
    return size * 0.5 / (dist * half_angle) * lod_bias


def unity_drawn(group, h):
    """Levels Unity draws at relative height h: LODGroupExtensions.GetCurrentLOD's
    `relativeHeight >= lod.screenRelativeTransitionHeight` (first i); below the last value the
    group is culled. A cross-fade (m_FadeMode != 0, fadeTransitionWidth > 0) also draws the next
    level in the `width` fraction of level i's height range next to its transition height (Unity
    manual, LOD Group: Fade Transition Width)."""
    if group["enabled"] == 0:  # a disabled LODGroup leaves every renderer on
        return list(range(len(group["heights"])))
    heights = group["heights"]
    for i, t in enumerate(heights):
        if h >= t:
            drawn = [i]
            if group["fade_mode"] != 0 and group["widths"][i] > 0 and i + 1 < len(heights):
                upper = 1.0 if i == 0 else heights[i - 1]
                if h < t + group["widths"][i] * (upper - t):
                    drawn.append(i + 1)
            return drawn
    return []


# --------------------------------------------------------------------------------------------
# Unreal


class UnrealRecorder:
    """What the script did through the fake `unreal` module."""

    def __init__(self, num_lods, wrong_class=False):
        self.num_lods = num_lods
        self.wrong_class = wrong_class
        self.loaded = []
        self.set_calls = []
        self.saved = []
        self.subsystems = []


def make_fake_unreal(rec):
    m = types.ModuleType("unreal")
    m.__doc__ = "fake unreal module (tests/engines/unity_unreal.py)"

    class Object:
        pass

    class StaticMesh(Object):
        def __init__(self, path):
            self.path = path

        def get_num_lods(self):
            return rec.num_lods

        def get_path_name(self):
            return self.path

    class Texture2D(Object):
        def __init__(self, path):
            self.path = path

    class EditorAssetLibrary:
        @staticmethod
        def load_asset(asset_path):
            rec.loaded.append(asset_path)
            return Texture2D(asset_path) if rec.wrong_class else StaticMesh(asset_path)

        @staticmethod
        def save_loaded_asset(asset, only_if_is_dirty=True):
            rec.saved.append(asset)
            return True

    class EditorSubsystem(Object):
        pass

    class StaticMeshEditorSubsystem(EditorSubsystem):
        def set_lod_screen_sizes(self, static_mesh, screen_sizes):
            rec.set_calls.append((static_mesh, list(screen_sizes)))
            return True

        def get_lod_screen_sizes(self, static_mesh):
            return list(rec.set_calls[-1][1]) if rec.set_calls else []

        def get_lod_count(self, static_mesh):
            return rec.num_lods

    def get_editor_subsystem(cls):
        rec.subsystems.append(cls)
        if cls is not StaticMeshEditorSubsystem:
            raise TypeError(f"fake unreal: get_editor_subsystem({cls!r}) not faked")
        return cls()

    def _log(*args):
        pass

    for name, value in dict(
        Object=Object,
        StaticMesh=StaticMesh,
        Texture2D=Texture2D,
        EditorAssetLibrary=EditorAssetLibrary,
        EditorSubsystem=EditorSubsystem,
        StaticMeshEditorSubsystem=StaticMeshEditorSubsystem,
        get_editor_subsystem=get_editor_subsystem,
        log=_log,
        log_warning=_log,
        log_error=_log,
    ).items():
        setattr(m, name, value)

    def __getattr__(name):
        raise AttributeError(f"fake unreal module: the script uses unreal.{name}, which is not faked")

    m.__getattr__ = __getattr__
    return m


def script_comments(path):
    with open(path, "rb") as f:
        return [t.string for t in tokenize.tokenize(f.readline) if t.type == tokenize.COMMENT]


def check_usage_comment(path):
    """The usage line (`py FILE /Game/...`) names the script's own file, and no comment names
    another `*.py`."""
    base = os.path.basename(path)
    comments = script_comments(path)
    text = "\n".join(comments)
    problems = []
    if f"py {base} " not in text:
        problems.append(f"no usage `py {base} ...` in the script's comments")
    for c in comments:
        for word in c.replace("`", " ").split():
            w = word.strip(".,;:()'\"")
            if w.endswith(".py") and w != base:
                problems.append(f"a comment names {w!r}, the script is {base!r}: {c.strip()}")
    return problems


def run_unreal_script(path, num_lods, asset="/Game/FacetlodCheck/SM_Case", wrong_class=False):
    """Execute the script (not as __main__) with the fake module, call apply(asset)."""
    rec = UnrealRecorder(num_lods, wrong_class)
    saved_mod = sys.modules.get("unreal")
    saved_argv = sys.argv[:]
    sys.modules["unreal"] = make_fake_unreal(rec)
    sys.argv = [path]
    try:
        g = runpy.run_path(path, run_name="facetlod_unreal_check")
        if rec.loaded or rec.set_calls or rec.saved:
            raise CheckError("the script touched the editor on import (outside apply)")
        if not callable(g.get("apply")):
            raise CheckError("the script defines no apply(asset_path)")
        result = None
        error = None
        try:
            result = g["apply"](asset)
        except Exception as e:  # the caller decides whether that was expected
            error = e
        return rec, result, error
    finally:
        sys.argv = saved_argv
        if saved_mod is None:
            sys.modules.pop("unreal", None)
        else:
            sys.modules["unreal"] = saved_mod


def ue_screen_radius_squared(radius, dist, fov_y_deg, aspect):
    # ComputeBoundsScreenRadiusSquared; ProjMatrix.M[2][3] = 1 for a perspective projection
    p11 = 1.0 / math.tan(math.radians(fov_y_deg) * 0.5)
    p00 = p11 / aspect
    screen_multiple = max(0.5 * p00, 0.5 * p11)
    return (screen_multiple * radius) ** 2 / max(1.0, dist * dist)


def ue_compute_static_mesh_lod(sizes8, r2, min_lod=0):
    # ComputeStaticMeshLOD: walk backwards, the first with (ScreenSize*0.5)^2 > ScreenRadiusSquared
    for i in range(UE_MAX_STATIC_MESH_LODS - 1, -1, -1):
        if (sizes8[i] * 0.5) ** 2 > r2:
            return max(i, min_lod)
    return min_lod


def ue_compute_lod_for_meshes(sizes, r2):
    # ComputeLODForMeshes (no forced LOD, no dithering): the same walk with `>=` over the mesh's
    # LOD batches; none found: the lowest LOD index in the array
    for i in range(len(sizes) - 1, -1, -1):
        if (sizes[i] * 0.5) ** 2 >= r2:
            return i
    return 0


# --------------------------------------------------------------------------------------------
# Frames


def camera_distance(center, ref, d, frame):
    ux, uy, uz = DIRECTIONS[frame % len(DIRECTIONS)]
    return math.hypot(
        center[0] + d * ux - ref[0], center[1] + d * uy - ref[1], center[2] + d * uz - ref[2]
    )


def check_frames(case, engine, drawn_at, describe, out):
    """drawn_at(path_index, frame) -> (list of exported levels drawn, the engine's quantity);
    describe(quantity) -> text for a failing frame. Appends failing-frame messages to `out`;
    returns the number of frames checked."""
    levels = [l["lod"] for l in case["levels"]]
    monotone = bool(case.get("monotone", True))
    frames = 0
    for p, path in enumerate(case["paths"]):
        dist, select = path["distance"], path["select"]
        kind = path.get("kind")
        if len(dist) != len(select):
            out.append(f"{engine}: path {p}: {len(dist)} distances, {len(select)} select")
            continue
        prev = None
        for i in range(len(dist)):
            frames += 1
            drawn, q = drawn_at(p, i)
            problems = []
            k = drawn[0] if len(drawn) == 1 else None
            if k is None:
                problems.append(f"{len(drawn)} levels drawn {drawn}, expected exactly one")
            elif not 0 <= k < len(levels):
                problems.append(f"level {k} drawn, only {len(levels)} exported")
                k = None
            else:
                lod = levels[k]
                if lod > select[i]:
                    problems.append(f"draws LOD {lod} (level {k}), coarser than select {select[i]}")
                elif monotone and lod != select[i]:
                    problems.append(f"draws LOD {lod} (level {k}), runtime select {select[i]}")
                if kind == "out_and_back" and prev is not None and abs(k - prev) > 1:
                    problems.append(f"level {prev} -> {k} skips an exported level")
            if problems:
                where = f"{engine}: path {p} ({kind}) frame {i}: dist {dist[i]:.6g}, {describe(q)}"
                out.extend(f"{where}: {m}" for m in problems)
            prev = k
    return frames


def resolve(cases_dir, case, fmt):
    f = case.get("files", {}).get(fmt)
    return None if f is None else os.path.join(cases_dir, f)


def rel_err(a, b):
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def check_switches(engine, implied, case, out):
    """implied[k] (k >= 1): the world distance where the engine's numbers put level k's start."""
    for k, lvl in enumerate(case["levels"]):
        if k == 0:
            continue
        want = lvl["begin_world"]
        got = implied[k]
        if not (math.isfinite(got) and rel_err(got, want) <= SWITCH_RTOL):
            out.append(
                f"{engine}: level {k} (LOD {lvl['lod']}) begins at {got:.7g} world units by the "
                f"engine's formula, the case says begin_world {want:.7g}"
            )


def check_unity(case, cases_dir, out):
    path = resolve(cases_dir, case, "unity")
    if path is None:
        return None
    n = len(case["levels"])
    fov = case["fov_y_deg"]
    tan_half = math.tan(math.radians(fov) * 0.5)
    try:
        g = parse_unity_lodgroup(path)
    except (CheckError, yaml.YAMLError, OSError) as e:
        out.append(f"unity: {os.path.basename(path)}: {e}")
        return 0
    heights = g["heights"]
    structural = []
    if len(heights) != n:
        structural.append(f"{len(heights)} m_LODs, {n} exported levels")
    if len(heights) > UNITY_MAX_LODS:
        structural.append(f"{len(heights)} m_LODs, a LODGroup holds at most {UNITY_MAX_LODS}")
    if rel_err(g["size"], 2.0 * case["radius"]) > 1e-6:
        structural.append(f"m_Size {g['size']!r}, expected 2R = {2.0 * case['radius']!r}")
    if math.dist(g["ref"], case["center"]) > 1e-6 * max(1.0, case["radius"]):
        structural.append(f"m_LocalReferencePoint {g['ref']}, the case's centre is {case['center']}")
    if g["fade_mode"] != 0:
        structural.append(f"m_FadeMode {g['fade_mode']}, expected 0 (none)")
    if any(w != 0 for w in g["widths"]):
        structural.append(f"fadeTransitionWidth {g['widths']}, expected 0")
    if g["enabled"] != 1:
        structural.append(f"m_Enabled {g['enabled']!r}")
    if heights and heights[-1] != 0:
        structural.append(f"the last screenRelativeHeight is {heights[-1]!r}, expected 0 (never culled)")
    if any(not (0 <= h <= 1) for h in heights):
        structural.append(f"screenRelativeHeight outside [0, 1]: {heights}")
    if any(a <= b for a, b in zip(heights, heights[1:])):
        structural.append(f"screenRelativeHeight not strictly decreasing: {heights}")
    meta_path = resolve(cases_dir, case, "unity_meta")
    if meta_path is None:
        structural.append("no unity_meta file")
    else:
        try:
            pct = parse_unity_meta(meta_path)
            if pct != heights:
                structural.append(f"meta lODScreenPercentages {pct} != LODGroup heights {heights}")
        except (CheckError, yaml.YAMLError, OSError) as e:
            structural.append(f"{os.path.basename(meta_path)}: {e}")
    out.extend(f"unity: {s}" for s in structural)
    if len(heights) == n:
        # level k starts where h falls to height[k-1]: dist = size/2 / (height * tan)
        implied = [0.0] + [
            g["size"] * 0.5 / (h * tan_half) if h > 0 else math.inf for h in heights[:-1]
        ]
        check_switches("unity", implied, case, out)

    center = case["center"]

    def drawn_at(p, i):
        d = case["paths"][p]["distance"][i]
        dist = camera_distance(center, g["ref"], d, i)
        h = unity_relative_height(g["size"], dist, fov)
        return unity_drawn(g, h), h

    def describe(h):
        return f"relative height {h:.6g}"

    return check_frames(case, "unity", drawn_at, describe, out)


def check_unreal(case, cases_dir, out):
    path = resolve(cases_dir, case, "unreal")
    if path is None:
        return None
    n = len(case["levels"])
    name = os.path.basename(path)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            py_compile.compile(path, cfile=os.path.join(tmp, "script.pyc"), doraise=True)
    except py_compile.PyCompileError as e:
        out.append(f"unreal: {name} does not compile: {e.msg}")
        return 0
    try:
        out.extend(f"unreal: {p}" for p in check_usage_comment(path))
    except (tokenize.TokenError, SyntaxError) as e:
        out.append(f"unreal: {name}: tokenize: {e}")
    try:
        rec, result, error = run_unreal_script(path, n)
    except Exception as e:
        out.append(f"unreal: {name}: executing the script: {type(e).__name__}: {e}")
        return 0
    if error is not None:
        out.append(f"unreal: apply() raised {type(error).__name__}: {error}")
        return 0
    if len(rec.set_calls) != 1:
        out.append(f"unreal: apply() called set_lod_screen_sizes {len(rec.set_calls)} times")
        return 0
    mesh, sizes = rec.set_calls[0]
    if rec.loaded != ["/Game/FacetlodCheck/SM_Case"] or getattr(mesh, "path", None) != rec.loaded[0]:
        out.append(f"unreal: set_lod_screen_sizes got {mesh!r}, not the loaded asset")
    if len(rec.saved) != 1 or rec.saved[0] is not mesh:
        out.append(f"unreal: the mesh was saved {len(rec.saved)} times (expected once, after the sizes)")
    if not all(_is_num(s) for s in sizes):
        out.append(f"unreal: the sizes are not all numbers: {sizes!r}")
        return 0
    sizes = [float(s) for s in sizes]
    # The script's own guards: a mesh with another LOD count or a non-static-mesh asset is refused.
    for label, kwargs in (("a mesh with one LOD more", dict(num_lods=n + 1)),
                          ("a Texture2D asset", dict(num_lods=n, wrong_class=True))):
        try:
            rec2, _, err2 = run_unreal_script(path, **kwargs)
            if err2 is None or rec2.set_calls:
                out.append(f"unreal: apply() on {label} did not refuse it")
        except Exception as e:
            out.append(f"unreal: {name}: executing the script: {type(e).__name__}: {e}")
    json_path = resolve(cases_dir, case, "unreal_json")
    if json_path is None:
        out.append("unreal: no unreal_json file")
    else:
        try:
            with open(json_path, "r", encoding="utf-8") as f:
                js = json.load(f)
            jsizes = js.get("screen_sizes")
            if not isinstance(jsizes, list) or len(jsizes) != len(sizes) or any(
                not _is_num(a) or rel_err(float(a), b) > 1e-9 for a, b in zip(jsizes, sizes)
            ):
                out.append(f"unreal: set_lod_screen_sizes got {sizes}, the JSON says {jsizes}")
            want_lods = [l["lod"] for l in case["levels"]]
            if js.get("lods") != want_lods:
                out.append(f"unreal: the JSON's lods {js.get('lods')} != the case's levels {want_lods}")
        except (OSError, ValueError) as e:
            out.append(f"unreal: {os.path.basename(json_path)}: {e}")
    if len(sizes) != n:
        out.append(f"unreal: {len(sizes)} screen sizes, {n} exported levels")
        return 0
    if n > UE_MAX_STATIC_MESH_LODS:
        out.append(f"unreal: {n} LODs, a static mesh holds at most {UE_MAX_STATIC_MESH_LODS}")
        return 0
    if sizes[0] != 1.0:
        out.append(f"unreal: ScreenSize[0] = {sizes[0]!r}, expected 1.0")
    if any(a <= b for a, b in zip(sizes, sizes[1:])) or sizes[-1] <= 0:
        out.append(f"unreal: screen sizes not strictly decreasing and positive: {sizes}")
    fov, aspect, radius = case["fov_y_deg"], case.get("aspect", 16.0 / 9.0), case["radius"]
    tan_half = math.tan(math.radians(fov) * 0.5)
    # landscape: screen size = R / (dist * tan(fov_y/2)), so LOD k begins at R / (size_k * tan)
    implied = [0.0] + [radius / (s * tan_half) if s > 0 else math.inf for s in sizes[1:]]
    check_switches("unreal", implied, case, out)
    sizes8 = sizes + [0.0] * (UE_MAX_STATIC_MESH_LODS - n)
    center = case["center"]

    def drawn_at(p, i):
        d = case["paths"][p]["distance"][i]
        dist = camera_distance(center, center, d, i)  # UE's bounds origin: the sphere's centre
        r2 = ue_screen_radius_squared(radius, dist, fov, aspect)
        a = ue_compute_static_mesh_lod(sizes8, r2)
        b = ue_compute_lod_for_meshes(sizes, r2)
        return ([a] if a == b else [a, b]), (r2, a, b)

    def describe(q):
        r2, a, b = q
        text = f"screen size {2.0 * math.sqrt(r2):.6g}"
        if a != b:
            text += f" (ComputeStaticMeshLOD {a} != ComputeLODForMeshes {b})"
        return text

    return check_frames(case, "unreal", drawn_at, describe, out)


# --------------------------------------------------------------------------------------------


def main(argv):
    if len(argv) != 2:
        sys.stderr.write("usage: unity_unreal.py CASES_JSON\n")
        return 2
    cases_path = argv[1]
    try:
        with open(cases_path, "r", encoding="utf-8") as f:
            cases = json.load(f)["cases"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        sys.stderr.write(f"unity_unreal.py: {cases_path}: {e}\n")
        return 2
    if not cases:
        sys.stderr.write(f"unity_unreal.py: {cases_path}: no cases\n")
        return 2
    cases_dir = os.path.dirname(os.path.abspath(cases_path))
    start = time.perf_counter()
    failed = []
    totals = {"unity": 0, "unreal": 0}
    checked = {"unity": 0, "unreal": 0}
    for case in cases:
        cid = case.get("id", "?")
        line = []
        case_fail = []
        for engine, fn in (("unity", check_unity), ("unreal", check_unreal)):
            out = []
            try:
                frames = fn(case, cases_dir, out)
            except (KeyError, TypeError, ValueError, IndexError) as e:
                out.append(f"{engine}: malformed case: {type(e).__name__}: {e}")
                frames = 0
            if frames is None:
                line.append(f"{engine} absent")
                continue
            checked[engine] += 1
            totals[engine] += frames
            bad = len(out)
            line.append(f"{engine} {frames} frames" + (f", {bad} failures" if bad else ""))
            case_fail.extend(out)
        status = "FAIL" if case_fail else "ok  "
        print(f"{status} {cid}: " + "; ".join(line), flush=True)
        if case_fail:
            failed.append((cid, case_fail))
            for msg in case_fail[:MAX_FRAME_REPORTS]:
                print(f"       {msg}")
            if len(case_fail) > MAX_FRAME_REPORTS:
                print(f"       ... {len(case_fail) - MAX_FRAME_REPORTS} more")
    elapsed = time.perf_counter() - start
    for engine in ("unity", "unreal"):
        if checked[engine] == 0:
            failed.append(("-", [f"{engine}: no case has the {engine} export"]))
            print(f"FAIL no case has the {engine} export")
    print(
        f"total: {len(cases)} cases, {len(cases) - len([f for f in failed if f[0] != '-'])} passed; "
        f"unity {checked['unity']} cases / {totals['unity']} frames, "
        f"unreal {checked['unreal']} cases / {totals['unreal']} frames; {elapsed:.2f} s"
    )
    if failed:
        first = failed[0]
        print(f"FAILED: {len(failed)} case(s); first: {first[0]}: {first[1][0]}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
