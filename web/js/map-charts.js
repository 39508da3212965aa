// The charts of a drag map (docs/model.md §11), drawn with Observable Plot (the global `Plot`)
// from the map's data: the heat map of the total torque over speed × oil temperature for one
// supply flow, the contact region outlined on it, and the same slices as drag curves.

import { chartKey, colour, keySymbol, plot } from "./charts.js";
import { fmt, h } from "./dom.js";

const Plot = () => globalThis.Plot;

const CONTACT = "#d62728";

/**
 * The cell edges of a grid axis: midway between neighbours, the outer cells as wide as their
 * neighbour (a single value gets a cell of ±5 % of itself, at least ±1).
 */
function cellEdges(values) {
  if (values.length === 1) {
    const half = Math.max(1, Math.abs(values[0]) * 0.05);
    return [values[0] - half, values[0] + half];
  }
  const mids = values.slice(1).map((v, i) => (values[i] + v) / 2);
  return [values[0] - (mids[0] - values[0]), ...mids, values.at(-1) + (values.at(-1) - mids.at(-1))];
}

/**
 * The slices of flow `flowIndex`, in temperature order: slice `k = i_t · n_f + i_f`, with
 * n_f = 1 without a flow axis (the order the map's JSON states).
 */
export function slicesOfFlow(map, flowIndex) {
  const nf = map.supply_flows_l_min?.length || 1;
  return map.slices.filter((_, k) => k % nf === flowIndex);
}

/**
 * The heat map of the total drag torque over speed (x) and oil temperature (y) for the slices
 * of one flow: a cell per grid point, coloured on one scale for the whole map (`domain`), and
 * each slice's contact bands outlined in red over its row.
 */
export function heatMap(map, flowIndex, { domain, width = 820, height = 360 } = {}) {
  const P = Plot();
  const slices = slicesOfFlow(map, flowIndex);
  const temps = slices.map((s) => s.oil_temperature_c);
  const tEdges = cellEdges(temps);
  const cells = slices.flatMap((s, i) => {
    const sEdges = cellEdges(s.points.map((p) => p.speed_rpm));
    return s.points.map((p, j) => ({ ...p, temperature: s.oil_temperature_c, x1: sEdges[j], x2: sEdges[j + 1], y1: tEdges[i], y2: tEdges[i + 1] }));
  });
  const contact = slices.flatMap((s, i) => s.summary.contact_bands.map((b) => ({ ...b, temperature: s.oil_temperature_c, y1: tEdges[i], y2: tEdges[i + 1] })));
  const flow = slices[0]?.supply_flow_l_min;
  const chart = plot({
    width,
    height: Math.max(height, 70 + temps.length * 26),
    marginLeft: 60,
    ariaLabel: `Heat map of the total drag torque over speed and oil temperature${flow != null ? ` at ${fmt(flow)} L/min` : ""}`,
    ariaDescription: slices.map((s) => `${fmt(s.oil_temperature_c)} °C: T_s ${fmt(s.summary.peak_low_speed_torque_nm, 3)} N·m at ${fmt(s.summary.peak_low_speed_rpm)} rpm, ${s.summary.contact_bands.length} contact bands`).join("; "),
    x: { label: "Friction-plate speed [rpm] →", domain: [cellEdges(map.speeds_rpm)[0], cellEdges(map.speeds_rpm).at(-1)] },
    y: { label: "↑ Oil temperature [°C]", domain: [tEdges[0], tEdges.at(-1)], ticks: temps },
    color: { type: "linear", scheme: "viridis", domain, legend: true, label: "Total drag torque [N·m]" },
    marks: [
      P.rect(cells, { x1: "x1", x2: "x2", y1: "y1", y2: "y2", fill: "torque_total_nm", ariaDescription: "torque cells" }),
      P.rect(contact, { x1: "from_rpm", x2: "to_rpm", y1: "y1", y2: "y2", fill: "none", stroke: CONTACT, strokeWidth: 2, inset: 1, ariaDescription: "contact region" }),
      P.tip(
        cells,
        P.pointer({
          x: (c) => (c.x1 + c.x2) / 2,
          y: (c) => (c.y1 + c.y2) / 2,
          channels: {
            "speed [rpm]": "speed_rpm",
            "temperature [°C]": "temperature",
            "total [N·m]": (c) => fmt(c.torque_total_nm),
            "power loss [W]": (c) => fmt(c.power_loss_w),
            contact: (c) => (c.contact ? "yes" : "no"),
          },
          format: { x: false, y: false, fill: false },
        }),
      ),
    ],
  });
  const key = [{ symbol: keySymbol({ shape: "dot", stroke: CONTACT, strokeWidth: 2, r: 5 }), label: "outlined: contact bands (the plate touches)" }];
  return h("div", {}, chartKey("Key of the heat map", key), chart);
}

/** The slices of one flow as drag curves, one per temperature, their contact points marked. */
export function sliceCurves(map, flowIndex, { width = 820, height = 360 } = {}) {
  const P = Plot();
  const slices = slicesOfFlow(map, flowIndex);
  const labels = slices.map((s) => `${fmt(s.oil_temperature_c)} °C`);
  const rows = slices.flatMap((s, i) => s.points.map((p) => ({ ...p, slice: labels[i] })));
  const chart = plot({
    width,
    height,
    ariaLabel: "Drag curves of the map's slices",
    ariaDescription: slices.map((s, i) => `${labels[i]}: T_s ${fmt(s.summary.peak_low_speed_torque_nm, 3)} N·m, n_c ${fmt(s.summary.critical_rubbing_rpm)} rpm`).join("; "),
    x: { label: "Friction-plate speed [rpm] →", grid: true },
    y: { label: "↑ Total drag torque [N·m]", grid: true, zero: true },
    color: { domain: labels, range: labels.map((_, i) => colour(i)), legend: true },
    marks: [
      P.ruleY([0]),
      labels.map((l, i) => P.line(rows.filter((r) => r.slice === l), { x: "speed_rpm", y: "torque_total_nm", stroke: () => l, strokeWidth: 2, ariaDescription: `slice ${labels[i]}` })),
      P.dot(rows.filter((r) => r.contact), { x: "speed_rpm", y: "torque_total_nm", stroke: CONTACT, r: 3.5, strokeWidth: 1.5, ariaDescription: "points in contact" }),
      P.tip(rows, P.pointerX({ x: "speed_rpm", y: "torque_total_nm", channels: { slice: "slice", contact: (r) => (r.contact ? "yes" : "no") }, format: { stroke: false } })),
    ],
  });
  const key = [{ symbol: keySymbol({ shape: "dot", stroke: CONTACT, strokeWidth: 1.5, r: 3.5 }), label: "in contact" }];
  return h("div", {}, chartKey("Key of the slice curves", key), chart);
}
