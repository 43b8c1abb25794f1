// Validates glTF/GLB files with the Khronos glTF validator (npm package `gltf-validator`) and
// exits non-zero when any has an error. usage: NODE_PATH=DIR/node_modules node validate.js FILE..
// Prints one summary line per file, and each error and warning.
'use strict';
const fs = require('fs');
const validator = require('gltf-validator');

async function main(files) {
  let failed = 0;
  for (const file of files) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
      maxIssues: 100,
    });
    const i = report.issues;
    console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ` +
      `${i.numHints} hints (gltf-validator ${report.validatorVersion})`);
    for (const m of i.messages.filter((m) => m.severity <= 1)) {
      console.log(`  ${m.severity === 0 ? 'error' : 'warning'} ${m.code} ${m.pointer || ''}: ${m.message}`);
    }
    if (i.numErrors > 0) failed++;
  }
  process.exit(failed ? 1 : 0);
}

main(process.argv.slice(2)).catch((e) => {
  console.error(e);
  process.exit(2);
});
