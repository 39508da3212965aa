// The Sweep view: sweep the working design over a speed range or list, follow the job live,
// then the drag curve (several sweeps overlaid), the summary, the table of points and the CSV.

import * as api from "../api.js";
import { colour, componentKey, dragCurve, figure } from "../charts.js";
import { definitionList, download, fmt, h, replace, shortId, status, table } from "../dom.js";
import { SchemaForm } from "../form.js";
import { followWithProgress } from "../progress.js";
import { grooveSketch } from "../sketch.js";
import { onSweepRequest, onWorking, reportDesignErrors, working } from "../state.js";
import { clearSummary, errorSummary } from "./problems.js";

/** The speed fields of a sweep request (the API's defaults: 100…6000 rpm in 100 rpm steps). */
const SPEEDS_TREE = {
  kind: "group",
  key: "",
  children: [
    { kind: "number", key: "from_rpm", default: 100, description: "First speed of the range." },
    { kind: "number", key: "to_rpm", default: 6000, description: "Last speed of the range, included when on the grid." },
    { kind: "number", key: "step_rpm", default: 100, description: "Step of the range." },
    { kind: "numbers", key: "speeds_rpm", nullable: true, description: "Explicit speeds instead of a range (at most 10 000)." },
  ],
};

const LABELS = { from_rpm: "From", to_rpm: "To", step_rpm: "Step", speeds_rpm: "Speeds" };

/** How many speeds a range request gives (the grid from `from` in steps, `to` included when on it). */
export function rangeCount({ from_rpm = 100, to_rpm = 6000, step_rpm = 100 }) {
  if (!(step_rpm > 0) || to_rpm < from_rpm) return 0;
  return Math.floor((to_rpm - from_rpm) / step_rpm + 1e-9) + 1;
}

const POINT_COLUMNS = [
  { label: "speed [rpm]", value: (p) => fmt(p.speed_rpm, 6), numeric: true },
  { label: "total [N·m]", value: (p) => fmt(p.torque_total_nm), numeric: true },
  { label: "viscous [N·m]", value: (p) => fmt(p.torque_viscous_nm), numeric: true },
  { label: "collision [N·m]", value: (p) => fmt(p.torque_collision_nm), numeric: true },
  { label: "power loss [W]", value: (p) => fmt(p.power_loss_w), numeric: true },
  { label: "rupture radius [mm]", value: (p) => fmt(p.rupture_radius_mm), numeric: true },
  { label: "contact", value: (p) => (p.contact ? "yes" : "no") },
  { label: "rub solver", value: (p) => p.rub_solver },
];

function summaryFacts(s) {
  const bands = s.contact_bands.length ? s.contact_bands.map((b) => `${fmt(b.from_rpm)}–${fmt(b.to_rpm)}`).join(", ") + " rpm" : "none";
  return [
    ["T_s (low-speed peak)", `${fmt(s.peak_low_speed_torque_nm)} N·m at ${fmt(s.peak_low_speed_rpm)} rpm`],
    ["n_c (first contact)", s.critical_rubbing_rpm != null ? `${fmt(s.critical_rubbing_rpm)} rpm` : "none"],
    ["Sustained rubbing from", s.sustained_rubbing_rpm != null ? `${fmt(s.sustained_rubbing_rpm)} rpm` : "none"],
    ["Contact bands", bands],
    ["Torque at the highest speed", `${fmt(s.torque_at_max_speed_nm)} N·m`],
    ["Mean power loss", `${fmt(s.mean_power_loss_w)} W`],
    ["Contact area coefficient ψ", fmt(s.contact_area_coefficient)],
  ];
}

/**
 * Names the working design `w` in `line`, as every view that runs it does: its label, its id
 * while it is an unmodified stored design, and a link to edit it.
 */
export function showWorkingDesign(line, w) {
  replace(line, "Design: ", h("strong", {}, w.label ?? "none"), w.design_id ? [" (stored, ", h("code", {}, shortId(w.design_id)), ")"] : null, " · ", h("a", { href: "#/design" }, "edit it"));
}

/**
 * The speeds of a request, as a sweep takes them: a range or a list, with the count of speeds
 * they give. `name` names the radio group (and prefixes its ids), `countId` the count line.
 * `read()` is the request's speed fields, or null when a control does not read.
 */
export function speedPicker({ name, countId }) {
  const modeRange = h("input", { type: "radio", name, id: `${name}-range`, value: "range", checked: true });
  const modeList = h("input", { type: "radio", name, id: `${name}-list`, value: "list" });
  const form = new SchemaForm(SPEEDS_TREE, { labels: LABELS, hints: { speeds_rpm: "Comma-separated." } });
  const countLine = h("p", { class: "hint", "aria-live": "polite", id: countId });
  const element = h(
    "fieldset",
    { class: "group" },
    h("legend", {}, "Speeds"),
    h(
      "div",
      { class: "row", role: "radiogroup", "aria-label": "How the speeds are given" },
      h("span", { class: "checkbox" }, modeRange, h("label", { for: `${name}-range` }, "A range")),
      h("span", { class: "checkbox" }, modeList, h("label", { for: `${name}-list` }, "A list")),
    ),
    form.element,
    countLine,
  );
  function updateCount() {
    const v = form.peek();
    if (v === undefined) return;
    const n = modeList.checked ? (v.speeds_rpm ?? []).length : rangeCount(v);
    countLine.textContent = `${n} speed${n === 1 ? "" : "s"}.`;
  }
  function syncMode() {
    const list = modeList.checked;
    for (const key of ["from_rpm", "to_rpm", "step_rpm"]) form.fields.get(key).element.hidden = list;
    form.fields.get("speeds_rpm").element.hidden = !list;
    updateCount();
  }
  modeRange.addEventListener("change", syncMode);
  modeList.addEventListener("change", syncMode);
  form.onInput(updateCount);
  form.set({});
  syncMode();
  return {
    element,
    form,
    read() {
      const value = form.read();
      if (value === null) return null;
      if (modeList.checked) return { speeds_rpm: value.speeds_rpm ?? [] };
      const { speeds_rpm, ...range } = value;
      return range;
    },
  };
}

export function sweepView(section) {
  const heading = h("h2", { id: "h-sweep", tabindex: "-1" }, "Sweep");
  const designLine = h("p", { class: "design-line" });
  const sketchSlot = h("div", { class: "mini-sketch" });
  const picker = speedPicker({ name: "speed-mode", countId: "speed-count" });
  const speedsForm = picker.form;
  const summary = h("div", { class: "error-summary", hidden: true, tabindex: "-1" });
  const submit = h("button", { type: "submit", class: "primary", id: "run-sweep" }, "Run sweep");
  const progressSlot = h("div", { class: "progress-slot" });
  const form = h(
    "form",
    { id: "sweep-form", novalidate: true, "aria-labelledby": "h-sweep" },
    h("div", { class: "sweep-design" }, sketchSlot, designLine),
    picker.element,
    summary,
    h("div", { class: "toolbar" }, submit),
    progressSlot,
  );

  const components = { total: true, viscous: true, collision: true };
  const toggles = Object.keys(components).map((name) => {
    const id = `component-${name}`;
    return h("span", { class: "checkbox" }, h("input", { type: "checkbox", id, checked: true, onchange: (e) => { components[name] = e.target.checked; render(); } }), h("label", { for: id }, name));
  });
  const chartSlot = h("div", { class: "chart-slot", id: "drag-chart" });
  const overlaySlot = h("div", { id: "overlays" });
  const detailSlot = h("div", { id: "sweep-detail" });
  const addInput = h("input", { id: "add-sweep-id", type: "text", autocomplete: "off", spellcheck: "false", placeholder: "job id" });
  const addStatus = h("p", { class: "status", role: "status" });
  const results = h(
    "section",
    { class: "results", "aria-labelledby": "h-curve", hidden: true },
    h("h3", { id: "h-curve" }, "Drag curve"),
    h("fieldset", { class: "row inline" }, h("legend", {}, "Show"), toggles),
    chartSlot,
    h("h3", {}, "Sweeps"),
    overlaySlot,
    detailSlot,
  );
  replace(
    section,
    heading,
    h("p", { class: "lede" }, "Sweeps the working design and overlays the results to compare designs."),
    form,
    results,
    h(
      "form",
      { class: "toolbar add-sweep", novalidate: true, onsubmit: (e) => { e.preventDefault(); addById(addInput.value.trim()); } },
      h("label", { for: "add-sweep-id" }, "Add a finished sweep by its id"),
      addInput,
      h("button", { type: "submit" }, "Add"),
      addStatus,
    ),
  );

  /** The overlaid sweeps: `{id, label, colour, visible, data}`; `selected` is the one tabled. */
  const overlays = [];
  let selected = null;
  let colourIndex = 0;

  const speedsRequest = () => picker.read();

  function showDesign(w) {
    showWorkingDesign(designLine, w);
    replace(sketchSlot, w.complete ? grooveSketch(w.complete, { size: 96, label: "Groove sketch of the design to sweep" }) : "");
  }
  onWorking(showDesign);

  async function run(source, label, speeds) {
    clearSummary(summary);
    speedsForm.clearErrors();
    submit.disabled = true;
    try {
      const job = await api.submitSweep(source, speeds);
      const final = await followWithProgress(progressSlot, job, { title: `Sweep of ${label}` });
      if (final.state === "succeeded") await add(final.id, label);
    } catch (e) {
      if (e instanceof api.ProblemError) {
        const errors = e.fieldErrors;
        const designErrors = errors.filter((x) => x.field.startsWith("design"));
        speedsForm.showErrors(errors.filter((x) => !designErrors.includes(x)));
        if (designErrors.length) reportDesignErrors(designErrors);
        errorSummary(summary, e.problem, errors, (field) => {
          if (field.startsWith("design")) location.hash = "#/design";
          else speedsForm.fieldFor(field)?.focus();
        });
      } else {
        errorSummary(summary, { title: "The sweep could not be submitted", detail: e.message }, [], () => {});
      }
    } finally {
      submit.disabled = false;
    }
  }

  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    const speeds = speedsRequest();
    if (!speeds) return;
    const w = working();
    if (!w.design && !w.design_id) return;
    run(w.design_id ? { design_id: w.design_id } : { design: w.design }, w.label, speeds);
  });

  onSweepRequest((source, label) => {
    const speeds = speedsRequest();
    if (speeds) run(source, label, speeds);
  });

  async function add(id, label) {
    if (overlays.some((o) => o.id === id)) {
      selected = id;
      render();
      return;
    }
    const data = await api.sweep(id);
    overlays.push({ id, label: uniqueLabel(label ?? `sweep ${shortId(id)}`), colour: colour(colourIndex++), visible: true, data });
    selected = id;
    render();
  }

  function uniqueLabel(label) {
    let out = label;
    for (let i = 2; overlays.some((o) => o.label === out); i++) out = `${label} #${i}`;
    return out;
  }

  async function addById(id) {
    if (!id) return;
    try {
      await add(id, null);
      status(addStatus, "ok", `Added sweep ${shortId(id)}.`);
    } catch (e) {
      status(addStatus, "error", `Could not add ${id}: ${e.message}`);
    }
  }

  async function csv(o) {
    const file = await api.sweepCsv(o.id);
    download(file.text, file.filename);
  }

  function render() {
    results.hidden = overlays.length === 0;
    const shown = overlays.filter((o) => o.visible);
    const comps = Object.keys(components).filter((k) => components[k]);
    replace(
      chartSlot,
      shown.length && comps.length
        ? figure(
            dragCurve(shown.map((o) => ({ label: o.label, colour: o.colour, points: o.data.points, summary: o.data.summary })), {
              components: comps,
              width: Math.max(560, Math.min(1200, chartSlot.clientWidth || 900)),
            }),
            componentKey(comps),
          )
        : h("p", {}, "Nothing to draw: pick a sweep and a component."),
    );
    replace(
      overlaySlot,
      table(
        [
          {
            label: "Show",
            value: (o) => h("input", { type: "checkbox", checked: o.visible, "aria-label": `Show ${o.label}`, onchange: (e) => { o.visible = e.target.checked; render(); } }),
          },
          { label: "Sweep", value: (o) => h("span", {}, h("span", { class: "swatch", style: `background:${o.colour}`, "aria-hidden": "true" }), " ", o.label) },
          { label: "points", value: (o) => String(o.data.points.length), numeric: true },
          { label: "T_s [N·m]", value: (o) => fmt(o.data.summary.peak_low_speed_torque_nm), numeric: true },
          { label: "n_c [rpm]", value: (o) => fmt(o.data.summary.critical_rubbing_rpm), numeric: true },
          { label: "sustained [rpm]", value: (o) => fmt(o.data.summary.sustained_rubbing_rpm), numeric: true },
          {
            label: "Actions",
            value: (o) =>
              h(
                "span",
                { class: "actions" },
                h("button", { type: "button", "aria-pressed": String(o.id === selected), onclick: () => { selected = o.id; render(); } }, "Details"),
                h("button", { type: "button", onclick: () => csv(o).catch((e) => status(addStatus, "error", e.message)) }, "CSV"),
                h("button", { type: "button", onclick: () => { overlays.splice(overlays.indexOf(o), 1); if (selected === o.id) selected = overlays[0]?.id ?? null; render(); } }, "Remove"),
              ),
          },
        ],
        overlays,
        { caption: "Overlaid sweeps", rowAttrs: (o) => ({ "data-sweep": o.id }) },
      ),
    );
    // The shown sweeps (at most eight, the first as reference) through POST /v1/comparisons.
    const compared = shown.slice(0, 8);
    if (compared.length >= 2) {
      const compare = (format) =>
        api
          .compareSweeps(compared.map((c) => c.id), format)
          .then((f) => download(f.text, f.filename, format === "svg" ? "image/svg+xml" : "text/csv"))
          .catch((e) => status(addStatus, "error", `Could not compare: ${e.message}`));
      overlaySlot.append(
        h(
          "div",
          { class: "toolbar", id: "compare-sweeps" },
          h("span", {}, `Compare the ${compared.length} shown sweeps (POST /v1/comparisons, the first as reference):`),
          h("button", { type: "button", onclick: () => compare("csv") }, "Comparison CSV"),
          h("button", { type: "button", onclick: () => compare("svg") }, "Comparison SVG"),
        ),
      );
    }
    const o = overlays.find((x) => x.id === selected);
    replace(
      detailSlot,
      o
        ? [
            h("h3", { id: "h-points" }, `${o.label}: ${o.data.points.length} points`),
            definitionList(summaryFacts(o.data.summary)),
            h("div", { class: "toolbar" }, h("button", { type: "button", id: "download-csv", onclick: () => csv(o).catch((e) => status(addStatus, "error", e.message)) }, "Download CSV")),
            h("div", { class: "table-scroll", tabindex: "0", role: "region", "aria-labelledby": "h-points" }, table(POINT_COLUMNS, o.data.points, { caption: `Points of ${o.label}` })),
          ]
        : null,
    );
  }

  showDesign(working());

  return {
    ready: Promise.resolve(),
    show(id) {
      if (id) addById(id);
    },
  };
}
