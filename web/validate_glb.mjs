// Validates a glTF binary with the Khronos glTF validator and prints its
// counts as JSON: { errors, warnings, infos, nodes, messages }.
// Usage: node validate_glb.mjs FILE.glb
import validator from 'gltf-validator';
import fs from 'fs';

const file = process.argv[2];
const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), { maxIssues: 50 });
const json = JSON.parse(fs.readFileSync(file).subarray(20, 20 + fs.readFileSync(file).readUInt32LE(12)).toString());
console.log(JSON.stringify({
  errors: report.issues.numErrors,
  warnings: report.issues.numWarnings,
  infos: report.issues.numInfos,
  nodes: (json.nodes || []).length,
  messages: report.issues.messages.filter((m) => m.severity === 0).slice(0, 10),
}));
