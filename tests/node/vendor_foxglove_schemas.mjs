// Writes the official Foxglove JSON schemas robocon's match files use into
// formats/foxglove_schemas/, from the pinned @foxglove/schemas package (package-lock.json):
//
//   npm ci --prefix tests/node && node tests/node/vendor_foxglove_schemas.mjs
//
// The files are the package's schemas byte for byte as the foxglove-sdk repository publishes them
// (schemas/jsonschema/NAME.json: JSON.stringify with two-space indents and a final newline).
// tests/test_foxglove.py checks that the vendored files still match the installed package.
import { writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const NAMES = ["Log", "FrameTransforms", "SceneUpdate"];

const require = createRequire(import.meta.url);
const schemas = require("@foxglove/schemas/jsonschema");
const version = require("@foxglove/schemas/package.json").version;
const out = join(dirname(fileURLToPath(import.meta.url)), "..", "..", "formats", "foxglove_schemas");

if (process.argv[2] === "--print") {
  // {name: schema} of the installed package, for the test
  process.stdout.write(JSON.stringify({ version, schemas: Object.fromEntries(NAMES.map((n) => [n, schemas[n]])) }));
} else {
  for (const name of NAMES) {
    writeFileSync(join(out, `${name}.json`), JSON.stringify(schemas[name], null, 2) + "\n");
  }
  console.log(`wrote ${NAMES.join(", ")} from @foxglove/schemas ${version} into ${out}`);
}
