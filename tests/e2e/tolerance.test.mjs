// Design → tolerance study: a small real study of radial with a coarse model (8 Sobol' samples
// with sensitivity, wobble uniform and the oil temperature normal, a few speeds), followed to its
// end; the fan chart drawn from the study's bands (its quantiles and the nominal curve at the
// API's values), P_contact(n), the statistics table, the tornado; every download; the jobs
// view's link back to it.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { api, assertAccessible, close, done, loadRadialCoarse, open, screenshot, vertices } from "./lib.mjs";

after(close);

const SPEEDS = { from_rpm: 400, to_rpm: 5200, step_rpm: 800 };
const SPEED_COUNT = 7; // 400, 1200, …, 5200
const SAMPLES = 8;
const WOBBLE = { low: 6, high: 10 };
const TEMPERATURE_SD = 2;

/**
 * The data values of the points of an SVG path drawn by Plot inside `chart`, through the
 * chart's own scales: `[[x, y], …]` in the order drawn.
 */
async function pathValues(page, selector) {
  return page.locator(selector).evaluate((path) => {
    const chart = path.closest("svg");
    const x = chart.scale("x");
    const y = chart.scale("y");
    const numbers = (path.getAttribute("d").match(/-?\d+(?:\.\d+)?(?:e-?\d+)?/g) ?? []).map(Number);
    const out = [];
    for (let i = 0; i + 1 < numbers.length; i += 2) out.push([x.invert(numbers[i]), y.invert(numbers[i + 1])]);
    return out;
  });
}

/** `a` and `b` equal within `tol` of the span of `b`. */
function close2(a, b, tol, what) {
  const span = Math.max(...b) - Math.min(...b) || Math.abs(b[0]) || 1;
  assert.equal(a.length, b.length, `${what}: count`);
  a.forEach((v, i) => assert.ok(Math.abs(v - b[i]) <= tol * span, `${what}[${i}]: ${v} against ${b[i]}`));
}

test("a small tolerance study draws its fan chart, statistics and tornado, and its downloads work", async () => {
  const page = await open("#/design");
  await loadRadialCoarse(page);
  await page.click('nav a[data-view="tolerance"]');
  const view = page.locator("#view-tolerance");
  for (const [key, value] of Object.entries(SPEEDS)) await view.locator(`.field[data-path="${key}"] input`).fill(String(value));
  await view.locator("#tol-speed-count", { hasText: `${SPEED_COUNT} speeds.` }).waitFor();

  // The inputs: the clearances held, the wobble uniform, the oil temperature normal around the design's.
  await view.locator("#tol-geometry-clearances-mm-vary").uncheck();
  await view.locator("#tol-dynamics-wobble-mrad-vary").check();
  await view.locator("#tol-dynamics-wobble-mrad-distribution").selectOption("uniform");
  await view.locator("#tol-dynamics-wobble-mrad-low").fill(String(WOBBLE.low));
  await view.locator("#tol-dynamics-wobble-mrad-high").fill(String(WOBBLE.high));
  await view.locator("#tol-oil-temperature-c-vary").check();
  await view.locator("#tol-oil-temperature-c-distribution").selectOption("normal");
  await view.locator("#tol-oil-temperature-c-sd").fill(String(TEMPERATURE_SD));
  await view.locator('.field[data-path="samples"] input').fill(String(SAMPLES));
  await view.locator("#tol-sensitivity").check();

  await page.click("#run-tolerance");
  const panel = view.locator(".job-progress");
  await panel.locator('[data-testid="job-state"]', { hasText: "succeeded" }).waitFor({ timeout: 180_000 });
  const id = await panel.getAttribute("data-job");
  await page.waitForURL(new RegExp(`#/tolerance/${id}$`));
  await view.locator("#tolerance-results:not([hidden])").waitFor();

  const stored = await api("GET", `/v1/tolerance-studies/${id}`);
  assert.equal(stored.status, 200, JSON.stringify(stored.body));
  const study = stored.body;
  // The request as the form stated it.
  assert.deepEqual(Object.keys(study.inputs).sort(), ["dynamics.wobble_mrad", "oil.temperature_c"]);
  assert.deepEqual(study.inputs["dynamics.wobble_mrad"], { distribution: "uniform", ...WOBBLE });
  assert.equal(study.inputs["oil.temperature_c"].sd, TEMPERATURE_SD);
  assert.equal(study.samples, SAMPLES);
  assert.equal(study.bands.length, SPEED_COUNT);
  assert.ok(study.sensitivity, "run with sensitivity");
  // Progress as data: the last count shown is every sweep of the study.
  assert.equal(await view.locator("#tolerance-sweeps").textContent(), `${study.sweeps} of ${study.sweeps} sweeps done.`);

  // The fan chart: each band an area over every speed (a top and a bottom vertex per speed),
  // the median and the nominal curve a vertex per speed, at the study's values.
  const fan = "#tolerance-fan";
  for (const band of ["p05–p95 band", "p25–p75 band"]) {
    assert.equal(vertices(await view.locator(`${fan} g[aria-description="${band}"] path`).getAttribute("d")), 2 * SPEED_COUNT, band);
  }
  const speeds = study.bands.map((b) => b.speed_rpm);
  const median = await pathValues(view, `${fan} g[aria-description="median"] path`);
  close2(median.map((p) => p[0]), speeds, 1e-6, "median speeds");
  close2(median.map((p) => p[1]), study.bands.map((b) => b.torque_total_nm.p50), 1e-4, "median torque");
  const outer = await pathValues(view, `${fan} g[aria-description="p05–p95 band"] path`);
  // d3's area: the upper edge (p95) left to right, then the lower edge (p05) right to left.
  close2(outer.slice(0, SPEED_COUNT).map((p) => p[1]), study.bands.map((b) => b.torque_total_nm.p95), 1e-4, "p95");
  close2(outer.slice(SPEED_COUNT).map((p) => p[1]).reverse(), study.bands.map((b) => b.torque_total_nm.p05), 1e-4, "p05");
  const nominal = await pathValues(view, `${fan} g[aria-description="nominal curve"] path`);
  close2(nominal.map((p) => p[1]), study.nominal.points.map((p) => p.torque_total_nm), 1e-4, "nominal torque");

  // P_contact(n): a vertex per speed at the study's shares, on [0, 1].
  const contact = await pathValues(view, '#tolerance-contact g[aria-description="contact probability"] path');
  close2(contact.map((p) => p[1]), study.bands.map((b) => b.contact_probability), 1e-4, "P_contact");

  // The statistics table: a row per metric, the mean of T_s as the API states it, with its interval.
  const rows = view.locator("#tolerance-statistics tbody tr");
  assert.equal(await rows.count(), Object.keys(study.statistics).length);
  const ts = study.statistics.peak_low_speed_torque_nm;
  const mean = await view.locator('#tolerance-statistics tr[data-metric="peak_low_speed_torque_nm"] td:nth-child(3)').textContent();
  const f = (x) => String(Number(x.toPrecision(4)));
  assert.equal(mean, `${f(ts.mean)} [${f(ts.mean_ci.low)}, ${f(ts.mean_ci.high)}]`);
  assert.ok(ts.mean_ci.low <= ts.mean && ts.mean <= ts.mean_ci.high);

  // The tornado of T_s: one bar per factor whose total index is finite.
  const indices = study.sensitivity.peak_low_speed_torque_nm;
  const finite = Object.values(indices).filter((v) => Number.isFinite(v.total)).length;
  assert.ok(finite >= 1);
  assert.equal(await view.locator('#tolerance-tornado g[aria-description="total indices"] rect').count(), finite);
  assert.equal(await view.locator("#tolerance-tornado tbody tr").count(), Object.keys(indices).length);

  // The downloads: the samples table (a row per sample) and the service's SVGs.
  const save = async (file) => {
    const [dl] = await Promise.all([page.waitForEvent("download"), view.locator(`#tolerance-downloads a[data-file="${file}"]`).click()]);
    return { text: readFileSync(await dl.path(), "utf8"), name: dl.suggestedFilename() };
  };
  const csv = await save("samples.csv");
  const lines = csv.text.trim().split("\n");
  assert.match(lines[0], /^sample,/);
  assert.ok(lines[0].includes("dynamics.wobble_mrad") && lines[0].includes("oil.temperature_c"), lines[0]);
  assert.equal(lines.length - 1, SAMPLES);
  assert.match(csv.name, /\.csv$/);
  for (const file of ["fan.svg", "contact.svg", "tornado-peak_low_speed_torque_nm.svg"]) {
    const svg = await save(file);
    assert.match(svg.text, /<svg[\s>]/, file);
  }
  // Another metric's tornado, drawn and downloaded for that metric.
  await view.locator("#tornado-metric").selectOption("mean_power_loss_w");
  const other = await save("tornado-mean_power_loss_w.svg");
  assert.ok(other.text.includes("mean_power_loss_w"), "the tornado of the chosen metric");

  await assertAccessible(page, "tolerance view with a study");
  await screenshot(page, "tolerance-study", { docs: "workbench-tolerance.png", of: "#tolerance-results" });

  // The jobs view links the finished study back to this view.
  await page.click('nav a[data-view="jobs"]');
  const link = page.locator(`#jobs-list tr[data-job="${id}"] a`, { hasText: "study" });
  await link.click();
  await page.waitForURL(new RegExp(`#/tolerance/${id}$`));
  await view.locator("#h-tolerance-result").waitFor();
  await done(page);
});

test("a refused study shows the API's errors beside the input and the setting they name", async () => {
  const page = await open("#/design");
  await loadRadialCoarse(page);
  await page.click('nav a[data-view="tolerance"]');
  const view = page.locator("#view-tolerance");
  const body = { preset: "radial", inputs: { "dynamics.wobble_mrad": { distribution: "uniform", low: -5, high: 10 } }, samples: 6 };
  const refused = await api("POST", "/v1/tolerance-studies", body);
  assert.equal(refused.status, 422);
  const message = (field) => refused.body.errors.find((e) => e.field === field)?.message;
  assert.ok(message("inputs.dynamics.wobble_mrad.low") && message("samples"), JSON.stringify(refused.body));

  await view.locator("#tol-geometry-clearances-mm-vary").uncheck();
  await view.locator("#tol-oil-temperature-c-vary").uncheck();
  await view.locator("#tol-dynamics-wobble-mrad-distribution").selectOption("uniform");
  await view.locator("#tol-dynamics-wobble-mrad-low").fill("-5");
  await view.locator("#tol-dynamics-wobble-mrad-high").fill("10");
  await view.locator('.field[data-path="samples"] input').fill("6");
  await page.click("#run-tolerance");
  const rowError = view.locator("#tol-dynamics-wobble-mrad-error");
  await rowError.waitFor();
  assert.ok((await rowError.textContent()).includes(`low: ${message("inputs.dynamics.wobble_mrad.low")}`));
  assert.equal(await view.locator("#tol-dynamics-wobble-mrad-low").getAttribute("aria-invalid"), "true");
  const summary = view.locator(".error-summary");
  assert.equal(await summary.getAttribute("role"), "alert");
  // Both refusals (the range, and 6 samples with Sobol') are named in the summary; the sampling one beside its field too.
  const fields = await summary.locator("code").allTextContents();
  assert.ok(fields.includes("inputs.dynamics.wobble_mrad.low"), fields.join(", "));
  assert.ok(fields.includes("samples"), fields.join(", "));
  assert.equal(await view.locator('.field[data-path="samples"] .error').textContent(), message("samples"));
  await summary.getByRole("button", { name: "inputs.dynamics.wobble_mrad.low" }).click();
  assert.equal(await page.evaluate(() => document.activeElement.id), "tol-dynamics-wobble-mrad-low");
  await assertAccessible(page, "tolerance view with field errors");
  await screenshot(page, "tolerance-field-errors");
  await done(page);
});
