// The charts, drawn with Observable Plot (vendored, loaded as the global `Plot`): SVG with a
// label and a description for assistive technology, and a pointer tip for hover.

import { h, fmt } from "./dom.js";

const Plot = () => globalThis.Plot;

/**
 * `Plot.plot(options)` with a `group` role on every mark's `<g>`: Plot names each mark with
 * `aria-label` (and our `ariaDescription`), which ARIA only allows on an element with a role.
 * The pointer tips are drawn later, on hover, so they are given theirs as they appear.
 */
function plot(options) {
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
 * The Pareto front: `designs` (with `x`, `y`, optional `z`) as dots, coloured by `z` when there
 * are three objectives; `background` (the samples) grey; `references` (radial, spiral70)
 * labelled; the knee and the selected design ringed. `onSelect(design)` on click.
 */
export function paretoChart({ designs, background = [], references = [], labels, knee, selected, onSelect, width = 640, height = 420 }) {
  const P = Plot();
  const tipChannels = {
    "front design": "index",
    grooves: (d) => d.variables.groove_count,
    "depth [mm]": (d) => fmt(d.variables.groove_depth_mm, 3),
    "width [mm]": (d) => fmt(d.variables.groove_width_mm, 3),
    "dam ratio": (d) => fmt(d.variables.dam_ratio, 3),
    "offsets [°]": (d) => [1, 2, 3, 4].map((k) => fmt(d.variables[`offset${k}_deg`], 3)).join(", "),
    "n_c [rpm]": (d) => fmt(d.metrics?.critical_rubbing_rpm),
    "power [W]": (d) => fmt(d.metrics?.mean_power_loss_w),
    "ψ": (d) => fmt(d.metrics?.contact_area_coefficient, 3),
  };
  if (labels.z) tipChannels[labels.z] = (d) => fmt(d.z);
  const ring = (d, r, stroke, label) => P.dot(d, { x: "x", y: "y", r, stroke, strokeWidth: 2.5, fill: "none", ariaDescription: label });
  const three = Boolean(labels.z);
  const marks = [
    P.dot(background, { x: "x", y: "y", r: 2.5, fill: "#9aa3ad", fillOpacity: 0.55, ariaDescription: "samples" }),
    P.line(designs, { x: "x", y: "y", stroke: "#5a6470", strokeOpacity: 0.5, ariaHidden: true }),
    P.dot(designs, { x: "x", y: "y", r: 5.5, fill: three ? "z" : "#1f4e8c", stroke: "white", strokeWidth: 1, ariaDescription: "front designs" }),
    ring(designs.filter((d) => d.index === knee), 9, "#d62728", "knee"),
    ring(designs.filter((d) => d.index === selected), 11, "black", "selected design"),
    P.dot(references, { x: "x", y: "y", symbol: "cross", r: 6, stroke: "#6b3d99", strokeWidth: 2, ariaDescription: "reference designs" }),
    P.text(references, { x: "x", y: "y", text: "label", dx: 8, textAnchor: "start", fill: "#4b1f69", ariaHidden: true }),
    P.tip(designs, P.pointer({ x: "x", y: "y", channels: tipChannels, format: { x: (v) => fmt(v), y: (v) => fmt(v), fill: false } })),
  ];
  const chart = plot({
    width,
    height,
    ariaLabel: `Pareto front: ${labels.x} against ${labels.y}${three ? `, coloured by ${labels.z}` : ""}`,
    ariaDescription: `${designs.length} verified front designs${background.length ? ` and ${background.length} samples` : ""}. Pick a design with the pointer or in the table below.`,
    x: { label: `${labels.x} →`, grid: true },
    y: { label: `↑ ${labels.y}`, grid: true },
    color: three ? { type: "linear", scheme: "viridis", legend: true, label: labels.z } : undefined,
    marks,
  });
  chart.addEventListener("click", () => {
    if (chart.value) onSelect?.(chart.value);
  });
  return chart;
}

/** Sensitivities: SRC bars and Spearman ticks per variable, one panel per output. */
export function sensitivityChart(rows, { width = 760 } = {}) {
  const P = Plot();
  const outputs = [...new Set(rows.map((r) => r.output))];
  const variables = [...new Set(rows.map((r) => r.variable))];
  return plot({
    width,
    height: 60 + outputs.length * (variables.length * 20 + 30),
    marginLeft: 120,
    marginRight: 170,
    ariaLabel: "Sensitivities of the objectives to the variables",
    ariaDescription: outputs.map((o) => `${o}: ${rows.filter((r) => r.output === o).map((r) => `${r.variable} ${fmt(r.src, 2)}`).join(", ")}`).join("; "),
    x: { label: "Standardised regression coefficient (bars), Spearman ρ (ticks) →", domain: [-1, 1], grid: true },
    y: { label: null, domain: variables },
    fy: { label: null, domain: outputs },
    color: { type: "diverging", scheme: "BuRd", domain: [-1, 1] },
    marks: [
      P.barX(rows, { x: "src", y: "variable", fy: "output", fill: "src" }),
      P.tickX(rows, { x: "spearman", y: "variable", fy: "output", strokeWidth: 2 }),
      P.ruleX([0]),
      P.tip(rows, P.pointerY({ x: "src", y: "variable", fy: "output", channels: { ρ: (r) => fmt(r.spearman, 3) } })),
    ],
  });
}

/** The comparison's total-torque curves: the optimum against radial, spiral70 and the random designs. */
export function comparisonChart(entries, { width = 680, height = 360 } = {}) {
  const P = Plot();
  const rows = entries.flatMap((e) => e.curve.map((p) => ({ ...p, label: e.label })));
  const labels = entries.map((e) => e.label);
  const range = labels.map((l, i) => (l === "optimum" ? "#d62728" : l === "radial" ? "#1f4e8c" : l === "spiral70" ? "#2ca02c" : ["#9aa3ad", "#7f8a96", "#b3a28a", "#a38fb8", "#8fb3a9"][i % 5]));
  return plot({
    width,
    height,
    ariaLabel: "Drag torque of the optimum against radial, spiral70 and random designs",
    ariaDescription: entries.map((e) => `${e.label}: T_s ${fmt(e.metrics?.peak_low_speed_torque_nm, 3)} N·m, T_high ${fmt(e.metrics?.torque_high_nm, 3)} N·m`).join("; "),
    x: { label: "Friction-plate speed [rpm] →", grid: true },
    y: { label: "↑ Total drag torque [N·m]", grid: true, zero: true },
    color: { domain: labels, range, legend: true },
    marks: [
      P.line(rows, { x: "speed_rpm", y: "torque_total_nm", stroke: "label", strokeWidth: (d) => (d.label === "optimum" ? 2.8 : 1.4) }),
      P.tip(rows, P.pointer({ x: "speed_rpm", y: "torque_total_nm", channels: { design: "label" } })),
    ],
  });
}
