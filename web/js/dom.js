// Small DOM and formatting helpers shared by every view.

let nextId = 0;

/** A unique element id with a readable prefix. */
export function uid(prefix) {
  nextId += 1;
  return `${prefix}-${nextId}`;
}

/**
 * Creates an element: `h("button", {class: "primary", onclick}, "Run")`. Attributes whose value
 * is `false`, `null` or `undefined` are left out; `on…` functions become listeners; children may
 * be strings, nodes, arrays or nothing.
 */
export function h(tag, attrs = {}, ...children) {
  const el = tag.startsWith("svg:")
    ? document.createElementNS("http://www.w3.org/2000/svg", tag.slice(4))
    : document.createElement(tag);
  for (const [key, value] of Object.entries(attrs ?? {})) {
    if (value === false || value === null || value === undefined) continue;
    if (key.startsWith("on") && typeof value === "function") {
      el.addEventListener(key.slice(2), value);
    } else if (key === "dataset") {
      Object.assign(el.dataset, value);
    } else {
      el.setAttribute(key, value === true ? "" : String(value));
    }
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const child of children) {
    if (child === null || child === undefined || child === false) continue;
    if (Array.isArray(child)) append(el, child);
    else el.append(child instanceof Node ? child : String(child));
  }
}

/** Replaces the children of `el`. */
export function replace(el, ...children) {
  el.replaceChildren();
  append(el, children);
  return el;
}

/** A number for people: `digits` significant digits, no exponent for ordinary magnitudes. */
export function fmt(x, digits = 4) {
  if (x === null || x === undefined) return "–";
  if (typeof x !== "number") return String(x);
  if (!Number.isFinite(x)) return x > 0 ? "∞" : x < 0 ? "−∞" : "NaN";
  if (x === 0) return "0";
  const a = Math.abs(x);
  if (a >= 1e6 || a < 1e-3) return x.toExponential(digits - 1);
  return String(Number(x.toPrecision(digits)));
}

/**
 * A number that may be only a lower bound (`atLeast`): "≥ 120" then, so that a bound is not
 * read as the value.
 */
export function fmtAtLeast(x, atLeast, digits = 4) {
  return x !== null && x !== undefined && atLeast ? `≥ ${fmt(x, digits)}` : fmt(x, digits);
}

/** A percentage with a sign: `+3.2 %`. */
export function pct(x) {
  if (x === null || x === undefined || !Number.isFinite(x)) return "–";
  const s = (x >= 0 ? "+" : "−") + Math.abs(x).toFixed(1);
  return `${s} %`;
}

/** An RFC 3339 timestamp in the reader's local time. */
export function when(iso) {
  if (!iso) return "–";
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? iso : d.toLocaleString();
}

/** Offers `text` as a file download named `filename`. */
export function download(text, filename, type = "text/csv") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = h("a", { href: url, download: filename, hidden: true });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

/** A status line that screen readers announce: `kind` is `info`, `ok` or `error`. */
export function status(el, kind, ...content) {
  el.className = `status status-${kind}`;
  el.setAttribute("role", kind === "error" ? "alert" : "status");
  replace(el, ...content);
}

/** A `<dl>` from `[term, value]` pairs. */
export function definitionList(pairs, attrs = {}) {
  return h("dl", { class: "facts", ...attrs }, pairs.flatMap(([dt, dd]) => [h("dt", {}, dt), h("dd", {}, dd)]));
}

/** A table from column definitions `{label, value(row), numeric?}` and rows. */
export function table(columns, rows, { caption, rowAttrs } = {}) {
  return h(
    "table",
    {},
    caption ? h("caption", {}, caption) : null,
    h("thead", {}, h("tr", {}, columns.map((c) => h("th", { scope: "col", class: c.numeric ? "num" : null }, c.label)))),
    h(
      "tbody",
      {},
      rows.map((row, i) =>
        h(
          "tr",
          rowAttrs ? rowAttrs(row, i) : {},
          columns.map((c) => h("td", { class: c.numeric ? "num" : null }, c.value(row, i))),
        ),
      ),
    ),
  );
}

/** A job or design id short enough to read: its last eight characters (UUIDv7 ids share their first ones). */
export function shortId(id) {
  return `…${String(id).slice(-8)}`;
}
