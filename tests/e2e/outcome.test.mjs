// An optimisation no design can satisfy (docs/model.md §7 "Outcome"): the contact area
// coefficient ψ is asked to be at least 0.99, which no groove within the bounds allows. The
// workbench says there is no feasible design and which constraints the nearest design breaks,
// offers nothing as an optimum or a knee, and draws the samples as infeasible.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { api, assertAccessible, close, done, open, screenshot, waitForJob } from "./lib.mjs";

after(close);

/** The coarse numerics of the other optimisation tests. */
const COARSE = { radial_nodes: 61, strips: 12, revolutions: 12 };

/** The default bounds of N_g, w_g and δ_r (docs/model.md §7), sent explicitly so that the bound below follows from the request. */
const BOUNDS = { groove_count: [12, 36], groove_width_mm: [1.5, 4.0], dam_ratio: [0, 0.5] };

const PSI_MIN = 0.99;

/**
 * The largest ψ any groove within `BOUNDS` can have on an annulus r_i…r_o [mm]. With
 * γ(r) = N_g·w_g/(2πr·cos β) on [r_g, r_o] (docs/model.md §2) and cos β ≤ 1, the grooves cover
 * at least N_g·w_g·(r_o − r_g) = N_g·w_g·(1 − δ_r)·(r_o − r_i) of the area π(r_o² − r_i²), so
 * ψ ≤ 1 − N_g·w_g·(1 − δ_r)/(π(r_o + r_i)), largest with the fewest, narrowest, shortest grooves.
 */
function largestPsi(rInner, rOuter) {
  return 1 - (BOUNDS.groove_count[0] * BOUNDS.groove_width_mm[0] * (1 - BOUNDS.dam_ratio[1])) / (Math.PI * (rOuter + rInner));
}

test("a run without a feasible design says so, names the constraint, and offers no optimum", async () => {
  const radial = (await api("GET", "/v1/presets/radial")).body.design;
  const psi = largestPsi(radial.geometry.inner_radius_mm, radial.geometry.outer_radius_mm);
  assert.ok(psi < PSI_MIN, `ψ ≤ ${psi} for every groove in the bounds, so ψ ≥ ${PSI_MIN} is impossible`);

  const r = await api("POST", "/v1/optimizations", {
    design: { ...radial, model: { ...radial.model, ...COARSE } },
    strategy: "joint",
    mode: "surrogate",
    samples: 12,
    population: 8,
    generations: 2,
    seed: 1,
    bounds: BOUNDS,
    constraints: { contact_area_min: PSI_MIN, contact_area_max: 1.0 },
  });
  assert.equal(r.status, 202, JSON.stringify(r.body));
  const id = r.body.id;
  const final = await waitForJob(id, 240);
  assert.equal(final.state, "succeeded", JSON.stringify(final.error));
  const samples = (await api("GET", `/v1/optimizations/${id}/samples`)).body.stages.at(-1).samples.filter((s) => s.metrics);

  const page = await open(`#/optimise/${id}`);
  const banner = page.locator("#outcome-banner");
  await banner.waitFor();
  assert.equal(await banner.getAttribute("role"), "status");
  assert.ok((await banner.getAttribute("class")).split(/\s+/).includes("outcome-no_feasible_design"));
  const said = await banner.textContent();
  assert.ok(said.includes("no design met every constraint"), said);
  // Every design breaks ψ ≥ 0.99, the least-violating one too.
  assert.ok((await page.locator("#hint-violated code").allTextContents()).includes("contact_area_min"), said);

  // Nothing is called an optimum or a knee, in text or in labels, and nothing can be saved.
  const results = page.locator("#optimisation-results");
  await results.locator('#pareto-chart svg[aria-label^="Pareto front"]').waitFor();
  await page.locator("#comparison-chart svg").first().waitFor();
  const words = await results.evaluate((el) => [el.textContent, ...[...el.querySelectorAll("[aria-label], [aria-description], [title]")].flatMap((e) => [e.getAttribute("aria-label"), e.getAttribute("aria-description"), e.getAttribute("title")])].filter(Boolean));
  for (const w of words) assert.doesNotMatch(w, /knee|optimum/i);
  assert.equal(await page.locator("#save-front-design, #sweep-front-design").count(), 0);
  assert.equal(await page.locator('table:has(caption:text("% change"))').count(), 0);

  // With no front the axes hold the samples: every one is drawn, hollow, as infeasible.
  const infeasible = page.locator('#pareto-chart g[aria-description="infeasible samples"] circle');
  assert.equal(await infeasible.count(), samples.length);
  assert.equal(await page.locator('#pareto-chart g[aria-description="feasible samples"] circle').count(), 0);
  for (const fill of await infeasible.evaluateAll((cs) => cs.map((c) => getComputedStyle(c).fill))) assert.equal(fill, "none");
  await infeasible.first().scrollIntoViewIfNeeded();
  const box = await infeasible.first().boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.locator('#pareto-chart [aria-label="tip"]', { hasText: "infeasible" }).waitFor();

  await assertAccessible(page, "optimise view without a feasible design");
  await screenshot(page, "optimise-no-feasible-design");
  await done(page);
});
