// The workbench's entry point: the token prompt, the views and the hash router
// (`#/design`, `#/sweep[/id]`, `#/optimise[/id]`, `#/calibrate[/id]`, `#/tolerance[/id]`,
// `#/map[/id]`, `#/jobs`).

import * as api from "./api.js";
import { h, replace } from "./dom.js";
import { onWorking } from "./state.js";
import { designView } from "./views/design.js";
import { sweepView } from "./views/sweep.js";
import { optimiseView } from "./views/optimise.js";
import { calibrateView } from "./views/calibrate.js";
import { toleranceView } from "./views/tolerance.js";
import { mapView } from "./views/map.js";
import { jobsView } from "./views/jobs.js";

const dialog = document.getElementById("token-dialog");
const input = document.getElementById("token-input");
const reason = document.getElementById("token-reason");

/**
 * The API's words with its `code` spans (Markdown backticks: "send `Authorization: Bearer
 * <token>`") as `<code>` elements, so that no raw backtick reaches the reader.
 */
function withCode(text) {
  return String(text)
    .split("`")
    .map((part, i) => (i % 2 === 1 ? h("code", {}, part) : part));
}

/** Asks for a token in a modal dialog; resolves to the token, or null when cancelled. */
function promptForToken(why, hadToken) {
  replace(reason, hadToken ? "The token was refused: " : "This service needs a bearer token: ", withCode(why));
  input.value = "";
  return new Promise((resolve) => {
    dialog.addEventListener(
      "close",
      () => resolve(dialog.returnValue === "ok" && input.value.trim() ? input.value.trim() : null),
      { once: true },
    );
    dialog.returnValue = "";
    dialog.showModal();
    input.focus();
  });
}
api.setTokenPrompt(promptForToken);

const sections = {
  design: document.getElementById("view-design"),
  sweep: document.getElementById("view-sweep"),
  optimise: document.getElementById("view-optimise"),
  calibrate: document.getElementById("view-calibrate"),
  tolerance: document.getElementById("view-tolerance"),
  map: document.getElementById("view-map"),
  jobs: document.getElementById("view-jobs"),
};
const views = {
  design: designView(sections.design),
  sweep: sweepView(sections.sweep),
  optimise: optimiseView(sections.optimise),
  calibrate: calibrateView(sections.calibrate),
  tolerance: toleranceView(sections.tolerance),
  map: mapView(sections.map),
  jobs: jobsView(sections.jobs),
};

onWorking((w) => {
  document.getElementById("working-name").textContent = w.label ?? "none yet";
});

let currentView = null;

/** Shows the view the hash names and hands it the rest of the hash (an id, if any). */
function route() {
  const [, name = "design", arg = null] = /^#\/(\w+)(?:\/([^/]+))?/.exec(location.hash) ?? [];
  const view = views[name] ? name : "design";
  for (const [key, section] of Object.entries(sections)) section.hidden = key !== view;
  for (const a of document.querySelectorAll("nav a[data-view]")) {
    if (a.dataset.view === view) a.setAttribute("aria-current", "page");
    else a.removeAttribute("aria-current");
  }
  const changed = currentView !== view;
  // The first view of a load keeps the focus where the browser puts it (the skip link comes first).
  const moveFocus = changed && currentView !== null;
  if (changed && currentView) views[currentView].hide?.();
  currentView = view;
  views[view].show?.(arg);
  if (changed) {
    document.title = `${view.charAt(0).toUpperCase()}${view.slice(1)} · wetclutch workbench`;
    if (moveFocus) sections[view].querySelector("h2")?.focus({ preventScroll: true });
  }
}

window.addEventListener("hashchange", route);

Promise.all(Object.values(views).map((v) => v.ready)).finally(() => {
  document.body.dataset.ready = "true";
});
route();
