// A form generated from a field tree (see `fieldTree` in api.js): one fieldset per group, one
// labelled control per field with its unit, its default and its description, and the API's
// field errors shown next to the field they name. An empty control means "the default": it is
// left out of the value, and the server fills it in.

import { h, uid, replace } from "./dom.js";

/** Units from the field-name suffixes of the schema (longest suffix first). */
const UNITS = [
  ["_mm2_s", "mm²/s"],
  ["_kg_m3", "kg/m³"],
  ["_n_s_m", "N·s/m"],
  ["_nm_s_rad", "N·m·s/rad"],
  ["_nm_rad", "N·m/rad"],
  ["_l_min", "L/min"],
  ["_pa_s", "Pa·s"],
  ["_n_m", "N/m"],
  ["_mrad", "mrad"],
  ["_rpm", "rpm"],
  ["_deg", "°"],
  ["_mm", "mm"],
  ["_nm", "N·m"],
  ["_pa", "Pa"],
  ["_n", "N"],
  ["_c", "°C"],
  ["_s", "s"],
];

/** The unit of a field from its name, or "" for a dimensionless one. */
export function unitOf(key) {
  const found = UNITS.find(([suffix]) => key.endsWith(suffix));
  return found ? found[1] : "";
}

/** A readable label from a field name without its unit suffix: `inner_radius_mm` → "Inner radius". */
export function labelOf(key) {
  const found = UNITS.find(([suffix]) => key.endsWith(suffix));
  const bare = found ? key.slice(0, -found[0].length) : key;
  const words = bare.replace(/_/g, " ");
  return words.charAt(0).toUpperCase() + words.slice(1);
}

/** Text with `code` spans, as the schema's descriptions write them. */
function prose(text) {
  return String(text).split("`").map((part, i) => (i % 2 ? h("code", {}, part) : part));
}

function show(value) {
  if (value === null) return "none";
  if (Array.isArray(value)) return value.map(show).join(", ");
  if (typeof value === "object") return JSON.stringify(value);
  return String(value);
}

/** "1 … 20", "> 0", "≤ 1" from the schema's limits, or "". */
function limitsText(node) {
  const lo = node.minimum ?? node.exclusiveMinimum;
  const hi = node.maximum ?? node.exclusiveMaximum;
  if (lo !== undefined && hi !== undefined) return `${lo} … ${hi}`;
  if (node.exclusiveMinimum !== undefined) return `> ${node.exclusiveMinimum}`;
  if (node.minimum !== undefined) return `≥ ${node.minimum}`;
  if (node.exclusiveMaximum !== undefined) return `< ${node.exclusiveMaximum}`;
  if (node.maximum !== undefined) return `≤ ${node.maximum}`;
  return "";
}

/** Client-side reading errors (a control whose text is not a number), reported like the API's. */
class ReadError extends Error {
  constructor(path, message) {
    super(message);
    this.path = path;
  }
}

export class SchemaForm {
  /**
   * @param tree      the group node to render (api.js `fieldTree`)
   * @param options   `order` (paths in display order), `labels` (path → label),
   *                  `nullableGroups` (paths of groups whose `null` means "absent", shown with a
   *                  checkbox), `skip` (paths left out), `hints` (path → extra hint text)
   */
  constructor(tree, options = {}) {
    this.options = { order: [], labels: {}, nullableGroups: [], skip: [], hints: {}, ...options };
    this.fields = new Map();
    this.listeners = [];
    this.tree = tree;
    this.element = h("div", { class: "schema-form" });
    this.root = this.group(tree, "", 2);
    this.element.append(...this.root.elements);
  }

  /** Calls `fn()` whenever a control changes. */
  onInput(fn) {
    this.listeners.push(fn);
  }

  changed() {
    for (const fn of this.listeners) fn();
  }

  sorted(children, prefix) {
    const order = this.options.order;
    const rank = (child) => {
      const i = order.indexOf(prefix + child.key);
      return i < 0 ? order.length : i;
    };
    return children
      .filter((c) => !this.options.skip.includes(prefix + c.key))
      .map((c, i) => ({ c, i }))
      .sort((a, b) => rank(a.c) - rank(b.c) || a.i - b.i)
      .map(({ c }) => c);
  }

  label(path, key) {
    return this.options.labels[path] ?? labelOf(key);
  }

  /** A group's controls. Top-level groups become fieldsets; its loose fields share one. */
  group(node, prefix, depth) {
    const parts = this.sorted(node.children, prefix).map((child) => ({ child, part: this.control(child, prefix + child.key, depth) }));
    const elements = [];
    let loose = [];
    const flush = () => {
      if (loose.length) elements.push(h("div", { class: "field-grid" }, loose));
      loose = [];
    };
    for (const { child, part } of parts) {
      if (child.kind === "group") {
        flush();
        elements.push(part.element);
      } else {
        loose.push(part.element);
      }
    }
    flush();
    return {
      elements,
      get: () => {
        const out = {};
        for (const { child, part } of parts) {
          const v = part.get();
          if (v !== undefined) out[child.key] = v;
        }
        return Object.keys(out).length ? out : undefined;
      },
      set: (value) => {
        for (const { child, part } of parts) part.set(value?.[child.key]);
      },
    };
  }

  control(node, path, depth) {
    switch (node.kind) {
      case "group":
        return this.groupControl(node, path, depth);
      case "number":
        return this.numberControl(node, path);
      case "enum":
        return this.enumControl(node, path);
      case "numbers":
        return node.length ? this.fixedNumbersControl(node, path) : this.numberListControl(node, path);
      case "enumSet":
        return this.enumSetControl(node, path);
      case "profile":
        return this.profileControl(node, path);
      case "choice":
        return this.choiceControl(node, path);
      default:
        return this.jsonControl(node, path);
    }
  }

  groupControl(node, path, depth) {
    const inner = this.group(node, `${path}.`, depth + 1);
    const legendId = uid("legend");
    const fieldset = h(
      "fieldset",
      { class: `group depth-${depth}`, "data-path": path },
      h("legend", { id: legendId }, this.label(path, node.key)),
      node.description ? h("p", { class: "hint" }, prose(node.description)) : null,
    );
    const body = h("div", { class: "group-body" }, inner.elements);
    const nullable = this.options.nullableGroups.includes(path);
    let present = null;
    if (nullable) {
      const id = uid("present");
      present = h("input", { type: "checkbox", id, checked: true, onchange: () => { sync(); this.changed(); } });
      fieldset.append(h("div", { class: "field checkbox" }, present, h("label", { for: id }, this.options.labels[`${path}?`] ?? `${this.label(path, node.key)}: present`)));
    }
    const sync = () => {
      if (!present) return;
      body.hidden = !present.checked;
      for (const el of body.querySelectorAll("input, select, textarea")) el.disabled = !present.checked;
    };
    fieldset.append(body);
    const error = h("p", { class: "error", hidden: true });
    fieldset.insertBefore(error, fieldset.children[1] ?? null);
    this.register(path, { element: fieldset, focus: () => (present ?? body.querySelector("input, select, textarea"))?.focus(), error });
    return {
      element: fieldset,
      get: () => (present && !present.checked ? null : inner.get()),
      set: (value) => {
        if (present) {
          present.checked = value !== null;
          sync();
        }
        inner.set(value ?? undefined);
      },
    };
  }

  /** The label, hint and error slot around one control. */
  field(node, path, control, { labelText, extraHint } = {}) {
    const id = control.id || uid("f");
    control.id = id;
    const hintId = `${id}-hint`;
    const errorId = `${id}-error`;
    const unit = unitOf(node.key);
    const hints = [];
    if (node.description) hints.push(node.description);
    const limits = limitsText(node);
    if (limits) hints.push(`Limits: ${limits}${unit ? ` ${unit}` : ""}.`);
    if (node.default !== undefined) hints.push(`Default: ${show(node.default)}${unit && node.default !== null ? ` ${unit}` : ""}.`);
    if (extraHint ?? this.options.hints[path]) hints.push(extraHint ?? this.options.hints[path]);
    control.setAttribute("aria-describedby", `${hintId} ${errorId}`);
    const error = h("p", { class: "error", id: errorId, hidden: true });
    const element = h(
      "div",
      { class: "field", "data-path": path },
      h("label", { for: id }, labelText ?? this.label(path, node.key), unit ? h("span", { class: "unit" }, ` [${unit}]`) : null),
      control,
      h("p", { class: "hint", id: hintId }, prose(hints.join(" "))),
      error,
    );
    this.register(path, { element, focus: () => control.focus(), error, control });
    return element;
  }

  register(path, entry) {
    this.fields.set(path, { messages: [], ...entry });
  }

  numberInput(node, { placeholder } = {}) {
    return h("input", {
      type: "number",
      step: node.integer ? "1" : "any",
      inputmode: node.integer ? "numeric" : "decimal",
      placeholder: placeholder ?? (node.default !== undefined && node.default !== null ? String(node.default) : ""),
      oninput: () => this.changed(),
    });
  }

  readNumber(input, path) {
    if (input.value === "") {
      if (input.validity.badInput) throw new ReadError(path, "is not a number");
      return undefined;
    }
    return Number(input.value);
  }

  numberControl(node, path) {
    const input = this.numberInput(node);
    return {
      element: this.field(node, path, input),
      get: () => this.readNumber(input, path),
      set: (value) => {
        input.value = value === undefined || value === null ? "" : String(value);
      },
    };
  }

  enumControl(node, path) {
    const select = h(
      "select",
      { onchange: () => this.changed() },
      h("option", { value: "" }, node.default !== undefined ? `default (${show(node.default)})` : "default"),
      node.options.map((o) => h("option", { value: o }, o)),
    );
    return {
      element: this.field(node, path, select),
      get: () => (select.value === "" ? undefined : select.value),
      set: (value) => {
        select.value = value ?? "";
      },
    };
  }

  /** A fixed-length list (offsets φ₁…φ₄, bounds [lower, upper]): one labelled input each. */
  fixedNumbersControl(node, path) {
    const names = this.options.labels[`${path}[]`] ?? (node.length === 2 ? ["lower", "upper"] : Array.from({ length: node.length }, (_, i) => String(i + 1)));
    const unit = unitOf(node.key);
    const errorId = uid("err");
    const error = h("p", { class: "error", id: errorId, hidden: true });
    const inputs = names.map((name, i) => {
      const input = this.numberInput(node, { placeholder: node.default?.[i] !== undefined ? String(node.default[i]) : "" });
      input.id = uid("f");
      input.setAttribute("aria-describedby", errorId);
      this.register(`${path}[${i}]`, { focus: () => input.focus(), error, control: input, prefix: `${name}: ` });
      return { name, input };
    });
    const hints = [node.description, node.default !== undefined ? `Default: ${show(node.default)}${unit ? ` ${unit}` : ""}.` : null].filter(Boolean);
    const element = h(
      "fieldset",
      { class: "field numbers", "data-path": path },
      h("legend", {}, this.label(path, node.key), unit ? h("span", { class: "unit" }, ` [${unit}]`) : null),
      h("div", { class: "row" }, inputs.map(({ name, input }) => h("span", { class: "sub" }, h("label", { for: input.id }, name), input))),
      hints.length ? h("p", { class: "hint" }, prose(hints.join(" "))) : null,
      error,
    );
    this.register(path, { element, focus: () => inputs[0].input.focus(), error, control: inputs[0].input });
    return {
      element,
      get: () => {
        const values = inputs.map(({ input }, i) => this.readNumber(input, `${path}[${i}]`));
        if (values.every((v) => v === undefined)) return undefined;
        // A partly filled list takes the defaults for the rest.
        return values.map((v, i) => v ?? node.default?.[i] ?? 0);
      },
      set: (value) => {
        inputs.forEach(({ input }, i) => {
          input.value = value?.[i] === undefined || value?.[i] === null ? "" : String(value[i]);
        });
      },
    };
  }

  /** A list of any length (measured clearances): comma-separated numbers; empty is `null`. */
  numberListControl(node, path) {
    const input = h("input", { type: "text", inputmode: "decimal", placeholder: "none", oninput: () => this.changed() });
    return {
      element: this.field(node, path, input, { extraHint: "Comma-separated numbers; empty for none." }),
      get: () => {
        const text = input.value.trim();
        if (text === "") return node.nullable ? null : undefined;
        return text.split(/[,;\s]+/).filter(Boolean).map((s, i) => {
          const x = Number(s);
          if (!Number.isFinite(x)) throw new ReadError(`${path}[${i}]`, `"${s}" is not a number`);
          return x;
        });
      },
      set: (value) => {
        input.value = Array.isArray(value) ? value.join(", ") : "";
      },
    };
  }

  enumSetControl(node, path) {
    const boxes = node.options.map((o) => {
      const id = uid("opt");
      return { o, box: h("input", { type: "checkbox", id, value: o, onchange: () => this.changed() }), id };
    });
    const errorId = uid("err");
    const error = h("p", { class: "error", id: errorId, hidden: true });
    const hints = [node.description, node.default !== undefined ? `Default: ${show(node.default)}.` : null].filter(Boolean);
    const element = h(
      "fieldset",
      { class: "field enum-set", "data-path": path, "aria-describedby": errorId },
      h("legend", {}, this.label(path, node.key)),
      h("div", { class: "row" }, boxes.map(({ o, box, id }) => h("span", { class: "sub checkbox" }, box, h("label", { for: id }, o)))),
      hints.length ? h("p", { class: "hint" }, prose(hints.join(" "))) : null,
      error,
    );
    this.register(path, { element, focus: () => boxes[0].box.focus(), error, control: boxes[0].box });
    return {
      element,
      get: () => {
        const picked = boxes.filter(({ box }) => box.checked).map(({ o }) => o);
        return picked.length ? picked : undefined;
      },
      set: (value) => {
        for (const { o, box } of boxes) box.checked = Array.isArray(value) && value.includes(o);
      },
    };
  }

  /** The initial groove profile: a named one, or a general curve of [r, θ] nodes. */
  profileControl(node, path) {
    const select = h(
      "select",
      { onchange: () => { sync(); this.changed(); } },
      node.options.map((o) => h("option", { value: o }, o)),
      h("option", { value: "custom" }, "custom curve"),
    );
    const area = h("textarea", { rows: 4, placeholder: "70 0\n85 -10\n100 -25", oninput: () => this.changed() });
    const areaLabel = h("label", { for: uid("nodes") }, "Curve nodes: one “r [mm] θ [°]” per line");
    area.id = areaLabel.getAttribute("for");
    const curve = h("div", { class: "curve", hidden: true }, areaLabel, area);
    const sync = () => {
      curve.hidden = select.value !== "custom";
    };
    const element = this.field(node, path, select);
    element.append(curve);
    return {
      element,
      get: () => {
        if (select.value !== "custom") return select.value;
        return area.value.split("\n").map((l) => l.trim()).filter(Boolean).map((line, i) => {
          const xs = line.split(/[\s,;]+/).map(Number);
          if (xs.length !== 2 || !xs.every(Number.isFinite)) throw new ReadError(path, `line ${i + 1} is not “r θ”`);
          return xs;
        });
      },
      set: (value) => {
        if (Array.isArray(value)) {
          select.value = "custom";
          area.value = value.map(([r, t]) => `${r} ${t}`).join("\n");
        } else {
          select.value = value ?? node.options[0];
        }
        sync();
      },
    };
  }

  /** A value that is one of some names, a number, or `null` (e.g. a limit that can be off). */
  choiceControl(node, path) {
    const select = h(
      "select",
      { onchange: () => { sync(); this.changed(); } },
      h("option", { value: "" }, node.default !== undefined ? `default (${show(node.default)})` : "default"),
      node.options.map((o) => h("option", { value: `name:${o}` }, o)),
      node.number ? h("option", { value: "number" }, "a value") : null,
      node.nullable ? h("option", { value: "null" }, "off") : null,
    );
    const number = this.numberInput(node.number ?? {}, { placeholder: "" });
    number.id = uid("f");
    const numberLabel = h("label", { for: number.id }, `Value${unitOf(node.key) ? ` [${unitOf(node.key)}]` : ""}`);
    const numberBox = h("span", { class: "sub", hidden: true }, numberLabel, number);
    const sync = () => {
      numberBox.hidden = select.value !== "number";
    };
    const element = this.field(node, path, select);
    element.insertBefore(numberBox, element.querySelector(".hint"));
    return {
      element,
      get: () => {
        const v = select.value;
        if (v === "") return undefined;
        if (v === "null") return null;
        if (v === "number") return this.readNumber(number, path) ?? null;
        return v.slice(5);
      },
      set: (value) => {
        if (value === undefined) select.value = "";
        else if (value === null) select.value = "null";
        else if (typeof value === "number") {
          select.value = "number";
          number.value = String(value);
        } else select.value = `name:${value}`;
        sync();
      },
    };
  }

  /** Anything the form does not know how to draw: its JSON. */
  jsonControl(node, path) {
    const area = h("textarea", { rows: 2, placeholder: node.default !== undefined ? JSON.stringify(node.default) : "", oninput: () => this.changed() });
    return {
      element: this.field(node, path, area, { extraHint: "JSON." }),
      get: () => {
        if (area.value.trim() === "") return undefined;
        try {
          return JSON.parse(area.value);
        } catch {
          throw new ReadError(path, "is not valid JSON");
        }
      },
      set: (value) => {
        area.value = value === undefined ? "" : JSON.stringify(value);
      },
    };
  }

  /**
   * The form's value (empty controls left out). A control that cannot be read is shown as a
   * field error, and `null` is returned.
   */
  read() {
    this.clearErrors();
    try {
      return this.root.get() ?? {};
    } catch (e) {
      if (!(e instanceof ReadError)) throw e;
      this.showErrors([{ field: e.path, message: e.message }]);
      this.focusFirstError();
      return null;
    }
  }

  /** The value without reporting: `undefined` while some control cannot be read. */
  peek() {
    try {
      return this.root.get() ?? {};
    } catch (e) {
      if (e instanceof ReadError) return undefined;
      throw e;
    }
  }

  set(value) {
    this.root.set(value);
    this.clearErrors();
  }

  /** The registered field that an error's path names, or the nearest enclosing one. */
  fieldFor(path) {
    let p = path;
    while (p) {
      const f = this.fields.get(p);
      if (f) return f;
      const cut = Math.max(p.lastIndexOf("."), p.lastIndexOf("["));
      p = cut > 0 ? p.slice(0, cut) : "";
    }
    return null;
  }

  /**
   * Shows `[{field, message}]` (paths relative to this form) next to their fields; answers the
   * errors that name no field of the form.
   */
  showErrors(errors) {
    const unmatched = [];
    for (const err of errors) {
      const f = this.fieldFor(err.field);
      if (!f) {
        unmatched.push(err);
        continue;
      }
      const exact = this.fields.get(err.field) === f;
      f.messages.push(exact ? `${f.prefix ?? ""}${err.message}` : `${err.field}: ${err.message}`);
      f.control?.setAttribute("aria-invalid", "true");
      f.element?.classList.add("invalid");
    }
    // Entries that share a slot (the inputs of one list) show their messages together.
    const slots = new Map();
    for (const f of this.fields.values()) {
      if (f.messages.length && f.error) slots.set(f.error, [...(slots.get(f.error) ?? []), ...f.messages]);
    }
    for (const [slot, messages] of slots) {
      slot.hidden = false;
      replace(slot, messages.join("; "));
    }
    return unmatched;
  }

  clearErrors() {
    for (const f of this.fields.values()) {
      f.messages = [];
      f.control?.removeAttribute("aria-invalid");
      f.element?.classList.remove("invalid");
      if (f.error) {
        f.error.hidden = true;
        f.error.replaceChildren();
      }
    }
  }

  focusFirstError() {
    const first = [...this.fields.values()].find((f) => f.messages.length);
    first?.focus();
  }
}

/** `value` with every field it leaves out taken from the tree's defaults. */
export function withDefaults(tree, value) {
  if (tree.kind !== "group") return value === undefined ? tree.default : value;
  if (value === null) return null;
  const out = {};
  for (const child of tree.children) {
    const v = withDefaults(child, value?.[child.key]);
    if (v !== undefined) out[child.key] = v;
  }
  return out;
}
