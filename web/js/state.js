// The working design, shared by the views: the Design view edits it, the Sweep view sweeps it
// and the Optimise view optimises its grooves. `design_id` is set while it is an unmodified
// stored design (then requests name it by id); `design` is the design as the form reads it
// (fields left empty take the API's defaults) and `complete` the same with the defaults filled
// in (for drawing it); `from` names the view that set it.

const listeners = new Set();
let current = { label: null, design: null, complete: null, design_id: null };

export function working() {
  return current;
}

export function setWorking(next) {
  current = { ...current, ...next };
  for (const fn of listeners) fn(current);
}

export function onWorking(fn) {
  listeners.add(fn);
}

const errorListeners = new Set();

/** Field errors of a request that named the working design (`design.…`), for the Design view. */
export function reportDesignErrors(errors) {
  for (const fn of errorListeners) fn(errors);
}

export function onDesignErrors(fn) {
  errorListeners.add(fn);
}

const sweepListeners = new Set();

/** Asks the Sweep view to sweep `source` (`{design_id}` or `{design}`) now, under `label`. */
export function requestSweep(source, label) {
  for (const fn of sweepListeners) fn(source, label);
}

export function onSweepRequest(fn) {
  sweepListeners.add(fn);
}
