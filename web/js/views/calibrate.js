// The Calibrate view: drag curves measured on one rig, each pasted or uploaded as CSV and paired
// with the design of the pack it was measured on; the coefficients to fit with their bounds;
// the job followed live; then the fitted curves over the measurements with their residuals,
// the fitted values ± standard error, the warnings, and the fit saved as a stored design.
// `#/calibrate/{id}` shows a finished calibration.

import * as api from "../api.js";
import { figure } from "../charts.js";
import { definitionList, download, fmt, h, replace, shortId, status, table, uid } from "../dom.js";
import { fitChart, residualChart } from "../fit-charts.js";
import { followWithProgress } from "../progress.js";
import { setWorking, working } from "../state.js";
import { clearSummary, errorSummary } from "./problems.js";

/** The test grid of the service's own tests: a quick look at a fit, ten times cheaper. */
const COARSE_MODEL = { radial_nodes: 51, strips: 12, revolutions: 10 };

/** The unit a parameter's name ends in, as the API's field names say it. */
function unitOf(name) {
  if (name.endsWith("_mrad")) return "mrad";
  if (name.endsWith("_deg")) return "°";
  return "";
}

/** The search settings of the body, empty meaning the API's default. */
const SETTINGS = [
  { key: "seed", label: "Seed", hint: "default 1" },
  { key: "global_samples", label: "Global-start samples", hint: "default 4 per parameter, at least 8; 0: the start only" },
  { key: "local_starts", label: "Local fits", hint: "default 2" },
  { key: "max_iterations", label: "Iterations per fit", hint: "default 30" },
  { key: "curve_points", label: "Points of each plotted curve", hint: "default 100" },
];

/** A number input that may stay empty (the API's default then). */
function optionalNumber(id, attrs = {}) {
  return h("input", { id, type: "number", step: "any", inputmode: "decimal", ...attrs });
}

function readNumber(input) {
  const v = input.value.trim();
  return v === "" ? undefined : Number(v);
}

export function calibrateView(section) {
  const heading = h("h2", { id: "h-calibrate", tabindex: "-1" }, "Calibrate");
  const experimentsSlot = h("div", { id: "calib-experiments", class: "calib-experiments" });
  const addButton = h("button", { type: "button", id: "calib-add" }, "Add a measured curve");
  const coarse = h("input", { type: "checkbox", id: "calib-coarse" });
  const parameterRows = h("tbody");
  const settingInputs = new Map(SETTINGS.map((s) => [s.key, optionalNumber(`calib-${s.key}`, { min: 0, step: 1 })]));
  const summary = h("div", { class: "error-summary", hidden: true, tabindex: "-1" });
  const submit = h("button", { type: "submit", class: "primary", id: "run-calibration" }, "Calibrate");
  const progressSlot = h("div", { class: "progress-slot" });
  const results = h("section", { class: "results", "aria-labelledby": "h-fit", hidden: true, id: "calib-results" });

  const form = h(
    "form",
    { id: "calibrate-form", novalidate: true, "aria-labelledby": "h-calibrate" },
    h(
      "fieldset",
      { class: "group" },
      h("legend", {}, "Measured curves"),
      h("p", { class: "hint" }, "One CSV per plate: speed_rpm, torque_nm and an optional weight per line, separated by commas, semicolons or tabs, with an optional header line. Torques in N·m of the whole pack, speeds in rpm of the friction plate."),
      experimentsSlot,
      h("div", { class: "toolbar" }, addButton),
    ),
    h(
      "fieldset",
      { class: "group" },
      h("legend", {}, "Coefficients to fit"),
      h("p", { class: "hint" }, "Empty bounds take the documented range, an empty start the first design's value."),
      h("table", { class: "calib-parameters" }, h("caption", {}, "Parameters, bounds and start"), h("thead", {}, h("tr", {}, ["Fit", "Lower", "Upper", "Start"].map((c) => h("th", { scope: "col" }, c)))), parameterRows),
    ),
    h(
      "fieldset",
      { class: "group" },
      h("legend", {}, "Search and numerics"),
      h(
        "div",
        { class: "field-grid" },
        SETTINGS.map((s) => h("div", { class: "field" }, h("label", { for: `calib-${s.key}` }, s.label), settingInputs.get(s.key), h("p", { class: "hint" }, s.hint))),
      ),
      h("p", { class: "checkbox" }, coarse, h("label", { for: "calib-coarse" }, `Coarse numerics for a quick look (${COARSE_MODEL.radial_nodes} radial nodes, ${COARSE_MODEL.strips} strips, ${COARSE_MODEL.revolutions} revolutions; a saved design keeps them)`)),
    ),
    summary,
    h("div", { class: "toolbar" }, submit),
    progressSlot,
  );
  replace(
    section,
    heading,
    h("p", { class: "lede" }, "Fits the model's coefficients (pumping, wobble, friction, contact angle, viscosity) to drag curves measured on one rig, and stores a design with the fitted values."),
    form,
    results,
  );

  let presets = [];
  const experiments = [];

  /** One measured curve: its design source and its CSV. */
  function addExperiment(preset = presets[0]?.name ?? "radial", csv = "") {
    const id = uid("calib-exp");
    const source = h(
      "select",
      { id: `${id}-source` },
      presets.map((p) => h("option", { value: `preset:${p.name}`, selected: p.name === preset }, `preset ${p.name}`)),
      h("option", { value: "working" }, "the working design"),
      h("option", { value: "stored" }, "a stored design (by id)"),
    );
    const storedId = h("input", { id: `${id}-design-id`, type: "text", autocomplete: "off", spellcheck: "false", hidden: true, "aria-label": "Stored design id", placeholder: "design id" });
    const text = h("textarea", { id: `${id}-csv`, rows: 8, spellcheck: "false", placeholder: "speed_rpm,torque_nm\n200,1.23\n400,1.87" });
    text.value = csv;
    const file = h("input", { id: `${id}-file`, type: "file", accept: ".csv,.tsv,.txt,text/csv,text/plain" });
    const remove = h("button", { type: "button" }, "Remove");
    const errorLine = h("p", { class: "error", hidden: true });
    const legend = h("legend", {});
    const card = h(
      "fieldset",
      { class: "calib-experiment" },
      legend,
      h("div", { class: "row" }, h("span", { class: "field" }, h("label", { for: source.id }, "Measured on"), source), storedId),
      h("label", { for: text.id }, "Measurements (CSV)"),
      text,
      h("div", { class: "toolbar" }, h("label", { for: file.id }, "or upload a file"), file, remove),
      errorLine,
    );
    const entry = { card, legend, source, storedId, text, errorLine };
    source.addEventListener("change", () => {
      storedId.hidden = source.value !== "stored";
    });
    file.addEventListener("change", async () => {
      const f = file.files?.[0];
      if (f) text.value = await f.text();
    });
    remove.addEventListener("click", () => {
      experiments.splice(experiments.indexOf(entry), 1);
      card.remove();
      relabel();
    });
    experiments.push(entry);
    experimentsSlot.append(card);
    relabel();
    return entry;
  }

  function relabel() {
    experiments.forEach((e, k) => {
      e.legend.textContent = `Curve ${k + 1} (experiments[${k}])`;
    });
  }
  addButton.addEventListener("click", () => addExperiment().text.focus());

  /** The rows of the parameters table: `{name, fit, lower, upper, start}` inputs. */
  const parameterInputs = [];
  function drawParameters(names) {
    for (const name of names) {
      const unit = unitOf(name);
      const fit = h("input", { type: "checkbox", id: `calib-fit-${name}`, checked: name === "pump_coefficient" || name === "wobble_mrad" });
      const bound = (what) => optionalNumber(`calib-${what}-${name}`, { "aria-label": `${what} of ${name}${unit ? ` [${unit}]` : ""}`, placeholder: "default" });
      const row = { name, fit, lower: bound("lower"), upper: bound("upper"), start: bound("start") };
      parameterInputs.push(row);
      parameterRows.append(
        h(
          "tr",
          { "data-parameter": name },
          h("td", {}, h("span", { class: "checkbox" }, fit, h("label", { for: fit.id }, h("code", {}, name), unit ? ` [${unit}]` : ""))),
          h("td", {}, row.lower),
          h("td", {}, row.upper),
          h("td", {}, row.start),
        ),
      );
    }
  }

  /** The experiment's design source in the body's terms. */
  function sourceOf(e) {
    const v = e.source.value;
    const model = coarse.checked ? { model: COARSE_MODEL } : null;
    if (v.startsWith("preset:")) return { preset: v.slice(7), ...(model ? { design: model } : {}) };
    if (v === "stored") return { design_id: e.storedId.value.trim(), ...(model ? { design: model } : {}) };
    const w = working();
    if (w.design_id) return { design_id: w.design_id, ...(model ? { design: model } : {}) };
    return { design: { ...(w.design ?? {}), ...(model ? { model: { ...(w.design?.model ?? {}), ...COARSE_MODEL } } : {}) } };
  }

  function body() {
    const parameters = {};
    for (const p of parameterInputs) {
      if (!p.fit.checked) continue;
      const bounds = {};
      for (const key of ["lower", "upper", "start"]) {
        const v = readNumber(p[key]);
        if (v !== undefined) bounds[key] = v;
      }
      parameters[p.name] = bounds;
    }
    const out = { experiments: experiments.map((e) => ({ ...sourceOf(e), measurements_csv: e.text.value })), parameters };
    for (const [key, input] of settingInputs) {
      const v = readNumber(input);
      if (v !== undefined) out[key] = v;
    }
    return out;
  }

  /** Shows each field error beside its experiment's card, or at its parameter's row. */
  function showErrors(errors) {
    for (const e of experiments) e.errorLine.hidden = true;
    for (const err of errors) {
      const m = /^experiments\[(\d+)\]/.exec(err.field);
      const e = m ? experiments[Number(m[1])] : null;
      if (!e) continue;
      e.errorLine.hidden = false;
      e.errorLine.textContent = `${err.field}: ${err.message}`;
    }
  }

  function focusField(field) {
    const m = /^experiments\[(\d+)\]/.exec(field);
    if (m) return experiments[Number(m[1])]?.text.focus();
    const p = /^parameters\.(\w+)(?:\.(lower|upper|start))?/.exec(field);
    if (p) return (parameterInputs.find((r) => r.name === p[1])?.[p[2] ?? "fit"] ?? null)?.focus();
    settingInputs.get(field)?.focus();
  }

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    clearSummary(summary);
    showErrors([]);
    submit.disabled = true;
    try {
      const job = await api.submitCalibration(body());
      const final = await followWithProgress(progressSlot, job, { title: "Calibration" });
      if (final.state === "succeeded") {
        history.replaceState(null, "", `#/calibrate/${final.id}`);
        await showResult(final.id);
      }
    } catch (e) {
      if (e instanceof api.ProblemError) {
        showErrors(e.fieldErrors);
        errorSummary(summary, e.problem, e.fieldErrors, focusField);
        summary.focus();
      } else {
        errorSummary(summary, { title: "The calibration could not be submitted", detail: e.message }, [], () => {});
      }
    } finally {
      submit.disabled = false;
    }
  });

  /** How an experiment is named in the results: its preset or stored design, else its place. */
  function labelOf(fit, k) {
    if (fit.preset) return `${k}: ${fit.preset}`;
    if (fit.design_id) return `${k}: design ${shortId(fit.design_id)}`;
    return `${k}: experiment ${k}`;
  }

  async function showResult(id) {
    const view = await api.calibration(id);
    const labels = view.experiments.map(labelOf);
    const width = Math.max(560, Math.min(1100, section.clientWidth || 900));
    const saveStatus = h("p", { class: "status", role: "status", id: "calib-save-status" });
    const saveExperiment = h("select", { id: "calib-save-experiment" }, labels.map((l, k) => h("option", { value: k }, l)));
    const saveName = h("input", { id: "calib-save-name", type: "text", autocomplete: "off", maxlength: 200, placeholder: `calibration ${shortId(id)}` });
    const saveButton = h("button", { type: "button", class: "primary", id: "calib-save" }, "Save as design");
    saveButton.addEventListener("click", async () => {
      saveButton.disabled = true;
      try {
        const stored = await api.saveCalibratedDesign(id, { experiment: Number(saveExperiment.value), name: saveName.value.trim() });
        setWorking({ label: stored.name ?? `design ${shortId(stored.id)}`, design: stored.design, complete: stored.design, design_id: stored.id, from: "calibrate" });
        status(saveStatus, "ok", "Saved as design ", h("code", { "data-design-id": stored.id }, stored.id), "; it is now the working design: ", h("a", { href: "#/sweep" }, "sweep it"), " or ", h("a", { href: "#/design" }, "look at it"), ".");
      } catch (e) {
        status(saveStatus, "error", `Could not save the design: ${e.message}`);
      } finally {
        saveButton.disabled = false;
      }
    });
    const artefact = (format) => api.calibrationFit(id, format).then((f) => download(f.text, f.filename, format === "svg" ? "image/svg+xml" : "text/csv"));
    const downloadStatus = h("p", { class: "status", role: "status" });
    const fail = (e) => status(downloadStatus, "error", e.message);
    replace(
      results,
      h("h3", { id: "h-fit" }, `Fit of calibration `, h("code", {}, shortId(id))),
      figure(fitChart(view.experiments, labels, { width }), "Circles: measurements; lines: the model at the fitted coefficients."),
      figure(residualChart(view.experiments, labels, { width, height: 220 }), "The relative residual (model − measured)/measured of every measured point."),
      h("h3", {}, "Fitted coefficients"),
      table(
        [
          { label: "Parameter", value: (p) => h("code", {}, p.name) },
          { label: "Value ± standard error", value: (p) => `${fmt(p.value)} ± ${p.standard_error == null ? "–" : fmt(p.standard_error, 2)}${unitOf(p.name) ? ` ${unitOf(p.name)}` : ""}`, numeric: true },
          { label: "Bounds", value: (p) => `${fmt(p.lower)} … ${fmt(p.upper)}`, numeric: true },
          { label: "Start", value: (p) => fmt(p.start), numeric: true },
          { label: "Identifiable", value: (p) => (p.identifiable ? "yes" : "no") },
        ],
        view.parameters,
        { caption: "Fitted values, linearised standard errors", rowAttrs: (p) => ({ "data-parameter": p.name }) },
      ),
      h("h3", {}, "Warnings"),
      view.warnings.length
        ? h("ul", { class: "calib-warnings", id: "calib-warnings" }, view.warnings.map((w) => h("li", { "data-kind": w.kind }, h("strong", {}, w.kind.replaceAll("_", " ")), `: ${w.message}`)))
        : h("p", { id: "calib-warnings" }, "None."),
      definitionList([
        ["Converged", view.convergence.converged ? `yes (${view.convergence.termination})` : `no (${view.convergence.termination})`],
        ["Residual RMS", view.experiments.map((e, k) => `${labels[k]} ${fmt(e.rms_residual_nm, 3)} N·m (${fmt(100 * e.rms_relative_residual, 3)} %)`).join("; ")],
        ["Points, degrees of freedom", `${view.residuals.points}, ${view.residuals.degrees_of_freedom}`],
        ["Engine evaluations", `${view.engine_evaluations} (${view.engine_rubbing_evaluations} rubbing)`],
      ]),
      h(
        "div",
        { class: "toolbar" },
        h("button", { type: "button", onclick: () => artefact("csv").catch(fail) }, "Download fit.csv"),
        h("button", { type: "button", onclick: () => artefact("svg").catch(fail) }, "Download fit.svg"),
      ),
      downloadStatus,
      h("h3", {}, "Save as design"),
      h(
        "div",
        { class: "save-row" },
        h("label", { for: saveExperiment.id }, "Design of"),
        saveExperiment,
        h("label", { for: saveName.id }, "Name"),
        saveName,
        saveButton,
        h("p", { class: "hint" }, "Stores that experiment's design with the fitted coefficients written in; sweeps and optimisations then start from it."),
        saveStatus,
      ),
    );
    results.hidden = false;
  }

  const ready = Promise.all([api.presets(), api.calibrationParameters()]).then(([p, names]) => {
    presets = p;
    drawParameters(names);
    addExperiment(presets.find((x) => x.name === "radial")?.name);
  });

  return {
    ready,
    async show(id) {
      await ready;
      if (!id) return;
      try {
        await showResult(id);
      } catch (e) {
        results.hidden = false;
        replace(results, h("p", { class: "status status-error", role: "alert" }, `Could not show calibration ${id}: ${e.message}`));
      }
    },
  };
}
