// The groove sketch: the friction surface (the annulus r_i…r_o) with its `count` grooves, each
// the natural cubic spline through the five profile nodes of MODEL.md §2, drawn `width_mm`
// wide across its centreline. Angles θ grow counter-clockwise, the direction the plate turns,
// so a groove with β < 0 (spiral70) trails the rotation.

import { h, fmt } from "./dom.js";

/** Second derivatives of the natural cubic spline through (xs, ys): M₀ = Mₙ = 0, Thomas algorithm. */
function moments(xs, ys) {
  const n = xs.length;
  const m = new Array(n).fill(0);
  if (n < 3) return m;
  const a = [], b = [], c = [], d = [];
  for (let i = 1; i < n - 1; i++) {
    const h0 = xs[i] - xs[i - 1];
    const h1 = xs[i + 1] - xs[i];
    a.push(h0);
    b.push(2 * (h0 + h1));
    c.push(h1);
    d.push(6 * ((ys[i + 1] - ys[i]) / h1 - (ys[i] - ys[i - 1]) / h0));
  }
  for (let i = 1; i < b.length; i++) {
    const w = a[i] / b[i - 1];
    b[i] -= w * c[i - 1];
    d[i] -= w * d[i - 1];
  }
  for (let i = b.length - 1; i >= 0; i--) {
    m[i + 1] = (d[i] - (i + 1 < b.length ? c[i] * m[i + 2] : 0)) / b[i];
  }
  return m;
}

/** The natural cubic spline through (xs, ys) as a function (linear beyond the ends). */
export function naturalSpline(xs, ys) {
  const m = moments(xs, ys);
  const n = xs.length;
  return (x) => {
    let i = 0;
    while (i < n - 2 && x > xs[i + 1]) i++;
    const hh = xs[i + 1] - xs[i];
    const t0 = xs[i + 1] - x;
    const t1 = x - xs[i];
    return (
      (m[i] * t0 ** 3 + m[i + 1] * t1 ** 3) / (6 * hh) +
      (ys[i] / hh - (m[i] * hh) / 6) * t0 +
      (ys[i + 1] / hh - (m[i + 1] * hh) / 6) * t1
    );
  };
}

const DEG = Math.PI / 180;

/** θ⁰(r) in radians for an initial profile, given the groove root radius r_g. */
function initialProfile(initial, rg) {
  if (initial === "spiral70") return (r) => -Math.tan(70 * DEG) * Math.log(r / rg);
  if (Array.isArray(initial) && initial.length >= 2) {
    const f = naturalSpline(initial.map((p) => p[0]), initial.map((p) => p[1] * DEG));
    return f;
  }
  return () => 0;
}

/** The five profile nodes [r_mm, θ_rad] of a design's grooves (MODEL.md §2). */
export function profileNodes(geometry, grooves) {
  const ri = geometry.inner_radius_mm;
  const ro = geometry.outer_radius_mm;
  const rg = ri + (grooves.dam_ratio ?? 0) * (ro - ri);
  const theta0 = initialProfile(grooves.profile?.initial ?? "radial", rg);
  const offsets = grooves.profile?.offsets_deg ?? [0, 0, 0, 0];
  return [0, 1, 2, 3, 4].map((k) => {
    const r = rg + (k * (ro - rg)) / 4;
    return [r, theta0(r) + (k === 0 ? 0 : (offsets[k - 1] ?? 0) * DEG)];
  });
}

function valid(design) {
  const g = design?.geometry;
  return g && Number.isFinite(g.inner_radius_mm) && Number.isFinite(g.outer_radius_mm) && g.inner_radius_mm > 0 && g.outer_radius_mm > g.inner_radius_mm;
}

/**
 * An SVG sketch of `design` (a complete design: defaults filled in). `label` names the figure
 * for assistive technology; the description says what is drawn.
 */
export function grooveSketch(design, { size = 260, label = "Groove sketch" } = {}) {
  if (!valid(design)) {
    return h("p", { class: "sketch-empty" }, "No sketch: the radii are not a valid annulus.");
  }
  const { inner_radius_mm: ri, outer_radius_mm: ro } = design.geometry;
  const grooves = design.grooves;
  const extent = ro * 1.04;
  const svg = h("svg:svg", {
    viewBox: `${-extent} ${-extent} ${2 * extent} ${2 * extent}`,
    width: size,
    height: size,
    role: "img",
    class: "sketch",
  });
  const clipId = `clip-${Math.random().toString(36).slice(2)}`;
  svg.append(
    h("svg:title", {}, label),
    h("svg:defs", {}, h("svg:clipPath", { id: clipId }, h("svg:circle", { r: ro }))),
    h("svg:circle", { r: ro, class: "land" }),
  );
  let description;
  if (!grooves) {
    description = `Smooth plate, r ${fmt(ri)}–${fmt(ro)} mm.`;
  } else {
    const nodes = profileNodes(design.geometry, grooves);
    const centre = naturalSpline(nodes.map((n) => n[0]), nodes.map((n) => n[1]));
    const rg = nodes[0][0];
    const steps = 48;
    const points = Array.from({ length: steps + 1 }, (_, i) => {
      const r = rg + ((ro - rg) * i) / steps;
      return [r, centre(r)];
    });
    const count = Math.max(0, Math.min(400, Math.round(grooves.count ?? 0)));
    const width = Math.max(grooves.width_mm ?? 0, 0);
    const g = h("svg:g", { "clip-path": `url(#${clipId})` });
    for (let j = 0; j < count; j++) {
      const turn = (2 * Math.PI * j) / count;
      const d = points
        .map(([r, t], i) => `${i ? "L" : "M"}${(r * Math.cos(t + turn)).toFixed(3)},${(-r * Math.sin(t + turn)).toFixed(3)}`)
        .join("");
      g.append(h("svg:path", { d, class: "groove", "stroke-width": width }));
    }
    svg.append(g);
    if (rg > ri) svg.append(h("svg:circle", { r: rg, class: "dam-line" }));
    for (const [r, t] of nodes) {
      svg.append(h("svg:circle", { cx: r * Math.cos(t), cy: -r * Math.sin(t), r: ro * 0.018, class: "node" }));
    }
    const initial = Array.isArray(grooves.profile?.initial) ? "custom-curve" : grooves.profile?.initial ?? "radial";
    description = `${count} ${initial} grooves, ${fmt(width)} mm wide and ${fmt(grooves.depth_mm)} mm deep, on r ${fmt(ri)}–${fmt(ro)} mm; the dots are the five profile nodes of the first groove.`;
  }
  svg.append(h("svg:circle", { r: ri, class: "bore" }), h("svg:desc", {}, description));
  svg.setAttribute("aria-label", `${label}: ${description}`);
  return svg;
}
