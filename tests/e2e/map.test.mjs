// Design → drag map: a small real map of radial with a coarse model (a few speeds × three oil
// temperatures), followed to its end; the heat map a cell per grid point coloured by the chart's
// own scale at the API's torque, the contact bands outlined, a curve per slice; the downloads
// (the long-form CSV, the Modelica table text); the jobs view's link back to it. The FMU
// download (drag.fmu, wired in once the FMU crate is merged) is a test of its own.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { api, assertAccessible, close, COARSE, done, loadRadialCoarse, open, screenshot, vertices, waitForJob } from "./lib.mjs";

after(close);

const SPEEDS = { from_rpm: 400, to_rpm: 5200, step_rpm: 800 };
const SPEED_COUNT = 7; // 400, 1200, …, 5200
const TEMPERATURES = [30, 50, 70];

test("a small drag map draws its heat map and slices, and its downloads work", async () => {
  const page = await open("#/design");
  await loadRadialCoarse(page);
  await page.click('nav a[data-view="map"]');
  const view = page.locator("#view-map");
  for (const [key, value] of Object.entries(SPEEDS)) await view.locator(`.field[data-path="${key}"] input`).fill(String(value));
  await view.locator("#map-speed-count", { hasText: `${SPEED_COUNT} speeds.` }).waitFor();
  await view.locator('.field[data-path="oil_temperatures_c"] input').fill(TEMPERATURES.join(", "));

  await page.click("#run-map");
  const panel = view.locator(".job-progress");
  await panel.locator('[data-testid="job-state"]', { hasText: "succeeded" }).waitFor({ timeout: 180_000 });
  const id = await panel.getAttribute("data-job");
  await page.waitForURL(new RegExp(`#/map/${id}$`));
  await view.locator("#map-results:not([hidden])").waitFor();

  const stored = await api("GET", `/v1/maps/${id}`);
  assert.equal(stored.status, 200, JSON.stringify(stored.body));
  const map = stored.body;
  assert.deepEqual(map.oil_temperatures_c, TEMPERATURES);
  assert.equal(map.speeds_rpm.length, SPEED_COUNT);
  assert.equal(map.slices.length, TEMPERATURES.length);

  // The heat map: a cell per grid point, each filled with the chart's colour of the API's torque.
  const torques = map.slices.flatMap((s) => s.points.map((p) => p.torque_total_nm));
  const cells = await view.locator("#map-heat").evaluate((root, values) => {
    const chart = [root, ...root.querySelectorAll("*")].find((e) => typeof e.scale === "function");
    const colour = chart.scale("color");
    const fills = [...root.querySelectorAll('g[aria-description="torque cells"] rect')].map((r) => r.getAttribute("fill"));
    return { fills, expected: values.map((t) => colour.apply(t)) };
  }, torques);
  assert.equal(cells.fills.length, SPEED_COUNT * TEMPERATURES.length);
  assert.deepEqual(cells.fills, cells.expected);
  // The contact region: one outline per contact band of every slice.
  const bands = map.slices.reduce((n, s) => n + (s.summary.contact_bands ?? []).length, 0);
  assert.equal(await view.locator('#map-heat g[aria-description="contact region"] rect').count(), bands);
  // The slices as curves: a line per temperature, a vertex per speed.
  for (const t of TEMPERATURES) {
    const d = await view.locator(`#map-curves g[aria-description="slice ${t} °C"] path`).getAttribute("d");
    assert.equal(vertices(d), SPEED_COUNT, `slice ${t} °C`);
  }
  assert.equal(await view.locator("#map-results tbody tr").count(), TEMPERATURES.length);

  // The downloads.
  const save = async (file) => {
    const [dl] = await Promise.all([page.waitForEvent("download"), view.locator(`#map-downloads a[data-file="${file}"]`).click()]);
    return { bytes: readFileSync(await dl.path()), name: dl.suggestedFilename() };
  };
  const csv = (await save("map.csv")).bytes.toString("utf8").trim().split("\n");
  assert.equal(csv.length - 1, SPEED_COUNT * TEMPERATURES.length, "a row per grid point");
  assert.ok(/speed/.test(csv[0]) && /temperature/.test(csv[0]), csv[0]);
  const modelica = (await save("modelica.txt")).bytes.toString("utf8");
  assert.match(modelica, /^#1\n/, "a Modelica table file starts with #1");
  // CombiTable2Ds: the speeds down the first column, the temperatures along the first row.
  assert.ok(modelica.includes(`double drag_torque_nm(${SPEED_COUNT + 1},${TEMPERATURES.length + 1})`), modelica.slice(0, 200));

  await assertAccessible(page, "map view with a map");
  await screenshot(page, "drag-map", { docs: "workbench-map.png", of: "#map-results" });

  await page.click('nav a[data-view="jobs"]');
  await page.locator(`#jobs-list tr[data-job="${id}"] a`, { hasText: "map" }).click();
  await page.waitForURL(new RegExp(`#/map/${id}$`));
  await view.locator("#h-map-result").waitFor();
  await done(page);
});

test("the map's FMU download is an FMI archive with its model description", async () => {
  const radial = (await api("GET", "/v1/presets/radial")).body.design;
  const submitted = await api("POST", "/v1/maps", { design: { ...radial, model: { ...radial.model, ...COARSE } }, ...SPEEDS, oil_temperatures_c: TEMPERATURES });
  assert.equal(submitted.status, 202, JSON.stringify(submitted.body));
  const id = submitted.body.id;
  assert.equal((await waitForJob(id, 180)).state, "succeeded");
  const page = await open(`#/map/${id}`);
  const view = page.locator("#view-map");
  await view.locator("#map-results:not([hidden])").waitFor();
  const [dl] = await Promise.all([page.waitForEvent("download"), view.locator('#map-downloads a[data-file="drag.fmu"]').click()]);
  const bytes = readFileSync(await dl.path());
  assert.equal(bytes.subarray(0, 4).toString("latin1"), "PK\u0003\u0004", "the FMU is a zip archive");
  assert.ok(bytes.includes(Buffer.from("modelDescription.xml")), "with its model description");
  assert.match(dl.suggestedFilename(), /\.fmu$/);
  await done(page);
});
