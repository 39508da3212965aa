// The Calibrate view (issue 22): the README's example (the CSVs shipped under
// examples/calibration/) pasted and uploaded, fitted on coarse numerics and a small budget, its
// values ± standard error as the API reports them, the fit chart's legend outside the data,
// and the fit saved as a design; the jobs view lists calibration jobs under their kind and
// links them to the view; the token dialog shows the API's code spans as code, not as
// backticks.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { api, assertAccessible, chartGeometry, close, done, open, overlaps, screenshot, waitForJob } from "./lib.mjs";

after(close);

const EXAMPLES = join(dirname(fileURLToPath(import.meta.url)), "..", "..", "examples", "calibration");
const RADIAL_CSV = join(EXAMPLES, "radial.csv");
const SPIRAL_CSV = join(EXAMPLES, "spiral.csv");

test("the calibration view fits the shipped example and saves the design", async () => {
  const page = await open("#/calibrate");
  await page.getByRole("link", { name: "Calibrate" }).and(page.locator('[aria-current="page"]')).waitFor();
  const first = page.locator(".calib-experiment").nth(0);
  await first.locator("select").selectOption("preset:radial");
  // The first curve is pasted, the second uploaded.
  await first.locator("textarea").fill(readFileSync(RADIAL_CSV, "utf8"));
  await page.click("#calib-add");
  const second = page.locator(".calib-experiment").nth(1);
  await second.locator("select").selectOption("preset:spiral70");
  await second.locator('input[type="file"]').setInputFiles(SPIRAL_CSV);
  await page.waitForFunction(() => document.querySelectorAll(".calib-experiment textarea")[1]?.value.startsWith("speed_rpm"));

  // The README's request: pump and wobble, wobble within 2–15 mrad; cheap numerics and budget.
  assert.equal(await page.isChecked("#calib-fit-pump_coefficient"), true);
  assert.equal(await page.isChecked("#calib-fit-wobble_mrad"), true);
  await page.fill("#calib-lower-wobble_mrad", "2");
  await page.fill("#calib-upper-wobble_mrad", "15");
  await page.fill("#calib-global_samples", "0");
  await page.fill("#calib-local_starts", "1");
  await page.fill("#calib-max_iterations", "4");
  await page.fill("#calib-curve_points", "20");
  await page.check("#calib-coarse");
  await assertAccessible(page, "calibrate form");
  await page.click("#run-calibration");
  await page.locator("#calib-results:not([hidden])").waitFor({ timeout: 240_000 });
  const id = /#\/calibrate\/([0-9a-f-]+)/.exec(page.url())?.[1];
  assert.ok(id, page.url());

  // The page shows what the API says: values ± standard errors, warnings, two charts.
  const view = (await api("GET", `/v1/calibrations/${id}`)).body;
  assert.deepEqual(view.parameters.map((p) => p.name), ["pump_coefficient", "wobble_mrad"]);
  const wobble = view.parameters[1];
  assert.ok(wobble.lower === 2 && wobble.upper === 15, JSON.stringify(wobble));
  for (const p of view.parameters) {
    const cell = await page.locator(`#calib-results tr[data-parameter="${p.name}"] td`).nth(1).textContent();
    assert.match(cell, /^\S+ ± \S+/);
    const shown = Number(cell.split(" ± ")[0]);
    assert.ok(Math.abs(shown - p.value) <= 1e-3 * Math.abs(p.value), `${p.name}: ${cell} against ${p.value}`);
  }
  assert.equal(await page.locator("#calib-results figure svg").count() >= 2, true);
  // The legend of the two experiments sits outside the data (a curve's peak may be anywhere).
  const fit = await chartGeometry(page.locator("#calib-results figure.chart").first());
  assert.equal(fit.legends.length, 1, "the fit chart has a legend");
  assert.ok(!overlaps(fit.legends[0], fit.area), `legend ${JSON.stringify(fit.legends[0])} is outside the plot area ${JSON.stringify(fit.area)}`);
  assert.equal(await page.locator("#calib-warnings li").count(), view.warnings.length);
  await assertAccessible(page, "calibration results");
  await screenshot(page, "calibrate-fit");

  // Save the spiral plate's design: the stored design carries the fitted coefficients.
  await page.selectOption("#calib-save-experiment", "1");
  await page.fill("#calib-save-name", "e2e rig spiral70");
  await page.click("#calib-save");
  const code = page.locator("#calib-save-status code[data-design-id]");
  await code.waitFor();
  const designId = await code.getAttribute("data-design-id");
  const stored = (await api("GET", `/v1/designs/${designId}`)).body;
  assert.equal(stored.name, "e2e rig spiral70");
  assert.equal(stored.design.model.pump_coefficient, view.parameters[0].value);
  assert.equal(stored.design.dynamics.wobble_mrad, view.parameters[1].value);
  assert.equal(stored.design.grooves.count, (await api("GET", "/v1/presets/spiral70")).body.design.grooves.count);
  assert.equal(await page.locator("#working-name").textContent(), "e2e rig spiral70");
  await done(page);
});

test("the jobs filter lists every kind the API runs and shows calibration jobs", async () => {
  const submitted = await api("POST", "/v1/calibrations", {
    experiments: [{ preset: "spiral70", design: { model: { radial_nodes: 51, strips: 12, revolutions: 10 } }, measurements_csv: "speed_rpm;torque_nm\n500;1,1\n1000;1,6\n1500;1,9\n" }],
    parameters: { pump_coefficient: {} },
    global_samples: 0,
    local_starts: 1,
    max_iterations: 1,
    curve_points: 0,
  });
  assert.equal(submitted.status, 202, JSON.stringify(submitted.body));
  const id = submitted.body.id;
  assert.equal((await waitForJob(id, 120)).state, "succeeded");

  const page = await open("#/jobs");
  const kinds = (await api("GET", "/openapi.json")).body.components.schemas.JobKind.enum;
  assert.ok(kinds.includes("calibration"), JSON.stringify(kinds));
  assert.deepEqual(await page.locator("#jobs-kind option").evaluateAll((os) => os.map((o) => o.value)), ["", ...kinds]);
  await page.selectOption("#jobs-kind", "calibration");
  const row = page.locator(`#jobs-list tr[data-job="${id}"]`);
  await row.waitFor();
  await page.waitForFunction(() => [...document.querySelectorAll("#jobs-list tbody tr")].every((r) => r.dataset.kind === "calibration"));
  await assertAccessible(page, "jobs view filtered to calibrations");
  await row.getByRole("link", { name: "fit" }).click();
  await page.locator("#calib-results:not([hidden])").waitFor({ timeout: 30_000 });
  assert.equal(new URL(page.url()).hash, `#/calibrate/${id}`);
  await done(page);
});

test("the token dialog shows the API's code spans as code", async () => {
  const page = await open("#/calibrate", { token: false });
  await page.getByRole("dialog", { name: "API token" }).waitFor();
  const reason = page.locator("#token-reason");
  assert.doesNotMatch(await reason.textContent(), /`/);
  assert.match(await reason.locator("code").first().textContent(), /Authorization: Bearer/);
  await page.getByRole("button", { name: "Cancel" }).click();
  await page.context().close();
});
