// Shared helpers for the Node.js engine checks (threejs.mjs, babylon.mjs): finding the engine
// packages, reading the cases file (CASES.md) and reporting failures.
//
// The packages live outside the repository (target/npm-engines/node_modules, installed by
// run-node.sh from package.json here). ES modules ignore NODE_PATH, so packages are resolved with
// CommonJS resolution (which honours NODE_PATH, then falls back to target/npm-engines) and the
// resolved file is then imported as an ES module.

import { createRequire } from 'node:module';
import { readFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const fallback = join(here, '..', '..', 'target', 'npm-engines', 'node_modules');

/** The path of `spec` (a package or a file inside one), via NODE_PATH, else target/npm-engines. */
export function resolvePackage(spec) {
  const tries = [createRequire(import.meta.url), createRequire(join(fallback, 'x.js'))];
  let err;
  for (const req of tries) {
    try {
      return req.resolve(spec);
    } catch (e) {
      err = e;
    }
  }
  throw new Error(
    `cannot find ${spec}: run tests/engines/run-node.sh (it installs into target/npm-engines), ` +
      `or set NODE_PATH to a node_modules holding it (${err.message.split('\n')[0]})`,
  );
}

/** `import()` of a resolved package file. */
export async function importPackage(spec) {
  return import(pathToFileURL(resolvePackage(spec)).href);
}

/** The version field of an installed package. */
export function packageVersion(name, anyFileInside) {
  let dir = dirname(resolvePackage(anyFileInside));
  for (let i = 0; i < 8; i++) {
    try {
      const p = JSON.parse(readFileSync(join(dir, 'package.json'), 'utf8'));
      if (p.name === name) return p.version;
    } catch {
      /* keep going up */
    }
    dir = dirname(dir);
  }
  return '?';
}

/** `{ path, dir, cases }` of a cases.json (CASES.md). */
export function readCases(path) {
  if (!path) {
    console.error('usage: node SCRIPT CASES_JSON');
    process.exit(2);
  }
  const abs = resolve(path);
  const cases = JSON.parse(readFileSync(abs, 'utf8')).cases;
  if (!Array.isArray(cases)) throw new Error(`${abs}: no "cases" array`);
  return { path: abs, dir: dirname(abs), cases };
}

/** A case's family: its `family` field, else its id up to the first `-` (the table: s1, bump, …). */
export function family(c) {
  return c.family ?? String(c.id).split('-')[0];
}

export const isNum = (x) => typeof x === 'number' && Number.isFinite(x);

/** Relative closeness for f32 values written as decimals. */
export function close(a, b, rel = 1e-5) {
  return isNum(a) && isNum(b) && Math.abs(a - b) <= rel * Math.max(Math.abs(a), Math.abs(b), 1e-30);
}

/**
 * Failure bookkeeping: per-frame failures (with the frame's numbers) and per-case ones (a bad
 * file, a load error), counted per family.
 */
export class Report {
  constructor(engine) {
    this.engine = engine;
    this.failures = [];
    this.families = new Map();
  }

  fam(c) {
    const f = family(c);
    if (!this.families.has(f)) this.families.set(f, { cases: 0, skipped: 0, frames: 0, failed: 0 });
    return this.families.get(f);
  }

  /** A case was checked (or skipped: no file of this format). */
  caseSeen(c, skipped = false) {
    const f = this.fam(c);
    if (skipped) f.skipped++;
    else f.cases++;
  }

  frames(c, n) {
    this.fam(c).frames += n;
  }

  /** One failure: `what` says which rule; `frame` holds the frame's numbers, if any. */
  fail(c, what, frame = null) {
    this.fam(c).failed++;
    this.failures.push({ id: c.id, what, ...(frame ?? {}) });
  }

  /** Prints the summary (one line per family, a total, the first failures); the exit status. */
  finish(show = 12) {
    let cases = 0, skipped = 0, frames = 0, failed = 0;
    for (const [name, f] of [...this.families].sort((a, b) => a[0].localeCompare(b[0]))) {
      cases += f.cases; skipped += f.skipped; frames += f.frames; failed += f.failed;
      console.log(
        `${this.engine}: ${f.failed ? 'FAIL' : 'ok  '} ${name}: ${f.cases} case(s), ${f.frames} frames` +
          `${f.skipped ? `, ${f.skipped} without this format` : ''}${f.failed ? `, ${f.failed} failure(s)` : ''}`,
      );
    }
    console.log(
      `${this.engine}: total ${cases} case(s), ${frames} frames, ${skipped} case(s) without this format: ` +
        `${failed ? `${failed} FAILURE(S)` : 'all passed'}`,
    );
    if (cases === 0) {
      console.log(`${this.engine}: FAIL: no case had a file for this engine`);
      return 1;
    }
    for (const f of this.failures.slice(0, show)) {
      const { id, what, ...rest } = f;
      const nums = Object.entries(rest)
        .map(([k, v]) => `${k}=${typeof v === 'number' && !Number.isInteger(v) ? v.toPrecision(8) : JSON.stringify(v)}`)
        .join(' ');
      console.log(`  ${id}: ${what}${nums ? ` [${nums}]` : ''}`);
    }
    if (this.failures.length > show) console.log(`  … and ${this.failures.length - show} more`);
    return failed ? 1 : 0;
  }
}
