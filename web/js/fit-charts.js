// The charts of a calibration, drawn with Observable Plot (the global `Plot`): each fitted curve
// over its measurements, and the relative residual of every measured point.

import { colour, plot } from "./charts.js";
import { fmt } from "./dom.js";

const Plot = () => globalThis.Plot;

/** The colour scale of the experiments, `labels` in order. */
function colours(labels) {
  return { domain: labels, range: labels.map((_, i) => colour(i)), legend: labels.length > 1 };
}

/**
 * Drag torque against speed: per experiment its measurements (circles) and its fitted curve
 * (a line; the model at the measured speeds when no plotting grid was asked for).
 */
export function fitChart(experiments, labels, { width = 820, height = 400 } = {}) {
  const P = Plot();
  const measured = experiments.flatMap((e, k) => e.points.map((p) => ({ ...p, experiment: labels[k] })));
  const fitted = experiments.flatMap((e, k) =>
    (e.curve.length ? e.curve.map((c) => ({ speed_rpm: c.speed_rpm, torque_nm: c.torque_nm })) : e.points.map((p) => ({ speed_rpm: p.speed_rpm, torque_nm: p.model_nm }))).map((c) => ({ ...c, experiment: labels[k] })),
  );
  return plot({
    width,
    height,
    ariaLabel: "Fitted drag curves over the measurements",
    ariaDescription: experiments.map((e, k) => `${labels[k]}: ${e.points.length} measured points, RMS residual ${fmt(e.rms_residual_nm, 3)} N·m (${fmt(100 * e.rms_relative_residual, 3)} %).`).join(" "),
    x: { label: "Friction-plate speed [rpm] →", grid: true },
    y: { label: "↑ Drag torque [N·m]", grid: true, zero: true },
    color: colours(labels),
    marks: [
      P.ruleY([0]),
      P.line(fitted, { x: "speed_rpm", y: "torque_nm", stroke: "experiment", strokeWidth: 2, ariaDescription: "fitted curves" }),
      P.dot(measured, { x: "speed_rpm", y: "measured_nm", stroke: "experiment", r: 3, ariaDescription: "measurements" }),
      P.tip(measured, P.pointer({ x: "speed_rpm", y: "measured_nm", channels: { experiment: "experiment", "model [N·m]": "model_nm", "residual [%]": (p) => fmt(100 * p.relative_residual, 3) } })),
    ],
  });
}

/** The relative residual (model − measured)/measured of every measured point, in %. */
export function residualChart(experiments, labels, { width = 820, height = 220 } = {}) {
  const P = Plot();
  const rows = experiments.flatMap((e, k) => e.points.map((p) => ({ speed_rpm: p.speed_rpm, pct: 100 * p.relative_residual, weight: p.weight, experiment: labels[k] })));
  return plot({
    width,
    height,
    ariaLabel: "Relative residuals of the measured points",
    ariaDescription: experiments.map((e, k) => `${labels[k]}: RMS ${fmt(100 * e.rms_relative_residual, 3)} %`).join("; "),
    x: { label: "Friction-plate speed [rpm] →", grid: true },
    y: { label: "↑ (model − measured)/measured [%]", grid: true },
    color: colours(labels),
    marks: [
      P.ruleY([0]),
      P.dot(rows, { x: "speed_rpm", y: "pct", stroke: "experiment", fill: "experiment", fillOpacity: 0.4, r: 3, ariaDescription: "residuals" }),
      P.tip(rows, P.pointer({ x: "speed_rpm", y: "pct", channels: { experiment: "experiment", weight: "weight" } })),
    ],
  });
}
