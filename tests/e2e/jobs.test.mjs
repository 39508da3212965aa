// The job list: a running job is cancelled from the list; the filters and paging work.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { api, assertAccessible, close, done, open, screenshot, waitForJob } from "./lib.mjs";

const RADIAL_CSV = join(dirname(fileURLToPath(import.meta.url)), "..", "..", "examples", "calibration", "radial.csv");

after(close);

/** A sweep that takes minutes: the rub-impact simulation at every one of 1500 rubbing speeds. */
const SLOW_SWEEP = {
  preset: "radial",
  speeds_rpm: Array.from({ length: 1500 }, (_, i) => 4000 + i),
};

/** Waits until every listed job has this state and kind (or none is listed, and the view says so). */
async function listShows(page, { state, kind }) {
  await page.waitForFunction(
    ([s, k]) => {
      const rows = [...document.querySelectorAll("#jobs-list tbody tr")];
      if (rows.length === 0) return document.querySelector("#jobs-list")?.textContent.includes("No jobs match.");
      return rows.every((r) => r.dataset.state === s && r.dataset.kind === k);
    },
    [state, kind],
  );
}

test("a running job is cancelled from the list", async () => {
  const radial = (await api("GET", "/v1/presets/radial")).body.design;
  const submitted = await api("POST", "/v1/sweeps", {
    design: { ...radial, model: { ...radial.model, rub_solver: "simulate", revolutions: 200 } },
    speeds_rpm: SLOW_SWEEP.speeds_rpm,
  });
  assert.equal(submitted.status, 202, JSON.stringify(submitted.body));
  const id = submitted.body.id;

  const page = await open("#/jobs");
  const row = page.locator(`#jobs-list tr[data-job="${id}"]`);
  await page.locator(`#jobs-list tr[data-job="${id}"][data-state="running"]`).waitFor({ timeout: 30_000 });
  await assertAccessible(page, "jobs view");
  await row.getByRole("button", { name: "Cancel" }).click();
  await page.locator(`#jobs-list tr[data-job="${id}"][data-state="cancelled"]`).waitFor({ timeout: 30_000 });
  const after = await api("GET", `/v1/jobs/${id}`);
  assert.equal(after.body.state, "cancelled");
  await screenshot(page, "jobs-cancelled");

  // Filters: the cancelled sweep is listed under state=cancelled and kind=sweep, not under
  // kind=optimization.
  await page.selectOption("#jobs-state", "cancelled");
  await page.selectOption("#jobs-kind", "sweep");
  await listShows(page, { state: "cancelled", kind: "sweep" });
  await row.waitFor();
  await page.selectOption("#jobs-kind", "optimization");
  await listShows(page, { state: "cancelled", kind: "optimization" });
  assert.equal(await row.count(), 0);
  await done(page);
});

test("the kind filter offers every kind the API lists, calibration among them", async () => {
  const submitted = await api("POST", "/v1/calibrations", {
    experiments: [{ preset: "radial", measurements_csv: readFileSync(RADIAL_CSV, "utf8") }],
    parameters: { pump_coefficient: {} },
  });
  assert.equal(submitted.status, 202, JSON.stringify(submitted.body));
  const id = submitted.body.id;
  await api("POST", `/v1/jobs/${id}/cancel`);
  const finished = await waitForJob(id, 60);
  const page = await open("#/jobs");
  const offered = await page.locator("#jobs-kind option").evaluateAll((os) => os.map((o) => o.value).filter(Boolean));
  const document = (await api("GET", "/openapi.json")).body;
  assert.deepEqual(offered, document.components.schemas.JobKind.enum);
  assert.ok(offered.includes("calibration"), offered.join(", "));
  await page.selectOption("#jobs-state", finished.state);
  await page.selectOption("#jobs-kind", "calibration");
  await listShows(page, { state: finished.state, kind: "calibration" });
  await page.locator(`#jobs-list tr[data-job="${id}"]`).waitFor();
  await done(page);
});

test("the job list pages through every job exactly once", async () => {
  // Enough queued-and-finished jobs for three pages of 10: short sweeps of one speed each.
  for (let i = 0; i < 12; i++) {
    const r = await api("POST", "/v1/sweeps", { preset: "smooth", speeds_rpm: [100 + i] });
    assert.equal(r.status, 202);
  }
  const all = [];
  for (let cursor = null; ; ) {
    const r = await api("GET", `/v1/jobs?limit=100${cursor ? `&cursor=${cursor}` : ""}`);
    all.push(...r.body.items.map((j) => j.id));
    cursor = r.body.next_cursor;
    if (!cursor) break;
  }
  const page = await open("#/jobs");
  await page.selectOption("#jobs-limit", "10");
  // Wait for the page of 10 itself: the first load's page of 20 (all 16 jobs) may still be on
  // screen when the limit changes, and reading it would count the second page twice.
  await page.waitForFunction(() => document.querySelectorAll("#jobs-list tbody tr").length === 10);
  const seen = [];
  for (;;) {
    seen.push(...(await page.locator("#jobs-list tbody tr").evaluateAll((rows) => rows.map((r) => r.dataset.job))));
    if (await page.locator("#jobs-older").isDisabled()) break;
    const first = await page.locator("#jobs-list tbody tr").first().getAttribute("data-job");
    await page.click("#jobs-older");
    await page.waitForFunction((f) => document.querySelector("#jobs-list tbody tr")?.dataset.job !== f, first);
  }
  // Newer jobs may have been added at the head meanwhile; every job the API listed appears once.
  assert.deepEqual(seen.filter((id) => all.includes(id)), all);
  assert.equal(new Set(seen).size, seen.length);
  await screenshot(page, "jobs-pages");
  await done(page);
});
