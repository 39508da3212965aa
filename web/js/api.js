// Every call the workbench makes to the wetclutch API, and every assumption it makes about the
// shape of an answer, is in this module. The views see only the plain objects returned here,
// so a change of the API is adapted in one place.

const TOKEN_KEY = "wetclutch-token";

/** The final states of a job: its event stream ends with one of them. */
export const FINAL_STATES = ["succeeded", "failed", "cancelled"];
export const JOB_STATES = ["queued", "running", ...FINAL_STATES];

/** An answer that is not 2xx, with its RFC 9457 problem document. */
export class ProblemError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
    /** `[{field, message}]`, the fields named as the request named them (`design.geometry.…`). */
    this.fieldErrors = Array.isArray(problem.errors) ? problem.errors : [];
  }
}

let askForToken = async () => null;
let pendingPrompt = null;

/**
 * Sets how a token is obtained when the API answers 401: `prompt(reason, hadToken)` resolves to
 * the token, or to null when the user declines.
 */
export function setTokenPrompt(prompt) {
  askForToken = prompt;
}

function storedToken() {
  return sessionStorage.getItem(TOKEN_KEY);
}

/** One prompt at a time: every request that got 401 meanwhile waits for the same answer. */
function promptOnce(reason, hadToken) {
  pendingPrompt ??= Promise.resolve(askForToken(reason, hadToken)).finally(() => {
    pendingPrompt = null;
  });
  return pendingPrompt;
}

async function readProblem(resp) {
  const text = await resp.text();
  try {
    const doc = JSON.parse(text);
    if (doc && typeof doc === "object") return doc;
  } catch {
    // not JSON: fall through
  }
  return { title: resp.statusText || `HTTP ${resp.status}`, status: resp.status, detail: text.slice(0, 300) };
}

/**
 * Sends a request with the bearer token, if one is known. On 401 it asks for a token once and
 * tries again. Answers the response; throws `ProblemError` for any other non-2xx answer.
 */
async function send(method, path, { body, headers = {}, signal } = {}) {
  for (;;) {
    const token = storedToken();
    const h = { Accept: "application/json, application/problem+json", ...headers };
    if (token) h.Authorization = `Bearer ${token}`;
    if (body !== undefined) h["Content-Type"] = "application/json";
    const resp = await fetch(path, {
      method,
      headers: h,
      body: body === undefined ? undefined : JSON.stringify(body),
      signal,
      cache: "no-store",
    });
    if (resp.status === 401) {
      const problem = await readProblem(resp);
      if (storedToken() !== token) continue; // another request got a new token meanwhile
      const entered = await promptOnce(problem.detail ?? "This service needs a token.", Boolean(token));
      if (!entered) throw new ProblemError(401, problem);
      sessionStorage.setItem(TOKEN_KEY, entered.trim());
      continue;
    }
    if (!resp.ok) throw new ProblemError(resp.status, await readProblem(resp));
    return resp;
  }
}

async function getJson(path, options) {
  return (await send("GET", path, options)).json();
}

async function postJson(path, body, options) {
  const resp = await send("POST", path, { ...options, body });
  return { status: resp.status, location: resp.headers.get("Location"), body: await resp.json() };
}

/** The file name of a `Content-Disposition` header, or `fallback`. */
function filenameOf(resp, fallback) {
  const cd = resp.headers.get("Content-Disposition") ?? "";
  const m = /filename\*?=(?:UTF-8'')?"?([^";]+)"?/i.exec(cd);
  return m ? decodeURIComponent(m[1]) : fallback;
}

const enc = encodeURIComponent;

// ---------------------------------------------------------------------------------------------
// The OpenAPI document, read into the field trees the forms are drawn from.

let documentPromise = null;

/** The service's OpenAPI document (public: no token needed). */
export function openapi() {
  documentPromise ??= fetch("/openapi.json", { headers: { Accept: "application/json" } }).then((r) => {
    if (!r.ok) throw new Error(`/openapi.json answered ${r.status}`);
    return r.json();
  });
  return documentPromise;
}

function deref(doc, schema) {
  let s = schema;
  for (let i = 0; s && s.$ref && i < 20; i++) {
    const name = s.$ref.replace("#/components/schemas/", "");
    s = { ...doc.components.schemas[name], ...withoutRef(s) };
  }
  return s ?? {};
}

function withoutRef(s) {
  const { $ref, ...rest } = s;
  return rest;
}

/**
 * Unwraps `oneOf: [{type: null}, X]`, `type: [T, "null"]` and `$ref`s: the schema of the value,
 * whether `null` is allowed, and the wrapper's description and default (utoipa puts them beside
 * the `$ref`, or not at all, so they are read wherever they are).
 */
function unwrap(doc, schema) {
  let s = deref(doc, schema);
  let nullable = false;
  const description = schema.description;
  const dflt = schema.default;
  for (let i = 0; i < 5; i++) {
    const alts = s.oneOf ?? s.anyOf;
    if (!alts) break;
    const others = alts.filter((a) => a.type !== "null");
    if (others.length !== alts.length) nullable = true;
    if (others.length !== 1) break;
    const { oneOf, anyOf, ...outer } = s;
    s = { ...deref(doc, others[0]), ...Object.fromEntries(Object.entries(outer).filter(([, v]) => v !== undefined)) };
    s.description ??= deref(doc, others[0]).description;
  }
  if (Array.isArray(s.type)) {
    if (s.type.includes("null")) nullable = true;
    const types = s.type.filter((t) => t !== "null");
    s = { ...s, type: types.length === 1 ? types[0] : types };
  }
  return { s, nullable, description: description ?? s.description, default: dflt !== undefined ? dflt : s.default };
}

/**
 * A field tree of the schema `name`: groups `{kind: "group", key, description, children}` and
 * fields `{kind, key, description, default, nullable, …}` of kind `number` (`integer`, limits),
 * `enum` (`options`), `numbers` (`length` when the default fixes it), `enumSet`, `profile`
 * (a named initial profile or a curve), `choice` (names, a number or null) or `json`.
 */
export function fieldTree(doc, name, { skip = [] } = {}) {
  const build = (key, schema, parentDefault) => {
    const { s, nullable, description, default: own } = unwrap(doc, schema);
    const dflt = own !== undefined ? own : parentDefault?.[key];
    const base = { key, description, default: dflt, nullable };
    if (s.type === "object" || s.properties) {
      const children = Object.entries(s.properties ?? {}).map(([k, v]) => build(k, v, dflt ?? undefined));
      return { ...base, kind: "group", children };
    }
    if (s.type === "number" || s.type === "integer") {
      return {
        ...base,
        kind: "number",
        integer: s.type === "integer",
        minimum: s.minimum,
        maximum: s.maximum,
        exclusiveMinimum: typeof s.exclusiveMinimum === "number" ? s.exclusiveMinimum : undefined,
        exclusiveMaximum: typeof s.exclusiveMaximum === "number" ? s.exclusiveMaximum : undefined,
      };
    }
    if (s.type === "string" && Array.isArray(s.enum)) return { ...base, kind: "enum", options: s.enum };
    if (s.type === "array") {
      const items = unwrap(doc, s.items ?? {}).s;
      if (items.type === "number" || items.type === "integer") {
        const length = Array.isArray(dflt) && !nullable ? dflt.length : undefined;
        return { ...base, kind: "numbers", length };
      }
      if (items.type === "string" && Array.isArray(items.enum)) {
        return { ...base, kind: "enumSet", options: items.enum, minItems: s.minItems, maxItems: s.maxItems };
      }
    }
    const alts = (s.oneOf ?? []).map((a) => unwrap(doc, a).s);
    const named = alts.find((a) => a.type === "string" && Array.isArray(a.enum));
    if (named && alts.some((a) => a.type === "array")) return { ...base, kind: "profile", options: named.enum };
    if (named || alts.some((a) => a.type === "number")) {
      const number = alts.find((a) => a.type === "number");
      return {
        ...base,
        kind: "choice",
        options: named?.enum ?? [],
        number: number ? { exclusiveMinimum: number.exclusiveMinimum, minimum: number.minimum } : null,
        nullable: nullable || alts.some((a) => a.type === "null"),
      };
    }
    return { ...base, kind: "json" };
  };
  const root = build("", { $ref: `#/components/schemas/${name}` }, undefined);
  root.children = root.children.filter((c) => !skip.includes(c.key));
  return root;
}

/** Every kind of job the service runs, as its OpenAPI document lists them (`JobKind`). */
export async function jobKinds() {
  return (await openapi()).components.schemas.JobKind?.enum ?? [];
}

/** The coefficients a calibration can fit, as the OpenAPI document names them (`ParameterMap`). */
export async function calibrationParameters() {
  const doc = await openapi();
  return deref(doc, { $ref: "#/components/schemas/ParameterMap" }).propertyNames?.enum ?? [];
}

/** The field tree of a design (`DesignSpec`). */
export async function designTree() {
  return fieldTree(await openapi(), "DesignSpec");
}

/** The field tree of an optimisation request without its base-design fields. */
export async function optimisationTree() {
  return fieldTree(await openapi(), "OptimizationRequestBody", { skip: ["design", "design_id", "preset"] });
}

/**
 * population × generations at most per optimisation mode, `{surrogate, direct}`, as the API's
 * document states the rule it applies (`x-budget`, a rule JSON Schema cannot state).
 */
export async function optimisationBudget() {
  const b = (await openapi()).components.schemas.OptimizationRequestBody?.["x-budget"] ?? {};
  return { surrogate: b.surrogate ?? null, direct: b.direct ?? null };
}

// ---------------------------------------------------------------------------------------------
// Designs and presets.

/** `[{name, design}]`, every default filled in. */
export async function presets() {
  const body = await getJson("/v1/presets");
  return Array.isArray(body) ? body : body.items ?? body.presets ?? [];
}

/** A page of stored designs, newest first: `{items: [{id, name, design, created_at}], next}`. */
export async function designs({ limit = 50, cursor } = {}) {
  const q = new URLSearchParams({ limit: String(limit) });
  if (cursor) q.set("cursor", cursor);
  const body = await getJson(`/v1/designs?${q}`);
  return { items: body.items, next: body.next_cursor ?? null };
}

export async function design(id) {
  return getJson(`/v1/designs/${enc(id)}`);
}

/** Stores a design: the stored `{id, name, design, created_at}`. */
export async function saveDesign({ name, design }) {
  return (await postJson("/v1/designs", { name: name || null, design })).body;
}

/**
 * The body's design source: a stored design by id, or the full design inline. (Issue 12 lets a
 * preset carry a partial design laid over it; the workbench sends complete designs, which both
 * the current and the coming API accept.)
 */
function designSource(source) {
  if (source.design_id) return { design_id: source.design_id };
  return { design: source.design };
}

// ---------------------------------------------------------------------------------------------
// Sweeps.

/** Queues a sweep of `source` over `speeds` (`{from_rpm, to_rpm, step_rpm}` or `{speeds_rpm}`): the job. */
export async function submitSweep(source, speeds) {
  return (await postJson("/v1/sweeps", { ...designSource(source), ...speeds })).body;
}

/**
 * A finished sweep: `{id, design, design_id, summary, points}`; each point has `speed_rpm`,
 * `torque_total_nm`, `torque_viscous_nm`, `torque_collision_nm`, `power_loss_w`, `contact`, …
 * (the CSV's columns), the summary `peak_low_speed_torque_nm`, `peak_low_speed_rpm`,
 * `contact_bands: [{from_rpm, to_rpm}]`, `critical_rubbing_rpm`, `sustained_rubbing_rpm`,
 * `torque_at_max_speed_nm`, `mean_power_loss_w`, `contact_area_coefficient`.
 */
export async function sweep(id) {
  const body = await getJson(`/v1/sweeps/${enc(id)}`);
  body.summary.contact_bands ??= [];
  return body;
}

/** The sweep's curve as CSV: `{text, filename}`. */
export async function sweepCsv(id) {
  const resp = await send("GET", `/v1/sweeps/${enc(id)}/curve.csv`, { headers: { Accept: "text/csv" } });
  return { text: await resp.text(), filename: filenameOf(resp, `sweep-${id}.csv`) };
}

// ---------------------------------------------------------------------------------------------
// Jobs.

/**
 * The comparison of 2 to 8 finished sweeps (`POST /v1/comparisons`) as CSV or SVG text:
 * `{text, filename}`; `format` is `csv` or `svg`.
 */
export async function compareSweeps(ids, format) {
  const accept = format === "svg" ? "image/svg+xml" : "text/csv";
  const resp = await send("POST", "/v1/comparisons", { body: { sweeps: ids }, headers: { Accept: accept } });
  return { text: await resp.text(), filename: filenameOf(resp, `comparison.${format}`) };
}

/** A page of jobs, newest first: `{items, next}`; `state` and `kind` filter when given. */
export async function jobs({ state, kind, limit = 20, cursor } = {}) {
  const q = new URLSearchParams({ limit: String(limit) });
  if (state) q.set("state", state);
  if (kind) q.set("kind", kind);
  if (cursor) q.set("cursor", cursor);
  const body = await getJson(`/v1/jobs?${q}`);
  return { items: body.items, next: body.next_cursor ?? null };
}

export async function job(id) {
  return getJson(`/v1/jobs/${enc(id)}`);
}

/** Asks a job to stop: the job as it is now. */
export async function cancelJob(id) {
  return (await postJson(`/v1/jobs/${enc(id)}/cancel`, undefined)).body;
}

export const isFinal = (job) => FINAL_STATES.includes(job.state);

/** Splits a text stream of Server-Sent Events into `{event, data, id}` records. */
function eventParser(onEvent) {
  let buffer = "";
  let record = { event: "message", data: [], id: null };
  return (chunk) => {
    buffer += chunk;
    let nl;
    while ((nl = buffer.search(/\r\n|\r|\n/)) >= 0) {
      const line = buffer.slice(0, nl);
      buffer = buffer.slice(nl + (buffer.startsWith("\r\n", nl) ? 2 : 1));
      if (line === "") {
        if (record.data.length) onEvent({ event: record.event, data: record.data.join("\n"), id: record.id });
        record = { event: "message", data: [], id: record.id };
        continue;
      }
      if (line.startsWith(":")) continue;
      const colon = line.indexOf(":");
      const field = colon < 0 ? line : line.slice(0, colon);
      const value = colon < 0 ? "" : line.slice(colon + 1).replace(/^ /, "");
      if (field === "event") record.event = value;
      else if (field === "data") record.data.push(value);
      else if (field === "id") record.id = value;
    }
  };
}

/**
 * Follows a job over its event stream (`state` and `progress` events, each carrying the job)
 * until it reaches a final state, calling `onJob(job)` for every event; resolves to the final
 * job. The stream is read with `fetch` rather than `EventSource` so that it carries the bearer
 * token. It stops reading (and closes the stream) as soon as it sees a final state; it
 * reconnects with `Last-Event-ID` only when the connection drops before one, and stops when a
 * reconnect is answered 204 (nothing follows the final event).
 */
export async function followJob(id, onJob, { signal } = {}) {
  let lastId = null;
  let final = null;
  for (let attempt = 0; ; attempt++) {
    const headers = { Accept: "text/event-stream" };
    if (lastId) headers["Last-Event-ID"] = lastId;
    const resp = await send("GET", `/v1/jobs/${enc(id)}/events`, { headers, signal });
    if (resp.status === 204) return final ?? job(id);
    const reader = resp.body.pipeThrough(new TextDecoderStream()).getReader();
    const feed = eventParser((ev) => {
      if (ev.id) lastId = ev.id;
      if (ev.event !== "state" && ev.event !== "progress") return;
      const j = JSON.parse(ev.data);
      onJob(j);
      if (isFinal(j)) final = j;
    });
    try {
      while (!final) {
        const { value, done } = await reader.read();
        if (done) break;
        feed(value);
      }
    } finally {
      reader.cancel().catch(() => {});
    }
    if (final) return final;
    await new Promise((r) => setTimeout(r, Math.min(500 * 2 ** attempt, 5000)));
  }
}

// ---------------------------------------------------------------------------------------------
// Optimisations.

/** Queues an optimisation of `source`'s grooves with `settings` (the request without a design): the job. */
export async function submitOptimisation(source, settings) {
  return (await postJson("/v1/optimizations", { ...designSource(source), ...settings })).body;
}

/**
 * Where an optimisation is, from its job's progress as the API gives it as data:
 * `{stage, generation, generations, hypervolume}`, each null when the job does not say (the
 * generation only while an NSGA-II generation is what the job counts).
 */
export function optimisationProgress(progress) {
  const generation = progress?.unit === "generation";
  return {
    stage: progress?.stage ?? null,
    generation: generation ? progress.step : null,
    generations: generation ? progress.of : null,
    hypervolume: progress?.hypervolume ?? null,
  };
}

/**
 * An infinite crowding distance (an end of the front) is `null` in the API; here it is Infinity,
 * so that it sorts and compares as one.
 */
function crowdingOf(c) {
  return c === null ? Infinity : c;
}

/** What each objective is called, its unit, the metric it is read from, and its sense. */
export const OBJECTIVES = {
  peak_low_speed_torque: { label: "T_s", unit: "N·m", metric: "peak_low_speed_torque_nm" },
  torque_high: { label: "T_high", unit: "N·m", metric: "torque_high_nm" },
  mean_power_loss: { label: "mean power loss", unit: "W", metric: "mean_power_loss_w" },
  critical_rubbing_speed: { label: "n_c", unit: "rpm", metric: "critical_rubbing_rpm", maximised: true },
  sustained_rubbing_speed: { label: "sustained rubbing", unit: "rpm", metric: "sustained_rubbing_rpm", maximised: true },
};


/**
 * A design's true-model metrics, flat: the reporting sweep's figures (`sweep: {…}` in the
 * artefacts, already flat in the summary) next to the others.
 */
function metricsOf(m) {
  if (!m) return null;
  const { sweep, ...rest } = m;
  return { ...rest, ...(sweep ?? {}), contact_bands: sweep?.contact_bands ?? m.contact_bands ?? [], constraints: m.constraints ?? [] };
}

/**
 * A constraint as the API reports it: named by the request field that sets its limit, value and
 * limit in that field's unit; `unit` is the unit to show (`°` for the `_deg` fields).
 */
function constraintOf(c) {
  return { name: c.name, value: c.value, limit: c.limit, violation: c.violation, unit: c.name.endsWith("_deg") ? "°" : c.name.endsWith("_rpm") ? " rpm" : "" };
}

/**
 * One evaluated design of an artefact, in the workbench's shape. `metrics` carries W_t
 * (`transient_contact_width_rpm`, null where it was not computed) and
 * `transient_contact_width_is_bound` (W_t is only a lower bound, already above the guard);
 * `violated` names the constraints it breaks; `dominatesBase` (front designs only) says
 * whether it beats the base design on every objective; `design` (front designs only, null for a
 * run whose request is not served) is the whole design the API serves for it: the base design
 * with its groove, the one "Save as design" stores.
 */
function designOf(d, index) {
  const metrics = metricsOf(d.metrics);
  if (metrics) metrics.constraints = metrics.constraints.map(constraintOf);
  return {
    index,
    variables: d.variables,
    design: d.design ?? null,
    objectives: d.objectives ?? null,
    surrogate: d.surrogate_objectives ?? null,
    relativeError: d.relative_error ?? null,
    metrics,
    feasible: metrics?.feasible ?? false,
    violated: (metrics?.constraints ?? []).filter((c) => c.violation > 0).map((c) => c.name),
    error: d.error ?? null,
    rank: d.rank ?? null,
    crowding: d.crowding === undefined ? null : crowdingOf(d.crowding),
    dominatesBase: d.dominates_base ?? null,
  };
}

/** An objective's value for a design, from its metrics (no contact: `null`). */
export function objectiveValue(design, name) {
  return design.metrics?.[OBJECTIVES[name]?.metric] ?? null;
}

/**
 * The summary of a finished optimisation (`GET /v1/optimizations/{id}`): strategy, mode, seed,
 * `objectives` (names in order); `outcome`: `improved` (a feasible front design dominates the
 * base design), `base_is_best` (none does) or `no_feasible_design` (the verified front is
 * empty), null in runs stored before the service reported it; `base_candidate: {seeded,
 * reason}` (null in older runs); `stages: [{name, samples, screened_out, front_size,
 * verification, knee_index, surrogate: [{output, role, cv_r2, cv_rmse}], generations,
 * final_hypervolume}]`; `knee: {stage, index, variables, metrics}` (null without a feasible
 * front); `hint: {stage, variables, metrics, violated}` (the least-violating design when no
 * design is feasible, else null); `base` (metrics); `comparison: [{label, …, change_…_pct}]`
 * (the changes null without an optimum); `true_evaluations`; `rubbing_limits`; `links` (the
 * artefacts' paths; `save_knee` null without a knee). Every metrics object carries W_t,
 * `transient_contact_width_rpm`.
 */
export async function optimisation(id) {
  const body = await getJson(`/v1/optimizations/${enc(id)}`);
  body.outcome ??= null;
  body.base_candidate ??= null;
  if (body.knee) body.knee.metrics = metricsOf(body.knee.metrics);
  body.knee ??= null;
  if (body.hint) body.hint.metrics = metricsOf(body.hint.metrics);
  body.hint ??= null;
  body.base = metricsOf(body.base);
  return body;
}

/** Every stage's verified front: `[{stage, variables, knee, designs: [design]}]`, the final stage last. */
export async function front(id) {
  const body = await getJson(`/v1/optimizations/${enc(id)}/pareto`);
  return body.stages.map((s) => ({ stage: s.stage, variables: s.variables, knee: s.knee ?? null, designs: (s.pareto ?? []).map(designOf) }));
}

/** Every stage's Latin-hypercube samples with their true metrics: `[{stage, samples: [design]}]`. */
export async function samples(id) {
  const body = await getJson(`/v1/optimizations/${enc(id)}/samples`);
  return body.stages.map((s) => ({ stage: s.stage, samples: (s.samples ?? []).map(designOf) }));
}

/** Per stage and generation: `[{stage, history: [{generation, evaluations, feasible, front_size, hypervolume}]}]`. */
export async function history(id) {
  const body = await getJson(`/v1/optimizations/${enc(id)}/history`);
  return body.stages.map((s) => ({ stage: s.stage, history: s.history ?? [] }));
}

/**
 * Sensitivities per stage: `[{stage, rows: [{output, variable, src, spearman}], r2: {output: R²}}]`
 * (no rows in direct mode, which takes no samples).
 */
export async function sensitivity(id) {
  const body = await getJson(`/v1/optimizations/${enc(id)}/sensitivity`);
  return body.stages.map((s) => {
    const v = s.sensitivity;
    if (!v) return { stage: s.stage, rows: [], r2: {} };
    const rows = v.objectives.flatMap((output, i) => v.variables.map((variable, j) => ({ output, variable, src: v.src[i][j], spearman: v.spearman[i][j] })));
    return { stage: s.stage, rows, r2: Object.fromEntries(v.objectives.map((o, i) => [o, v.linear_r2[i]])) };
  });
}

/**
 * The comparison's curves: `[{label, variables, metrics, curve: [{speed_rpm, torque_total_nm, …}]}]`:
 * the optimum first (absent without a feasible front), then `base` (the design as given),
 * `radial`, `spiral70` and `random-1` … `random-5`.
 */
export async function comparison(id) {
  const body = await getJson(`/v1/optimizations/${enc(id)}/comparison`);
  return body.comparison.map((c) => ({ label: c.label, variables: c.variables, metrics: metricsOf(c.metrics), curve: c.curve }));
}

/** The labels of the comparison's entries that a chart of the run is scaled to (the random designs are not). */
export const COMPARISON_REFERENCES = ["optimum", "base", "radial", "spiral70"];

/** Saves design `k` of the final front as a stored design: the stored design (409 when the front is empty). */
export async function saveFrontDesign(id, k) {
  return (await postJson(`/v1/optimizations/${enc(id)}/pareto/${k}/design`, undefined)).body;
}

/** The media type of an artefact path by its extension (the JSON artefacts have none). */
function artefactType(path) {
  const bare = path.split("?")[0];
  if (bare.endsWith(".csv")) return "text/csv";
  if (bare.endsWith(".svg")) return "image/svg+xml";
  if (bare.endsWith(".txt")) return "text/plain";
  return "application/json";
}

/**
 * An artefact of a run as a file, `path` one of the summary's `links` (`/pareto.csv`,
 * `/pareto`, …): `{text, filename, type}`. Fetched rather than followed as a link, so that it
 * carries the bearer token; `fallback` names the file when the answer does not.
 */
export async function artefactFile(path, fallback) {
  const type = artefactType(path);
  const resp = await send("GET", path, { headers: { Accept: type } });
  return { text: await resp.text(), filename: filenameOf(resp, fallback), type };
}

/**
 * A binary artefact (a map's `drag.fmu`, a zip archive) as `{blob, filename, type}`: read as
 * bytes, never as text, which would mangle it.
 */
export async function artefactBlob(path, fallback, type = "application/octet-stream") {
  const resp = await send("GET", path, { headers: { Accept: `${type}, application/zip;q=0.9, */*;q=0.1` } });
  return { blob: await resp.blob(), filename: filenameOf(resp, fallback), type };
}


// ---------------------------------------------------------------------------------------------
// Calibrations.

/** Queues a calibration (the `POST /v1/calibrations` body as it is): the job. */
export async function submitCalibration(body) {
  return (await postJson("/v1/calibrations", body)).body;
}

/**
 * A finished calibration: `parameters: [{name, value, standard_error, lower, upper, start,
 * identifiable}]`, `residuals`, `experiments: [{preset?, design_id?, rms_residual_nm,
 * rms_relative_residual, points: [{speed_rpm, measured_nm, model_nm, relative_residual, …}],
 * curve: [{speed_rpm, torque_nm}]}]`, `warnings: [{kind, parameters, message}]`, `convergence`,
 * `engine_evaluations`.
 */
export async function calibration(id) {
  return getJson(`/v1/calibrations/${enc(id)}`);
}

/** The calibration's fit as CSV or SVG: `{text, filename}`; `format` is `csv` or `svg`. */
export async function calibrationFit(id, format) {
  const type = format === "svg" ? "image/svg+xml" : "text/csv";
  const resp = await send("GET", `/v1/calibrations/${enc(id)}/fit.${format}`, { headers: { Accept: type } });
  return { text: await resp.text(), filename: filenameOf(resp, `calibration-${id}.${format}`) };
}

/** Stores experiment `experiment`'s design with the fitted coefficients: the stored design. */
export async function saveCalibratedDesign(id, { experiment, name }) {
  return (await postJson(`/v1/calibrations/${enc(id)}/design`, { experiment, name: name || null })).body;
}

// ---------------------------------------------------------------------------------------------
// Tolerance studies (docs/model.md §10).

/**
 * The inputs a study may vary, as the request's document lists them: the design fields' paths
 * (`geometry.clearance_mm`, `oil.temperature_c`, …) named in backticks in the description of
 * `inputs`, in its order.
 */
export async function toleranceInputs() {
  const body = (await openapi()).components.schemas.ToleranceStudyRequestBody;
  const text = body?.properties?.inputs?.description ?? "";
  const paths = [...text.matchAll(/`([a-z]+\.[a-z_]+)`/g)].map((m) => m[1]);
  return [...new Set(paths)];
}

/**
 * The distributions an input may take, from `DistributionSpec`: `[{name, description,
 * parameters: [{key, required}]}]`; a parameter that is not required (a normal's `mean`, a
 * lognormal's `median`) is the design's own value when left out.
 */
export async function distributions() {
  const doc = await openapi();
  const spec = deref(doc, { $ref: "#/components/schemas/DistributionSpec" });
  return (spec.oneOf ?? []).map((alt) => {
    const a = deref(doc, alt);
    // In the order people write them: the optional centre (mean, median) first, then the
    // required ones as `required` lists them (low, mode, high); `properties` is alphabetical.
    const required = (a.required ?? []).filter((k) => k !== "distribution");
    const optional = Object.keys(a.properties ?? {}).filter((k) => k !== "distribution" && !required.includes(k));
    const parameters = [...optional.map((key) => ({ key, required: false })), ...required.map((key) => ({ key, required: true }))];
    return { name: a.properties.distribution.enum[0], description: a.description ?? "", parameters };
  });
}

/**
 * Queues a study of `source`: `settings` are the speeds (as a sweep's), `inputs` (keyed by
 * path, each a distribution), `samples`, `method`, `seed` and `sensitivity`. The job.
 */
export async function submitToleranceStudy(source, settings) {
  return (await postJson("/v1/tolerance-studies", { ...designSource(source), ...settings })).body;
}

/**
 * Where a job is in the units it counts (a study's `sweep`s, a map's `slice`s), from its
 * progress as data: `{done, of}`, null where it does not say (its final progress is only "done").
 */
export function progressCount(progress, unit) {
  const counted = progress?.unit === unit;
  return { done: counted ? progress.step : null, of: counted ? progress.of : null };
}

/**
 * A finished study (`GET /v1/tolerance-studies/{id}`): `inputs`, `method`, `seed`, `samples`,
 * `sweeps`, `columns`; `nominal` (a sweep's `{summary, points}`); `statistics[metric]` with
 * `mean, sd, min, max, p05…p95` and the 90 % intervals `mean_ci, p05_ci, p50_ci, p95_ci`
 * (`{low, high}`), `no_rubbing_probability` for the rubbing speeds, every non-finite value
 * null; `bands: [{speed_rpm, torque_total_nm: {mean, p05, p25, p50, p75, p95}, torque_viscous_nm,
 * torque_collision_nm, contact_probability}]`; `sensitivity[metric][factor]` (`first_order`,
 * `total`, their `_ci`), null without sensitivity; `links` (`samples_csv`, `fan_svg`,
 * `contact_svg`, `tornado_svg` only with sensitivity).
 */
export async function toleranceStudy(id) {
  const body = await getJson(`/v1/tolerance-studies/${enc(id)}`);
  body.nominal.summary.contact_bands ??= [];
  body.sensitivity ??= null;
  return body;
}

/** The tornado's path for one metric (the route draws `peak_low_speed_torque_nm` without one). */
export function tornadoPath(links, metric) {
  return links.tornado_svg ? `${links.tornado_svg}?metric=${enc(metric)}` : null;
}

// ---------------------------------------------------------------------------------------------
// Drag maps (docs/model.md §11).

/**
 * Queues a map of `source`: `settings` are the speeds (as a sweep's), `oil_temperatures_c`
 * and, optionally, `supply_flows_l_min`. The job.
 */
export async function submitMap(source, settings) {
  return (await postJson("/v1/maps", { ...designSource(source), ...settings })).body;
}

/**
 * A finished map (`GET /v1/maps/{id}`): the axes `speeds_rpm`, `oil_temperatures_c`,
 * `supply_flows_l_min` (null without a flow axis) and `slices`, temperature outer and flow
 * inner, each `{oil_temperature_c, supply_flow_l_min, summary, points}` with the summary and
 * points of a sweep (`supply_flow_l_min` the flow used, the design's without a flow axis).
 * `links` are the exports' paths: `map_csv`, `modelica_txt` and `drag_fmu`.
 */
export async function map(id) {
  const body = await getJson(`/v1/maps/${enc(id)}`);
  body.supply_flows_l_min ??= null;
  for (const s of body.slices) s.summary.contact_bands ??= [];
  // The FMU is served beside the tables (`drag.fmu`), linked or not.
  body.links.drag_fmu ??= `${body.links.self}/drag.fmu`;
  return body;
}
