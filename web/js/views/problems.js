// The summary of a refused request: the problem's title and detail, and every field error as a
// button that moves the focus to its field (the errors are also shown next to the fields).

import { h, replace } from "../dom.js";

/** Fills `el` with `problem` and its field `errors`; `focus(field)` moves to a field. */
export function errorSummary(el, problem, errors, focus) {
  const count = errors.length;
  replace(
    el,
    h("h3", {}, problem.title ?? "The request was refused"),
    problem.detail ? h("p", {}, problem.detail) : null,
    count
      ? h(
          "ul",
          {},
          errors.map((e) =>
            h("li", {}, h("button", { type: "button", class: "link", onclick: () => focus(e.field) }, h("code", {}, e.field || "(request)")), ` ${e.message}`),
          ),
        )
      : null,
  );
  el.setAttribute("role", "alert");
  el.hidden = false;
}

/** Hides the summary. */
export function clearSummary(el) {
  el.hidden = true;
  el.replaceChildren();
}
