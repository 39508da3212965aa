// Shared by the e2e tests: the browser, pages that already hold the API token, the API itself
// (for setting up and for expected values), screenshots, and the axe-core check.

import { createRequire } from "node:module";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import assert from "node:assert/strict";

function env(name) {
  const v = process.env[name];
  if (!v) throw new Error(`${name} is not set: run the tests through tests/e2e/run.sh`);
  return v;
}

export const BASE = env("E2E_BASE");
export const TOKEN = env("E2E_TOKEN");
const SHOTS = env("E2E_SCREENSHOTS");
const DOCS = process.env.E2E_DOCS || null;
const require = createRequire(join(env("E2E_NODE_MODULES"), "noop.js"));
const { chromium } = require("playwright-core");
const AXE_SOURCE = readFileSync(require.resolve("axe-core/axe.min.js"), "utf8");

let browser = null;

/** A coarse model grid (seconds per sweep), for tests of what the views do with a result. */
export const COARSE = { radial_nodes: 61, strips: 12, revolutions: 12 };

/** Loads the `radial` preset in the Design view as the working design, on the COARSE grid. */
export async function loadRadialCoarse(page) {
  await page.click('nav a[data-view="design"]');
  await page.selectOption("#start-from", "preset:radial");
  await page.click("#load-design");
  await page.getByText("Loaded radial.").waitFor();
  for (const [key, value] of Object.entries(COARSE)) {
    await page.fill(`.field[data-path="model.${key}"] input`, String(value));
  }
  await page.locator("#working-name").getByText("radial (edited)").waitFor();
}

export async function launch() {
  browser ??= await chromium.launch({ executablePath: env("E2E_CHROMIUM"), headless: true, args: ["--no-sandbox"] });
  return browser;
}

export async function close() {
  await browser?.close();
  browser = null;
}

/**
 * A new page at `hash` of the workbench. With `token` the page starts with the API token in
 * its session storage (as if it had been entered); every uncaught error, CSP violation and
 * console error other than a failed API answer is collected in `page.problems`, and every
 * response from the first request on in `page.responses` (the context starts with an empty cache).
 */
export async function open(hash = "#/design", { token = true } = {}) {
  const context = await (await launch()).newContext({ acceptDownloads: true, viewport: { width: 1360, height: 1000 } });
  if (token) await context.addInitScript((t) => sessionStorage.setItem("wetclutch-token", t), TOKEN);
  const page = await context.newPage();
  page.problems = [];
  page.responses = [];
  page.on("response", (r) => page.responses.push(r));
  page.on("pageerror", (e) => page.problems.push(`page error: ${e.message}`));
  page.on("console", (m) => {
    if (m.type() === "error" && !/Failed to load resource: the server responded with a status of (401|404|409|422)/.test(m.text())) {
      page.problems.push(`console: ${m.text()}`);
    }
  });
  await page.goto(`${BASE}/${hash}`);
  if (token) await page.waitForSelector("body[data-ready=true]");
  return page;
}

/** Closes the page's context, failing if the page reported problems. */
export async function done(page) {
  const problems = page.problems;
  await page.context().close();
  assert.deepEqual(problems, [], "the page reported errors");
}

/**
 * A screenshot named after the test under the target directory; with `docs` (and E2E_DOCS set)
 * also the element `of` (its top 900 px at most) as docs/<docs>, for the README.
 */
export async function screenshot(page, name, { docs, of } = {}) {
  await page.screenshot({ path: join(SHOTS, `${name}.png`), fullPage: true });
  if (docs && DOCS) {
    const el = page.locator(of);
    await el.scrollIntoViewIfNeeded();
    const box = await el.boundingBox();
    await page.screenshot({ path: join(DOCS, docs), fullPage: true, clip: { x: box.x, y: box.y + (await page.evaluate(() => scrollY)), width: box.width, height: Math.min(900, box.height) } });
  }
}

/** Runs axe-core on the page as it is: no serious or critical violation. */
export async function assertAccessible(page, what) {
  await page.evaluate(AXE_SOURCE);
  const result = await page.evaluate(async () => {
    const r = await globalThis.axe.run(document, { resultTypes: ["violations"] });
    return r.violations.map((v) => ({ id: v.id, impact: v.impact, help: v.help, nodes: v.nodes.map((n) => n.target.join(" ")).slice(0, 5) }));
  });
  const bad = result.filter((v) => v.impact === "serious" || v.impact === "critical");
  assert.deepEqual(bad, [], `${what}: serious or critical accessibility violations`);
}

/** Calls the API directly (with the token): `{status, body}`. */
export async function api(method, path, body) {
  const resp = await fetch(`${BASE}${path}`, {
    method,
    headers: { Authorization: `Bearer ${TOKEN}`, "Content-Type": "application/json" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await resp.text();
  let parsed = text;
  try {
    parsed = JSON.parse(text);
  } catch {
    // CSV or empty
  }
  return { status: resp.status, body: parsed, headers: resp.headers };
}

/** Polls a job until it is final; throws when it is not within `seconds`. */
export async function waitForJob(id, seconds) {
  const until = Date.now() + seconds * 1000;
  for (;;) {
    const job = (await api("GET", `/v1/jobs/${id}`)).body;
    if (["succeeded", "failed", "cancelled"].includes(job.state)) return job;
    if (Date.now() > until) throw new Error(`job ${id} is still ${job.state} after ${seconds} s`);
    await new Promise((res) => setTimeout(res, 300));
  }
}

/** The number of vertices of an SVG path drawn by d3 (`M…L…L…`). */
export function vertices(d) {
  return (d.match(/[ML]/g) ?? []).length;
}

/**
 * The geometry of the Observable Plot chart inside `locator`, in viewport pixels: `area`, the
 * plot area (the rectangle the x and y scales' ranges span, where the data is drawn), and
 * `legends`, the boxes of every key and legend that belongs to the chart (the workbench's
 * `.chart-key` lists and Plot's own swatches and colour ramps).
 */
export async function chartGeometry(locator) {
  return locator.evaluate((root) => {
    const chart = [root, ...root.querySelectorAll("*")].find((e) => typeof e.scale === "function");
    if (!chart) throw new Error("no Plot chart here");
    const svg = chart.tagName.toLowerCase() === "svg" ? chart : [...chart.querySelectorAll(":scope > svg")].at(-1);
    const [x0, x1] = chart.scale("x").range;
    const [y0, y1] = chart.scale("y").range;
    const m = svg.getScreenCTM();
    const a = new DOMPoint(Math.min(x0, x1), Math.min(y0, y1)).matrixTransform(m);
    const b = new DOMPoint(Math.max(x0, x1), Math.max(y0, y1)).matrixTransform(m);
    const box = (r) => ({ x: r.x, y: r.y, width: r.width, height: r.height });
    const legends = [...root.querySelectorAll('.chart-key, [class*="-swatches"], [class*="-ramp"]')].map((e) => box(e.getBoundingClientRect()));
    return { area: { x: a.x, y: a.y, width: b.x - a.x, height: b.y - a.y }, legends };
  });
}

/** Whether two boxes `{x, y, width, height}` overlap (touching edges do not). */
export function overlaps(a, b) {
  return a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height;
}

/** The scale `name` (`x`, `y`, `color`, …) of the Observable Plot chart inside `locator`: `{domain, range}`. */
export async function chartScale(locator, name) {
  return locator.evaluate((root, n) => {
    const chart = [root, ...root.querySelectorAll("*")].find((e) => typeof e.scale === "function");
    const s = chart.scale(n);
    return { domain: s.domain, range: s.range };
  }, name);
}
