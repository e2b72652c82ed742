#!/usr/bin/env node
// Validates .glb files with Khronos' glTF validator (npm package `gltf-validator`).
// Usage: node .ci/validate-glb.mjs FILE.glb...
// Exits 1 if any file has an error or a warning (infos and hints are printed, not fatal),
// 2 on bad usage or when the validator package cannot be found. The package is looked up
// from $GLTF_VALIDATOR_DIR (a folder with node_modules/gltf-validator), then from this
// script's folder (`npm ci --prefix .ci` installs the pinned version there), then from the
// current directory.
import { createRequire } from 'node:module';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

function loadValidator() {
  const here = path.dirname(fileURLToPath(import.meta.url));
  const roots = [process.env.GLTF_VALIDATOR_DIR, here, process.cwd()].filter(Boolean);
  for (const root of roots) {
    try {
      return createRequire(path.join(path.resolve(root), 'package.json'))('gltf-validator');
    } catch {
      // try the next root
    }
  }
  console.error(`gltf-validator not found under ${roots.join(', ')}; set GLTF_VALIDATOR_DIR`);
  process.exit(2);
}

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: node .ci/validate-glb.mjs FILE.glb...');
  process.exit(2);
}
const validator = loadValidator();
let failed = 0;
for (const file of files) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, { maxIssues: 100 });
  const { numErrors, numWarnings, numInfos, numHints, messages } = report.issues;
  for (const m of messages) {
    const severity = ['error', 'warning', 'info', 'hint'][m.severity] ?? m.severity;
    console.log(`  ${file}: ${severity} ${m.code} ${m.pointer ?? ''} ${m.message}`);
  }
  const ok = numErrors === 0 && numWarnings === 0;
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${file}: ${numErrors} errors, ${numWarnings} warnings, ` +
    `${numInfos} infos, ${numHints} hints`);
  if (!ok) failed += 1;
}
console.log(`${files.length - failed} passed, ${failed} failed`);
process.exit(failed === 0 ? 0 : 1);
