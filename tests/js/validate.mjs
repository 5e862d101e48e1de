// Validate a .glb with the Khronos glTF validator; print the report as JSON.
// Usage: node validate.mjs FILE.glb
import { readFileSync } from "node:fs";
import validator from "gltf-validator";

const file = process.argv[2];
const bytes = new Uint8Array(readFileSync(file));
const report = await validator.validateBytes(bytes, { maxIssues: 100, format: "glb" });
console.log(JSON.stringify(report));
