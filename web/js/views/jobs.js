// The Jobs view: every job, newest first, filtered by state and kind (every kind the API
// lists), page by page; cancel a queued or running one; open a finished one's results. While
// a job on the page is queued or running, the page refreshes itself every two seconds.

import * as api from "../api.js";
import { h, replace, shortId, status, table, when } from "../dom.js";

const REFRESH_MS = 2000;

function resultLink(job) {
  if (job.state !== "succeeded") return null;
  if (job.kind === "sweep") return h("a", { href: `#/sweep/${job.id}` }, "curve");
  if (job.kind === "optimization") return h("a", { href: `#/optimise/${job.id}` }, "results");
  if (job.kind === "calibration") return h("a", { href: `#/calibrate/${job.id}` }, "fit");
  if (job.kind === "tolerance_study") return h("a", { href: `#/tolerance/${job.id}` }, "study");
  if (job.kind === "map") return h("a", { href: `#/map/${job.id}` }, "map");
  return null;
}

export function jobsView(section) {
  const heading = h("h2", { id: "h-jobs", tabindex: "-1" }, "Jobs");
  const stateSelect = h("select", { id: "jobs-state" }, h("option", { value: "" }, "any"), api.JOB_STATES.map((s) => h("option", { value: s }, s)));
  const kindSelect = h("select", { id: "jobs-kind" }, h("option", { value: "" }, "any"));
  const limitSelect = h("select", { id: "jobs-limit" }, [10, 20, 50, 100].map((n) => h("option", { value: n, selected: n === 20 }, String(n))));
  const newer = h("button", { type: "button", id: "jobs-newer" }, "← Newer");
  const older = h("button", { type: "button", id: "jobs-older" }, "Older →");
  const refresh = h("button", { type: "button", id: "jobs-refresh" }, "Refresh");
  const statusLine = h("p", { class: "status", role: "status" });
  const listSlot = h("div", { id: "jobs-list" });
  // The kinds come from the API's own document, so a new kind of job is never left out.
  const kindsReady = api
    .jobKinds()
    .then((kinds) => kindSelect.append(...kinds.map((k) => h("option", { value: k }, k))))
    .catch((e) => status(statusLine, "error", `Could not read the job kinds: ${e.message}`));
  replace(
    section,
    heading,
    h(
      "form",
      { class: "toolbar", novalidate: true, "aria-label": "Job filters", onsubmit: (e) => e.preventDefault() },
      h("label", { for: "jobs-state" }, "State"),
      stateSelect,
      h("label", { for: "jobs-kind" }, "Kind"),
      kindSelect,
      h("label", { for: "jobs-limit" }, "Per page"),
      limitSelect,
      refresh,
    ),
    listSlot,
    h("nav", { class: "toolbar", "aria-label": "Job pages" }, newer, older),
    statusLine,
  );

  /** Cursors of the pages before the current one (the first page has none). */
  let cursors = [];
  let cursor = null;
  let next = null;
  let timer = null;
  let visible = false;

  /** The number of the latest load: an earlier one still in flight (a refresh that the user's
   * click on "Older" overtook) is dropped when it answers, so it cannot draw a stale page. */
  let latest = 0;

  async function load() {
    clearTimeout(timer);
    const mine = ++latest;
    try {
      const page = await api.jobs({ state: stateSelect.value || undefined, kind: kindSelect.value || undefined, limit: Number(limitSelect.value), cursor: cursor ?? undefined });
      if (mine !== latest) return;
      next = page.next;
      draw(page.items);
      newer.disabled = cursors.length === 0 && cursor === null;
      older.disabled = !next;
      if (visible && page.items.some((j) => !api.isFinal(j))) timer = setTimeout(load, REFRESH_MS);
    } catch (e) {
      status(statusLine, "error", `Could not list the jobs: ${e.message}`);
    }
  }

  function draw(items) {
    replace(
      listSlot,
      items.length
        ? table(
            [
              { label: "Job", value: (j) => h("code", {}, j.id) },
              { label: "Kind", value: (j) => j.kind },
              { label: "State", value: (j) => h("span", { class: `state state-${j.state}` }, j.state) },
              {
                label: "Progress",
                value: (j) => h("span", {}, h("progress", { max: 1, value: j.state === "succeeded" ? 1 : j.progress.fraction, "aria-label": `Progress of ${shortId(j.id)}` }), " ", j.error?.message ?? j.progress.message),
              },
              { label: "Created", value: (j) => when(j.created_at) },
              { label: "Finished", value: (j) => when(j.finished_at) },
              {
                label: "Actions",
                value: (j) =>
                  h(
                    "span",
                    { class: "actions" },
                    resultLink(j),
                    api.isFinal(j) ? null : h("button", { type: "button", disabled: j.cancel_requested, onclick: () => cancel(j) }, j.cancel_requested ? "Cancelling…" : "Cancel"),
                  ),
              },
            ],
            items,
            { caption: "Jobs, newest first", rowAttrs: (j) => ({ "data-job": j.id, "data-state": j.state, "data-kind": j.kind }) },
          )
        : h("p", {}, "No jobs match."),
    );
  }

  async function cancel(j) {
    try {
      const after = await api.cancelJob(j.id);
      status(statusLine, "ok", `Cancel requested for ${shortId(j.id)}: it is ${after.state}.`);
    } catch (e) {
      status(statusLine, "error", `Could not cancel ${shortId(j.id)}: ${e.message}`);
    }
    load();
  }

  function restart() {
    cursors = [];
    cursor = null;
    load();
  }
  for (const el of [stateSelect, kindSelect, limitSelect]) el.addEventListener("change", restart);
  refresh.addEventListener("click", load);
  older.addEventListener("click", () => {
    if (!next) return;
    cursors.push(cursor);
    cursor = next;
    load();
  });
  newer.addEventListener("click", () => {
    if (!cursors.length) return;
    cursor = cursors.pop();
    load();
  });

  return {
    ready: kindsReady,
    show() {
      visible = true;
      load();
    },
    hide() {
      visible = false;
      clearTimeout(timer);
    },
  };
}
