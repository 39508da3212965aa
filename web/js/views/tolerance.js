// The Tolerance view (docs/model.md §10): a study of the working design under tolerances and
// uncertain coefficients. The request (speeds as a sweep's; the inputs that vary, each with a
// distribution; samples, method, seed, sensitivity), the sweeps done as the job reports them,
// then the result: each metric's statistics with their 90 % intervals and P(no rubbing), the fan
// chart of the curve around the nominal one, P_contact(n), the tornado of total Sobol' indices
// when sensitivity was run, and the downloads (samples table, the service's SVGs).

import * as api from "../api.js";
import { figure } from "../charts.js";
import { definitionList, fmt, h, replace, shortId, status, table } from "../dom.js";
import { SchemaForm, labelOf, unitOf } from "../form.js";
import { downloadList } from "../downloads.js";
import { followWithProgress } from "../progress.js";
import { contactChart, fanChart, tornadoChart } from "../tolerance-charts.js";
import { onWorking, reportDesignErrors, working } from "../state.js";
import { clearSummary, errorSummary } from "./problems.js";
import { showWorkingDesign, speedPicker } from "./sweep.js";

/** The request fields this view draws itself (the design source, the speeds, the inputs, the sensitivity switch). */
const OWN_FIELDS = ["design", "design_id", "preset", "from_rpm", "to_rpm", "step_rpm", "speeds_rpm", "inputs", "sensitivity"];

/** The metrics as people read them; the unit comes from the name's suffix. */
const METRIC_LABELS = {
  peak_low_speed_torque_nm: "T_s (low-speed peak)",
  peak_low_speed_rpm: "speed of T_s",
  torque_at_max_speed_nm: "torque at the top speed",
  mean_power_loss_w: "mean power loss",
  critical_rubbing_rpm: "n_c (first contact)",
  sustained_rubbing_rpm: "sustained rubbing from",
};

const metricLabel = (m) => METRIC_LABELS[m] ?? labelOf(m);

/** The metrics of an answer (its objects are keyed alphabetically) in the order above, T_s first; any other after them. */
function inOrder(metrics) {
  const known = Object.keys(METRIC_LABELS);
  const rank = (m) => (known.includes(m) ? known.indexOf(m) : known.length);
  return [...metrics].sort((a, b) => rank(a) - rank(b));
}
const metricUnit = (m) => (m.endsWith("_w") ? "W" : unitOf(m));

/** A rubbing speed's statistic that is not finite is +∞ (a sample that never rubs); any other is missing. */
function statText(metric, x) {
  if (x === null || x === undefined) return metric.endsWith("rubbing_rpm") ? "∞" : "–";
  return fmt(x);
}

/** A value with its 90 % interval: "12.3 [12.1, 12.6]". */
function withInterval(metric, x, ci) {
  if (!ci) return statText(metric, x);
  return `${statText(metric, x)} [${statText(metric, ci.low)}, ${statText(metric, ci.high)}]`;
}

/** An input's distribution in words: "uniform 0.18 … 0.22". */
function distributionText(d) {
  const { distribution, ...params } = d;
  return `${distribution} ${Object.entries(params).filter(([, v]) => v !== null && v !== undefined).map(([k, v]) => `${k} ${fmt(v)}`).join(", ")}`;
}

/** The starting values of the form's inputs: the README's worked example (±0.02 mm per gap, 6–10 mrad, 35–45 °C). */
const EXAMPLE = {
  "geometry.clearances_mm": { distribution: "uniform", low: 0.18, high: 0.22 },
  "dynamics.wobble_mrad": { distribution: "uniform", low: 6, high: 10 },
  "oil.temperature_c": { distribution: "uniform", low: 35, high: 45 },
};

/**
 * One input of the study: whether it varies, its distribution and that distribution's
 * parameters (a parameter left empty is left out: a missing mean or median is the design's own
 * value). Errors the API names under `inputs.<path>` are shown beside it.
 */
function inputRow(path, kinds) {
  const slug = path.replace(/[^a-z0-9]+/g, "-");
  const unit = unitOf(path.split(".").pop());
  const vary = h("input", { type: "checkbox", id: `tol-${slug}-vary` });
  const select = h("select", { id: `tol-${slug}-distribution`, "aria-label": `Distribution of ${path}` }, kinds.map((k) => h("option", { value: k.name }, k.name)));
  const params = h("div", { class: "field-grid tol-params" });
  const error = h("p", { class: "error", hidden: true, id: `tol-${slug}-error` });
  const values = new Map();
  const inputs = new Map();
  const element = h(
    "fieldset",
    { class: "group tol-input", "data-input": path },
    h("legend", {}, h("code", {}, path), unit ? h("span", { class: "unit" }, ` [${unit}]`) : null),
    h("div", { class: "row" }, h("span", { class: "checkbox" }, vary, h("label", { for: vary.id }, "Varies")), select),
    params,
    error,
  );
  function draw() {
    for (const [key, input] of inputs) values.set(key, input.value);
    inputs.clear();
    const kind = kinds.find((k) => k.name === select.value);
    replace(
      params,
      kind.parameters.map((p) => {
        const id = `tol-${slug}-${p.key}`;
        const input = h("input", { type: "number", step: "any", inputmode: "decimal", id, "data-param": p.key, disabled: !vary.checked, "aria-describedby": error.id });
        input.value = values.get(p.key) ?? "";
        inputs.set(p.key, input);
        const paramUnit = p.key === "sigma_log" ? "" : unit;
        return h(
          "div",
          { class: "field", "data-path": `inputs.${path}.${p.key}` },
          h("label", { for: id }, p.key, paramUnit ? h("span", { class: "unit" }, ` [${paramUnit}]`) : null),
          input,
          p.required ? null : h("p", { class: "hint" }, "Empty: the design's value."),
        );
      }),
    );
  }
  function sync() {
    select.disabled = !vary.checked;
    for (const input of inputs.values()) input.disabled = !vary.checked;
    params.hidden = !vary.checked;
  }
  select.addEventListener("change", draw);
  vary.addEventListener("change", sync);
  draw();
  sync();
  return {
    path,
    element,
    set(d) {
      vary.checked = Boolean(d);
      if (d) {
        select.value = d.distribution;
        for (const [k, v] of Object.entries(d)) if (k !== "distribution") values.set(k, String(v));
        inputs.clear();
      }
      draw();
      sync();
    },
    /** The distribution as the request states it, or undefined when the input does not vary. */
    read() {
      if (!vary.checked) return undefined;
      const out = { distribution: select.value };
      for (const [key, input] of inputs) if (input.value !== "") out[key] = Number(input.value);
      return out;
    },
    clearErrors() {
      error.hidden = true;
      error.replaceChildren();
      for (const input of inputs.values()) input.removeAttribute("aria-invalid");
      element.classList.remove("invalid");
    },
    /** Shows an error whose field is `inputs.<path>[.<parameter>]`. */
    showError(field, message) {
      const rest = field.slice(`inputs.${path}`.length).replace(/^\./, "");
      inputs.get(rest)?.setAttribute("aria-invalid", "true");
      element.classList.add("invalid");
      error.hidden = false;
      error.append(h("span", {}, `${rest ? `${rest}: ` : ""}${message} `));
    },
    /** Focuses the control an error's `field` names (a parameter's input), else the row's first control. */
    focus(field = "") {
      const named = inputs.get(field.slice(`inputs.${path}.`.length));
      (vary.checked ? named ?? [...inputs.values()][0] ?? select : vary).focus();
    },
  };
}

/**
 * Links to a study's artefacts: the samples table and the service's SVGs (the tornado of the
 * metric shown). A click fetches the file with the bearer token, as every download here does.
 */
function downloads(study, metric, statusLine) {
  const links = study.links;
  const files = [
    [links.samples_csv, "Samples (CSV)", "samples.csv"],
    [links.fan_svg, "Fan chart (SVG)", "fan.svg"],
    [links.contact_svg, "P_contact(n) (SVG)", "contact.svg"],
    metric ? [api.tornadoPath(links, metric), `Tornado of ${metric} (SVG)`, `tornado-${metric}.svg`] : null,
  ].filter((f) => f && f[0]);
  return downloadList("tolerance-downloads", `tolerance-study-${study.id}`, files, statusLine);
}

/** The statistics table: per metric the nominal value, mean, sd, quantiles with intervals, range and P(no rubbing). */
function statisticsTable(study) {
  const metrics = inOrder(Object.keys(study.statistics));
  const nominal = study.nominal.summary;
  return table(
    [
      { label: "Metric", value: (m) => h("span", { "data-metric": m }, metricLabel(m), metricUnit(m) ? ` [${metricUnit(m)}]` : "") },
      { label: "nominal", value: (m) => statText(m, nominal[m]), numeric: true },
      { label: "mean [90 % CI]", value: (m) => withInterval(m, study.statistics[m].mean, study.statistics[m].mean_ci), numeric: true },
      { label: "sd", value: (m) => statText(m, study.statistics[m].sd), numeric: true },
      { label: "min", value: (m) => statText(m, study.statistics[m].min), numeric: true },
      { label: "p05 [90 % CI]", value: (m) => withInterval(m, study.statistics[m].p05, study.statistics[m].p05_ci), numeric: true },
      { label: "p25", value: (m) => statText(m, study.statistics[m].p25), numeric: true },
      { label: "p50 [90 % CI]", value: (m) => withInterval(m, study.statistics[m].p50, study.statistics[m].p50_ci), numeric: true },
      { label: "p75", value: (m) => statText(m, study.statistics[m].p75), numeric: true },
      { label: "p95 [90 % CI]", value: (m) => withInterval(m, study.statistics[m].p95, study.statistics[m].p95_ci), numeric: true },
      { label: "max", value: (m) => statText(m, study.statistics[m].max), numeric: true },
      { label: "P(no rubbing)", value: (m) => (study.statistics[m].no_rubbing_probability == null ? "" : fmt(study.statistics[m].no_rubbing_probability, 3)), numeric: true },
    ],
    metrics,
    { caption: `Metrics over ${study.samples} samples (∞: a sample that does not rub up to the top speed)`, rowAttrs: (m) => ({ "data-metric": m }) },
  );
}

/** The Sobol' indices of one metric as a table, largest total first. */
function indicesTable(indices, metric) {
  const rows = Object.entries(indices).sort((a, b) => (b[1].total ?? -Infinity) - (a[1].total ?? -Infinity));
  const ci = (c) => (c ? `[${fmt(c.low, 3)}, ${fmt(c.high, 3)}]` : "");
  return table(
    [
      { label: "Factor", value: ([f]) => h("code", {}, f) },
      { label: "first order", value: ([, v]) => fmt(v.first_order, 3), numeric: true },
      { label: "90 % CI", value: ([, v]) => ci(v.first_order_ci), numeric: true },
      { label: "total", value: ([, v]) => fmt(v.total, 3), numeric: true },
      { label: "90 % CI", value: ([, v]) => ci(v.total_ci), numeric: true },
    ],
    rows,
    { caption: `Sobol' indices of ${metric}`, rowAttrs: ([f]) => ({ "data-factor": f }) },
  );
}

export function toleranceView(section) {
  const heading = h("h2", { id: "h-tolerance", tabindex: "-1" }, "Tolerance study");
  const designLine = h("p", { class: "design-line" });
  const picker = speedPicker({ name: "tol-speed-mode", countId: "tol-speed-count" });
  const inputsSlot = h("div", { class: "tol-inputs" });
  const settingsSlot = h("div", {});
  const sensitivity = h("input", { type: "checkbox", id: "tol-sensitivity" });
  const summary = h("div", { class: "error-summary", hidden: true, tabindex: "-1" });
  const submit = h("button", { type: "submit", class: "primary", id: "run-tolerance" }, "Run study");
  const progressSlot = h("div", { class: "progress-slot" });
  const sweepsLine = h("p", { class: "hint", id: "tolerance-sweeps", "aria-live": "polite" });
  const form = h(
    "form",
    { id: "tolerance-form", novalidate: true, "aria-labelledby": "h-tolerance" },
    designLine,
    picker.element,
    h("fieldset", { class: "group" }, h("legend", {}, "Inputs that vary"), h("p", { class: "hint" }, "Each around the design's own value; at least one. A distribution reaching outside the input's valid range is refused."), inputsSlot),
    h(
      "fieldset",
      { class: "group" },
      h("legend", {}, "Sampling"),
      settingsSlot,
      h("p", { class: "checkbox" }, sensitivity, h("label", { for: "tol-sensitivity" }, "Sensitivity: first-order and total Sobol' indices (N·(factors + 2) sweeps)")),
    ),
    summary,
    h("div", { class: "toolbar" }, submit),
    progressSlot,
    sweepsLine,
  );
  const loadStatus = h("p", { class: "status", role: "status" });
  const results = h("section", { class: "results", id: "tolerance-results", "aria-labelledby": "h-tolerance-result", hidden: true });
  replace(
    section,
    heading,
    h("p", { class: "lede" }, "How far the curve and the rubbing speeds move when the clearances, the wobble, the oil and the model's coefficients vary, and which of them moves them."),
    form,
    loadStatus,
    results,
  );

  let rows = [];
  let settingsForm = null;
  let shown = null;

  onWorking((w) => showWorkingDesign(designLine, w));
  showWorkingDesign(designLine, working());

  const ready = Promise.all([api.toleranceInputs(), api.distributions(), api.openapi()])
    .then(([paths, kinds, doc]) => {
      rows = paths.map((p) => inputRow(p, kinds));
      for (const r of rows) r.set(EXAMPLE[r.path]);
      replace(inputsSlot, rows.map((r) => r.element));
      settingsForm = new SchemaForm(api.fieldTree(doc, "ToleranceStudyRequestBody", { skip: OWN_FIELDS }), { order: ["samples", "method", "seed"] });
      replace(settingsSlot, settingsForm.element);
    })
    .catch((e) => status(loadStatus, "error", `Could not read the study's fields: ${e.message}`));

  function clearErrors() {
    clearSummary(summary);
    picker.form.clearErrors();
    settingsForm?.clearErrors();
    for (const r of rows) r.clearErrors();
  }

  /** Shows the API's field errors beside their controls; answers a focus function for the summary. */
  function showErrors(errors) {
    const designErrors = errors.filter((x) => x.field.startsWith("design"));
    const inputErrors = errors.filter((x) => x.field.startsWith("inputs"));
    for (const e of inputErrors) rows.find((r) => e.field === `inputs.${r.path}` || e.field.startsWith(`inputs.${r.path}.`))?.showError(e.field, e.message);
    const rest = errors.filter((x) => !designErrors.includes(x) && !inputErrors.includes(x));
    const unmatched = picker.form.showErrors(rest);
    settingsForm.showErrors(unmatched);
    if (designErrors.length) reportDesignErrors(designErrors);
    return (field) => {
      if (field.startsWith("design")) location.hash = "#/design";
      else if (field.startsWith("inputs")) rows.find((r) => field === `inputs.${r.path}` || field.startsWith(`inputs.${r.path}.`))?.focus(field);
      else (picker.form.fieldFor(field) ?? settingsForm.fieldFor(field))?.focus();
    };
  }

  /**
   * The sweeps done, as the running job reports them. The finished count is the stored study's
   * own (see showResults): a finished job's progress is only "done", without the counts, and a
   * study that ends before the first event shows no running count at all.
   */
  function showSweeps(job) {
    const p = api.progressCount(job.progress, "sweep");
    if (p.done !== null) sweepsLine.textContent = `${p.done} of ${p.of} sweeps done.`;
  }

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    clearErrors();
    const speeds = picker.read();
    const settings = settingsForm?.read();
    if (!speeds || !settings) return;
    const w = working();
    if (!w.design && !w.design_id) return;
    const inputs = Object.fromEntries(rows.map((r) => [r.path, r.read()]).filter(([, d]) => d !== undefined));
    submit.disabled = true;
    sweepsLine.textContent = "";
    try {
      const source = w.design_id ? { design_id: w.design_id } : { design: w.design };
      const job = await api.submitToleranceStudy(source, { ...speeds, ...settings, inputs, sensitivity: sensitivity.checked });
      const final = await followWithProgress(progressSlot, job, { title: `Tolerance study of ${w.label}`, onEvent: showSweeps });
      if (final.state === "succeeded") location.hash = `#/tolerance/${final.id}`;
    } catch (e) {
      if (e instanceof api.ProblemError) {
        errorSummary(summary, e.problem, e.fieldErrors, showErrors(e.fieldErrors));
      } else {
        errorSummary(summary, { title: "The study could not be submitted", detail: e.message }, [], () => {});
      }
    } finally {
      submit.disabled = false;
    }
  });

  function render(study) {
    const statusLine = h("p", { class: "status", role: "status" });
    const componentSelect = h(
      "select",
      { id: "fan-component" },
      [["torque_total_nm", "total"], ["torque_viscous_nm", "viscous"], ["torque_collision_nm", "collision"]].map(([v, l]) => h("option", { value: v }, l)),
    );
    const fanSlot = h("div", { class: "chart-slot", id: "tolerance-fan" });
    const width = () => Math.max(560, Math.min(1200, results.clientWidth || 900));
    const drawFan = () => replace(fanSlot, figure(fanChart(study, { column: componentSelect.value, width: width() }), `The ${componentSelect.selectedOptions[0].textContent} torque over ${study.samples} samples: quantile bands, median and the nominal design.`));
    componentSelect.addEventListener("change", drawFan);
    const metrics = study.sensitivity ? inOrder(Object.keys(study.sensitivity)) : [];
    const metricSelect = h("select", { id: "tornado-metric" }, metrics.map((m) => h("option", { value: m }, `${metricLabel(m)} (${m})`)));
    const tornadoSlot = h("div", { class: "chart-slot", id: "tolerance-tornado" });
    const downloadsSlot = h("div", {});
    const contactSlot = h("div", { class: "chart-slot", id: "tolerance-contact" });
    const drawSensitivity = () => {
      const m = metricSelect.value || null;
      replace(downloadsSlot, downloads(study, m, statusLine));
      if (m) replace(tornadoSlot, figure(tornadoChart(study.sensitivity[m], m, { width: Math.min(900, width()) }), `Which input drives ${metricLabel(m)}: total Sobol' indices with their 90 % intervals.`), indicesTable(study.sensitivity[m], m));
    };
    metricSelect.addEventListener("change", drawSensitivity);
    const noRub = ["critical_rubbing_rpm", "sustained_rubbing_rpm"].filter((m) => study.statistics[m]?.no_rubbing_probability != null);
    const top = study.bands.at(-1)?.speed_rpm;
    replace(
      results,
      h("h3", { id: "h-tolerance-result" }, `Study ${shortId(study.id)}: ${study.samples} samples`),
      definitionList([
        ["Design", study.preset ? `preset ${study.preset}` : study.design_id ? `stored design ${shortId(study.design_id)}` : "the design submitted"],
        ["Inputs", h("ul", { class: "plain" }, Object.entries(study.inputs).map(([p, d]) => h("li", {}, h("code", {}, p), " ", distributionText(d))))],
        ["Sampling", `${study.method}, seed ${study.seed}; ${study.sweeps} sweeps at ${study.bands.length} speeds`],
        ...noRub.map((m) => [`P(no ${m === "critical_rubbing_rpm" ? "contact" : "sustained rubbing"} up to ${fmt(top)} rpm)`, h("span", { "data-no-rubbing": m }, fmt(study.statistics[m].no_rubbing_probability, 3))]),
      ]),
      downloadsSlot,
      statusLine,
      h("div", { class: "table-scroll", tabindex: "0", role: "region", "aria-label": "Statistics of the metrics", id: "tolerance-statistics" }, statisticsTable(study)),
      h("h3", {}, "The curve's spread"),
      h("p", { class: "row" }, h("label", { for: "fan-component" }, "Component"), componentSelect),
      fanSlot,
      h("h3", {}, "Contact probability"),
      contactSlot,
      h("h3", {}, "Sensitivity"),
      metrics.length
        ? [h("p", { class: "row" }, h("label", { for: "tornado-metric" }, "Metric"), metricSelect), tornadoSlot]
        : h("p", { id: "tolerance-no-sensitivity" }, "Run without sensitivity: submit with “Sensitivity” checked for the Sobol' indices."),
    );
    results.hidden = false;
    drawFan();
    replace(contactSlot, figure(contactChart(study, { width: width() }), "P_contact(n): the share of samples in contact at each speed."));
    drawSensitivity();
  }

  async function showResults(id) {
    if (shown === id) return;
    shown = id;
    status(loadStatus, "info", `Loading tolerance study ${shortId(id)}…`);
    try {
      const study = await api.toleranceStudy(id);
      if (shown !== id) return;
      render(study);
      sweepsLine.textContent = `${study.sweeps} of ${study.sweeps} sweeps done.`;
      status(loadStatus, "ok", `Tolerance study ${shortId(id)}.`);
    } catch (e) {
      shown = null;
      status(loadStatus, "error", `Could not load tolerance study ${id}: ${e.message}`);
    }
  }

  return {
    ready,
    show(id) {
      if (id) showResults(id);
    },
  };
}
