// Validates one binary glTF (.glb) file with the Khronos glTF-Validator.
//
//   node validate.mjs FILE.glb
//
// Prints the report's issue summary as JSON on standard output:
//   {"file", "numErrors", "numWarnings", "numInfos", "numHints", "truncated", "messages", "info"}
// Exit status: 0 when the file has no errors (warnings and hints are allowed), 1 when it has
// errors, 2 on a usage or I/O error (the reason goes to standard error).
//
// AVE's tests run this on the worlds ave::world::write_glb produces, so the exporter is checked
// against the reference implementation of the specification and not only against tinygltf.
import { readFile } from 'node:fs/promises';
import { basename } from 'node:path';
import validator from 'gltf-validator';

const USAGE = 'usage: node validate.mjs FILE.glb';

async function main(argv) {
  if (argv.length !== 1 || argv[0] === '-h' || argv[0] === '--help') {
    process.stderr.write(`${USAGE}\n`);
    return 2;
  }
  const file = argv[0];
  let bytes;
  try {
    bytes = new Uint8Array(await readFile(file));
  } catch (err) {
    process.stderr.write(`validate.mjs: cannot read ${file}: ${err.message}\n`);
    return 2;
  }

  let report;
  try {
    report = await validator.validateBytes(bytes, {
      uri: basename(file),
      // Every message is wanted: a test that fails should say all that is wrong at once.
      maxIssues: 0,
      // A world is self-contained; any external reference is itself a defect.
      externalResourceFunction: (uri) =>
        Promise.reject(new Error(`external resource ${uri} not allowed`)),
    });
  } catch (err) {
    process.stderr.write(`validate.mjs: validator failed on ${file}: ${err.message ?? err}\n`);
    return 2;
  }

  const issues = report.issues;
  const summary = {
    file,
    numErrors: issues.numErrors,
    numWarnings: issues.numWarnings,
    numInfos: issues.numInfos,
    numHints: issues.numHints,
    truncated: issues.truncated,
    messages: issues.messages,
    info: report.info ?? null,
  };
  process.stdout.write(`${JSON.stringify(summary, null, 2)}\n`);
  return issues.numErrors === 0 ? 0 : 1;
}

main(process.argv.slice(2)).then(
  (code) => { process.exitCode = code; },
  (err) => {
    process.stderr.write(`validate.mjs: ${err?.stack ?? err}\n`);
    process.exitCode = 2;
  },
);
