// The charts of a tolerance study (docs/model.md §10), drawn with Observable Plot (the global
// `Plot`) from the study's data: the fan of the curve (quantile bands and the median over the
// samples, with the nominal curve), P_contact(n), and the tornado of total Sobol' indices.

import { chartKey, keySymbol, plot } from "./charts.js";
import { fmt, h } from "./dom.js";

const Plot = () => globalThis.Plot;

const FAN = "#1f4e8c";
const NOMINAL = "#1b1f24";
const CONTACT = "#b4500f";

/** A filled square for a key entry, as the chart fills its band. */
function swatch(fill, opacity) {
  return h("svg:svg", { width: 16, height: 14, viewBox: "0 0 16 14", "aria-hidden": "true" }, h("svg:rect", { x: 1, y: 2, width: 14, height: 10, fill, "fill-opacity": opacity }));
}

/** A line for a key entry, dashed with `dash`. */
function stroke(colour, dash) {
  return h("svg:svg", { width: 22, height: 14, viewBox: "0 0 22 14", "aria-hidden": "true" }, h("svg:line", { x1: 1, x2: 21, y1: 7, y2: 7, stroke: colour, "stroke-width": 2, "stroke-dasharray": dash ?? "none" }));
}

/**
 * The fan chart of one torque component (`column`, `torque_total_nm` by default): per sweep
 * speed the p05–p95 and p25–p75 bands and the median over the samples, and the nominal
 * design's curve over them. The key is a list above the chart.
 */
export function fanChart(study, { column = "torque_total_nm", width = 820, height = 400 } = {}) {
  const P = Plot();
  const rows = study.bands.map((b) => ({ speed_rpm: b.speed_rpm, ...b[column] }));
  const nominal = study.nominal.points;
  const widest = rows.reduce((best, r) => (!best || r.p95 - r.p05 > best.p95 - best.p05 ? r : best), null);
  const chart = plot({
    width,
    height,
    ariaLabel: "Fan chart of the drag torque over the samples, with the nominal curve",
    ariaDescription: `${study.samples} samples at ${rows.length} speeds. The widest p05–p95 band is ${fmt(widest?.p05, 3)}–${fmt(widest?.p95, 3)} N·m at ${fmt(widest?.speed_rpm)} rpm; the nominal T_s is ${fmt(study.nominal.summary.peak_low_speed_torque_nm, 3)} N·m.`,
    x: { label: "Friction-plate speed [rpm] →", grid: true },
    y: { label: "↑ Drag torque [N·m]", grid: true, zero: true },
    marks: [
      P.areaY(rows, { x: "speed_rpm", y1: "p05", y2: "p95", fill: FAN, fillOpacity: 0.18, ariaDescription: "p05–p95 band" }),
      P.areaY(rows, { x: "speed_rpm", y1: "p25", y2: "p75", fill: FAN, fillOpacity: 0.38, ariaDescription: "p25–p75 band" }),
      P.line(rows, { x: "speed_rpm", y: "p50", stroke: FAN, strokeWidth: 2, ariaDescription: "median" }),
      P.line(nominal, { x: "speed_rpm", y: column, stroke: NOMINAL, strokeWidth: 1.8, strokeDasharray: "6,3", ariaDescription: "nominal curve" }),
      P.ruleY([0]),
      P.tip(
        rows,
        P.pointerX({
          x: "speed_rpm",
          y: "p50",
          channels: { "p05 [N·m]": "p05", "p25 [N·m]": "p25", "median [N·m]": "p50", "p75 [N·m]": "p75", "p95 [N·m]": "p95", "mean [N·m]": "mean" },
          format: { y: false },
        }),
      ),
    ],
  });
  const key = [
    { symbol: swatch(FAN, 0.18), label: "p05–p95" },
    { symbol: swatch(FAN, 0.5), label: "p25–p75" },
    { symbol: stroke(FAN), label: "median" },
    { symbol: stroke(NOMINAL, "6,3"), label: "nominal design" },
  ];
  return h("div", {}, chartKey("Key of the fan chart", key), chart);
}

/** P_contact(n): the share of samples in contact at each sweep speed, on [0, 1]. */
export function contactChart(study, { width = 820, height = 240 } = {}) {
  const P = Plot();
  const rows = study.bands.map((b) => ({ speed_rpm: b.speed_rpm, p: b.contact_probability }));
  const touching = rows.filter((r) => r.p > 0);
  return plot({
    width,
    height,
    ariaLabel: "Contact probability against speed",
    ariaDescription: touching.length
      ? `Some samples touch from ${fmt(touching[0].speed_rpm)} rpm; the largest share in contact is ${fmt(Math.max(...rows.map((r) => r.p)), 3)}.`
      : "No sample touches at any sweep speed.",
    x: { label: "Friction-plate speed [rpm] →", grid: true },
    y: { label: "↑ P_contact(n)", grid: true, domain: [0, 1] },
    marks: [
      P.areaY(rows, { x: "speed_rpm", y: "p", fill: CONTACT, fillOpacity: 0.15, ariaHidden: true }),
      P.line(rows, { x: "speed_rpm", y: "p", stroke: CONTACT, strokeWidth: 2, ariaDescription: "contact probability" }),
      P.dot(rows, { x: "speed_rpm", y: "p", fill: CONTACT, r: 2, ariaHidden: true }),
      P.tip(rows, P.pointerX({ x: "speed_rpm", y: "p", channels: { "P_contact": (r) => fmt(r.p, 3) }, format: { y: false } })),
    ],
  });
}

/**
 * The tornado of one metric's total Sobol' indices (`indices[factor]`), largest first: a bar
 * per factor, its 90 % interval as a rule, the first-order index as a tick. A factor whose
 * index is not finite (null) is left out and named in the description.
 */
export function tornadoChart(indices, metric, { width = 760 } = {}) {
  const P = Plot();
  const all = Object.entries(indices).map(([factor, v]) => ({ factor, total: v.total, first: v.first_order, low: v.total_ci?.low, high: v.total_ci?.high }));
  const rows = all.filter((r) => Number.isFinite(r.total)).sort((a, b) => b.total - a.total);
  const missing = all.filter((r) => !Number.isFinite(r.total)).map((r) => r.factor);
  const reach = Math.max(1, ...rows.flatMap((r) => [r.total, r.high, r.first]).filter(Number.isFinite));
  const lower = Math.min(0, ...rows.flatMap((r) => [r.low, r.first]).filter(Number.isFinite));
  const chart = plot({
    width,
    height: 60 + rows.length * 28,
    marginLeft: 200,
    ariaLabel: `Total Sobol' indices of ${metric}`,
    ariaDescription: `${rows.map((r) => `${r.factor} ${fmt(r.total, 2)} [${fmt(r.low, 2)}, ${fmt(r.high, 2)}]`).join("; ")}${missing.length ? `; not finite: ${missing.join(", ")}` : ""}.`,
    x: { label: "Total index (bar, 90 % interval), first-order index (tick) →", domain: [lower, reach], grid: true },
    y: { label: null, domain: rows.map((r) => r.factor) },
    marks: [
      P.barX(rows, { x: "total", y: "factor", fill: FAN, fillOpacity: 0.75, ariaDescription: "total indices" }),
      P.ruleY(rows.filter((r) => Number.isFinite(r.low) && Number.isFinite(r.high)), { x1: "low", x2: "high", y: "factor", stroke: NOMINAL, strokeWidth: 1.5, ariaDescription: "90 % intervals" }),
      P.tickX(rows.filter((r) => Number.isFinite(r.first)), { x: "first", y: "factor", stroke: CONTACT, strokeWidth: 2.5, ariaDescription: "first-order indices" }),
      P.ruleX([0]),
      P.tip(rows, P.pointerY({ x: "total", y: "factor", channels: { "first order": (r) => fmt(r.first, 3), "90 % interval": (r) => `${fmt(r.low, 3)} … ${fmt(r.high, 3)}` } })),
    ],
  });
  const key = [
    { symbol: swatch(FAN, 0.75), label: "total index" },
    { symbol: stroke(NOMINAL), label: "its 90 % interval" },
    { symbol: keySymbol({ shape: "dot", fill: CONTACT, r: 3 }), label: "first-order index (tick)" },
  ];
  return h("div", {}, chartKey("Key of the tornado", key), chart);
}
