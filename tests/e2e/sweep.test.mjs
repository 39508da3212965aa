// Design → sweep: pick spiral70 with a coarse model, sweep it, follow the job to its end, see
// the curve with one point per requested speed, download the CSV; then overlay a second sweep.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { api, assertAccessible, close, done, open, screenshot, vertices } from "./lib.mjs";

after(close);

const COARSE = { radial_nodes: 61, strips: 12, revolutions: 12 };
const SPEEDS = { from_rpm: 200, to_rpm: 5000, step_rpm: 300 };
// The grid from_rpm, from_rpm + step, … up to to_rpm inclusive, counted directly.
const EXPECTED_POINTS = (() => {
  let n = 0;
  for (let s = SPEEDS.from_rpm; s <= SPEEDS.to_rpm + 1e-9; s += SPEEDS.step_rpm) n++;
  return n;
})();

/** The CSV header as the README documents it (the line after "…and its CSV have the same columns"). */
function documentedHeader() {
  const readme = readFileSync(fileURLToPath(new URL("../../README.md", import.meta.url)), "utf8");
  const after = readme.split("its CSV have the same columns")[1];
  assert.ok(after, "the README documents the CSV columns");
  return after.split("```")[1].trim();
}

async function loadPresetCoarse(page, preset) {
  await page.click('nav a[data-view="design"]');
  await page.selectOption("#start-from", `preset:${preset}`);
  await page.click("#load-design");
  await page.getByText(`Loaded ${preset}.`).waitFor();
  for (const [key, value] of Object.entries(COARSE)) {
    await page.fill(`.field[data-path="model.${key}"] input`, String(value));
  }
  await page.locator("#working-name").getByText(`${preset} (edited)`).waitFor();
}

async function sweep(page, label) {
  await page.click('nav a[data-view="sweep"]');
  for (const [key, value] of Object.entries(SPEEDS)) {
    await page.fill(`#view-sweep .field[data-path="${key}"] input`, String(value));
  }
  await page.getByText(`${EXPECTED_POINTS} speeds.`).waitFor();
  const before = (await page.locator("#view-sweep .job-progress").getAttribute("data-job", { timeout: 100 }).catch(() => null)) ?? "none";
  await page.click("#run-sweep");
  const panel = page.locator(`#view-sweep .job-progress:not([data-job="${before}"])`);
  await panel.locator('[data-testid="job-state"]', { hasText: "succeeded" }).waitFor({ timeout: 60_000 });
  assert.equal(await panel.locator("progress").evaluate((p) => p.value), 1);
  await page.locator("#h-points", { hasText: `${label}: ${EXPECTED_POINTS} points` }).waitFor();
  return panel.getAttribute("data-job");
}

test("a coarse spiral70 sweep runs to its end and draws every point", async () => {
  const page = await open("#/design");
  await loadPresetCoarse(page, "spiral70");
  const jobId = await sweep(page, "spiral70 (edited)");

  // The curve: the total-torque line of this sweep has one vertex per speed.
  const line = page.locator('#drag-chart g[aria-description="total torque, spiral70 (edited)"] path');
  assert.equal(vertices(await line.getAttribute("d")), EXPECTED_POINTS);
  // The table has one row per speed, and its speeds are the requested grid.
  const speeds = await page.locator("#sweep-detail table tbody tr td:first-child").allTextContents();
  assert.deepEqual(speeds.map(Number), Array.from({ length: EXPECTED_POINTS }, (_, i) => SPEEDS.from_rpm + i * SPEEDS.step_rpm));
  // T_s is marked where the API's summary puts it.
  const stored = await api("GET", `/v1/sweeps/${jobId}`);
  assert.equal(stored.status, 200);
  assert.equal(stored.body.design.model.radial_nodes, COARSE.radial_nodes);
  const tsLabel = await page.locator("#drag-chart svg text", { hasText: "T_s" }).first().textContent();
  assert.ok(tsLabel.includes(String(Number(stored.body.summary.peak_low_speed_torque_nm.toPrecision(3)))), tsLabel);
  const bands = await page.locator('#drag-chart g[aria-description="contact bands"] rect').count();
  assert.equal(bands, stored.body.summary.contact_bands.length);

  // The CSV download: the documented header and one row per speed.
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("#download-csv")]);
  const text = readFileSync(await download.path(), "utf8");
  const lines = text.trim().split("\n");
  assert.equal(lines[0], documentedHeader());
  assert.equal(lines.length - 1, EXPECTED_POINTS);
  assert.match(download.suggestedFilename(), /\.csv$/);

  await assertAccessible(page, "sweep view with a curve");
  await screenshot(page, "sweep-spiral70");
  await done(page);
});

test("a second sweep overlays the first", async () => {
  const page = await open("#/design");
  await loadPresetCoarse(page, "radial");
  await sweep(page, "radial (edited)");
  await loadPresetCoarse(page, "spiral70");
  await sweep(page, "spiral70 (edited)");
  const rows = page.locator("#overlays tbody tr");
  assert.equal(await rows.count(), 2);
  for (const label of ["radial (edited)", "spiral70 (edited)"]) {
    const d = await page.locator(`#drag-chart g[aria-description="total torque, ${label}"] path`).getAttribute("d");
    assert.equal(vertices(d), EXPECTED_POINTS, label);
  }
  // Hiding one removes its line.
  await rows.first().locator('input[type="checkbox"]').uncheck();
  assert.equal(await page.locator('#drag-chart g[aria-description="total torque, radial (edited)"]').count(), 0);
  await rows.first().locator('input[type="checkbox"]').check();
  await page.locator('#drag-chart g[aria-description="total torque, radial (edited)"]').waitFor();
  // The two shown sweeps compared by the API: one CSV row per sweep and common speed.
  const [comparison] = await Promise.all([
    page.waitForEvent("download"),
    page.locator("#compare-sweeps button", { hasText: "Comparison CSV" }).click(),
  ]);
  const compared = readFileSync(await comparison.path(), "utf8").trim().split("\n");
  assert.match(compared[0], /^sweep,sweep_id,speed_rpm,torque_total_nm/);
  assert.equal(compared.length - 1, 2 * EXPECTED_POINTS);
  await assertAccessible(page, "sweep view with two sweeps");
  await screenshot(page, "sweep-overlay", { docs: "workbench-sweep.png", of: "#view-sweep .results" });
  await done(page);
});
