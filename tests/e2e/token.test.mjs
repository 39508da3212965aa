// With a token configured, the page and its assets load without one (the API does not), and
// the first API call asks for the token once; a wrong one is refused and asked for again.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { BASE, TOKEN, assertAccessible, close, done, open, screenshot } from "./lib.mjs";

after(close);

test("the page is public, the API is not: the page asks for the token once and then works", async () => {
  for (const path of ["/", "/assets/js/main.js", "/assets/vendor/plot-0.6.17/plot.umd.min.js"]) {
    assert.equal((await fetch(`${BASE}${path}`)).status, 200, path);
  }
  assert.equal((await fetch(`${BASE}/v1/presets`)).status, 401);
  const page = await open("#/design", { token: false });
  const dialog = page.getByRole("dialog", { name: "API token" });
  await dialog.waitFor();
  await assertAccessible(page, "token dialog");
  await screenshot(page, "token-prompt");
  await page.getByLabel("Token", { exact: true }).fill("not-the-token");
  await dialog.getByRole("button", { name: "Use token" }).click();
  await page.locator("#token-reason", { hasText: "refused" }).waitFor();
  await page.getByLabel("Token", { exact: true }).fill(TOKEN);
  await dialog.getByRole("button", { name: "Use token" }).click();
  await page.waitForSelector("body[data-ready=true]");
  await page.locator('.field[data-path="geometry.inner_radius_mm"] input').waitFor();
  assert.equal(await dialog.isVisible(), false);
  // Every preset came through with the token, and a reload in the same tab does not ask again.
  assert.deepEqual(await page.locator('#start-from optgroup[label="Presets"] option').allTextContents(), ["smooth", "radial", "spiral70"]);
  await page.reload();
  await page.waitForSelector("body[data-ready=true]");
  assert.equal(await dialog.isVisible(), false);
  await assertAccessible(page, "design view");
  await done(page);
});
