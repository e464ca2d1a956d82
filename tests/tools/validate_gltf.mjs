// Runs the Khronos glTF validator on one .gltf/.glb file and prints the
// report's summary as JSON on stdout: the issue counts and every error and
// warning message. Exit status: 0 valid, 1 when the report has errors (or, with
// --fail-on-warnings, warnings), 2 on usage or I/O failure.
//   node tests/tools/validate_gltf.mjs FILE [--fail-on-warnings]
// Needs `npm ci` in tests/tools (package.json pins the validator).
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import validator from 'gltf-validator';

const args = process.argv.slice(2);
const failOnWarnings = args.includes('--fail-on-warnings');
const files = args.filter((a) => !a.startsWith('--'));
if (files.length !== 1) {
  console.error('usage: node validate_gltf.mjs FILE [--fail-on-warnings]');
  process.exit(2);
}
const file = files[0];

try {
  const bytes = await readFile(file);
  const report = await validator.validateBytes(new Uint8Array(bytes), {
    uri: path.basename(file),
    maxIssues: 0,  // no limit
    // External buffers/images are resolved beside the file.
    externalResourceFunction: (uri) =>
      readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))),
  });
  const issues = report.issues;
  const summary = {
    file,
    validatorVersion: report.validatorVersion,
    numErrors: issues.numErrors,
    numWarnings: issues.numWarnings,
    numInfos: issues.numInfos,
    numHints: issues.numHints,
    // severity 0 = error, 1 = warning
    messages: issues.messages.filter((m) => m.severity <= 1).map((m) => ({
      severity: m.severity === 0 ? 'error' : 'warning',
      code: m.code,
      message: m.message,
      pointer: m.pointer,
    })),
  };
  console.log(JSON.stringify(summary, null, 2));
  const failed = issues.numErrors > 0 || (failOnWarnings && issues.numWarnings > 0);
  process.exit(failed ? 1 : 0);
} catch (error) {
  console.error(`${file}: ${error}`);
  process.exit(2);
}
