// Babylon.js engine check: loads every case's `--format gltf` GLB with the real Babylon.js glTF
// loader (npm @babylonjs/core + @babylonjs/loaders, versions pinned in package.json) under
// NullEngine, then drives Babylon's own LOD selection (Mesh.getLOD) with an addLODLevel chain built
// from `extras.facetlod` by the recipe in BABYLON.md, and compares with the runtime's answers in
// the cases file (tests/engines/CASES.md).
//
// Babylon source relied on (node_modules/@babylonjs/...):
//   loaders glTF/2.0/Extensions/MSFT_lod.pure.js: MSFT_lod is *progressive loading*, not a
//     distance LOD: `_getLODs` orders the levels coarsest first; each finer level, once loaded,
//     disposes the previous one (`_disposeTransformNode(previousNodeLOD._babylonTransformNode)`);
//     `onNodeLODsLoadedObservable` fires per level (0 = coarsest). With the whole GLB in memory
//     nothing is deferred unless `useRangeRequests` is on (then each level's buffer range is read
//     after the previous level is shown). MSFT_screencoverage is not read by Babylon at all.
//   loaders glTF/2.0/Extensions/ExtrasAsMetadata.pure.js: node extras -> `metadata.gltf.extras`.
//   core Meshes/mesh.pure.js `getLOD(camera, boundingSphere)`:
//     distanceToCamera = bSphere.centerWorld.subtract(camera.globalPosition).length();
//     screen coverage mode: meshArea = π·(bSphere.radiusWorld·camera.minZ/distanceToCamera)²,
//     compareValue = meshArea / camera.screenArea;
//     distance mode: a level is drawn when its distance < distanceToCamera (levels sorted far
//     first; LOD 0 = the mesh itself below the nearest level); coverage mode: when its coverage >
//     compareValue (sorted smallest first).
//   core Cameras/camera.pure.js `screenArea` (perspective, FOVMODE_VERTICAL_FIXED):
//     y = minZ·2·tan(fov/2); x = engine.getAspectRatio(camera)·y; return x·y.
//
// Per frame: the drawn level's table LOD <= select[i] (never coarser), = select[i] when the case is
// monotone (Babylon has no hysteresis), and on out_and_back paths no exported level is skipped.
//
// usage: node babylon.mjs CASES_JSON   (run-node.sh sets NODE_PATH)

import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { importPackage, packageVersion, readCases, Report, isNum, close } from './lib.mjs';

const B = await importPackage('@babylonjs/core/index.js');
await importPackage('@babylonjs/loaders/glTF/index.js'); // registers the glTF loader, MSFT_lod, ExtrasAsMetadata
B.Logger.LogLevels = B.Logger.WarningLogLevel | B.Logger.ErrorLogLevel; // no banner per engine
const version = packageVersion('@babylonjs/core', '@babylonjs/core/index.js');
const loadersVersion = packageVersion('@babylonjs/loaders', '@babylonjs/loaders/index.js');

/** The JSON chunk of a GLB. */
function glbJson(bytes) {
  const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (v.getUint32(0, true) !== 0x46546c67) throw new Error('not a GLB');
  const len = v.getUint32(12, true);
  if (v.getUint32(16, true) !== 0x4e4f534a) throw new Error('first GLB chunk is not JSON');
  return JSON.parse(new TextDecoder().decode(bytes.subarray(20, 20 + len)));
}

/** The glTF node index a Babylon node was made from (the loader's pointer metadata), or null. */
function gltfNodeIndex(node) {
  for (const p of node._internalMetadata?.gltf?.pointers ?? []) {
    const m = /^\/nodes\/(\d+)$/.exec(p);
    if (m) return Number(m[1]);
  }
  return null;
}

/** Triangles of a level: the node's own and its child meshes' (several primitives). */
function triangles(node) {
  return [node, ...node.getChildMeshes(false)].reduce((t, m) => t + (m.getTotalIndices ? m.getTotalIndices() / 3 : 0), 0);
}

/**
 * Loads the GLB as Babylon does, with range requests so that MSFT_lod's levels arrive one at a
 * time; at each `onNodeLODsLoadedObservable` the one live level is recorded and kept (a clone:
 * the loader disposes it when the next finer level arrives). Returns the snapshots and the scene.
 */
async function loadProgressive(scene, bytes, levelCount, useRangeRequests) {
  const snapshots = [];
  const keep = new Set();
  let sawExtension = false;
  let done, failed;
  const complete = new Promise((res, rej) => ((done = res), (failed = rej)));
  const levelNodes = () =>
    [...scene.transformNodes, ...scene.meshes].filter((n) => !keep.has(n) && gltfNodeIndex(n) !== null);
  B.SceneLoader.OnPluginActivatedObservable.addOnce((loader) => {
    loader.onExtensionLoadedObservable.add((ext) => {
      if (ext.name !== 'MSFT_lod') return;
      sawExtension = true;
      ext.onNodeLODsLoadedObservable.add((index) => {
        try {
          const live = levelNodes().filter((n) => !n.isDisposed() && n.isEnabled());
          const snap = { index, live: live.map((n) => ({ node: gltfNodeIndex(n), triangles: triangles(n) })) };
          if (live.length === 1) snap.kept = keepLevel(live[0], keep);
          snapshots.push(snap);
        } catch (e) {
          failed(e); // an exception here would otherwise be lost in the loader's promise chain
        }
      });
    });
    loader.onCompleteObservable.addOnce(() => done());
    loader.onErrorObservable.addOnce((e) => failed(e));
  });
  await B.ImportMeshAsync(bytes, scene, {
    pluginExtension: '.glb',
    pluginOptions: {
      gltf: { useRangeRequests, extensionOptions: { MSFT_lod: { maxLODsToLoad: Math.max(10, levelCount) } } },
    },
  });
  let timer;
  await Promise.race([complete, new Promise((_, rej) => (timer = setTimeout(() => rej(new Error('load never completed')), 20000)))]);
  clearTimeout(timer);
  const final = levelNodes().filter((n) => !n.isDisposed());
  return { snapshots, sawExtension, final };
}

/** A copy of a level that survives the loader's disposal: one Mesh (merged if several primitives). */
function keepLevel(node, keep) {
  const prims = [node, ...node.getChildMeshes(false)].filter((m) => m.getTotalIndices && m.getTotalIndices() > 0);
  let mesh;
  if (prims.length === 1 && prims[0] === node) {
    mesh = node.clone(`${node.name}-kept`, node.parent, true); // shares the geometry, same parent (__root__)
  } else {
    // glTF meshes with several primitives load as a TransformNode with one Mesh per primitive;
    // addLODLevel takes one Mesh, so merge them (world transforms baked in).
    mesh = B.Mesh.MergeMeshes(prims, false, true, undefined, false, true);
    mesh.name = `${node.name}-kept-merged`;
  }
  mesh.setEnabled(false);
  keep.add(mesh);
  return { mesh, primitives: prims.length };
}

async function checkCase(c, file) {
  const bytes = new Uint8Array(readFileSync(join(dir, file)));
  const json = glbJson(bytes);
  const n = c.levels.length;
  const fail = (what, frame) => report.fail(c, what, frame);

  // The file's structure: the finest node carries MSFT_lod.ids (the coarser levels in order).
  const rootIndex = json.scenes?.[json.scene ?? 0]?.nodes?.[0];
  const root = json.nodes?.[rootIndex];
  const ids = root?.extensions?.MSFT_lod?.ids ?? [];
  const nodeOfLevel = [rootIndex, ...ids];
  if (nodeOfLevel.length !== n) fail(`${file}: ${nodeOfLevel.length} levels in MSFT_lod, the case has ${n}`);

  // (a) Babylon's progressive MSFT_lod load, coarsest first.
  const H = c.viewport_height_px;
  const engine = new B.NullEngine({
    renderWidth: Math.round(c.aspect * H), renderHeight: H, textureSize: 256, deterministicLockstep: false, lockstepMaxSteps: 1,
  });
  const scene = new B.Scene(engine);
  const { snapshots, sawExtension, final } = await loadProgressive(scene, bytes, n, true);
  if (n > 1 && !sawExtension) fail('Babylon did not load the MSFT_lod extension');
  if (snapshots.length !== n) fail(`onNodeLODsLoadedObservable fired ${snapshots.length} times for ${n} levels`);
  const kept = new Array(n).fill(null);
  snapshots.forEach((s, i) => {
    const k = n - 1 - i; // Babylon loads the coarsest first
    const want = { node: nodeOfLevel[k], triangles: c.triangles[c.levels[k].lod] };
    if (s.index !== i) fail(`MSFT_lod level event ${i} reported index ${s.index}`);
    if (s.live.length !== 1 || s.live[0].node !== want.node || s.live[0].triangles !== want.triangles) {
      fail(`after MSFT_lod load ${i} Babylon shows ${JSON.stringify(s.live)}, expected exported level ${k} ` +
        `(table LOD ${c.levels[k].lod}): ${JSON.stringify([want])}`);
    } else {
      kept[k] = s.kept;
    }
  });
  if (final.length !== 1 || gltfNodeIndex(final[0]) !== rootIndex) {
    fail(`after the load Babylon keeps glTF nodes ${JSON.stringify(final.map(gltfNodeIndex))}, expected only ${rootIndex} (the finest)`);
    return;
  }

  // Extras as metadata on the finest node.
  const node0 = final[0];
  const extras = node0.metadata?.gltf?.extras;
  if (!extras) return fail('no metadata.gltf.extras on the finest node');
  if (JSON.stringify(extras) !== JSON.stringify(root.extras)) fail('metadata.gltf.extras differ from the file\'s node extras');
  const fl = extras.facetlod;
  const cov = extras.MSFT_screencoverage;
  if (!fl) return fail('no extras.facetlod');
  if (!checkExtras(c, fl, cov, fail)) return;

  // (b) Babylon's own LOD selection with the chain built from extras.facetlod (BABYLON.md).
  if (kept.some((x) => x === null)) return; // already failed above
  const mesh0 = node0 instanceof B.Mesh && node0.getTotalIndices() > 0 ? node0 : kept[0].mesh;
  const levelMeshes = [mesh0, ...kept.slice(1).map((x) => x.mesh)];
  const R = fl.radius;
  const camera = new B.UniversalCamera('camera', new B.Vector3(0, 0, 10), scene);
  camera.fov = (c.fov_y_deg * Math.PI) / 180; // radians, vertical
  camera.fovMode = B.Camera.FOVMODE_VERTICAL_FIXED;
  camera.minZ = 0.05;
  camera.maxZ = 1e7;
  scene.activeCamera = camera;
  mesh0.computeWorldMatrix(true);
  const sphere = mesh0.getBoundingInfo().boundingSphere;
  const center = sphere.centerWorld.clone();
  // facetlod's centre is in the GLB's coordinates; Babylon's __root__ converts to its left-handed
  // world, so compare through the parent's world matrix.
  const parentMatrix = mesh0.parent ? mesh0.parent.getWorldMatrix() : B.Matrix.Identity();
  const expectCenter = B.Vector3.TransformCoordinates(B.Vector3.FromArray(fl.center), parentMatrix);
  if (B.Vector3.Distance(center, expectCenter) > 1e-5 * R) {
    fail(`Babylon's boundingSphere.centerWorld ${center} is not extras.facetlod.center ${fl.center} (${expectCenter} in Babylon's world)`);
  }
  const rb = sphere.radiusWorld; // Babylon's radius: the box's half-diagonal, not facetlod's R
  const D = fl.switch_distances;

  // Distance mode: mesh0.addLODLevel(R · D_k, level k).
  for (let k = 1; k < n; k++) mesh0.addLODLevel(R * D[k - 1], levelMeshes[k]);
  walk(c, camera, mesh0, levelMeshes, center, 'distance');

  // Screen-coverage mode: coverage_k = π·r_b² / (4·aspect·tan²(fov/2)·(R·D_k)²).
  for (let k = 1; k < n; k++) mesh0.removeLODLevel(levelMeshes[k]);
  mesh0.useLODScreenCoverage = true;
  const aspect = engine.getAspectRatio(camera);
  const t = Math.tan(camera.fov / 2);
  for (let k = 1; k < n; k++) {
    const dist = R * D[k - 1];
    mesh0.addLODLevel((Math.PI * rb * rb) / (4 * aspect * t * t * dist * dist), levelMeshes[k]);
  }
  walk(c, camera, mesh0, levelMeshes, center, 'screen coverage');

  scene.dispose();
  engine.dispose();
}

/** extras.facetlod against the case: the numbers the recipe needs are there and agree. */
function checkExtras(c, fl, cov, fail) {
  const n = c.levels.length;
  let ok = true;
  const bad = (what) => {
    fail(`extras.facetlod: ${what}`);
    ok = false;
  };
  if (!isNum(fl.radius)) bad(`radius is ${JSON.stringify(fl.radius)}: the recipe needs the world bounding radius`);
  else if (!close(fl.radius, c.radius)) bad(`radius ${fl.radius}, the case's ${c.radius}`);
  if (!Array.isArray(fl.center) || fl.center.length !== 3 || !fl.center.every(isNum)) bad(`center is ${JSON.stringify(fl.center)}`);
  else if (c.center && fl.center.some((x, i) => Math.abs(x - c.center[i]) > 1e-5 * c.radius)) bad(`center ${fl.center}, the case's ${c.center}`);
  if (!Array.isArray(fl.switch_distances) || fl.switch_distances.length !== n - 1 || !fl.switch_distances.every(isNum)) {
    bad(`switch_distances is ${JSON.stringify(fl.switch_distances)}, expected ${n - 1} numbers`);
    return false;
  }
  if (JSON.stringify(fl.lods) !== JSON.stringify(c.levels.map((l) => l.lod))) bad(`lods ${JSON.stringify(fl.lods)}, the case's levels ${JSON.stringify(c.levels.map((l) => l.lod))}`);
  if (!close(fl.fov_y_deg, c.fov_y_deg)) bad(`fov_y_deg ${fl.fov_y_deg}, the case's ${c.fov_y_deg}`);
  if (!close(fl.viewport_height_px, c.viewport_height_px)) bad(`viewport_height_px ${fl.viewport_height_px}, the case's ${c.viewport_height_px}`);
  if (isNum(fl.radius)) {
    fl.switch_distances.forEach((d, i) => {
      const w = c.levels[i + 1].begin_world;
      if (!close(fl.radius * d, w, 2e-5)) bad(`radius × switch_distances[${i}] = ${fl.radius * d}, the case's levels[${i + 1}].begin_world ${w}`);
    });
  }
  // MSFT_screencoverage has Unity's meaning (docs/export.md): value k = 1 / (D_{k+1} tan(fov/2)), last 0.
  const t = Math.tan((c.fov_y_deg * Math.PI) / 360);
  if (!Array.isArray(cov) || cov.length !== n) {
    fail(`extras.MSFT_screencoverage is ${JSON.stringify(cov)}, expected ${n} values`);
    ok = false;
  } else {
    cov.forEach((h, k) => {
      const want = k + 1 < n ? 1 / (fl.switch_distances[k] * t) : 0;
      if (!(k + 1 < n ? close(h, want, 2e-5) : h === 0)) {
        fail(`extras.MSFT_screencoverage[${k}] = ${h}, 1/(switch_distances[${k}]·tan(fov/2)) = ${want}`);
        ok = false;
      }
    });
  }
  return ok;
}

/** Every path of the case through mesh0.getLOD(camera). */
function walk(c, camera, mesh0, levelMeshes, center, mode) {
  for (const path of c.paths) {
    const outAndBack = path.kind === 'out_and_back';
    let previous = null;
    report.frames(c, path.distance.length);
    for (let i = 0; i < path.distance.length; i++) {
      const d = path.distance[i];
      camera.position.copyFromFloats(center.x, center.y, center.z + d);
      camera.setTarget(center);
      camera.getViewMatrix(true); // updates camera.globalPosition, which getLOD reads
      const frame = { mode, path: path.kind, frame: i, distance: d, select: path.select[i] };
      const got = mesh0.getLOD(camera);
      const k = levelMeshes.indexOf(got);
      if (k < 0) {
        report.fail(c, `getLOD returned ${got ? got.name : 'null (culled)'}`, frame);
        previous = null;
        continue;
      }
      const drawn = c.levels[k].lod;
      Object.assign(frame, { drawn, level: k });
      if (drawn > path.select[i]) report.fail(c, 'drawn LOD coarser than the runtime\'s select', frame);
      else if (c.monotone && drawn !== path.select[i]) report.fail(c, 'drawn LOD is not the runtime\'s select (monotone case)', frame);
      if (outAndBack && previous !== null && Math.abs(k - previous) > 1) {
        report.fail(c, `skipped an exported level (level ${previous} -> ${k})`, frame);
      }
      previous = k;
    }
  }
}

// Main, at the end so that every declaration above is initialised.
const started = Date.now();
const { dir, cases } = readCases(process.argv[2]);
const report = new Report(`Babylon.js ${version}`);
if (loadersVersion !== version) console.log(`Babylon.js: @babylonjs/loaders ${loadersVersion} differs from core ${version}`);

for (const c of cases) {
  const file = c.files?.gltf;
  if (!file) {
    report.caseSeen(c, true);
    continue;
  }
  report.caseSeen(c);
  try {
    await checkCase(c, file);
  } catch (e) {
    report.fail(c, `${file}: ${e.stack ?? e}`);
  }
}

process.exitCode = report.finish();
console.log(`Babylon.js: ${((Date.now() - started) / 1000).toFixed(2)} s`);
