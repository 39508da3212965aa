// The Map view (docs/model.md §11): a drag map of the working design over speed × oil
// temperature (× supply flow), for system simulation. The request (speeds as a sweep's, the
// temperatures, optionally the flows), the job's progress, then the map: per flow a heat map of
// the total torque with the contact region outlined, the same slices as curves, each slice's
// summary, and the exports (the long-form CSV, the Modelica table text, the FMU).

import * as api from "../api.js";
import { figure } from "../charts.js";
import { fmt, h, replace, shortId, status, table } from "../dom.js";
import { SchemaForm } from "../form.js";
import { heatMap, sliceCurves, slicesOfFlow } from "../map-charts.js";
import { downloadList } from "../downloads.js";
import { followWithProgress } from "../progress.js";
import { onWorking, reportDesignErrors, working } from "../state.js";
import { clearSummary, errorSummary } from "./problems.js";
import { showWorkingDesign, speedPicker } from "./sweep.js";

/** The map's own axes (the speeds are a sweep's). */
const AXES_TREE = {
  kind: "group",
  key: "",
  children: [
    { kind: "numbers", key: "oil_temperatures_c", description: "Oil temperatures of the map, strictly increasing, at least one." },
    { kind: "numbers", key: "supply_flows_l_min", description: "Supply flows of a third axis, strictly increasing; empty: the design's own flow, no flow axis." },
  ],
};

/** The exports: `[links key, label, file name, binary]` (the FMU is bytes). */
const EXPORTS = [
  ["map_csv", "Map (CSV)", "map.csv", false],
  ["modelica_txt", "Modelica tables (text)", "modelica.txt", false],
  ["drag_fmu", "FMU (FMI 2.0, Linux x86_64)", "drag.fmu", true],
];

/** Links to a map's exports. */
function downloads(map, statusLine) {
  const files = EXPORTS.map(([key, label, file, binary]) => [map.links[key], label, file, binary]);
  return downloadList("map-downloads", `map-${map.map_id}`, files, statusLine);
}

/** Every slice's sweep summary, one row each. */
function slicesTable(map) {
  return table(
    [
      { label: "oil [°C]", value: (s) => fmt(s.oil_temperature_c), numeric: true },
      { label: "flow [L/min]", value: (s) => fmt(s.supply_flow_l_min), numeric: true },
      { label: "T_s [N·m]", value: (s) => fmt(s.summary.peak_low_speed_torque_nm), numeric: true },
      { label: "at [rpm]", value: (s) => fmt(s.summary.peak_low_speed_rpm), numeric: true },
      { label: "n_c [rpm]", value: (s) => fmt(s.summary.critical_rubbing_rpm), numeric: true },
      { label: "sustained [rpm]", value: (s) => fmt(s.summary.sustained_rubbing_rpm), numeric: true },
      { label: "contact bands [rpm]", value: (s) => (s.summary.contact_bands.length ? s.summary.contact_bands.map((b) => `${fmt(b.from_rpm)}–${fmt(b.to_rpm)}`).join(", ") : "none") },
      { label: "mean power loss [W]", value: (s) => fmt(s.summary.mean_power_loss_w), numeric: true },
    ],
    map.slices,
    { caption: "Slices (temperature outer, flow inner)", rowAttrs: (s, k) => ({ "data-slice": k }) },
  );
}

export function mapView(section) {
  const heading = h("h2", { id: "h-map", tabindex: "-1" }, "Drag map");
  const designLine = h("p", { class: "design-line" });
  const picker = speedPicker({ name: "map-speed-mode", countId: "map-speed-count" });
  const axesForm = new SchemaForm(AXES_TREE, { labels: { oil_temperatures_c: "Oil temperatures", supply_flows_l_min: "Supply flows" } });
  axesForm.set({ oil_temperatures_c: [20, 40, 60, 80] });
  const summary = h("div", { class: "error-summary", hidden: true, tabindex: "-1" });
  const submit = h("button", { type: "submit", class: "primary", id: "run-map" }, "Run map");
  const progressSlot = h("div", { class: "progress-slot" });
  const slicesLine = h("p", { class: "hint", id: "map-slices", "aria-live": "polite" });
  const form = h(
    "form",
    { id: "map-form", novalidate: true, "aria-labelledby": "h-map" },
    designLine,
    picker.element,
    h("fieldset", { class: "group" }, h("legend", {}, "Temperatures and flows"), axesForm.element),
    summary,
    h("div", { class: "toolbar" }, submit),
    progressSlot,
    slicesLine,
  );
  const loadStatus = h("p", { class: "status", role: "status" });
  const results = h("section", { class: "results", id: "map-results", "aria-labelledby": "h-map-result", hidden: true });
  replace(
    section,
    heading,
    h("p", { class: "lede" }, "The drag torque of the working design over speed and oil temperature (and supply flow) in one job, as the table a system-simulation model reads: CSV, Modelica tables, an FMU."),
    form,
    loadStatus,
    results,
  );

  let shown = null;

  onWorking((w) => showWorkingDesign(designLine, w));
  showWorkingDesign(designLine, working());

  /**
   * The slices done, as the running job reports them. The finished count is the stored map's
   * own (see showResults): a finished job's progress has no counts, and a map that ends before
   * the first event shows no running count at all.
   */
  function showSlices(job) {
    const p = api.progressCount(job.progress, "slice");
    if (p.done !== null) slicesLine.textContent = `${p.done} of ${p.of} slices done.`;
  }

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    clearSummary(summary);
    picker.form.clearErrors();
    axesForm.clearErrors();
    const speeds = picker.read();
    const axes = axesForm.read();
    if (!speeds || !axes) return;
    const w = working();
    if (!w.design && !w.design_id) return;
    submit.disabled = true;
    slicesLine.textContent = "";
    try {
      const source = w.design_id ? { design_id: w.design_id } : { design: w.design };
      const job = await api.submitMap(source, { ...speeds, ...axes });
      const final = await followWithProgress(progressSlot, job, { title: `Map of ${w.label}`, onEvent: showSlices });
      if (final.state === "succeeded") location.hash = `#/map/${final.id}`;
    } catch (e) {
      if (e instanceof api.ProblemError) {
        const designErrors = e.fieldErrors.filter((x) => x.field.startsWith("design"));
        const rest = picker.form.showErrors(e.fieldErrors.filter((x) => !designErrors.includes(x)));
        axesForm.showErrors(rest);
        if (designErrors.length) reportDesignErrors(designErrors);
        errorSummary(summary, e.problem, e.fieldErrors, (field) => {
          if (field.startsWith("design")) location.hash = "#/design";
          else (picker.form.fieldFor(field) ?? axesForm.fieldFor(field))?.focus();
        });
      } else {
        errorSummary(summary, { title: "The map could not be submitted", detail: e.message }, [], () => {});
      }
    } finally {
      submit.disabled = false;
    }
  });

  function render(map) {
    const statusLine = h("p", { class: "status", role: "status" });
    const flows = map.supply_flows_l_min ?? null;
    const flowSelect = flows ? h("select", { id: "map-flow" }, flows.map((f, i) => h("option", { value: i }, `${fmt(f)} L/min`))) : null;
    const heatSlot = h("div", { class: "chart-slot", id: "map-heat" });
    const curvesSlot = h("div", { class: "chart-slot", id: "map-curves" });
    // One colour scale for every flow, so that two flows' maps read alike.
    const torques = map.slices.flatMap((s) => s.points.map((p) => p.torque_total_nm)).filter(Number.isFinite);
    const domain = [Math.min(0, ...torques), Math.max(...torques)];
    const width = () => Math.max(560, Math.min(1200, results.clientWidth || 900));
    const draw = () => {
      const i = flowSelect ? Number(flowSelect.value) : 0;
      const flow = slicesOfFlow(map, i)[0]?.supply_flow_l_min;
      const at = flow != null ? ` at ${fmt(flow)} L/min` : "";
      replace(heatSlot, figure(heatMap(map, i, { domain, width: width() }), `Total drag torque over speed × oil temperature${at}; the contact bands outlined.`));
      replace(curvesSlot, figure(sliceCurves(map, i, { width: width() }), `The slices${at} as drag curves.`));
    };
    flowSelect?.addEventListener("change", draw);
    replace(
      results,
      h("h3", { id: "h-map-result" }, `Map ${shortId(map.map_id)}: ${map.speeds_rpm.length} speeds × ${map.oil_temperatures_c.length} temperatures${flows ? ` × ${flows.length} flows` : ""}`),
      downloads(map, statusLine),
      statusLine,
      flowSelect ? h("p", { class: "row" }, h("label", { for: "map-flow" }, "Supply flow"), flowSelect) : null,
      heatSlot,
      curvesSlot,
      h("div", { class: "table-scroll", tabindex: "0", role: "region", "aria-label": "Slices of the map" }, slicesTable(map)),
    );
    results.hidden = false;
    draw();
  }

  async function showResults(id) {
    if (shown === id) return;
    shown = id;
    status(loadStatus, "info", `Loading map ${shortId(id)}…`);
    try {
      const map = await api.map(id);
      if (shown !== id) return;
      render(map);
      slicesLine.textContent = `${map.slices.length} of ${map.slices.length} slices done.`;
      status(loadStatus, "ok", `Map ${shortId(id)}.`);
    } catch (e) {
      shown = null;
      status(loadStatus, "error", `Could not load map ${id}: ${e.message}`);
    }
  }

  return {
    ready: Promise.resolve(),
    show(id) {
      if (id) showResults(id);
    },
  };
}
