// Validates glTF/glb files with the Khronos glTF-Validator (npm gltf-validator).
// usage: node tests/js/validate_gltf.mjs FILE...   Exits 1 when any file has an error.
import { readFile } from 'node:fs/promises';
import validator from 'gltf-validator';

let failed = 0;
for (const path of process.argv.slice(2)) {
  const bytes = new Uint8Array(await readFile(path));
  const report = await validator.validateBytes(bytes, {
    uri: path,
    maxIssues: 50,
    externalResourceFunction: () => Promise.reject(new Error('no external resources expected')),
  });
  const { numErrors, numWarnings, numInfos } = report.issues;
  console.log(`${path}: ${numErrors} errors, ${numWarnings} warnings, ${numInfos} infos`);
  for (const m of report.issues.messages.filter((x) => x.severity <= 1)) {
    console.log(`  [${m.severity === 0 ? 'error' : 'warning'}] ${m.code} ${m.pointer ?? ''}: ${m.message}`);
  }
  if (numErrors > 0) failed++;
}
process.exit(failed ? 1 : 0);
