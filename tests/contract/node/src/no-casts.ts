// Fails when a contract source escapes the type checker (see escapes.ts).
//
// Usage: node dist/no-casts.js FILE.ts…
import { readFileSync } from "node:fs";

import { escapes } from "./escapes.ts";

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error("usage: no-casts.js FILE.ts…");
  process.exit(2);
}
const found = files.flatMap((f) => escapes(f, readFileSync(f, "utf8")));
for (const line of found) {
  console.error(line);
}
process.exit(found.length > 0 ? 1 : 0);
