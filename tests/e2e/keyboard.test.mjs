// Keyboard use: the skip link, the views reached from the navigation with Enter, and every
// control of the design form reached with Tab, in order, each with a label.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { close, done, open, screenshot } from "./lib.mjs";

after(close);

test("the views and every design field are reachable from the keyboard", async () => {
  const page = await open("#/design");
  await page.keyboard.press("Tab");
  assert.equal(await page.evaluate(() => document.activeElement.textContent), "Skip to content");
  await page.keyboard.press("Tab");
  assert.equal(await page.evaluate(() => document.activeElement.dataset.view), "design");
  await page.keyboard.press("Tab");
  await page.keyboard.press("Enter");
  await page.locator("#view-sweep:not([hidden])").waitFor();
  assert.equal(await page.evaluate(() => document.activeElement.id), "h-sweep");
  assert.equal(await page.locator('nav a[aria-current="page"]').textContent(), "Sweep");

  await page.goto(`${page.url().split("#")[0]}#/design`);
  await page.waitForSelector("body[data-ready=true]");
  const controls = await page.$$eval("#design-form input, #design-form select, #design-form textarea, #design-form button", (els) =>
    els.filter((e) => !e.disabled && e.offsetParent !== null).map((e) => e.id),
  );
  assert.ok(controls.length > 40, `only ${controls.length} controls`);
  // Every control has a label (its accessible name is not empty).
  const unnamed = await page.$$eval("#design-form input, #design-form select, #design-form textarea", (els) =>
    els.filter((e) => !(e.labels?.length || e.getAttribute("aria-label"))).map((e) => e.outerHTML.slice(0, 80)),
  );
  assert.deepEqual(unnamed, []);
  await page.focus("#start-from");
  const visited = [];
  for (let i = 0; i < controls.length + 5 && visited.length < controls.length; i++) {
    const id = await page.evaluate(() => document.activeElement.id);
    if (controls.includes(id) && !visited.includes(id)) visited.push(id);
    await page.keyboard.press("Tab");
  }
  assert.deepEqual(visited, controls, "Tab visits every control of the form in document order");
  await screenshot(page, "keyboard-design");
  await done(page);
});
