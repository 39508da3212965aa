// Invalid input: the API's field errors are shown next to the fields they name, in the API's
// own words (read here from the API directly), and the summary lists them.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { api, assertAccessible, close, done, open, screenshot } from "./lib.mjs";

after(close);

/** The API's message for `field` when `body` is posted to `path`. */
async function apiMessage(path, body, field) {
  const r = await api("POST", path, body);
  assert.equal(r.status, 422, JSON.stringify(r.body));
  const e = r.body.errors.find((x) => x.field === field);
  assert.ok(e, `the API names ${field}: ${JSON.stringify(r.body.errors)}`);
  return e.message;
}

test("an invalid design field shows the API's error next to it", async () => {
  const page = await open("#/design");
  const radial = (await api("GET", "/v1/presets/radial")).body.design;
  const bad = { ...radial, geometry: { ...radial.geometry, outer_radius_mm: 60 } };
  const expected = await apiMessage("/v1/designs", { name: "bad", design: bad }, "design.geometry.outer_radius_mm");

  const field = page.locator('.field[data-path="geometry.outer_radius_mm"]');
  await field.locator("input").fill("60");
  await page.fill("#design-name", "bad");
  await page.getByRole("button", { name: "Save as stored design" }).click();
  await field.locator(".error").waitFor();
  assert.equal(await field.locator(".error").textContent(), expected);
  assert.equal(await field.locator("input").getAttribute("aria-invalid"), "true");
  // The error is announced to assistive technology as the input's description.
  const describedBy = (await field.locator("input").getAttribute("aria-describedby")).split(" ");
  assert.ok(describedBy.includes(await field.locator(".error").getAttribute("id")));
  const summary = page.locator("#design-form .error-summary");
  assert.equal(await summary.getAttribute("role"), "alert");
  assert.ok((await summary.textContent()).includes("design.geometry.outer_radius_mm"));
  // The summary's entry moves the focus to the field.
  await summary.getByRole("button", { name: "design.geometry.outer_radius_mm" }).click();
  assert.equal(await page.evaluate(() => document.activeElement.closest(".field")?.dataset.path), "geometry.outer_radius_mm");

  await assertAccessible(page, "design view with a field error");
  await screenshot(page, "design-field-error");

  // Fixing it clears the error and stores the design.
  await field.locator("input").fill("100");
  await page.getByRole("button", { name: "Save as stored design" }).click();
  await page.getByText("Saved as “bad”").waitFor();
  assert.equal(await field.locator(".error").isHidden(), true);
  await done(page);
});

test("an invalid sweep step shows the API's error next to the step", async () => {
  const page = await open("#/sweep");
  const expected = await apiMessage("/v1/sweeps", { preset: "radial", from_rpm: 100, to_rpm: 600, step_rpm: -5 }, "step_rpm");
  await page.fill('#view-sweep .field[data-path="step_rpm"] input', "-5");
  await page.fill('#view-sweep .field[data-path="to_rpm"] input', "600");
  await page.click("#run-sweep");
  const error = page.locator('#view-sweep .field[data-path="step_rpm"] .error');
  await error.waitFor();
  assert.equal(await error.textContent(), expected);
  await screenshot(page, "sweep-field-error");
  await done(page);
});
