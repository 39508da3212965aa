// The page's weight: everything `/` loads (through every view), as transferred, compressed,
// stays under 500 kB; and it all comes from this origin.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { BASE, close, done, open, screenshot } from "./lib.mjs";

after(close);

const BUDGET_BYTES = 500 * 1000;

test("the whole page transfers in under 500 kB compressed, all from this origin", async () => {
  const page = await open("#/design", { token: true });
  // The responses of the first load (an empty cache) and of visiting every view.
  for (const view of ["sweep", "optimise", "jobs", "design"]) await page.click(`nav a[data-view="${view}"]`);
  await page.waitForLoadState("networkidle");
  const rows = [];
  for (const r of page.responses) {
    const url = new URL(r.url());
    assert.equal(url.origin, new URL(BASE).origin, `${r.url()} is from another origin`);
    if (url.pathname.startsWith("/v1/") || url.pathname === "/openapi.json") continue;
    const sizes = await r.request().sizes();
    rows.push({ path: url.pathname, bytes: sizes.responseBodySize + sizes.responseHeadersSize, encoding: r.headers()["content-encoding"] ?? "identity" });
  }
  const total = rows.reduce((s, r) => s + r.bytes, 0);
  for (const r of rows) console.log(`  ${String(r.bytes).padStart(7)} B  ${r.encoding.padEnd(8)} ${r.path}`);
  console.log(`  ${String(total).padStart(7)} B  total of ${rows.length} files`);
  assert.ok(rows.some((r) => r.path === "/"), "the page itself was counted");
  assert.ok(rows.some((r) => r.path.endsWith("plot.umd.min.js")), "the chart library was counted");
  for (const r of rows.filter((x) => x.path.endsWith(".js"))) assert.equal(r.encoding, "gzip", `${r.path} is compressed`);
  assert.ok(total < BUDGET_BYTES, `${total} bytes`);
  await screenshot(page, "size-design-view");
  await done(page);
});
