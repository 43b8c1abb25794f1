// three.js engine check: runs the real `THREE.LOD` (npm `three`, version pinned in package.json)
// on every case's `--format threejs` file and compares the level it shows with the runtime's
// answers in the cases file (tests/engines/CASES.md).
//
// The rule relied on is three.js's own, src/objects/LOD.js:
//   addLevel( object, distance = 0, hysteresis = 0 ): distance = Math.abs( distance ); levels kept
//     sorted by distance (a level of equal distance goes after the earlier ones);
//   update( camera ): distance = |camera world position − LOD world position| / camera.zoom;
//     levels[ 0 ] shown; for i = 1…: levelDistance = levels[ i ].distance, lowered by
//     levelDistance * levels[ i ].hysteresis while levels[ i ].object.visible; if
//     distance >= levelDistance level i replaces i − 1, else stop; the rest are hidden.
// Nothing is re-implemented here: each frame calls lod.update(camera) and reads `visible`.
//
// Per frame (CASES.md): exactly one level visible; its table LOD <= select[i]; on out_and_back
// paths consecutive frames move at most one position in the file's level list, and with
// exact_hysteresis (and monotone) the drawn LOD equals hysteresis[i]. A `distance` or
// `hysteresis` that is not a finite number fails the case (three.js reads null as 0:
// Math.abs(null) === 0). The LOD is placed at case.center (the origin for these cases): three.js
// measures to the LOD object's origin, and export.md says to put it at the bounding centre.
//
// usage: node threejs.mjs CASES_JSON   (run-node.sh sets NODE_PATH)

import { readFileSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { resolvePackage, packageVersion, readCases, Report, isNum, close } from './lib.mjs';
import { pathToFileURL } from 'node:url';

// The ES module build (what `import * as THREE from 'three'` gives an application).
const THREE = await import(pathToFileURL(join(dirname(resolvePackage('three')), 'three.module.js')).href);
const version = packageVersion('three', 'three');

const started = Date.now();
const { dir, cases } = readCases(process.argv[2]);
const report = new Report(`three.js ${version}`);

for (const c of cases) {
  const file = c.files?.threejs;
  if (!file) {
    report.caseSeen(c, true);
    continue;
  }
  report.caseSeen(c);
  let doc;
  try {
    doc = JSON.parse(readFileSync(join(dir, file), 'utf8'));
  } catch (e) {
    report.fail(c, `cannot read ${file}: ${e.message}`);
    continue;
  }
  if (!checkFile(c, doc, file)) continue;
  const levels = doc.levels;
  for (const path of c.paths) checkPath(c, levels, path);
}

process.exitCode = report.finish();
console.log(`three.js: ${((Date.now() - started) / 1000).toFixed(2)} s`);

/** The file's own consistency with the case: numbers present, levels as the case's. */
function checkFile(c, doc, file) {
  let ok = true;
  const bad = (what) => {
    report.fail(c, `${file}: ${what}`);
    ok = false;
  };
  const want = 'for (const l of levels) lod.addLevel(meshes[l.lod], l.distance, l.hysteresis)';
  if (doc.usage !== want) bad(`usage is ${JSON.stringify(doc.usage)}, this check follows ${JSON.stringify(want)}`);
  if (!Array.isArray(doc.levels) || doc.levels.length === 0) {
    bad('no levels');
    return false;
  }
  if (!close(doc.radius, c.radius)) bad(`radius ${doc.radius}, the case's ${c.radius}`);
  if (doc.levels.length !== c.levels.length) bad(`${doc.levels.length} levels, the case has ${c.levels.length}`);
  doc.levels.forEach((l, k) => {
    // null (or a missing number) would be taken as 0 by three.js: a real bug once.
    if (!isNum(l.distance)) bad(`levels[${k}].distance is ${JSON.stringify(l.distance)}, not a number`);
    if (!isNum(l.hysteresis)) bad(`levels[${k}].hysteresis is ${JSON.stringify(l.hysteresis)}, not a number`);
    if (isNum(l.hysteresis) && (l.hysteresis < 0 || l.hysteresis >= 1)) bad(`levels[${k}].hysteresis ${l.hysteresis} outside [0, 1)`);
    if (c.levels[k] && l.lod !== c.levels[k].lod) bad(`levels[${k}].lod ${l.lod}, the case's ${c.levels[k].lod}`);
    if (l.triangles !== undefined && l.triangles !== c.triangles[l.lod]) {
      bad(`levels[${k}].triangles ${l.triangles}, the case's LOD ${l.lod} has ${c.triangles[l.lod]}`);
    }
    if (k > 0 && isNum(l.distance) && isNum(doc.levels[k - 1].distance) && !(l.distance > doc.levels[k - 1].distance)) {
      bad(`levels[${k}].distance ${l.distance} not above levels[${k - 1}]'s (three.js would reorder them)`);
    }
  });
  return ok;
}

/** One path through a fresh LOD. */
function checkPath(c, levels, path) {
  const center = c.center ?? [0, 0, 0];
  const lod = new THREE.LOD();
  lod.position.set(center[0], center[1], center[2]); // three.js measures to the LOD's origin
  const objects = levels.map((l, k) => {
    const o = new THREE.Object3D();
    o.name = `level${k}-lod${l.lod}`;
    return o;
  });
  // Exactly the file's usage line: for (const l of levels) lod.addLevel(meshes[l.lod], l.distance, l.hysteresis)
  const meshes = [];
  levels.forEach((l, k) => (meshes[l.lod] = objects[k]));
  for (const l of levels) lod.addLevel(meshes[l.lod], l.distance, l.hysteresis);

  const camera = new THREE.PerspectiveCamera(c.fov_y_deg, c.aspect, 0.01, 1e7);
  const outAndBack = path.kind === 'out_and_back';
  let previous = null;
  const n = path.distance.length;
  report.frames(c, n);
  for (let i = 0; i < n; i++) {
    const d = path.distance[i];
    camera.position.set(center[0], center[1], center[2] + d);
    camera.lookAt(center[0], center[1], center[2]);
    camera.updateMatrixWorld();
    lod.updateMatrixWorld();
    lod.update(camera);

    const visible = objects.map((o, k) => (o.visible ? k : -1)).filter((k) => k >= 0);
    const frame = { path: path.kind, frame: i, distance: d, select: path.select[i], hysteresis: path.hysteresis?.[i] };
    if (visible.length !== 1) {
      report.fail(c, `${visible.length} levels visible (exported levels ${visible.join(',')})`, frame);
      previous = null;
      continue;
    }
    const k = visible[0];
    const drawn = levels[k].lod;
    Object.assign(frame, { drawn, level: k });
    if (lod.getCurrentLevel() !== k) report.fail(c, `getCurrentLevel() ${lod.getCurrentLevel()} but level ${k} visible`, frame);
    if (drawn > path.select[i]) report.fail(c, 'drawn LOD coarser than the runtime\'s select', frame);
    if (outAndBack) {
      if (previous !== null && Math.abs(k - previous) > 1) {
        report.fail(c, `skipped an exported level (level ${previous} -> ${k})`, frame);
      }
      if (c.exact_hysteresis && c.monotone && drawn !== path.hysteresis[i]) {
        report.fail(c, 'drawn LOD is not the runtime\'s Hysteresis', frame);
      }
    }
    previous = k;
  }
}
