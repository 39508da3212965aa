// The charts, drawn with Observable Plot (vendored, loaded as the global `Plot`): SVG with a
// label and a description for assistive technology, and a pointer tip for hover.

import { h, fmt, fmtAtLeast } from "./dom.js";

const Plot = () => globalThis.Plot;

/**
 * `Plot.plot(options)` with a `group` role on every mark's `<g>`: Plot names each mark with
 * `aria-label` (and our `ariaDescription`), which ARIA only allows on an element with a role.
 * The pointer tips are drawn later, on hover, so they are given theirs as they appear.
 */
export function plot(options) {
  const chart = Plot().plot(options);
  const label = () => {
    for (const g of chart.querySelectorAll("g[aria-label]:not([role]), g[aria-description]:not([role])")) g.setAttribute("role", "group");
  };
  label();
  new MutationObserver(label).observe(chart, { childList: true, subtree: true });
  return chart;
}

/** Colours for overlaid series (Tableau 10, as d3 ships it). */
export function colour(i) {
  return globalThis.d3.schemeTableau10[i % 10];
}

/** A `<figure>` around a chart with a visible caption. */
export function figure(chart, caption, attrs = {}) {
  return h("figure", { class: "chart", ...attrs }, chart, caption ? h("figcaption", {}, caption) : null);
}

const COMPONENTS = {
  total: { column: "torque_total_nm", dash: null, label: "total" },
  viscous: { column: "torque_viscous_nm", dash: "6,3", label: "viscous" },
  collision: { column: "torque_collision_nm", dash: "1.5,2.5", label: "collision" },
};

/**
 * Drag curves of one or more sweeps: `series` is `[{label, colour, points, summary}]`; for each,
 * the chosen components (`total`, `viscous`, `collision`), T_s marked, the contact bands shaded,
 * and n_c and the sustained rubbing speed as rules.
 */
export function dragCurve(series, { components = ["total", "viscous", "collision"], width = 820, height = 420 } = {}) {
  const P = Plot();
  const domain = series.map((s) => s.label);
  const range = series.map((s) => s.colour);
  const speeds = series.flatMap((s) => s.points.map((p) => p.speed_rpm));
  const span = Math.max(...speeds) - Math.min(...speeds) || 1;
  const marks = [];
  const bands = series.flatMap((s) => s.summary.contact_bands.map((b) => ({ ...b, series: s.label })));
  marks.push(P.rectX(bands, { x1: "from_rpm", x2: "to_rpm", fill: "series", fillOpacity: 0.13, ariaDescription: "contact bands" }));
  // A band narrower than a pixel or two still shows, as a faint rule at its middle.
  const narrow = bands.filter((b) => b.to_rpm - b.from_rpm < span * 0.004);
  marks.push(P.ruleX(narrow, { x: (b) => (b.from_rpm + b.to_rpm) / 2, stroke: "series", strokeOpacity: 0.45, strokeWidth: 3, ariaDescription: "narrow contact bands" }));
  marks.push(P.ruleY([0]));
  for (const name of components) {
    const c = COMPONENTS[name];
    for (const s of series) {
      marks.push(
        P.line(s.points, {
          x: "speed_rpm",
          y: c.column,
          stroke: () => s.label,
          strokeWidth: name === "total" ? 2 : 1.5,
          strokeDasharray: c.dash,
          ariaDescription: `${c.label} torque, ${s.label}`,
        }),
      );
    }
  }
  if (components.includes("total")) {
    for (const s of series) {
      marks.push(P.dot(s.points, { x: "speed_rpm", y: "torque_total_nm", fill: () => s.label, r: 1.8, ariaHidden: true }));
    }
  }
  const peaks = series.map((s) => ({ series: s.label, rpm: s.summary.peak_low_speed_rpm, torque: s.summary.peak_low_speed_torque_nm }));
  marks.push(P.dot(peaks, { x: "rpm", y: "torque", stroke: "series", fill: "white", r: 5, strokeWidth: 2, symbol: "diamond", ariaDescription: "T_s" }));
  marks.push(P.text(peaks, { x: "rpm", y: "torque", text: (d) => `T_s ${fmt(d.torque, 3)} N·m`, dx: 10, textAnchor: "start", fill: "series", fontWeight: "bold", ariaHidden: true }));
  // n_c (dotted) and the sustained rubbing speed (dashed), labelled in the top margin.
  // Every other series has its labels left of the rule, so that two close rules stay readable.
  const rubbing = (key, what) =>
    series.map((s, i) => ({ series: s.label, rpm: s.summary[key], what, left: i % 2 === 1 })).filter((r) => r.rpm != null);
  const firstContact = rubbing("critical_rubbing_rpm", "n_c");
  const sustained = rubbing("sustained_rubbing_rpm", "sustained rubbing");
  for (const [rows, dash, dy] of [[firstContact, "2,3", -24], [sustained, "8,3", -10]]) {
    marks.push(P.ruleX(rows, { x: "rpm", stroke: "series", strokeDasharray: dash, strokeWidth: 1.5, ariaDescription: rows[0]?.what ?? "" }));
    for (const left of [false, true]) {
      const side = rows.filter((r) => r.left === left);
      const text = (d) => `${d.what} ${fmt(d.rpm, 4)}`;
      marks.push(P.text(side, { x: "rpm", text, frameAnchor: "top", textAnchor: left ? "end" : "start", dx: left ? -3 : 3, dy, fill: "series", ariaHidden: true }));
    }
  }
  const tipRows = series.flatMap((s) => s.points.map((p) => ({ ...p, series: s.label })));
  marks.push(
    P.tip(
      tipRows,
      P.pointerX({
        x: "speed_rpm",
        y: "torque_total_nm",
        channels: {
          sweep: "series",
          "total [N·m]": "torque_total_nm",
          "viscous [N·m]": "torque_viscous_nm",
          "collision [N·m]": "torque_collision_nm",
          contact: (p) => (p.contact ? "yes" : "no"),
        },
        format: { x: true, y: false, stroke: false, sweep: true },
      }),
    ),
  );
  const description = series
    .map((s) => `${s.label}: ${s.points.length} points; T_s ${fmt(s.summary.peak_low_speed_torque_nm, 3)} N·m at ${fmt(s.summary.peak_low_speed_rpm)} rpm; n_c ${fmt(s.summary.critical_rubbing_rpm)} rpm; sustained rubbing ${fmt(s.summary.sustained_rubbing_rpm)} rpm; ${s.summary.contact_bands.length} contact bands.`)
    .join(" ");
  return plot({
    width,
    height,
    marginRight: 30,
    marginTop: 44,
    ariaLabel: "Drag torque against speed",
    ariaDescription: description,
    x: { label: "Friction-plate speed [rpm] →", grid: true },
    y: { label: "↑ Drag torque [N·m]", grid: true, zero: true },
    color: { domain, range, legend: series.length > 1 },
    marks,
  });
}

/** The dash legend of the drag-curve components. */
export function componentKey(components) {
  return h(
    "ul",
    { class: "dash-key", "aria-label": "Line styles" },
    components.map((name) =>
      h(
        "li",
        {},
        h("svg:svg", { width: 34, height: 10, "aria-hidden": "true" }, h("svg:line", { x1: 1, x2: 33, y1: 5, y2: 5, stroke: "currentColor", "stroke-width": 2, "stroke-dasharray": COMPONENTS[name].dash ?? "none" })),
        ` ${COMPONENTS[name].label}`,
      ),
    ),
    h("li", {}, "◇ T_s"),
    h("li", {}, "shaded: contact bands"),
    h("li", {}, "dotted rule: n_c"),
    h("li", {}, "dashed rule: sustained rubbing"),
  );
}

/** Hypervolume per generation, one line per stage (`[{stage, history}]`). */
export function hypervolumeChart(stages, { width = 520, height = 260 } = {}) {
  const P = Plot();
  const rows = stages.flatMap((s) => s.history.filter((g) => g.hypervolume != null).map((g) => ({ ...g, stage: s.stage })));
  return plot({
    width,
    height,
    ariaLabel: "Hypervolume per generation",
    ariaDescription: stages.map((s) => `${s.stage}: ${s.history.length} generations, last hypervolume ${fmt(s.history.at(-1)?.hypervolume)}`).join("; "),
    x: { label: "Generation →", grid: true },
    y: { label: "↑ Hypervolume", grid: true },
    color: { legend: stages.length > 1 },
    marks: [
      P.line(rows, { x: "generation", y: "hypervolume", stroke: "stage", strokeWidth: 2 }),
      P.dot(rows, { x: "generation", y: "hypervolume", fill: "stage", r: 2.5 }),
      P.tip(rows, P.pointer({ x: "generation", y: "hypervolume", channels: { stage: "stage", feasible: "feasible", "front size": "front_size", evaluations: "evaluations" } })),
    ],
  });
}

/**
 * A chart's key as a list beside the chart, never over its data: `items` are `[{symbol, label}]`
 * with `symbol` an SVG element 14 px square (see `keySymbol`).
 */
export function chartKey(label, items) {
  return h("ul", { class: "chart-key", "aria-label": label }, items.map((i) => h("li", {}, i.symbol, ` ${i.label}`)));
}

/**
 * The symbol of a key entry, drawn as the chart draws it: `shape` a dot (`fill`, `stroke`,
 * radius `r`), one of Plot's symbols by name (`cross`, `star`, `diamond`, as d3 draws them) or
 * an arrow.
 */
export function keySymbol({ shape = "dot", fill = "none", stroke = "none", r = 4, strokeWidth = 1.5 }) {
  const svg = (...children) => h("svg:svg", { width: 16, height: 14, viewBox: "-8 -7 16 14", "aria-hidden": "true" }, ...children);
  if (shape === "arrow") {
    return svg(h("svg:path", { d: "M-7,0H5M1,-4L6,0L1,4", fill: "none", stroke, "stroke-width": strokeWidth }));
  }
  if (shape === "dot") return svg(h("svg:circle", { r, fill, stroke, "stroke-width": strokeWidth }));
  const d3 = globalThis.d3;
  const type = { cross: d3.symbolCross, star: d3.symbolStar, diamond: d3.symbolDiamond }[shape];
  return svg(h("svg:path", { d: d3.symbol(type, 60)(), fill, stroke, "stroke-width": strokeWidth }));
}

/**
 * The window of a zoomed axis: `values` (the verified front's) padded by 15 % of their span, at
 * least 5 % of their magnitude, so that a front of one design still gets a window of its own
 * size; `[0, 1]` when there is nothing to zoom on.
 */
function zoomDomain(values) {
  const v = values.filter(Number.isFinite);
  if (!v.length) return [0, 1];
  const lo = Math.min(...v);
  const hi = Math.max(...v);
  const pad = Math.max((hi - lo) * 0.15, Math.abs(hi) * 0.05, 1e-6);
  return [lo - pad, hi + pad];
}

const within = ([lo, hi], v) => v >= lo && v <= hi;

/**
 * A reference that lies outside the window `x` × `y`: an arrow inside the window that ends
 * near its edge, on the line from the window's centre towards the point (measured in window
 * widths, so that the direction reads alike on both axes), and where its label goes.
 */
function edgeArrow(p, x, y) {
  const span = [x[1] - x[0], y[1] - y[0]];
  const centre = [(x[0] + x[1]) / 2, (y[0] + y[1]) / 2];
  const dir = [(p.x - centre[0]) / span[0], (p.y - centre[1]) / span[1]];
  const reach = 0.47 / Math.max(Math.abs(dir[0]), Math.abs(dir[1]));
  const at = (f) => [0, 1].map((k) => centre[k] + dir[k] * reach * f * span[k]);
  const [x1, y1] = at(0.8);
  const [x2, y2] = at(1);
  const [tx, ty] = at(0.7);
  const anchor = dir[0] > 0.05 ? "end" : dir[0] < -0.05 ? "start" : "middle";
  return { ...p, x1, y1, x2, y2, tx, ty, anchor };
}

const FRONT_BLUE = "#1f4e8c";
const SAMPLE_GREY = "#9aa3ad";
const INFEASIBLE = "#b4500f";
const REFERENCE = "#6b3d99";
const BASE_INK = "#1b1f24";
const HINT_RED = "#a4001d";

/**
 * The Pareto front, zoomed on the verified front (`designs`, with `x`, `y`, optional `z`;
 * coloured by `z` with three objectives): the window is the front's with a margin, so that
 * the trade-off is readable however far the samples spread. `samples` (with `feasible`) are
 * drawn where they fall inside it: feasible ones grey, infeasible ones hollow and orange.
 * `references` (`[{label, x, y, base}]`: the base design and the presets) are drawn where they
 * are when inside the window and otherwise as arrows at its edge pointing at them, labelled
 * with their values. `hint` is the least-violating design of a run without a feasible one;
 * when there is no front the window is zoomed on it and the samples instead. The knee and the
 * selected design are ringed; `onSelect(design)` on a click on a front design. The key is a
 * list above the chart, outside the data.
 */
export function paretoChart({ designs, samples = [], references = [], hint = null, labels, knee, selected, onSelect, width = 640, height = 420 }) {
  const P = Plot();
  const three = Boolean(labels.z);
  const focus = designs.length ? designs : [...(hint ? [hint] : []), ...samples];
  const x = zoomDomain(focus.map((d) => d.x));
  const y = zoomDomain(focus.map((d) => d.y));
  const inside = (d) => within(x, d.x) && within(y, d.y);
  const shown = samples.filter(inside);
  const feasible = shown.filter((d) => d.feasible);
  const infeasible = shown.filter((d) => !d.feasible);
  const placed = references.filter(inside);
  const arrows = references.filter((r) => !inside(r)).map((r) => edgeArrow(r, x, y));
  const refText = (r) => `${r.label} (${fmt(r.x, 3)}, ${fmt(r.y, 3)})`;
  const what = (d) => (d.kind === "front" ? `front design ${d.index}` : d.kind === "hint" ? "least-violating design (infeasible)" : d.feasible ? "feasible sample" : "infeasible sample");
  const pointed = [
    ...shown.map((d) => ({ ...d, kind: "sample" })),
    ...(hint && inside(hint) ? [{ ...hint, kind: "hint" }] : []),
    ...designs.map((d) => ({ ...d, kind: "front" })),
  ];
  const tipChannels = {
    design: what,
    violates: (d) => (d.violated?.length ? d.violated.join(", ") : null),
    grooves: (d) => d.variables.groove_count,
    "depth [mm]": (d) => fmt(d.variables.groove_depth_mm, 3),
    "width [mm]": (d) => fmt(d.variables.groove_width_mm, 3),
    "dam ratio": (d) => fmt(d.variables.dam_ratio, 3),
    "offsets [°]": (d) => [1, 2, 3, 4].map((k) => fmt(d.variables[`offset${k}_deg`], 3)).join(", "),
    "n_c [rpm]": (d) => fmt(d.metrics?.critical_rubbing_rpm),
    "W_t [rpm]": (d) => fmtAtLeast(d.metrics?.transient_contact_width_rpm, d.metrics?.transient_contact_width_is_bound),
    "power [W]": (d) => fmt(d.metrics?.mean_power_loss_w),
    "ψ": (d) => fmt(d.metrics?.contact_area_coefficient, 3),
  };
  if (three) tipChannels[labels.z] = (d) => fmt(d.z);
  const ring = (d, r, stroke, label) => P.dot(d, { x: "x", y: "y", r, stroke, strokeWidth: 2.5, fill: "none", ariaDescription: label });
  const marks = [
    P.dot(feasible, { x: "x", y: "y", r: 2.5, fill: SAMPLE_GREY, fillOpacity: 0.7, ariaDescription: "feasible samples" }),
    P.dot(infeasible, { x: "x", y: "y", r: 3, fill: "none", stroke: INFEASIBLE, strokeWidth: 1.3, ariaDescription: "infeasible samples" }),
    // The references under the front, so that a front design on one of them (the seeded base) stays visible.
    P.dot(placed, { x: "x", y: "y", symbol: (r) => (r.base ? "star" : "cross"), r: 6, stroke: (r) => (r.base ? BASE_INK : REFERENCE), fill: (r) => (r.base ? BASE_INK : "none"), strokeWidth: 2, ariaDescription: "reference designs" }),
    P.line(designs, { x: "x", y: "y", stroke: "#5a6470", strokeOpacity: 0.5, ariaHidden: true }),
    P.dot(designs, { x: "x", y: "y", r: 5.5, fill: three ? "z" : FRONT_BLUE, stroke: "white", strokeWidth: 1, ariaDescription: "front designs" }),
    ring(designs.filter((d) => d.index === knee), 9, "#d62728", "knee"),
    ring(designs.filter((d) => d.index === selected), 11, "black", "selected design"),
    P.dot(hint && inside(hint) ? [hint] : [], { x: "x", y: "y", r: 7, symbol: "diamond", stroke: HINT_RED, strokeWidth: 2, fill: "none", ariaDescription: "least-violating design" }),
    P.text(placed, { x: "x", y: "y", text: "label", dx: 9, textAnchor: "start", fill: "#4b1f69", stroke: "white", strokeWidth: 3, paintOrder: "stroke", ariaHidden: true }),
    P.arrow(arrows, { x1: "x1", y1: "y1", x2: "x2", y2: "y2", stroke: (r) => (r.base ? BASE_INK : REFERENCE), strokeWidth: 2, headLength: 9, ariaDescription: "references off the axes" }),
    ["start", "middle", "end"].map((anchor) =>
      P.text(arrows.filter((a) => a.anchor === anchor), { x: "tx", y: "ty", text: refText, textAnchor: anchor, fill: "#4b1f69", stroke: "white", strokeWidth: 3, paintOrder: "stroke", ariaHidden: true }),
    ),
    P.tip(pointed, P.pointer({ x: "x", y: "y", channels: tipChannels, format: { x: (v) => fmt(v), y: (v) => fmt(v), fill: false } })),
  ];
  const chart = plot({
    width,
    height,
    ariaLabel: `Pareto front: ${labels.x} against ${labels.y}${three ? `, coloured by ${labels.z}` : ""}`,
    ariaDescription: `${designs.length} verified front designs; ${feasible.length} feasible and ${infeasible.length} infeasible samples inside the axes, ${samples.length - shown.length} outside. ${references.map((r) => `${refText(r)}${inside(r) ? "" : ", off the axes"}`).join("; ")}. Pick a design with the pointer or in the table below.`,
    x: { label: `${labels.x} →`, grid: true, domain: x },
    y: { label: `↑ ${labels.y}`, grid: true, domain: y },
    color: three ? { type: "linear", scheme: "viridis", legend: true, label: labels.z } : undefined,
    marks,
  });
  chart.addEventListener("click", () => {
    if (chart.value?.kind === "front") onSelect?.(chart.value);
  });
  const key = [
    designs.length && { symbol: keySymbol({ fill: three ? "#3b8e8c" : FRONT_BLUE, stroke: "white", r: 5 }), label: `verified front${three ? " (colour: the third objective)" : ""}` },
    designs.some((d) => d.index === knee) && { symbol: keySymbol({ stroke: "#d62728", strokeWidth: 2.2, r: 5.5 }), label: "knee" },
    selected !== null && selected !== undefined && { symbol: keySymbol({ stroke: "black", strokeWidth: 2.2, r: 6 }), label: "selected" },
    hint && { symbol: keySymbol({ shape: "diamond", stroke: HINT_RED, strokeWidth: 2 }), label: "least-violating design" },
    feasible.length && { symbol: keySymbol({ fill: SAMPLE_GREY, r: 2.5 }), label: "feasible samples" },
    infeasible.length && { symbol: keySymbol({ stroke: INFEASIBLE, r: 3, strokeWidth: 1.3 }), label: "infeasible samples" },
    references.some((r) => r.base) && { symbol: keySymbol({ shape: "star", fill: BASE_INK, stroke: BASE_INK }), label: "your base design" },
    references.some((r) => !r.base) && { symbol: keySymbol({ shape: "cross", stroke: REFERENCE, strokeWidth: 2 }), label: "radial, spiral70" },
    arrows.length && { symbol: keySymbol({ shape: "arrow", stroke: REFERENCE, strokeWidth: 2 }), label: "off the axes: arrow towards it" },
  ].filter(Boolean);
  return h("div", {}, chartKey("Key of the Pareto chart", key), chart);
}

/**
 * Sensitivities: SRC bars and Spearman ticks per variable, one panel per output. The axis is
 * symmetric and holds the largest absolute value: Spearman's ρ stays within ±1, but a
 * standardised regression coefficient exceeds 1 when the variables are correlated.
 */
export function sensitivityChart(rows, { width = 760 } = {}) {
  const P = Plot();
  const outputs = [...new Set(rows.map((r) => r.output))];
  const variables = [...new Set(rows.map((r) => r.variable))];
  const reach = Math.max(1, ...rows.flatMap((r) => [Math.abs(r.src), Math.abs(r.spearman)]).filter(Number.isFinite));
  return plot({
    width,
    height: 60 + outputs.length * (variables.length * 20 + 30),
    marginLeft: 120,
    marginRight: 170,
    ariaLabel: "Sensitivities of the objectives to the variables",
    ariaDescription: outputs.map((o) => `${o}: ${rows.filter((r) => r.output === o).map((r) => `${r.variable} ${fmt(r.src, 2)}`).join(", ")}`).join("; "),
    x: { label: "Standardised regression coefficient (bars), Spearman ρ (ticks) →", domain: [-reach, reach], grid: true },
    y: { label: null, domain: variables },
    fy: { label: null, domain: outputs },
    color: { type: "diverging", scheme: "BuRd", domain: [-1, 1], clamp: true },
    marks: [
      P.barX(rows, { x: "src", y: "variable", fy: "output", fill: "src" }),
      P.tickX(rows, { x: "spearman", y: "variable", fy: "output", strokeWidth: 2 }),
      P.ruleX([0]),
      P.tip(rows, P.pointerY({ x: "src", y: "variable", fy: "output", channels: { ρ: (r) => fmt(r.spearman, 3) } })),
    ],
  });
}

/** The highest point of a curve (`null` for an empty one). */
function peakOf(curve) {
  return curve.reduce((best, p) => (Number.isFinite(p.torque_total_nm) && (!best || p.torque_total_nm > best.torque_total_nm) ? p : best), null);
}

/** The speed at which a curve first rises through `top` (linear between its points): where its clipped line leaves the axes. */
function exitSpeed(curve, top) {
  const k = curve.findIndex((p) => p.torque_total_nm > top);
  if (k <= 0) return curve[0].speed_rpm;
  const [a, b] = [curve[k - 1], curve[k]];
  return a.speed_rpm + ((top - a.torque_total_nm) / (b.torque_total_nm - a.torque_total_nm)) * (b.speed_rpm - a.speed_rpm);
}

const COMPARISON_COLOURS = { optimum: "#d62728", base: BASE_INK, radial: FRONT_BLUE, spiral70: "#2ca02c" };
const RANDOM_COLOURS = ["#9aa3ad", "#7f8a96", "#b3a28a", "#a38fb8", "#8fb3a9"];

/**
 * The comparison's total-torque curves, scaled to the entries named in `scaleTo` (the optimum,
 * the base design and the presets): a random design that rises above them would otherwise
 * flatten the curves the comparison is about. Its curve is clipped at the top of the axes and
 * marked there with a triangle and its label, and a note under the chart names it and its
 * peak.
 */
export function comparisonChart(entries, { scaleTo, width = 680, height = 360 } = {}) {
  const P = Plot();
  const scaled = entries.filter((e) => scaleTo.includes(e.label));
  const top = Math.max(1e-6, ...(scaled.length ? scaled : entries).map((e) => peakOf(e.curve)?.torque_total_nm ?? 0)) * 1.08;
  const offScale = entries
    .filter((e) => !scaleTo.includes(e.label))
    .map((e) => ({ e, peak: peakOf(e.curve) }))
    .filter(({ peak }) => peak && peak.torque_total_nm > top)
    .map(({ e, peak }) => ({ label: e.label, speed_rpm: peak.speed_rpm, torque_nm: peak.torque_total_nm, exit_rpm: exitSpeed(e.curve, top), top }))
    .sort((a, b) => a.exit_rpm - b.exit_rpm)
    .map((o, i) => ({ ...o, row: i % 2 }));
  const rows = entries.flatMap((e) => e.curve.map((p) => ({ ...p, label: e.label })));
  const labels = entries.map((e) => e.label);
  const range = labels.map((l, i) => COMPARISON_COLOURS[l] ?? RANDOM_COLOURS[i % RANDOM_COLOURS.length]);
  const optimum = labels.includes("optimum");
  const chart = plot({
    width,
    height,
    marginTop: 44,
    ariaLabel: optimum ? "Drag torque of the optimum against the base design, radial, spiral70 and random designs" : "Drag torque of the base design against radial, spiral70 and random designs",
    ariaDescription: entries.map((e) => `${e.label}: T_s ${fmt(e.metrics?.peak_low_speed_torque_nm, 3)} N·m, T_high ${fmt(e.metrics?.torque_high_nm, 3)} N·m`).join("; "),
    x: { label: "Friction-plate speed [rpm] →", grid: true },
    // The axis label sits beside the axis, leaving the top margin to the off-scale labels.
    marginLeft: 60,
    y: { label: "Total drag torque [N·m]", labelAnchor: "center", grid: true, domain: [0, top] },
    color: { domain: labels, range, legend: true },
    marks: [
      P.line(rows, { x: "speed_rpm", y: "torque_total_nm", stroke: "label", strokeWidth: (d) => (d.label === "optimum" ? 2.8 : scaleTo.includes(d.label) ? 2 : 1.4), clip: true }),
      P.dot(offScale, { x: "exit_rpm", y: "top", symbol: "triangle", r: 5, fill: "label", ariaDescription: "off scale" }),
      // Labels in two rows above the axes, so that neighbouring markers keep theirs readable.
      [0, 1].map((row) => P.text(offScale.filter((o) => o.row === row), { x: "exit_rpm", y: "top", text: (d) => `${d.label} ↑`, dy: row ? -26 : -12, fill: "#4f5863", ariaHidden: true })),
      // Hover only what is drawn: a clipped point above the axes has no tip.
      P.tip(rows.filter((p) => p.torque_total_nm <= top), P.pointer({ x: "speed_rpm", y: "torque_total_nm", channels: { design: "label" } })),
    ],
  });
  const note = offScale.length
    ? h("p", { class: "hint off-scale" }, `Clipped at the top of the axes (▲): ${offScale.map((o) => `${o.label} off scale (peak ${fmt(o.torque_nm, 3)} N·m at ${fmt(o.speed_rpm)} rpm)`).join("; ")}.`)
    : null;
  return h("div", {}, chart, note);
}
