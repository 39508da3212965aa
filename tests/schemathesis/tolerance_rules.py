"""The rules of the tolerance inputs (MODEL.md §10; src/schema/tolerances.rs) that JSON Schema
cannot state, computed from the request alone: a tolerance study's `inputs` and a robust
optimisation's `tolerances`. The document states the rest (the nine keys, at least one, not both
clearance inputs, each parameter in its field's range, spreads at least 0).

Each input's distribution is centred on the design's value; `geometry.clearances_mm` is one
distribution per gap, the stated one (for a gap at h₀, the mean clearance) moved by the gap's
offset from h₀ (a lognormal scaled by h/h₀). The server checks, per distribution and stopping at
an input's first error: a normal's mean in the field's range (`mean`), then the parameters
against each other (uniform and triangular high ≥ low: `high`; low ≤ mode ≤ high: `mode`; a
normal's truncation holding a representable probability: `sd`), then every value the
distribution can give inside the range (`low` or `high` by the side it leaves; a normal's
`mean`, a lognormal's `median`, whose draws are cut at its quantiles [1e-6, 1 − 1e-6]).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from statistics import NormalDist
from typing import Any

# Each input's valid range [min, max], as the OpenAPI document states it (test_document.py
# holds this table to the document, which reads the service's one range table).
INPUT_RANGES: dict[str, tuple[float, float]] = {
    "geometry.clearance_mm": (1e-9, 10.0),
    "geometry.clearances_mm": (1e-9, 10.0),
    "dynamics.wobble_mrad": (0.0, 1000.0),
    "operation.supply_flow_l_min": (1e-6, 1e4),
    "oil.temperature_c": (-60.0, 400.0),
    "model.pump_coefficient": (0.0, 100.0),
    "oil.contact_angle_deg": (0.0, 180.0),
    "dynamics.friction_coefficient": (0.0, 10.0),
    "oil.surface_tension_n_m": (0.0, 10.0),
}
PARAMETERS = {
    "normal": ("mean", "sd"),
    "uniform": ("low", "high"),
    "triangular": ("low", "mode", "high"),
    "lognormal": ("median", "sigma_log"),
}
# A lognormal's draws lie within [median·exp(σ·Φ⁻¹(p)), median·exp(σ·Φ⁻¹(1 − p))], p = 1e-6
# (Φ⁻¹(1e-6) ≈ −4.7534; 1 − 1e-6 is a double a little off, as the server computes it too).
LOGNORMAL_TAIL = 1e-6
LOGNORMAL_Z = (NormalDist().inv_cdf(LOGNORMAL_TAIL), NormalDist().inv_cdf(1.0 - LOGNORMAL_TAIL))
# The server's Φ⁻¹ and this one may differ in the last digits: a lognormal's reach this close
# to a bound is judged by the server's arithmetic, and either answer is accepted.
REACH_TOLERANCE = 1e-9
# The server refuses a truncated normal whose interval holds less than the smallest normal
# double of probability; far above that, the two computations cannot disagree.
MASS_FLOOR = 1e-250


def _mean(values: list[float]) -> float:
    """The mean as the server sums it: left to right (Python's sum() compensates since 3.12)."""
    total = 0.0
    for v in values:
        total += v
    return total / len(values)


def gap_clearances(design: Mapping[str, Any]) -> list[float]:
    """Each gap's nominal clearance [mm]: the list, or clearance_mm for each of 2·plates gaps."""
    geometry = design["geometry"]
    listed = geometry.get("clearances_mm")
    if isinstance(listed, list):
        return list(listed)
    return [geometry["clearance_mm"]] * (2 * geometry["friction_plates"])


def nominal(design: Mapping[str, Any], path: str) -> float:
    """The design's value of an input (a clearance's is h₀, the mean of the list if any)."""
    if path in ("geometry.clearance_mm", "geometry.clearances_mm"):
        listed = design["geometry"].get("clearances_mm")
        if isinstance(listed, list) and listed:
            return _mean(listed)
        return design["geometry"]["clearance_mm"]
    section, name = path.split(".")
    return design[section][name]


def _normal_mass(mean: float, sd: float, low: float, high: float) -> float:
    """P(low ≤ X ≤ high) for X ~ N(mean, sd), mean inside [low, high]."""
    alpha, beta = (low - mean) / sd, (high - mean) / sd
    return 1.0 - 0.5 * math.erfc(-alpha / math.sqrt(2.0)) - 0.5 * math.erfc(beta / math.sqrt(2.0))


def _scaled(value: float, factor: float) -> float:
    try:
        return value * math.exp(factor)
    except OverflowError:
        return math.inf


def distribution_fault(
    spec: Mapping[str, Any],
    centre: float,
    bounds: tuple[float, float],
    shift: tuple[float, float] | None = None,
) -> set[str]:
    """The parameters the server may name for one distribution centred on `centre` (its
    field's value) in a field of range `bounds`; `shift` = (h − h₀, h/h₀) moves a stated gap
    distribution to a gap of nominal h. Empty when it is accepted."""
    lo, hi = bounds
    offset, scale = shift or (0.0, 1.0)

    def at(x: float) -> float:
        return x if offset == 0.0 else x + offset

    kind = spec.get("distribution")
    if kind == "normal":
        given, sd = spec.get("mean"), spec["sd"]
        mean = centre if given is None else at(given)
        if not lo <= mean <= hi:
            return {"mean"}
        if sd < 0:
            return {"sd"}
        if sd > 0 and lo != hi and _normal_mass(mean, sd, lo, hi) < MASS_FLOOR:
            return {"sd"}
        return set()
    if kind in ("uniform", "triangular"):
        low, high = at(spec["low"]), at(spec["high"])
        if high < low:
            return {"high"}
        if kind == "triangular" and not low <= at(spec["mode"]) <= high:
            return {"mode"}
        if low < lo:
            return {"low"}
        if high > hi:
            return {"high"}
        return set()
    if kind == "lognormal":
        given, sigma = spec.get("median"), spec["sigma_log"]
        median = centre if given is None else (given if scale == 1.0 else given * scale)
        if median <= 0:
            return {"median"}
        if sigma < 0:
            return {"sigma_log"}
        if sigma == 0:
            reach = (median, median)
            tolerance = 0.0
        else:
            reach = (_scaled(median, LOGNORMAL_Z[0] * sigma), _scaled(median, LOGNORMAL_Z[1] * sigma))
            tolerance = REACH_TOLERANCE
        if reach[0] < lo + tolerance * abs(lo) or reach[1] > hi - tolerance * abs(hi):
            return {"median"}
        return set()
    return set()


def input_fields(
    inputs: object, design: Mapping[str, Any] | None, field: str
) -> list[str]:
    """The fields (`{field}.{path}.{parameter}`) the server may name for `inputs` on
    `design`, the resolved design of the request. With a stored design (None) the design's
    values are unknown here: an input whose check depends on them may name any of its
    parameters."""
    if not isinstance(inputs, Mapping):
        return []
    fields: list[str] = []
    for path, spec in inputs.items():
        bounds = INPUT_RANGES.get(path)
        if bounds is None or not isinstance(spec, Mapping):
            continue
        name = f"{field}.{path}"
        if design is None:
            fields += [f"{name}.{p}" for p in PARAMETERS.get(spec.get("distribution"), ())]
            continue
        if path == "geometry.clearances_mm":
            h0 = nominal(design, path)
            faults: set[str] = set()
            for h in gap_clearances(design):
                faults = distribution_fault(spec, h, bounds, (h - h0, h / h0))
                if faults:
                    break
        else:
            faults = distribution_fault(spec, nominal(design, path), bounds)
        fields += [f"{name}.{p}" for p in sorted(faults)]
    return fields


def factor_count(inputs: Mapping[str, Any], design: Mapping[str, Any]) -> int:
    """The sensitivity factors: one per input, plus one per gap of geometry.clearances_mm."""
    count = 0
    for path in inputs:
        count += 1
        if path == "geometry.clearances_mm":
            count += len(gap_clearances(design))
    return count
