// Optimisation from the form: live progress by stage and generation (a long run, cancelled from
// its progress panel); a small run (small budgets, a coarse model) with its
// front, a front design picked with the pointer, saved as a design and swept; and a
// three-objective run whose third objective is the dots' colour, picked with the keyboard.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { api, assertAccessible, close, done, open, screenshot, vertices, waitForJob } from "./lib.mjs";

after(close);

const COARSE = { radial_nodes: 61, strips: 12, revolutions: 12 };
/**
 * Small surrogate budgets (16 true-model samples, 24 × 10 surrogate evaluations: seconds on the
 * coarse model). The smallest the API allows (10, 4, 1) leaves no feasible design on the front;
 * with these, seed 1 (two objectives) and seed 2 (three) give fronts of two designs.
 */
const SMALL = { strategy: "joint", mode: "surrogate", samples: 16, population: 24, generations: 10, seed: 1 };

async function coarseRadial(page) {
  await page.selectOption("#start-from", "preset:radial");
  await page.click("#load-design");
  for (const [key, value] of Object.entries(COARSE)) await page.fill(`.field[data-path="model.${key}"] input`, String(value));
}

async function fillSettings(page, settings) {
  await page.selectOption('.field[data-path="strategy"] select', settings.strategy);
  await page.selectOption('.field[data-path="mode"] select', settings.mode);
  for (const key of ["samples", "population", "generations", "seed"]) {
    if (settings[key] !== undefined) await page.fill(`.field[data-path="${key}"] input`, String(settings[key]));
  }
  await page.selectOption('.field[data-path="constraints.sustained_rubbing_min_rpm"] select', "null");
  await page.getByText(`Population × generations = ${(settings.population * settings.generations).toLocaleString("en")} `).waitFor();
}

test("an optimisation's progress is shown by stage and generation, and it can be cancelled", async () => {
  const page = await open("#/design");
  await coarseRadial(page);
  await page.click('nav a[data-view="optimise"]');
  // Direct mode: every generation is eight true-model evaluations, so the run lasts long
  // enough to be watched (8 × 1000 = 8000 evaluations, within the 20 000 of direct mode).
  await fillSettings(page, { strategy: "joint", mode: "direct", population: 8, generations: 1000, seed: 1 });
  await page.click("#run-optimisation");
  const bar = page.locator(".stage-line", { hasText: "joint" }).locator("progress");
  await bar.waitFor({ timeout: 60_000 });
  await page.waitForFunction(() => Number(document.querySelector(".stage-line progress")?.value) >= 2, null, { timeout: 60_000 });
  assert.equal(await bar.getAttribute("max"), "1000");
  const text = await page.locator(".stage-line").textContent();
  assert.match(text, /joint\s+generation \d+ of 1000/);
  await screenshot(page, "optimise-progress");
  const panel = page.locator(".job-progress");
  await panel.getByRole("button", { name: "Cancel" }).click();
  await panel.locator('[data-testid="job-state"]', { hasText: "cancelled" }).waitFor({ timeout: 30_000 });
  const id = await panel.getAttribute("data-job");
  assert.equal((await api("GET", `/v1/jobs/${id}`)).body.state, "cancelled");
  await done(page);
});

test("a small optimisation: its front, a design picked, saved and swept", async () => {
  const page = await open("#/design");
  await coarseRadial(page);
  await page.click('nav a[data-view="optimise"]');
  await fillSettings(page, SMALL);
  await page.click("#run-optimisation");

  // The job runs to its end, then the results are shown.
  const panel = page.locator(".job-progress");
  await panel.locator('[data-testid="job-state"]', { hasText: "succeeded" }).waitFor({ timeout: 240_000 });
  const id = await panel.getAttribute("data-job");
  await page.waitForURL(`**/#/optimise/${id}`);
  await page.locator('#pareto-chart svg[aria-label^="Pareto front"]').waitFor();

  // The front drawn is the API's final front, one dot per design.
  const fronts = (await api("GET", `/v1/optimizations/${id}/pareto`)).body.stages;
  const front = fronts.at(-1).pareto;
  assert.ok(front.length >= 1, "the front has a design");
  const dots = page.locator('#pareto-chart g[aria-description="front designs"] circle');
  assert.equal(await dots.count(), front.length);

  // Hover shows a design's variables; a click selects it.
  await dots.first().scrollIntoViewIfNeeded();
  const box = await dots.first().boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.locator('#pareto-chart [aria-label="tip"]', { hasText: "grooves" }).waitFor();
  await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
  const heading = page.locator("#h-selection");
  await heading.waitFor();
  const k = Number(/Front design (\d+)/.exec(await heading.textContent())[1]);
  const expected = front[k];
  const count = expected.variables.groove_count;
  assert.ok(Number.isInteger(count), `groove_count ${count} is an integer`);
  const facts = await page.locator("#selection-facts").textContent();
  assert.ok(facts.includes(`Grooves N_g${count}`), facts);
  // The groove-angle constraint is shown in degrees against the request's default limit, 80°.
  const angle = expected.metrics.constraints.find((c) => c.name === "groove_angle_max_deg");
  assert.equal(angle.limit, 80);
  assert.ok(facts.includes(`groove_angle_max_deg${Number(angle.value.toPrecision(4))}° (limit 80°)`), facts);
  // An end of the front (crowding null in the API) shows an infinite crowding distance.
  const crowding = await page.locator("#optimisation-results table:has(caption:text('Front of stage'))").evaluate((t) => {
    const column = [...t.tHead.rows[0].cells].findIndex((th) => th.textContent === "crowding");
    return [...t.tBodies[0].rows].map((r) => r.cells[column].textContent);
  });
  assert.deepEqual(crowding.map((c) => c === "∞"), front.map((d) => d.crowding === null));
  await screenshot(page, "optimise-selected");

  // The other artefacts are drawn: hypervolume per generation, the comparison's curves.
  const history = (await api("GET", `/v1/optimizations/${id}/history`)).body.stages.at(-1).history;
  assert.equal(await page.locator('section[aria-labelledby="h-hv"] svg g[aria-label="dot"] circle').count(), history.filter((g) => g.hypervolume !== null).length);
  const comparison = (await api("GET", `/v1/optimizations/${id}/comparison`)).body.comparison;
  assert.equal(await page.locator('figure:has(svg[aria-label^="Drag torque of the optimum"]) g[aria-label="line"] path').count(), comparison.length);
  assert.equal(await page.locator('table:has(caption:text("% change")) tbody tr').count(), comparison.length);

  await assertAccessible(page, "optimise view with results");
  await screenshot(page, "optimise-results", { docs: "workbench-optimise.png", of: "#optimisation-results" });

  // Save the selection as a design: it is stored with the selection's grooves.
  await page.click("#save-front-design");
  const savedText = await page.locator("#selection .status-ok").textContent();
  const designId = /Saved as (\S+)/.exec(savedText)[1];
  const stored = await api("GET", `/v1/designs/${designId}`);
  assert.equal(stored.status, 200);
  assert.equal(stored.body.design.grooves.count, count);

  // Sweep it: the sweep view runs the stored design over the default speeds (100…6000 rpm, 60 points).
  await page.click("#sweep-front-design");
  await page.locator("#view-sweep:not([hidden])").waitFor();
  const sweepPanel = page.locator("#view-sweep .job-progress");
  await sweepPanel.locator('[data-testid="job-state"]', { hasText: "succeeded" }).waitFor({ timeout: 60_000 });
  const sweepId = await sweepPanel.getAttribute("data-job");
  const sweep = (await api("GET", `/v1/sweeps/${sweepId}`)).body;
  assert.equal(sweep.design_id, designId);
  assert.equal(sweep.points.length, 60);
  const path = await page.locator("#drag-chart g[aria-description^='total torque'] path").first().getAttribute("d");
  assert.equal(vertices(path), 60);
  await screenshot(page, "optimise-sweep-of-selection");
  await done(page);
});

test("with three objectives the third is the dots' colour", async () => {
  const radial = (await api("GET", "/v1/presets/radial")).body.design;
  const r = await api("POST", "/v1/optimizations", {
    design: { ...radial, model: { ...radial.model, ...COARSE } },
    ...SMALL,
    seed: 2,
    objectives: { names: ["peak_low_speed_torque", "torque_high", "mean_power_loss"] },
    constraints: { sustained_rubbing_min_rpm: null },
  });
  assert.equal(r.status, 202, JSON.stringify(r.body));
  const id = r.body.id;
  const final = await waitForJob(id, 120);
  assert.equal(final.state, "succeeded", JSON.stringify(final.error));
  const page = await open(`#/optimise/${id}`);
  await page.locator('#pareto-chart svg[aria-label^="Pareto front"]').waitFor();
  const front = (await api("GET", `/v1/optimizations/${id}/pareto`)).body.stages.at(-1).pareto;
  const fills = await page.locator('#pareto-chart g[aria-description="front designs"] circle').evaluateAll((cs) => cs.map((c) => c.getAttribute("fill")));
  assert.equal(fills.length, front.length);
  // A colour legend names the third objective; distinct power losses get distinct colours.
  assert.ok((await page.locator("#pareto-chart").textContent()).includes("mean power loss [W]"));
  const losses = new Set(front.map((d) => d.metrics.sweep.mean_power_loss_w.toPrecision(6)));
  assert.equal(new Set(fills).size, losses.size);
  // The keyboard picks a design from the table.
  const last = front.length - 1;
  await page.getByRole("button", { name: `Select front design ${last}` }).focus();
  await page.keyboard.press("Enter");
  await page.locator("#h-selection", { hasText: `Front design ${last}` }).waitFor();
  assert.equal(await page.getByRole("button", { name: `Select front design ${last}` }).getAttribute("aria-pressed"), "true");
  await screenshot(page, "optimise-three-objectives");
  await done(page);
});
