// The chart rules of docs/model.md §7 on figures chosen to break them, drawn by the workbench's
// own chart module as the server delivers it: a sensitivity coefficient above 1, a random
// comparison design far above the references, references inside and outside the Pareto
// window. A small optimisation rarely produces such figures, so they are given here.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { chartGeometry, chartScale, close, done, open, overlaps } from "./lib.mjs";

after(close);

/** Draws `charts.js`'s `name(...args)` into a fresh element with id `slot` of the page. */
async function draw(page, slot, name, args) {
  await page.evaluate(
    async ([id, fn, a]) => {
      const charts = await import("/assets/js/charts.js");
      const el = document.createElement("div");
      el.id = id;
      el.append(charts[fn](...a));
      document.querySelector("main").prepend(el);
    },
    [slot, name, args],
  );
  return page.locator(`#${slot}`);
}

const VARIABLES = { groove_count: 18, groove_depth_mm: 0.5, groove_width_mm: 3, dam_ratio: 0, offset1_deg: 0, offset2_deg: 0, offset3_deg: 0, offset4_deg: 0 };

test("a sensitivity bar of 1.574 ends inside its axis", async () => {
  const page = await open("#/design");
  const rows = [
    { output: "peak_low_speed_torque_nm", variable: "groove_count", src: 1.574, spearman: 0.9 },
    { output: "peak_low_speed_torque_nm", variable: "dam_ratio", src: -0.4, spearman: -0.3 },
    { output: "torque_high_nm", variable: "groove_count", src: -1.2, spearman: -0.8 },
    { output: "torque_high_nm", variable: "dam_ratio", src: 0.2, spearman: 0.1 },
  ];
  const chart = await draw(page, "sens", "sensitivityChart", [rows]);
  const x = await chartScale(chart, "x");
  assert.ok(x.domain[0] <= -1.574 && x.domain[1] >= 1.574, `the axis ${x.domain} holds 1.574`);
  const bars = await chart.locator('g[aria-label="bar"] rect').evaluateAll((rs) => rs.map((r) => [Number(r.getAttribute("x")), Number(r.getAttribute("x")) + Number(r.getAttribute("width"))]));
  assert.equal(bars.length, rows.length);
  const [left, right] = [Math.min(...x.range), Math.max(...x.range)];
  for (const [a, b] of bars) assert.ok(a >= left - 0.5 && b <= right + 0.5, `bar ${a}…${b} within the axis ${left}…${right}`);
  await done(page);
});

test("the comparison is scaled to its references, a random design above them clipped and named", async () => {
  const page = await open("#/design");
  // A drag curve rising to `peak` N·m at `at` rpm, then falling.
  const curve = (peak, at) => Array.from({ length: 50 }, (_, i) => {
    const speed = 100 + 100 * i;
    const t = speed <= at ? (peak * speed) / at : peak * Math.exp(-(speed - at) / 1500);
    return { speed_rpm: speed, torque_total_nm: t, torque_viscous_nm: t, torque_collision_nm: 0 };
  });
  const entries = [["optimum", 3.5, 900], ["base", 4, 900], ["radial", 4.5, 1000], ["spiral70", 3, 800], ["random-1", 12, 700], ["random-2", 4.2, 1500]].map(([label, peak, at]) => ({ label, metrics: null, curve: curve(peak, at) }));
  const chart = await draw(page, "comparison", "comparisonChart", [entries, { scaleTo: ["optimum", "base", "radial", "spiral70"] }]);
  const top = (await chartScale(chart, "y")).domain[1];
  assert.ok(top >= 4.5 && top < 12, `the torque axis ends at ${top}: above radial's 4.5 N·m peak, below random-1's 12`);
  const note = await chart.locator(".off-scale").textContent();
  assert.ok(note.includes("random-1 off scale"), note);
  assert.ok(!note.includes("random-2"), `random-2 (4.2 N·m) is on scale: ${note}`);
  assert.equal(await chart.locator('g[aria-description="off scale"] path').count(), 1);
  // Every curve is clipped to the plot area, so random-1 does not run over the legend or the labels.
  assert.equal(await chart.locator('g[aria-label="line"][clip-path] path').count(), entries.length);
  await done(page);
});

test("references outside the Pareto window are arrows inside it, the key outside the data", async () => {
  const page = await open("#/design");
  const design = (index, x, y) => ({ index, x, y, variables: VARIABLES, metrics: null });
  const designs = [design(0, 3.6, 1.4), design(1, 3.9, 1.3), design(2, 4.3, 1.1)];
  const samples = [
    { x: 3.8, y: 1.35, feasible: true, variables: VARIABLES, metrics: null, violated: [] },
    { x: 4.0, y: 1.2, feasible: false, variables: VARIABLES, metrics: null, violated: ["contact_area_min"] },
    { x: 9, y: 3, feasible: true, variables: VARIABLES, metrics: null, violated: [] },
  ];
  const references = [
    { label: "your base design", x: 4.0, y: 1.36, base: true },
    { label: "radial", x: 4.5, y: 1.6, base: false },
    { label: "spiral70", x: 1.2, y: 0.5, base: false },
  ];
  const chart = await draw(page, "pareto", "paretoChart", [{ designs, samples, references, labels: { x: "T_s [N·m]", y: "T_high [N·m]", z: null }, knee: 1, selected: null }]);
  const x = (await chartScale(chart, "x")).domain;
  const y = (await chartScale(chart, "y")).domain;
  const inside = (p) => p.x >= x[0] && p.x <= x[1] && p.y >= y[0] && p.y <= y[1];
  for (const d of designs) assert.ok(inside(d), `front design ${d.index} inside ${x} × ${y}`);
  assert.ok(!inside(samples[2]), "the window is the front's, not the samples'");
  assert.equal(await chart.locator('g[aria-description="feasible samples"] circle').count(), 1);
  assert.equal(await chart.locator('g[aria-description="infeasible samples"] circle').count(), 1);
  const outside = references.filter((r) => !inside(r)).length;
  assert.ok(outside >= 1 && outside < references.length, "some references inside the window, some outside");
  assert.equal(await chart.locator('g[aria-description="reference designs"] path').count(), references.length - outside);
  const arrows = chart.locator('g[aria-description="references off the axes"] path');
  assert.equal(await arrows.count(), outside);
  const { area, legends } = await chartGeometry(chart);
  for (const box of await arrows.evaluateAll((ps) => ps.map((p) => p.getBoundingClientRect().toJSON()))) {
    assert.ok(box.x >= area.x - 1 && box.x + box.width <= area.x + area.width + 1 && box.y >= area.y - 1 && box.y + box.height <= area.y + area.height + 1, `arrow ${JSON.stringify(box)} inside the plot area ${JSON.stringify(area)}`);
  }
  assert.equal(legends.length, 1, "the key");
  assert.ok(!overlaps(legends[0], area), "the key is outside the plot area");
  await done(page);
});
