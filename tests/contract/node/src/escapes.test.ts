// The cast checker finds what it must and nothing else.
import assert from "node:assert/strict";
import { it } from "node:test";

import { escapes } from "./escapes.ts";

it("finds assertions, non-null assertions, any and silenced errors", () => {
  const sample = [
    "const a = 1 as unknown as string;",
    "const b = [1] as const;",
    "let c: any = 1;",
    "const d = document.body!;",
    "// @ts-expect-error",
    "const e = <number>c;",
  ].join("\n");
  const found = escapes("sample.ts", sample).map((f) => f.split(": ")[0] + ": " + f.split(": ")[1]);
  assert.deepEqual(found.sort(), [
    "sample.ts:1: type assertion",
    "sample.ts:1: type assertion",
    "sample.ts:3: the any type",
    "sample.ts:4: non-null assertion",
    "sample.ts:5: compiler silenced",
    "sample.ts:6: type assertion",
  ]);
});

it("reads neither comments nor strings as escapes", () => {
  const sample = [
    "// a value as a string, any time",
    'const s = "read it as CSV, with any tool";',
    "const t = { ok: true } satisfies { ok: boolean };",
  ].join("\n");
  assert.deepEqual(escapes("sample.ts", sample), []);
});
