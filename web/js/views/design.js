// The Design view: start from a preset or a stored design, edit every field of the design
// schema (grouped as the schema is), see the grooves drawn as you type, and store the result.

import * as api from "../api.js";
import { h, replace, shortId, status } from "../dom.js";
import { SchemaForm, withDefaults } from "../form.js";
import { grooveSketch } from "../sketch.js";
import { onDesignErrors, onWorking, setWorking, working } from "../state.js";
import { clearSummary, errorSummary } from "./problems.js";

/** Display order (the README's design schema); fields the API adds later come last. */
const ORDER = [
  "geometry", "grooves", "oil", "operation", "dynamics", "model",
  "geometry.inner_radius_mm", "geometry.outer_radius_mm", "geometry.friction_plates", "geometry.clearance_mm",
  "geometry.clearances_mm", "geometry.plate_thickness_mm", "geometry.plate_density_kg_m3",
  "grooves.count", "grooves.depth_mm", "grooves.width_mm", "grooves.dam_ratio", "grooves.profile",
  "grooves.profile.initial", "grooves.profile.offsets_deg",
  "oil.temperature_c", "oil.nu40_mm2_s", "oil.nu100_mm2_s", "oil.density15_kg_m3", "oil.viscosity_pa_s",
  "oil.density_kg_m3", "oil.surface_tension_n_m", "oil.contact_angle_deg", "oil.air_viscosity_pa_s",
  "operation.supply_flow_l_min", "operation.steel_speed_rpm",
  "dynamics.wobble_mrad", "dynamics.axial_force_n", "dynamics.axial_order", "dynamics.contact_stiffness_n_m",
  "dynamics.contact_damping_n_s_m", "dynamics.friction_coefficient",
  "model.pump_coefficient", "model.radial_nodes", "model.strips", "model.revolutions", "model.low_speed_max_rpm",
  "model.rub_solver",
];

const LABELS = {
  geometry: "Geometry",
  grooves: "Grooves and profile",
  "grooves?": "Grooved plate (clear for a smooth plate)",
  oil: "Oil",
  operation: "Operation",
  dynamics: "Dynamics",
  model: "Model",
  "geometry.inner_radius_mm": "Inner radius r_i",
  "geometry.outer_radius_mm": "Outer radius r_o",
  "geometry.friction_plates": "Friction plates N_f",
  "geometry.clearance_mm": "Clearance h₀",
  "geometry.clearances_mm": "Measured clearances",
  "grooves.count": "Groove count N_g",
  "grooves.depth_mm": "Depth h_g",
  "grooves.width_mm": "Width w_g",
  "grooves.dam_ratio": "Dam ratio δ_r",
  "grooves.profile": "Profile",
  "grooves.profile.initial": "Initial profile θ⁰",
  "grooves.profile.offsets_deg": "Node offsets φ₁…φ₄",
  "grooves.profile.offsets_deg[]": ["φ₁", "φ₂", "φ₃", "φ₄"],
  "oil.temperature_c": "Temperature",
  "oil.nu40_mm2_s": "ν at 40 °C",
  "oil.nu100_mm2_s": "ν at 100 °C",
  "oil.density15_kg_m3": "Density at 15 °C",
  "oil.viscosity_pa_s": "Viscosity μ (overrides the grade)",
  "oil.density_kg_m3": "Density ρ (overrides the grade)",
  "oil.surface_tension_n_m": "Surface tension σ",
  "oil.contact_angle_deg": "Contact angle θ_c",
  "oil.air_viscosity_pa_s": "Air viscosity μ_air",
  "operation.supply_flow_l_min": "Supply flow Q_tot",
  "operation.steel_speed_rpm": "Steel-plate speed ω₁",
  "dynamics.wobble_mrad": "Wobble ε",
  "dynamics.axial_force_n": "Axial force F_a",
  "dynamics.axial_order": "Axial order n_a",
  "dynamics.contact_stiffness_n_m": "Contact stiffness k_s",
  "dynamics.contact_damping_n_s_m": "Contact damping c_s",
  "dynamics.friction_coefficient": "Friction coefficient f",
  "model.pump_coefficient": "Pump coefficient c_pump",
  "model.radial_nodes": "Radial nodes N_r",
  "model.strips": "Strips N_θ",
  "model.revolutions": "Revolutions N_rev",
  "model.low_speed_max_rpm": "T_s scan up to",
  "model.rub_solver": "Rub solver",
};

export function designView(section) {
  const heading = h("h2", { id: "h-design", tabindex: "-1" }, "Design");
  const startSelect = h("select", { id: "start-from" });
  const loadButton = h("button", { type: "button", id: "load-design" }, "Load");
  const startStatus = h("p", { class: "status", role: "status" });
  const summary = h("div", { class: "error-summary", hidden: true, tabindex: "-1" });
  const nameInput = h("input", { id: "design-name", type: "text", maxlength: 200, autocomplete: "off", "aria-describedby": "design-name-hint design-name-error" });
  const nameError = h("p", { class: "error", id: "design-name-error", hidden: true });
  const saveStatus = h("p", { class: "status", role: "status" });
  const sketchSlot = h("div", { class: "sketch-slot" });
  const sketchCaption = h("p", { class: "hint" }, "The plate turns counter-clockwise; the grooves are drawn to scale.");
  const formSlot = h("div");
  const form = h(
    "form",
    { id: "design-form", novalidate: true, "aria-labelledby": "h-design" },
    h(
      "div",
      { class: "toolbar" },
      h("label", { for: "start-from" }, "Start from"),
      startSelect,
      loadButton,
    ),
    startStatus,
    summary,
    formSlot,
    h(
      "div",
      { class: "save-row" },
      h("label", { for: "design-name" }, "Name"),
      nameInput,
      h("button", { type: "submit", class: "primary" }, "Save as stored design"),
      h("p", { class: "hint", id: "design-name-hint" }, "A label for people, at most 200 characters."),
      nameError,
      saveStatus,
    ),
  );
  replace(
    section,
    heading,
    h("p", { class: "lede" }, "Every field of the design schema, with its unit and default. Empty fields take the default."),
    h("div", { class: "design-layout" }, form, h("aside", { class: "design-aside", "aria-labelledby": "h-sketch" }, h("h3", { id: "h-sketch" }, "Groove sketch"), sketchSlot, sketchCaption)),
  );

  let tree = null;
  let schemaForm = null;
  let presetList = [];
  let storedList = [];
  let origin = null;

  function redrawSketch() {
    const value = schemaForm.peek();
    if (value === undefined) return;
    replace(sketchSlot, grooveSketch(withDefaults(tree, value), { label: "Groove sketch of the working design" }));
  }

  function edited() {
    redrawSketch();
    const value = schemaForm.peek();
    if (value === undefined) return;
    setWorking({ label: origin ? `${origin} (edited)` : "edited design", design: value, complete: withDefaults(tree, value), design_id: null, from: "design" });
  }

  function fillStartOptions() {
    const current = startSelect.value;
    replace(
      startSelect,
      h("optgroup", { label: "Presets" }, presetList.map((p) => h("option", { value: `preset:${p.name}` }, p.name))),
      storedList.length
        ? h("optgroup", { label: "Stored designs" }, storedList.map((d) => h("option", { value: `design:${d.id}` }, `${d.name ?? "unnamed"} · ${shortId(d.id)}`)))
        : null,
    );
    if ([...startSelect.options].some((o) => o.value === current)) startSelect.value = current;
  }

  async function refreshStored() {
    storedList = (await api.designs({ limit: 50 })).items;
    fillStartOptions();
  }

  function load(label, design, designId) {
    origin = label;
    schemaForm.set(design);
    clearProblems();
    nameInput.value = "";
    redrawSketch();
    setWorking({ label, design, complete: withDefaults(tree, design), design_id: designId ?? null, from: "design" });
  }

  async function loadSelected() {
    const [kind, key] = startSelect.value.split(/:(.*)/s);
    try {
      if (kind === "preset") {
        const p = presetList.find((x) => x.name === key);
        load(p.name, p.design, null);
      } else {
        const d = await api.design(key);
        load(d.name ?? `design ${shortId(d.id)}`, d.design, d.id);
      }
      status(startStatus, "ok", `Loaded ${working().label}.`);
    } catch (e) {
      status(startStatus, "error", `Could not load it: ${e.message}`);
    }
  }

  function clearProblems() {
    schemaForm.clearErrors();
    clearSummary(summary);
    nameError.hidden = true;
    nameInput.removeAttribute("aria-invalid");
  }

  /** Shows the API's field errors: `design.…` next to the form's fields, `name` by the name. */
  function showProblems(problem, fieldErrors) {
    clearProblems();
    const designErrors = fieldErrors.filter((e) => e.field === "design" || e.field.startsWith("design.") || e.field.startsWith("design["));
    const relative = designErrors.map((e) => ({ ...e, field: e.field.replace(/^design\.?/, "") }));
    schemaForm.showErrors(relative);
    for (const e of fieldErrors.filter((x) => x.field === "name")) {
      nameError.hidden = false;
      nameError.textContent = e.message;
      nameInput.setAttribute("aria-invalid", "true");
    }
    errorSummary(summary, problem, fieldErrors, (field) => {
      if (field === "name") nameInput.focus();
      else schemaForm.fieldFor(field.replace(/^design\.?/, ""))?.focus();
    });
  }

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    clearProblems();
    const value = schemaForm.read();
    if (value === null) return;
    status(saveStatus, "info", "Saving…");
    try {
      const saved = await api.saveDesign({ name: nameInput.value.trim(), design: value });
      const label = saved.name ?? `design ${shortId(saved.id)}`;
      origin = label;
      setWorking({ label, design: saved.design, complete: saved.design, design_id: saved.id, from: "design" });
      status(saveStatus, "ok", `Saved as “${label}” (`, h("code", {}, saved.id), "). ", h("a", { href: "#/sweep" }, "Sweep it"), " or ", h("a", { href: "#/optimise" }, "optimise its grooves"), ".");
      await refreshStored();
      startSelect.value = `design:${saved.id}`;
    } catch (e) {
      saveStatus.replaceChildren();
      if (e instanceof api.ProblemError) showProblems(e.problem, e.fieldErrors);
      else status(saveStatus, "error", e.message);
    }
  });
  loadButton.addEventListener("click", loadSelected);

  // A design made the working one elsewhere (a saved front design) is shown here too.
  onWorking((w) => {
    if (w.from === "design" || !w.design || !schemaForm) return;
    origin = w.label;
    schemaForm.set(w.design);
    nameInput.value = "";
    redrawSketch();
  });

  onDesignErrors((errors) => showProblems({ title: "The design was refused", detail: "" }, errors));

  const ready = (async () => {
    try {
      const [t, p] = await Promise.all([api.designTree(), api.presets()]);
      tree = t;
      presetList = p;
      schemaForm = new SchemaForm(tree, { order: ORDER, labels: LABELS, nullableGroups: ["grooves"] });
      schemaForm.onInput(edited);
      replace(formSlot, schemaForm.element);
      fillStartOptions();
      startSelect.value = "preset:radial";
      const radial = presetList.find((x) => x.name === "radial") ?? presetList[0];
      load(radial.name, radial.design, null);
      await refreshStored();
    } catch (e) {
      status(startStatus, "error", `The workbench could not read the API: ${e.message}`);
    }
  })();

  return { ready, show() {} };
}
