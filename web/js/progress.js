// The live progress of one job: state, a progress bar fed by the job's event stream, the
// progress message, and a cancel button while the job can still be stopped.

import * as api from "./api.js";
import { h, uid, replace, shortId } from "./dom.js";

/**
 * A progress panel for `job` (as answered by a submission). `onEvent(job)` sees every event;
 * the returned promise resolves to the job in its final state.
 */
export function followWithProgress(slot, job, { title, onEvent } = {}) {
  const id = uid("progress");
  const state = h("span", { class: `state state-${job.state}`, "data-testid": "job-state" }, job.state);
  const bar = h("progress", { max: 1, value: job.progress?.fraction ?? 0, "aria-labelledby": `${id}-label` });
  const message = h("p", { class: "progress-message", "aria-live": "polite" }, job.progress?.message ?? "");
  const cancel = h("button", { type: "button", onclick: () => api.cancelJob(job.id).then(update).catch(showError) }, "Cancel");
  const error = h("p", { class: "error", hidden: true });
  const panel = h(
    "div",
    { class: "job-progress", "data-job": job.id },
    h("p", { id: `${id}-label` }, title ?? "Job", " ", h("a", { href: `#/jobs/${job.id}` }, h("code", {}, shortId(job.id))), " ", state),
    bar,
    message,
    cancel,
    error,
  );
  replace(slot, panel);
  function update(j) {
    state.textContent = j.state;
    state.className = `state state-${j.state}`;
    bar.value = j.state === "succeeded" ? 1 : j.progress?.fraction ?? 0;
    bar.setAttribute("aria-valuetext", `${Math.round(bar.value * 100)} %, ${j.state}`);
    message.textContent = j.error?.message ?? j.progress?.message ?? "";
    cancel.hidden = api.isFinal(j);
    cancel.disabled = j.cancel_requested;
    if (j.cancel_requested && !api.isFinal(j)) cancel.textContent = "Cancelling…";
    onEvent?.(j);
  }
  function showError(e) {
    error.hidden = false;
    error.textContent = e.message;
  }
  update(job);
  return api.followJob(job.id, update).then((final) => {
    update(final);
    return final;
  });
}
