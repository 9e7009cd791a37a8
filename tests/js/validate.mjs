// Validates .glb files with the Khronos glTF-Validator; prints one JSON report per file:
// {"file", "errors", "warnings", "infos", "messages": [first 20 issues]}.
import { readFile } from "node:fs/promises";
import validator from "gltf-validator";

for (const file of process.argv.slice(2)) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, { maxIssues: 1000 });
  const issues = report.issues;
  console.log(JSON.stringify({
    file,
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    infos: issues.numInfos,
    animationCount: report.info ? report.info.animationCount : null,
    messages: issues.messages.slice(0, 20),
  }));
}
