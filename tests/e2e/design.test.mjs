// The Design view: the groove sketch follows the form as it is typed (as many grooves as
// `count`, the spline through the five profile nodes, each node moved by its offset), and a
// stored design is a starting point that the other views then name by its id.

import { after, test } from "node:test";
import assert from "node:assert/strict";
import { api, assertAccessible, close, done, open, screenshot } from "./lib.mjs";

after(close);

const SKETCH = "#view-design .design-aside svg.sketch";

/** The sketch as drawn: the groove paths' vertices and the node circles' centres. */
async function drawnSketch(page) {
  return page.locator(SKETCH).evaluate((svg) => ({
    grooves: [...svg.querySelectorAll("path.groove")].map((p) =>
      p.getAttribute("d").split(/[ML]/).filter(Boolean).map((xy) => xy.split(",").map(Number)),
    ),
    nodes: [...svg.querySelectorAll("circle.node")].map((c) => [Number(c.getAttribute("cx")), Number(c.getAttribute("cy"))]),
  }));
}

const polar = ([x, y]) => ({ r: Math.hypot(x, y), theta: Math.atan2(-y, x) });

test("the groove sketch follows the form as it is typed", async () => {
  const spiral = (await api("GET", "/v1/presets/spiral70")).body.design;
  const page = await open("#/design");
  await page.selectOption("#start-from", "preset:spiral70");
  await page.click("#load-design");
  await page.getByText("Loaded spiral70.").waitFor();

  let sketch = await drawnSketch(page);
  assert.equal(sketch.grooves.length, spiral.grooves.count, "one path per groove of the preset");
  assert.equal(sketch.nodes.length, 5, "five profile nodes");
  // The nodes sit at the dam radius and at quarters of the grooved band up to r_o.
  const { inner_radius_mm: ri, outer_radius_mm: ro } = spiral.geometry;
  const rg = ri + spiral.grooves.dam_ratio * (ro - ri);
  sketch.nodes.map(polar).forEach((n, k) => assert.ok(Math.abs(n.r - (rg + (k * (ro - rg)) / 4)) < 1e-9, `node ${k} at r ${n.r}`));
  // An interpolating spline passes through its nodes: the first groove's path (49 vertices from
  // r_g to r_o) has a vertex on each node (the SVG path is written with three decimals).
  const first = sketch.grooves[0];
  assert.equal(first.length, 49);
  sketch.nodes.forEach((node, k) => {
    const v = first[12 * k];
    assert.ok(Math.hypot(v[0] - node[0], v[1] - node[1]) < 2e-3, `vertex ${12 * k} is node ${k}`);
  });

  // Typing a count redraws that many grooves, evenly spaced.
  await page.fill('.field[data-path="grooves.count"] input', "7");
  await page.waitForFunction((sel) => document.querySelector(sel)?.querySelectorAll("path.groove").length === 7, SKETCH);
  sketch = await drawnSketch(page);
  const starts = sketch.grooves.map((g) => polar(g[0]).theta);
  for (let j = 1; j < 7; j++) {
    const step = (((starts[j] - starts[j - 1]) % (2 * Math.PI)) + 2 * Math.PI) % (2 * Math.PI);
    assert.ok(Math.abs(step - (2 * Math.PI) / 7) < 1e-3, `groove ${j} is 360°/7 after groove ${j - 1}`);
  }

  // An offset φ₂ of +20° more turns the third node by 20° and leaves the others where they were.
  const before = sketch.nodes.map(polar);
  const offsets = page.locator('.field[data-path="grooves.profile.offsets_deg"] input');
  const phi2 = Number((await offsets.nth(1).inputValue()) || spiral.grooves.profile.offsets_deg[1]);
  await offsets.nth(1).fill(String(phi2 + 20));
  await page.waitForFunction(
    ([sel, theta]) => {
      const c = document.querySelector(sel)?.querySelectorAll("circle.node")[2];
      return c && Math.abs(Math.atan2(-Number(c.getAttribute("cy")), Number(c.getAttribute("cx"))) - theta) > 1e-6;
    },
    [SKETCH, before[2].theta],
  );
  const after = (await drawnSketch(page)).nodes.map(polar);
  after.forEach((n, k) => {
    const turned = ((((n.theta - before[k].theta) * 180) / Math.PI + 540) % 360) - 180;
    assert.ok(Math.abs(turned - (k === 2 ? 20 : 0)) < 1e-6, `node ${k} turned ${turned}°`);
  });
  assert.equal(await page.locator("#working-name").textContent(), "spiral70 (edited)");
  await assertAccessible(page, "design view");
  await screenshot(page, "design-sketch");
  await done(page);
});

test("a stored design is a starting point, and the sweep names it by its id", async () => {
  const radial = (await api("GET", "/v1/presets/radial")).body.design;
  const name = `stored-${Date.now()}`;
  const stored = await api("POST", "/v1/designs", { name, design: { ...radial, grooves: { ...radial.grooves, count: 17 } } });
  assert.equal(stored.status, 201, JSON.stringify(stored.body));
  const page = await open("#/design");
  await page.selectOption("#start-from", `design:${stored.body.id}`);
  await page.click("#load-design");
  await page.getByText(`Loaded ${name}.`).waitFor();
  assert.equal(await page.locator('.field[data-path="grooves.count"] input').inputValue(), "17");
  assert.equal(await page.locator(`${SKETCH} path.groove`).count(), 17);
  assert.equal(await page.locator("#working-name").textContent(), name);
  await page.click('nav a[data-view="sweep"]');
  const line = await page.locator("#view-sweep .design-line").textContent();
  assert.ok(line.includes(name) && line.includes("stored") && line.includes(stored.body.id.slice(-8)), line);
  await screenshot(page, "design-stored-in-sweep");
  await done(page);
});
