// The Optimise view: the request (budgets with their limits, bounds, constraints, objectives),
// live progress by stage and generation, then the results: the run's outcome against the base
// design (improved, the base is best, or no feasible design with the constraints the nearest
// design breaks), the downloads, the Pareto front (hover for a design's variables and metrics,
// click or the table to select one), the selection's grooves, "save as design" and "sweep this
// design", the hypervolume history, the sensitivities and the comparison against the base
// design, radial, spiral70 and random designs. Without a feasible front nothing is offered as
// an optimum: there is no knee, no selection and no change against one.

import * as api from "../api.js";
import { comparisonChart, figure, hypervolumeChart, paretoChart, sensitivityChart } from "../charts.js";
import { definitionList, fmt, fmtAtLeast, h, pct, replace, shortId, status, table } from "../dom.js";
import { SchemaForm, withDefaults } from "../form.js";
import { downloadList } from "../downloads.js";
import { followWithProgress } from "../progress.js";
import { grooveSketch } from "../sketch.js";
import { onWorking, reportDesignErrors, requestSweep, setWorking, working } from "../state.js";
import { clearSummary, errorSummary } from "./problems.js";

const ORDER = [
  "strategy", "mode", "samples", "population", "generations", "seed", "objectives", "bounds", "constraints", "islands",
  "objectives.names", "objectives.low_speed_max_rpm", "objectives.max_rpm",
  "bounds.groove_count", "bounds.groove_depth_mm", "bounds.groove_width_mm", "bounds.dam_ratio", "bounds.offset_deg",
];

const LABELS = {
  samples: "Samples per stage",
  population: "Population",
  generations: "Generations",
  objectives: "Objectives",
  "objectives.names": "Objectives (two or three)",
  "objectives.low_speed_max_rpm": "T_s scan up to",
  "objectives.max_rpm": "T_high at",
  bounds: "Bounds of the variables",
  constraints: "Constraints",
  islands: "Island GA",
  "constraints.transient_contact_max_rpm": "Transient contact W_t at most",
};

/**
 * The base design of a run, from the request the optimisation view serves back: its complete
 * design and a label saying where it came from. `null` for a run whose request is not served.
 */
function baseOf(request) {
  if (!request?.design) return null;
  const label = request.preset ? `preset ${request.preset}` : request.design_id ? `stored design ${request.design_id}` : "the design submitted";
  return { label, design: request.design };
}

/** W_t of a design's metrics for people: "≥ …" where it is only a lower bound, "–" where not computed. */
function transientWidth(m) {
  return fmtAtLeast(m?.transient_contact_width_rpm, m?.transient_contact_width_is_bound);
}

/** First contact and W_t side by side, as every view of a design shows them. */
function contactText(m) {
  const nc = m?.critical_rubbing_rpm != null ? `${fmt(m.critical_rubbing_rpm)} rpm` : "no contact";
  return `${nc}; W_t ${transientWidth(m)} rpm`;
}

/** Where a rubbing limit came from, as `rubbing_limits` names it. */
const LIMIT_SOURCES = { base_design: "from the base design", request: "as requested", off: "off" };

/** The rubbing limits a run used (first contact, sustained rubbing, the transient-contact guard on W_t). */
function rubbingLimitsText(l) {
  const limit = (value, relation, source) => (value == null ? "off" : `${relation} ${fmt(value)} rpm (${LIMIT_SOURCES[source] ?? source})`);
  const base = l.base_transient_contact_width_rpm != null ? `; the base design's W_t ${fmt(l.base_transient_contact_width_rpm)} rpm` : "";
  return `first contact ${limit(l.critical_rubbing_min_rpm, "≥", l.critical_source)}; sustained rubbing ${limit(l.sustained_rubbing_min_rpm, "≥", l.sustained_source)}; W_t ${limit(l.transient_contact_max_rpm, "≤", l.transient_source)}${base}`;
}

/**
 * The run's outcome against the base design (docs/model.md §7 "Outcome"), as a status banner
 * above the results: which front designs beat the base design, that none does, or that no
 * design met every constraint together with the constraints the least-violating design breaks.
 */
function outcomeBanner(summary, finalDesigns) {
  const banner = (outcome, ...content) => h("div", { class: `outcome-banner outcome-${outcome}`, role: "status", id: "outcome-banner" }, ...content);
  switch (summary.outcome) {
    case "improved": {
      const better = finalDesigns.filter((d) => d.dominatesBase);
      return banner(
        "improved",
        h("strong", {}, "Improved: "),
        better.length
          ? `${better.length} of ${finalDesigns.length} front designs dominate your base design (at least as good in every objective, better in one): front design ${better.map((d) => d.index).join(", ")} (marked in the table's “beats base” column).`
          : "at least one front design dominates your base design (at least as good in every objective, better in one).",
      );
    }
    case "base_is_best":
      return banner(
        "base_is_best",
        h("strong", {}, "Base design is best: "),
        "no front design beats your base design on every objective. Each is better in one objective and worse in another; keep the base design, or pick a trade-off from the front.",
      );
    case "no_feasible_design": {
      const hint = summary.hint;
      return banner(
        "no_feasible_design",
        h("p", {}, h("strong", {}, "No feasible design: "), "no design met every constraint on the true model, so there is nothing to save or sweep."),
        hint
          ? h(
              "p",
              {},
              `The least-violating verified design (stage ${hint.stage}) violates `,
              h("span", { id: "hint-violated" }, hint.violated.map((name, i) => [i ? ", " : "", h("code", {}, name)])),
              `. Relax ${hint.violated.length > 1 ? "those constraints" : "that constraint"} or widen the bounds, and run again.`,
            )
          : null,
      );
    }
    default:
      return banner("unknown", "This run was stored before the service reported an outcome: compare the front with the base design below.");
  }
}

/** Whether the base design was one of the search's candidates, and why not (docs/model.md §7). */
function baseCandidateNote(candidate) {
  if (!candidate) return null;
  return h(
    "p",
    { class: "hint", id: "base-candidate" },
    candidate.seeded
      ? "Your base design was a candidate of the search: the first sample and a member of every initial population."
      : `Your base design was not a candidate of the search: ${candidate.reason ?? "no reason given"}. It is compared, not seeded, so the front need not hold a design as good as it.`,
  );
}

/**
 * Links to a run's artefacts (the summary's `links`). A click fetches the file with the bearer
 * token and saves it, as the sweep view's downloads do; the `href` stays the artefact's path, so
 * the link can be copied and works as it is where no token is needed.
 */
function downloads(id, links, statusLine) {
  const files = [
    [links.pareto_csv, "Verified designs (CSV)", "pareto.csv"],
    [links.pareto, "Fronts (JSON)", "pareto.json"],
    [links.samples, "Samples (JSON)", "samples.json"],
    [links.comparison, "Comparison (JSON)", "comparison.json"],
    [links.pareto_svg, "Pareto chart (SVG)", "pareto.svg"],
    [links.comparison_svg, "Comparison chart (SVG)", "comparison.svg"],
  ];
  return downloadList("optimisation-downloads", `optimisation-${id}`, files, statusLine);
}

export function optimiseView(section) {
  const heading = h("h2", { id: "h-optimise", tabindex: "-1" }, "Optimise");
  const baseLine = h("p", { class: "design-line" });
  const budgetLine = h("p", { class: "hint", id: "budget-line", "aria-live": "polite" });
  const summary = h("div", { class: "error-summary", hidden: true, tabindex: "-1" });
  const submit = h("button", { type: "submit", class: "primary", id: "run-optimisation" }, "Run optimisation");
  const formSlot = h("div");
  const progressSlot = h("div", { class: "progress-slot" });
  const stagesSlot = h("div", { class: "stage-progress" });
  const resultsSlot = h("div", { id: "optimisation-results" });
  const loadInput = h("input", { id: "load-optimisation-id", type: "text", autocomplete: "off", spellcheck: "false", placeholder: "job id" });
  const loadStatus = h("p", { class: "status", role: "status" });
  const form = h(
    "form",
    { id: "optimise-form", novalidate: true, "aria-labelledby": "h-optimise" },
    baseLine,
    formSlot,
    budgetLine,
    summary,
    h("div", { class: "toolbar" }, submit),
  );
  replace(
    section,
    heading,
    h("p", { class: "lede" }, "Optimises the grooves of the working design: its geometry, oil, operation, dynamics and model are kept. Empty fields take the defaults."),
    form,
    progressSlot,
    stagesSlot,
    resultsSlot,
    h(
      "form",
      { class: "toolbar", novalidate: true, onsubmit: (e) => { e.preventDefault(); location.hash = `#/optimise/${loadInput.value.trim()}`; } },
      h("label", { for: "load-optimisation-id" }, "Open a finished optimisation by its id"),
      loadInput,
      h("button", { type: "submit" }, "Open"),
      loadStatus,
    ),
  );

  let tree = null;
  /** population × generations at most per mode, from the API's document (the API checks it). */
  let budget = {};
  let settingsForm = null;
  let shown = null;

  function updateBudget() {
    const v = settingsForm?.peek();
    if (!v) return;
    const d = withDefaults(tree, v);
    const mode = d.mode ?? "surrogate";
    const product = (d.population ?? 100) * (d.generations ?? 200);
    const limit = budget[mode];
    budgetLine.textContent = `Population × generations = ${product.toLocaleString("en")} (at most ${limit?.toLocaleString("en") ?? "?"} in ${mode} mode)${mode === "surrogate" ? `; ${d.samples ?? 150} true-model samples per stage` : "; direct mode takes no samples (leave the samples empty)"}.`;
  }

  function showBase(w) {
    replace(baseLine, "Base design: ", h("strong", {}, w.label ?? "none"), " · ", h("a", { href: "#/design" }, "edit it"));
  }
  onWorking(showBase);

  const stageBars = new Map();
  function stageProgress(job) {
    const p = api.optimisationProgress(job.progress);
    if (!p.stage || p.generation === null) return;
    let entry = stageBars.get(p.stage);
    if (!entry) {
      const bar = h("progress", { max: p.generations, value: 0, "aria-label": `NSGA-II generations of stage ${p.stage}` });
      const text = h("span", {});
      entry = { bar, text, hypervolumes: [] };
      stageBars.set(p.stage, entry);
      stagesSlot.append(h("p", { class: "stage-line" }, h("strong", {}, p.stage), " ", bar, " ", text));
    }
    entry.bar.max = p.generations;
    entry.bar.value = p.generation;
    entry.text.textContent = `generation ${p.generation} of ${p.generations}`;
    if (p.hypervolume !== null) {
      entry.hypervolumes.push({ generation: p.generation, hypervolume: p.hypervolume });
      drawLiveHypervolume();
    }
  }

  const liveChart = h("div", { class: "chart-slot" });
  function drawLiveHypervolume() {
    const stages = [...stageBars].map(([stage, e]) => ({ stage, history: e.hypervolumes }));
    if (!liveChart.isConnected) stagesSlot.append(liveChart);
    replace(liveChart, figure(hypervolumeChart(stages, { width: 460, height: 200 }), "Hypervolume so far"));
  }

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    clearSummary(summary);
    const settings = settingsForm.read();
    if (settings === null) return;
    const w = working();
    if (!w.design && !w.design_id) return;
    submit.disabled = true;
    stageBars.clear();
    stagesSlot.replaceChildren();
    try {
      const source = w.design_id ? { design_id: w.design_id } : { design: w.design };
      const job = await api.submitOptimisation(source, settings);
      const final = await followWithProgress(progressSlot, job, { title: `Optimisation of ${w.label}`, onEvent: stageProgress });
      if (final.state === "succeeded") location.hash = `#/optimise/${final.id}`;
    } catch (e) {
      if (e instanceof api.ProblemError) {
        const designErrors = e.fieldErrors.filter((x) => x.field.startsWith("design"));
        settingsForm.showErrors(e.fieldErrors.filter((x) => !designErrors.includes(x)));
        if (designErrors.length) reportDesignErrors(designErrors);
        errorSummary(summary, e.problem, e.fieldErrors, (field) => {
          if (field.startsWith("design")) location.hash = "#/design";
          else settingsForm.fieldFor(field)?.focus();
        });
        settingsForm.focusFirstError();
      } else {
        errorSummary(summary, { title: "The optimisation could not be submitted", detail: e.message }, [], () => {});
      }
    } finally {
      submit.disabled = false;
    }
  });

  async function showResults(id) {
    if (shown === id) return;
    shown = id;
    status(loadStatus, "info", `Loading optimisation ${shortId(id)}…`);
    try {
      const [summaryBody, fronts, samples, hist, sens, comp] = await Promise.all([
        api.optimisation(id),
        api.front(id),
        api.samples(id),
        api.history(id),
        api.sensitivity(id),
        api.comparison(id),
      ]);
      renderResults(id, { summary: summaryBody, fronts, samples, hist, sens, comp, base: baseOf(summaryBody.request) });
      loadStatus.replaceChildren();
    } catch (e) {
      shown = null;
      status(loadStatus, "error", `Could not open optimisation ${id}: ${e.message}`);
    }
  }

  function renderResults(id, r) {
    const s = r.summary;
    const objectives = s.objectives;
    const axis = (name) => `${api.OBJECTIVES[name]?.label ?? name} [${api.OBJECTIVES[name]?.unit ?? ""}]`;
    const labels = { x: axis(objectives[0]), y: axis(objectives[1]), z: objectives[2] ? axis(objectives[2]) : null };
    const finalStage = r.fronts.at(-1)?.stage;
    const finalDesigns = r.fronts.at(-1)?.designs ?? [];
    const baseNote = r.base ? `Drawn on the base design “${r.base.label}”.` : "Not drawn: this run's request is not served, so its base design is not known.";
    const hasOptimum = r.comp.some((c) => c.label === "optimum");
    const randoms = r.comp.filter((c) => c.label.startsWith("random")).length;
    const randomsText = randoms ? ` and ${randoms} random designs` : "";
    const saved = new Map();
    const downloadStatus = h("p", { class: "status", role: "status" });
    let stageName = finalStage;
    let selected = null;

    const stageSelect = h("select", { id: "front-stage" }, r.fronts.map((f) => h("option", { value: f.stage, selected: f.stage === finalStage }, f.stage)));
    const frontSlot = h("div", { class: "chart-slot", id: "pareto-chart" });
    const frontTableSlot = h("div");
    const selectionSlot = h("div", { class: "selection", id: "selection", "aria-live": "polite" });
    const sensSlot = h("div", { class: "chart-slot" });

    const point = (d) => ({
      ...d,
      x: d.objectives?.[0] ?? api.objectiveValue(d, objectives[0]),
      y: d.objectives?.[1] ?? api.objectiveValue(d, objectives[1]),
      z: objectives[2] ? d.objectives?.[2] ?? api.objectiveValue(d, objectives[2]) : null,
    });
    const plotted = (d) => d.x !== null && d.y !== null;

    // The base design, radial and spiral70 as the comparison evaluated them (the summary's base
    // figures for a run stored before the comparison held the base design).
    const referenceDesigns = [
      r.comp.find((c) => c.label === "base") ?? { label: "base", metrics: s.base },
      ...r.comp.filter((c) => c.label === "radial" || c.label === "spiral70"),
    ].map((c) => ({ label: c.label === "base" ? "your base design" : c.label, base: c.label === "base", ...point({ metrics: c.metrics }) }));
    const references = referenceDesigns.filter(plotted);
    const unplotted = referenceDesigns.filter((c) => !plotted(c)).map((c) => c.label);

    function select(index) {
      selected = index;
      drawFront();
      drawSelection();
    }

    function frontCaption(f, designs) {
      const parts = [
        `Stage “${stageName}”: ${designs.length} verified front designs${labels.z ? " (coloured by the third objective)" : ""}`,
        designs.length ? "the axes zoomed on them" : "no verified design met every constraint, so the axes hold the samples",
        "samples inside the axes grey when feasible, hollow orange when infeasible",
        "your base design and the presets as points, or as arrows at the edge when off the axes",
      ];
      if (f.knee !== null) parts.push("the knee ringed red");
      if (stageName === finalStage && designs.length) parts.push("the selection black");
      const missing = unplotted.length ? ` ${unplotted.join(", ")}: not drawn (an objective without a value, e.g. no contact up to max_rpm).` : "";
      return `${parts.join("; ")}. Hover for a design's variables and metrics${stageName === finalStage && designs.length ? "; click a front design to select it" : ""}.${missing}`;
    }

    function drawFront() {
      const f = r.fronts.find((x) => x.stage === stageName);
      const designs = f.designs.map(point);
      const samples = (r.samples.find((x) => x.stage === stageName)?.samples ?? []).filter((x) => x.metrics).map(point).filter(plotted);
      const hint = s.hint && s.hint.stage === stageName ? point({ variables: s.hint.variables, metrics: s.hint.metrics, violated: s.hint.violated }) : null;
      replace(
        frontSlot,
        figure(
          paretoChart({
            designs,
            samples,
            references,
            hint: hint && plotted(hint) ? hint : null,
            labels,
            knee: f.knee,
            selected: stageName === finalStage ? selected : null,
            onSelect: (d) => (stageName === finalStage ? select(d.index) : null),
          }),
          frontCaption(f, designs),
        ),
      );
      replace(frontTableSlot, designs.length ? frontTable(designs) : h("p", { id: "empty-front" }, `The front of stage “${stageName}” is empty: no verified design met every constraint.`));
    }

    function frontTable(designs) {
      const beats = designs.some((d) => d.dominatesBase !== null);
      return h(
        "div",
        { class: "table-scroll", tabindex: "0", role: "region", "aria-labelledby": "h-front-table" },
        table(
          [
            { label: "#", value: (d) => String(d.index), numeric: true },
            { label: labels.x, value: (d) => fmt(d.x), numeric: true },
            { label: labels.y, value: (d) => fmt(d.y), numeric: true },
            ...(labels.z ? [{ label: labels.z, value: (d) => fmt(d.z), numeric: true }] : []),
            { label: "grooves", value: (d) => String(d.variables.groove_count), numeric: true },
            { label: "depth [mm]", value: (d) => fmt(d.variables.groove_depth_mm, 3), numeric: true },
            { label: "width [mm]", value: (d) => fmt(d.variables.groove_width_mm, 3), numeric: true },
            { label: "dam", value: (d) => fmt(d.variables.dam_ratio, 3), numeric: true },
            { label: "n_c [rpm]", value: (d) => fmt(d.metrics?.critical_rubbing_rpm), numeric: true },
            { label: "W_t [rpm]", value: (d) => transientWidth(d.metrics), numeric: true },
            ...(beats ? [{ label: "beats base", value: (d) => (d.dominatesBase ? "yes" : "no") }] : []),
            { label: "crowding", value: (d) => fmt(d.crowding, 3), numeric: true },
            {
              label: "Select",
              value: (d) =>
                stageName === finalStage
                  ? h("button", { type: "button", "aria-pressed": String(d.index === selected), "aria-label": `Select front design ${d.index}`, onclick: () => select(d.index) }, "Select")
                  : "–",
            },
          ],
          designs,
          { caption: `Front of stage “${stageName}”`, rowAttrs: (d) => ({ class: d.index === selected && stageName === finalStage ? "selected" : null, "data-index": d.index }) },
        ),
      );
    }

    function drawSelection() {
      const f = r.fronts.find((x) => x.stage === finalStage);
      const d = f.designs.find((x) => x.index === selected);
      if (!f.designs.length) {
        replace(selectionSlot, h("h3", {}, "Selected design"), h("p", {}, "The final front is empty: there is no design to save or sweep."));
        return;
      }
      if (!d) {
        replace(selectionSlot, h("h3", {}, "Selected design"), h("p", {}, `Pick a design of the final front in the chart${f.knee !== null ? " (the knee is ringed red)" : ""} or in the table below it.`));
        return;
      }
      const v = d.variables;
      const m = d.metrics ?? {};
      const saveStatus = h("p", { class: "status", role: "status" });
      const save = async () => {
        if (!saved.has(d.index)) saved.set(d.index, await api.saveFrontDesign(id, d.index));
        return saved.get(d.index);
      };
      replace(
        selectionSlot,
        h("h3", { id: "h-selection" }, `Front design ${d.index}${d.index === f.knee ? " (the knee)" : ""}`),
        // The design the API serves for it, the one "Save as design" stores.
        d.design ? grooveSketch(d.design, { size: 220, label: `Grooves of front design ${d.index}` }) : null,
        h("p", { class: "hint" }, baseNote),
        definitionList([
          ["Grooves N_g", String(v.groove_count)],
          ["Depth h_g", `${fmt(v.groove_depth_mm)} mm`],
          ["Width w_g", `${fmt(v.groove_width_mm)} mm`],
          ["Dam ratio δ_r", fmt(v.dam_ratio)],
          ["Offsets φ₁…φ₄", `${[1, 2, 3, 4].map((k) => fmt(v[`offset${k}_deg`], 3)).join(", ")} °`],
          ["T_s", `${fmt(m.peak_low_speed_torque_nm)} N·m at ${fmt(m.peak_low_speed_rpm)} rpm`],
          ["T_high", `${fmt(m.torque_high_nm)} N·m`],
          ["n_c", m.critical_rubbing_rpm != null ? `${fmt(m.critical_rubbing_rpm)} rpm` : "no contact"],
          ["Transient contact W_t", `${transientWidth(m)} rpm`],
          ["Sustained rubbing", m.sustained_rubbing_rpm != null ? `${fmt(m.sustained_rubbing_rpm)} rpm` : "none"],
          ["Mean power loss", `${fmt(m.mean_power_loss_w)} W`],
          ["Contact area ψ", fmt(m.contact_area_coefficient)],
          ...(d.dominatesBase !== null ? [["Beats the base design", d.dominatesBase ? "yes, on every objective" : "no"]] : []),
          ...(m.constraints ?? []).map((c) => [c.name, `${fmt(c.value)}${c.unit} (limit ${fmt(c.limit)}${c.unit})`]),
        ], { id: "selection-facts" }),
        h(
          "div",
          { class: "toolbar" },
          h("button", {
            type: "button",
            id: "save-front-design",
            onclick: async () => {
              try {
                const stored = await save();
                status(saveStatus, "ok", "Saved as ", h("code", {}, stored.id), ` (“${stored.name ?? "unnamed"}”).`);
              } catch (e) {
                status(saveStatus, "error", `Could not save it: ${e.message}`);
              }
            },
          }, "Save as design"),
          h("button", {
            type: "button",
            class: "primary",
            id: "sweep-front-design",
            onclick: async () => {
              try {
                const stored = await save();
                const label = stored.name ?? `front design ${d.index}`;
                setWorking({ label, design: stored.design, complete: stored.design, design_id: stored.id, from: "optimise" });
                location.hash = "#/sweep";
                requestSweep({ design_id: stored.id }, label);
              } catch (e) {
                status(saveStatus, "error", `Could not sweep it: ${e.message}`);
              }
            },
          }, "Sweep this design"),
        ),
        saveStatus,
      );
    }

    function drawSensitivity() {
      const sens = r.sens.find((x) => x.stage === stageName);
      replace(
        sensSlot,
        sens && sens.rows.length
          ? [
              figure(sensitivityChart(sens.rows), `Stage “${stageName}”: how each objective follows each variable over the Latin-hypercube samples (linear R²: ${Object.entries(sens.r2).map(([o, v]) => `${o} ${fmt(v, 3)}`).join(", ")}).`),
            ]
          : h("p", {}, "No sensitivities for this stage (direct mode takes no samples)."),
      );
    }

    stageSelect.addEventListener("change", () => {
      stageName = stageSelect.value;
      drawFront();
      drawSensitivity();
    });

    const comparisonColumns = [
      { label: "Design", value: (c) => c.label },
      { label: "T_s [N·m]", value: (c) => fmt(c.peak_low_speed_torque_nm), numeric: true },
      { label: "T_high [N·m]", value: (c) => fmt(c.torque_high_nm), numeric: true },
      { label: "power [W]", value: (c) => fmt(c.mean_power_loss_w), numeric: true },
      { label: "n_c [rpm]", value: (c) => fmt(c.critical_rubbing_rpm), numeric: true },
      { label: "W_t [rpm]", value: (c) => fmt(c.transient_contact_width_rpm), numeric: true },
      { label: "sustained [rpm]", value: (c) => fmt(c.sustained_rubbing_rpm), numeric: true },
      ...(hasOptimum
        ? [
            { label: "optimum vs it: T_s", value: (c) => pct(c.change_peak_low_speed_torque_pct), numeric: true },
            { label: "T_high", value: (c) => pct(c.change_torque_high_pct), numeric: true },
            { label: "power", value: (c) => pct(c.change_mean_power_loss_pct), numeric: true },
            { label: "n_c", value: (c) => pct(c.change_critical_rubbing_speed_pct), numeric: true },
          ]
        : []),
    ];
    replace(
      resultsSlot,
      h("h3", { id: "h-opt-results" }, `Optimisation `, h("code", {}, shortId(id))),
      outcomeBanner(s, finalDesigns),
      baseCandidateNote(s.base_candidate),
      h("section", { "aria-labelledby": "h-downloads" }, h("h4", { id: "h-downloads" }, "Downloads"), downloads(id, s.links, downloadStatus), downloadStatus),
      definitionList([
        ["Strategy, mode, seed", `${s.strategy}, ${s.mode}, ${s.seed}`],
        ["Objectives", objectives.map((o) => api.OBJECTIVES[o]?.label ?? o).join(", ")],
        ["True-model evaluations", String(s.true_evaluations)],
        ["Base design", `T_s ${fmt(s.base.peak_low_speed_torque_nm)} N·m, T_high ${fmt(s.base.torque_high_nm)} N·m, n_c ${contactText(s.base)}, sustained rubbing ${fmt(s.base.sustained_rubbing_rpm)} rpm`],
        ["Rubbing limits", rubbingLimitsText(s.rubbing_limits)],
        ...(s.knee ? [["Knee", `front design ${s.knee.index ?? "–"} of stage ${s.knee.stage}: T_s ${fmt(s.knee.metrics.peak_low_speed_torque_nm)} N·m, T_high ${fmt(s.knee.metrics.torque_high_nm)} N·m, n_c ${contactText(s.knee.metrics)}`]] : []),
      ]),
      table(
        [
          { label: "Stage", value: (x) => x.name },
          { label: "samples", value: (x) => String(x.samples), numeric: true },
          { label: "screened out", value: (x) => String(x.screened_out), numeric: true },
          { label: "front size", value: (x) => String(x.front_size), numeric: true },
          { label: "generations", value: (x) => String(x.generations), numeric: true },
          { label: "final hypervolume", value: (x) => fmt(x.final_hypervolume), numeric: true },
          { label: "surrogate cv R²", value: (x) => x.surrogate.map((q) => `${q.output} ${fmt(q.cv_r2, 3)}`).join("; ") || "–" },
        ],
        s.stages,
        { caption: "Stages" },
      ),
      h("h3", { id: "h-front" }, "Pareto front"),
      h("div", { class: "toolbar" }, h("label", { for: "front-stage" }, "Stage"), stageSelect),
      h("div", { class: "opt-layout" }, h("div", {}, frontSlot, h("h4", { id: "h-front-table" }, "Front designs"), frontTableSlot), selectionSlot),
      h("section", { "aria-labelledby": "h-hv" }, h("h3", { id: "h-hv" }, "Hypervolume history"), figure(hypervolumeChart(r.hist), "Hypervolume of the first feasible front after each NSGA-II generation.")),
      h("section", { "aria-labelledby": "h-sens" }, h("h3", { id: "h-sens" }, "Sensitivities"), sensSlot),
      h("h3", { id: "h-comparison" }, "Comparison"),
      figure(
        comparisonChart(r.comp, { scaleTo: api.COMPARISON_REFERENCES }),
        hasOptimum
          ? `The optimum (the knee) against your base design as given, radial and spiral70 (the presets' grooves on your base design)${randomsText}; the axes hold the first four.`
          : `Your base design as given against radial and spiral70 (the presets' grooves on your base design)${randomsText}; the axes hold the first three. No design met every constraint, so there is nothing to compare them with.`,
        { id: "comparison-chart" },
      ),
      table(comparisonColumns, s.comparison, {
        caption: hasOptimum ? "The optimum against each design: % change = 100·(optimum − design)/design" : "The compared designs",
      }),
    );
    drawFront();
    drawSelection();
    drawSensitivity();
  }

  const ready = (async () => {
    try {
      [tree, budget] = await Promise.all([api.optimisationTree(), api.optimisationBudget()]);
      settingsForm = new SchemaForm(tree, { order: ORDER, labels: LABELS });
      settingsForm.onInput(updateBudget);
      replace(formSlot, settingsForm.element);
      updateBudget();
    } catch (e) {
      errorSummary(summary, { title: "The workbench could not read the API", detail: e.message }, [], () => {});
    }
  })();

  return {
    ready,
    show(id) {
      showBase(working());
      if (id) ready.then(() => showResults(id));
    },
  };
}
