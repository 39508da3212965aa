// Optimisation from the form: live progress by stage and generation (a long run, cancelled from
// its progress panel); a small run (small budgets, a coarse model) with its
// front, a front design picked with the pointer, saved as a design and swept; the same run's
// outcome banner, charts and downloads against the rules of docs/model.md §7 (zoomed on the
// front, references as points or edge arrows, infeasible samples hollow, keys outside the data,
// sensitivity axes that hold their bars, the comparison scaled to its references); and a
// three-objective run whose third objective is the dots' colour, picked with the keyboard,
// with its outcome banner and legends checked too.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { readFile } from "node:fs/promises";
import { api, assertAccessible, chartGeometry, chartScale, close, done, open, overlaps, screenshot, vertices, waitForJob } from "./lib.mjs";

after(close);

const COARSE = { radial_nodes: 61, strips: 12, revolutions: 12 };
/**
 * Small surrogate budgets (16 true-model samples, 24 × 10 surrogate evaluations: seconds on the
 * coarse model). The form's runs switch the sustained-rubbing limit and the transient-contact
 * guard off (the guard from the form's own control): seed 1 then improves on the base design
 * and one of its random comparison designs peaks far above the references, so that the
 * comparison's clipping is drawn. The three-objective run keeps the guard.
 */
const SMALL = { strategy: "joint", mode: "surrogate", samples: 16, population: 24, generations: 10, seed: 1 };

/** The metric each objective of the small runs is read from (the API's field names). */
const METRIC = { peak_low_speed_torque: "peak_low_speed_torque_nm", torque_high: "torque_high_nm", mean_power_loss: "mean_power_loss_w" };

/** The id of the small run submitted from the form, which the chart test reuses. */
let smallRun = null;

async function coarseRadial(page) {
  await page.selectOption("#start-from", "preset:radial");
  await page.click("#load-design");
  for (const [key, value] of Object.entries(COARSE)) await page.fill(`.field[data-path="model.${key}"] input`, String(value));
}

async function fillSettings(page, settings) {
  await page.selectOption('.field[data-path="strategy"] select', settings.strategy);
  await page.selectOption('.field[data-path="mode"] select', settings.mode);
  for (const key of ["samples", "population", "generations", "seed"]) {
    if (settings[key] !== undefined) await page.fill(`#view-optimise .field[data-path="${key}"] input`, String(settings[key]));
  }
  await page.selectOption('.field[data-path="constraints.sustained_rubbing_min_rpm"] select', "null");
  await page.selectOption('.field[data-path="constraints.transient_contact_max_rpm"] select', "null");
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
  // The budget line states the limit the API's document gives as data (`x-budget`).
  const budget = (await api("GET", "/openapi.json")).body.components.schemas.OptimizationRequestBody["x-budget"];
  await page.getByText(`at most ${budget.surrogate.toLocaleString("en")} in surrogate mode`).waitFor();
  await page.click("#run-optimisation");

  // The job runs to its end, then the results are shown.
  const panel = page.locator(".job-progress");
  await panel.locator('[data-testid="job-state"]', { hasText: "succeeded" }).waitFor({ timeout: 240_000 });
  const id = await panel.getAttribute("data-job");
  smallRun = id;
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
  // Its grooves are drawn from the design /pareto serves for it: the run's own base design with its groove.
  await page.getByText("Drawn on the base design “the design submitted”.").waitFor();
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
  assert.equal(await page.locator('#comparison-chart g[aria-label="line"] path').count(), comparison.length);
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
  // The design drawn is the one served in /pareto, and it is the one stored.
  assert.deepEqual(stored.body.design, expected.design);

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

/**
 * Checks the outcome banner against the run's summary and final front from the API: its class,
 * and with `improved` every front design that dominates the base design named, with
 * `base_is_best` the sentence that none does.
 */
async function assertBanner(page, summary, front) {
  const banner = page.locator("#outcome-banner");
  assert.ok(["improved", "base_is_best"].includes(summary.outcome), summary.outcome);
  assert.equal(await banner.getAttribute("role"), "status");
  assert.ok((await banner.getAttribute("class")).split(/\s+/).includes(`outcome-${summary.outcome}`), await banner.getAttribute("class"));
  const said = await banner.textContent();
  if (summary.outcome === "improved") {
    const better = front.map((d, k) => (d.dominates_base ? k : null)).filter((k) => k !== null);
    assert.ok(better.length >= 1, "an improved run has a design that beats the base");
    assert.ok(said.includes(`front design ${better.join(", ")}`), said);
  } else {
    assert.ok(said.includes("no front design beats your base design on every objective"), said);
  }
}

/** Whether `v` lies in the closed interval `[lo, hi]`. */
const inside = ([lo, hi], v) => v >= lo && v <= hi;

test("the small run's outcome, charts and downloads follow the rules of docs/model.md §7", async () => {
  assert.ok(smallRun, "the small run of the previous test finished");
  const id = smallRun;
  const summary = (await api("GET", `/v1/optimizations/${id}`)).body;
  const fronts = (await api("GET", `/v1/optimizations/${id}/pareto`)).body.stages;
  const front = fronts.at(-1).pareto;
  const samples = (await api("GET", `/v1/optimizations/${id}/samples`)).body.stages.at(-1).samples;
  const comparison = (await api("GET", `/v1/optimizations/${id}/comparison`)).body.comparison;
  const [ox, oy] = summary.objectives.map((o) => METRIC[o]);
  // The run serves back the base design it ran: the form's coarse radial plate.
  for (const [key, value] of Object.entries(COARSE)) assert.equal(summary.request.design.model[key], value, key);
  const page = await open(`#/optimise/${id}`);
  const chart = page.locator("#pareto-chart");
  await chart.locator('svg[aria-label^="Pareto front"]').waitFor();

  // The banner says the outcome; the guard was off, as the form asked.
  await assertBanner(page, summary, front);
  assert.equal(summary.rubbing_limits.transient_source, "off");

  // The axes are zoomed on the verified front: they hold every front design, and are no wider
  // than the front's span (or a tenth of its magnitude, for a front of one design) on each side.
  const x = (await chartScale(chart, "x")).domain;
  const y = (await chartScale(chart, "y")).domain;
  for (const [domain, key] of [[x, ox], [y, oy]]) {
    const values = front.map((d) => d.metrics[key]);
    const [lo, hi] = [Math.min(...values), Math.max(...values)];
    const slack = Math.max(hi - lo, 0.1 * Math.abs(hi));
    assert.ok(domain[0] <= lo && domain[1] >= hi, `${key}: ${domain} holds the front ${lo}…${hi}`);
    assert.ok(domain[0] >= lo - slack && domain[1] <= hi + slack, `${key}: ${domain} is zoomed on the front ${lo}…${hi}`);
  }

  // Samples inside the axes are drawn (feasible grey, infeasible hollow in another colour), the others not.
  const drawn = samples.filter((s) => s.metrics && inside(x, s.metrics[ox]) && inside(y, s.metrics[oy]));
  const infeasible = chart.locator('g[aria-description="infeasible samples"] circle');
  const feasible = chart.locator('g[aria-description="feasible samples"] circle');
  assert.equal(await infeasible.count(), drawn.filter((s) => !s.metrics.feasible).length);
  assert.equal(await feasible.count(), drawn.filter((s) => s.metrics.feasible).length);
  const paint = (l) => l.evaluateAll((cs) => cs.map((c) => ({ fill: getComputedStyle(c).fill, stroke: getComputedStyle(c).stroke })));
  const hollow = await paint(infeasible);
  const filled = await paint(feasible);
  for (const p of hollow) assert.ok(p.fill === "none" || /rgba\(.*,\s*0\)/.test(p.fill), `an infeasible sample is hollow: ${p.fill}`);
  for (const p of filled) assert.ok(hollow.every((q) => q.stroke !== p.fill), "infeasible samples have a colour of their own");
  if (hollow.length) {
    await infeasible.first().scrollIntoViewIfNeeded();
  const box = await infeasible.first().boundingBox();
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await chart.locator('[aria-label="tip"]', { hasText: "infeasible" }).waitFor();
  }

  // The base design, radial and spiral70 are points inside the axes and arrows at the edge outside them.
  const references = comparison.filter((c) => ["base", "radial", "spiral70"].includes(c.label)).map((c) => [c.metrics[ox], c.metrics[oy]]);
  assert.equal(references.length, 3, "the comparison holds the base design and both presets");
  const within = references.filter(([a, b]) => inside(x, a) && inside(y, b)).length;
  assert.equal(await chart.locator('g[aria-description="reference designs"] path').count(), within);
  assert.equal(await chart.locator('g[aria-description="references off the axes"] path').count(), references.length - within);

  // The key is outside the data.
  const pareto = await chartGeometry(chart);
  assert.ok(pareto.legends.length >= 1, "the Pareto chart has a key");
  for (const l of pareto.legends) assert.ok(!overlaps(l, pareto.area), `key ${JSON.stringify(l)} is outside the plot area ${JSON.stringify(pareto.area)}`);

  // Every sensitivity bar ends inside its axis, which holds the largest |SRC|.
  const sens = page.locator('section[aria-labelledby="h-sens"] figure');
  const stage = (await api("GET", `/v1/optimizations/${id}/sensitivity`)).body.stages.at(-1).sensitivity;
  const largest = Math.max(...stage.src.flat().map(Math.abs));
  const axis = await chartScale(sens, "x");
  assert.ok(axis.domain[0] <= -largest && axis.domain[1] >= largest, `the axis ${axis.domain} holds ${largest}`);
  const bars = await sens.locator('g[aria-label="bar"] rect').evaluateAll((rs) => rs.map((r) => [Number(r.getAttribute("x")), Number(r.getAttribute("x")) + Number(r.getAttribute("width"))]));
  assert.equal(bars.length, stage.src.flat().length);
  const [left, right] = [Math.min(...axis.range), Math.max(...axis.range)];
  for (const [a, b] of bars) assert.ok(a >= left - 0.5 && b <= right + 0.5, `bar ${a}…${b} within the axis ${left}…${right}`);

  // The comparison is scaled to the optimum, the base and the presets; a random design above them is marked off scale.
  const peak = (c) => Math.max(...c.curve.map((p) => p.torque_total_nm));
  const referencePeak = Math.max(...comparison.filter((c) => !c.label.startsWith("random")).map(peak));
  const compared = page.locator("#comparison-chart");
  const top = (await chartScale(compared, "y")).domain[1];
  assert.ok(top >= referencePeak && top <= 1.25 * referencePeak, `the torque axis (to ${top}) is scaled to the references' peak ${referencePeak}`);
  const note = (await compared.locator(".off-scale").count()) ? await compared.locator(".off-scale").textContent() : "";
  const above = comparison.filter((c) => c.label.startsWith("random") && peak(c) > top);
  for (const c of comparison.filter((e) => e.label.startsWith("random"))) {
    assert.equal(note.includes(`${c.label} off scale`), above.includes(c), `${c.label} (peak ${peak(c)}) against the axis top ${top}: “${note}”`);
  }
  assert.equal(await compared.locator('g[aria-description="off scale"] path').count(), above.length);
  const curves = await chartGeometry(compared);
  for (const l of curves.legends) assert.ok(!overlaps(l, curves.area), "the comparison's legend is outside the plot area");

  // First contact and W_t side by side in the front table.
  const head = await page.locator("#optimisation-results table:has(caption:text('Front of stage')) thead th").allTextContents();
  assert.equal(head[head.indexOf("n_c [rpm]") + 1], "W_t [rpm]");

  // The downloads link the artefacts by their paths, and fetch them with the token.
  const hrefs = await page.locator("#optimisation-downloads a").evaluateAll((as) => as.map((a) => a.getAttribute("href")));
  const path = `/v1/optimizations/${id}`;
  for (const file of ["/pareto.csv", "/pareto", "/comparison", "/pareto.svg", "/comparison.svg"]) assert.ok(hrefs.includes(`${path}${file}`), `${path}${file} in ${hrefs}`);
  const csv = (await api("GET", `${path}/pareto.csv`)).body;
  const [download] = await Promise.all([page.waitForEvent("download"), page.locator(`#optimisation-downloads a[href="${path}/pareto.csv"]`).click()]);
  assert.equal(await readFile(await download.path(), "utf8"), csv);

  await assertAccessible(page, "optimise view: outcome, charts, downloads");
  await screenshot(page, "optimise-chart-rules");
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
  await assertBanner(page, (await api("GET", `/v1/optimizations/${id}`)).body, front);
  const fills = await page.locator('#pareto-chart g[aria-description="front designs"] circle').evaluateAll((cs) => cs.map((c) => c.getAttribute("fill")));
  assert.equal(fills.length, front.length);
  // A colour legend names the third objective, outside the data; distinct power losses get distinct colours.
  assert.ok((await page.locator("#pareto-chart").textContent()).includes("mean power loss [W]"));
  const geometry = await chartGeometry(page.locator("#pareto-chart"));
  assert.ok(geometry.legends.length >= 2, "the key and the colour ramp");
  for (const l of geometry.legends) assert.ok(!overlaps(l, geometry.area), "every legend is outside the plot area");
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
