"""The request rules of the wetclutch API that JSON Schema cannot state, computed here from the
request alone, independently of the server: relations between fields (r_i < r_o, a range's
ends), physics closed forms (the groove fraction γ along the centreline of MODEL.md §2, the oil
grade of MODEL.md §1) and budgets that multiply fields (README "Budget limits"). The rules the
document states as keywords (one base of `design_id` and `preset`, a speed list or a range, the
form of an id) are not here: a request that breaks them is not schema-valid.

`violations(path, body)` answers, for a request body of one of the POST operations, which
fields break such a rule, named as the server names them (`design.geometry.outer_radius_mm`).
hooks.py uses it to accept exactly those 422 answers to schema-valid requests; every other
rejection of a schema-valid request stays a failure.

Defaults are the reference design of MODEL.md §8 and the README's documented defaults.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from tolerance_rules import INPUT_RANGES, LOGNORMAL_Z, factor_count, input_fields

REFERENCE_DESIGN: dict[str, Any] = {
    "geometry": {
        "inner_radius_mm": 70.0,
        "outer_radius_mm": 100.0,
        "friction_plates": 2,
        "clearance_mm": 0.2,
        "clearances_mm": None,
    },
    "grooves": {
        "count": 18,
        "depth_mm": 0.5,
        "width_mm": 3.0,
        "dam_ratio": 0.0,
        "profile": {"initial": "radial", "offsets_deg": [0.0, 0.0, 0.0, 0.0]},
    },
    "oil": {
        "temperature_c": 40.0,
        "nu40_mm2_s": 35.0,
        "nu100_mm2_s": 7.5,
        "density15_kg_m3": 850.0,
        "viscosity_pa_s": None,
        "density_kg_m3": None,
        "surface_tension_n_m": 0.03,
        "contact_angle_deg": 30.0,
    },
    "model": {"radial_nodes": 201, "strips": 36, "pump_coefficient": 0.06},
    "dynamics": {"wobble_mrad": 8.0, "friction_coefficient": 0.12},
    "operation": {"supply_flow_l_min": 1.5},
}

# MODEL.md §2: smooth has no grooves; spiral70 is radial's groove on the 70° log spiral.
PRESET_GROOVES: dict[str, Any] = {
    "smooth": None,
    "radial": REFERENCE_DESIGN["grooves"],
    "spiral70": {
        **REFERENCE_DESIGN["grooves"],
        "profile": {"initial": "spiral70", "offsets_deg": [0.0, 0.0, 0.0, 0.0]},
    },
}

SPEED_RANGE_DEFAULTS = {"from_rpm": 100.0, "to_rpm": 6000.0, "step_rpm": 100.0}
MAX_SPEED_POINTS = 10_000
MAX_GRID_WORK = 100_000_000
REPORT_GRID_STEP_RPM = 100.0
OPTIMIZATION_DEFAULTS = {
    "mode": "surrogate",
    "population": 100,
    "generations": 200,
    "max_rpm": 5000.0,
    "contact_area_min": 0.6,
    "contact_area_max": 0.9,
    "samples": 150,
    "objectives": ["peak_low_speed_torque", "torque_high"],
}
ROBUST_DEFAULTS = {"samples": 32, "study_samples": 256}
MAX_SEARCH_SAMPLES = 256
MAX_STUDY_SAMPLES = 4096
MAX_ROBUST_SPEED_POINTS = 5_000_000
MAX_BUDGET = {"surrogate": 200_000, "direct": 20_000}
STUDY_DEFAULTS = {"samples": 256, "method": "sobol"}
MAX_STUDY_SPEED_POINTS = 250_000
MAX_MAP_GRID_POINTS = 50_000
BOUND_NAMES = ("groove_count", "groove_depth_mm", "groove_width_mm", "dam_ratio", "offset_deg")
# γ is sampled along the groove here and in the engine; a design this close to γ = 1 is judged
# by the engine's sampling, not this one.
GAMMA_TOLERANCE = 1e-3

Fields = list[str]


def finite(*values: object) -> bool:
    return all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        for v in values
    )


def section(given: object, base: Mapping[str, Any]) -> dict[str, Any]:
    """A design section with its missing fields taken from `base`."""
    merged = dict(base)
    if isinstance(given, Mapping):
        merged.update({k: v for k, v in given.items()})
    return merged


def resolve_design(body: Mapping[str, Any]) -> dict[str, Any] | None:
    """The design a request describes: the inline design over the preset (or the reference
    design), section by section. None when it comes from a stored design (`design_id`)."""
    if isinstance(body.get("design_id"), str):
        return None
    preset = body.get("preset")
    base = dict(REFERENCE_DESIGN)
    if isinstance(preset, str) and preset in PRESET_GROOVES:
        base["grooves"] = PRESET_GROOVES[preset]
    given = body.get("design")
    given = given if isinstance(given, Mapping) else {}
    design: dict[str, Any] = {}
    for name in ("geometry", "oil", "model", "dynamics", "operation"):
        design[name] = section(given.get(name), base[name])
    if "grooves" in given:
        grooves = given["grooves"]
        design["grooves"] = (
            None
            if grooves is None
            else section(grooves, base["grooves"] or REFERENCE_DESIGN["grooves"])
        )
    else:
        design["grooves"] = base["grooves"]
    if isinstance(design["grooves"], dict):
        design["grooves"]["profile"] = section(
            design["grooves"].get("profile"), REFERENCE_DESIGN["grooves"]["profile"]
        )
    return design


class NaturalSpline:
    """The natural cubic spline through (x, y) nodes (second derivative 0 at both ends)."""

    def __init__(self, xs: Sequence[float], ys: Sequence[float]) -> None:
        n = len(xs)
        self.xs, self.ys = list(xs), list(ys)
        h = [xs[i + 1] - xs[i] for i in range(n - 1)]
        # Tridiagonal system for the second derivatives m[1..n-2] (Thomas algorithm).
        m = [0.0] * n
        if n > 2:
            sub = [h[i - 1] for i in range(1, n - 1)]
            diag = [2.0 * (h[i - 1] + h[i]) for i in range(1, n - 1)]
            sup = [h[i] for i in range(1, n - 1)]
            rhs = [
                6.0 * ((ys[i + 1] - ys[i]) / h[i] - (ys[i] - ys[i - 1]) / h[i - 1])
                for i in range(1, n - 1)
            ]
            for i in range(1, len(diag)):
                w = sub[i] / diag[i - 1]
                diag[i] -= w * sup[i - 1]
                rhs[i] -= w * rhs[i - 1]
            sol = [0.0] * len(diag)
            sol[-1] = rhs[-1] / diag[-1]
            for i in range(len(diag) - 2, -1, -1):
                sol[i] = (rhs[i] - sup[i] * sol[i + 1]) / diag[i]
            m[1 : n - 1] = sol
        self.m, self.h = m, h

    def _segment(self, x: float) -> int:
        for i in range(len(self.h)):
            if x <= self.xs[i + 1]:
                return i
        return len(self.h) - 1

    def value(self, x: float) -> float:
        i = self._segment(x)
        h, a, b = self.h[i], self.xs[i + 1] - x, x - self.xs[i]
        m0, m1 = self.m[i], self.m[i + 1]
        return (
            m0 * a**3 / (6 * h)
            + m1 * b**3 / (6 * h)
            + (self.ys[i] / h - m0 * h / 6) * a
            + (self.ys[i + 1] / h - m1 * h / 6) * b
        )

    def slope(self, x: float) -> float:
        i = self._segment(x)
        h, a, b = self.h[i], self.xs[i + 1] - x, x - self.xs[i]
        m0, m1 = self.m[i], self.m[i + 1]
        return (
            -m0 * a**2 / (2 * h)
            + m1 * b**2 / (2 * h)
            - (self.ys[i] / h - m0 * h / 6)
            + (self.ys[i + 1] / h - m1 * h / 6)
        )


def max_groove_fraction(grooves: Mapping[str, Any], r_i: float, r_o: float) -> float | None:
    """max γ(r) = N·w·√(1 + (r·θ')²)/(2π·r) over [r_g, r_o] along the centreline of MODEL.md
    §2 (the natural spline through five nodes r_g + k(r_o − r_g)/4 at θ⁰(r_k) + offset_k); None
    when the profile is not usable (another rule names it)."""
    count, width, dam = grooves.get("count"), grooves.get("width_mm"), grooves.get("dam_ratio")
    profile = grooves["profile"]
    offsets = profile.get("offsets_deg")
    if not (finite(count, width, dam) and isinstance(offsets, list) and len(offsets) == 4):
        return None
    if not finite(*offsets) or not 0.0 <= dam < 1.0:
        return None
    r_g = r_i + dam * (r_o - r_i)
    initial = profile.get("initial")
    if initial == "radial":
        def theta0(_r: float) -> float:
            return 0.0
    elif initial == "spiral70":
        lead = math.tan(math.radians(70.0))

        def theta0(r: float) -> float:
            return -lead * math.log(r / r_g)
    elif isinstance(initial, list) and len(initial) >= 2:
        radii = [n[0] for n in initial]
        if any(b <= a for a, b in zip(radii, radii[1:])):
            return None
        curve = NaturalSpline(radii, [math.radians(n[1]) for n in initial])

        def theta0(r: float) -> float:
            return curve.value(r)
    else:
        return None
    node_r = [r_g + k * (r_o - r_g) / 4 for k in range(4)] + [r_o]
    if any(b <= a for a, b in zip(node_r, node_r[1:])):
        # A grooved band too narrow for five distinct nodes in floating point.
        return None
    node_theta = [theta0(r) + (0.0 if k == 0 else math.radians(offsets[k - 1]))
                  for k, r in enumerate(node_r)]
    centreline = NaturalSpline(node_r, node_theta)
    worst = 0.0
    samples = 2000
    for j in range(samples + 1):
        r = r_g + (r_o - r_g) * j / samples
        lean = r * centreline.slope(r)
        worst = max(worst, count * width * math.sqrt(1.0 + lean * lean) / (2 * math.pi * r))
    return worst


def walther_viscosity_mm2_s(nu40: float, nu100: float, temperature_c: float) -> float:
    """MODEL.md §1, Walther/ASTM D341: log10(log10(ν + 0.7)) = A − B·log10(T_K) through
    (313.15 K, ν₄₀) and (373.15 K, ν₁₀₀); inf where the formula overflows."""
    try:
        w40 = math.log10(math.log10(nu40 + 0.7))
        w100 = math.log10(math.log10(nu100 + 0.7))
        b = (w40 - w100) / (math.log10(373.15) - math.log10(313.15))
        a = w40 + b * math.log10(313.15)
        return float(10 ** (10 ** (a - b * math.log10(temperature_c + 273.15))) - 0.7)
    except (OverflowError, ValueError, ZeroDivisionError):
        return math.inf


def oil_density_kg_m3(density15: float, temperature_c: float) -> float:
    """MODEL.md §1: ρ(T) = ρ₁₅·(1 − 0.00065·(T − 15 °C))."""
    return density15 * (1 - 0.00065 * (temperature_c - 15.0))


def oil_grade_fields(oil: Mapping[str, Any]) -> Fields:
    """The grade must give a finite positive viscosity and density at the oil's temperature,
    unless they are given directly (MODEL.md §1)."""
    t, nu40, nu100, rho15 = (
        oil.get("temperature_c"),
        oil.get("nu40_mm2_s"),
        oil.get("nu100_mm2_s"),
        oil.get("density15_kg_m3"),
    )
    if not finite(t, nu40, nu100, rho15) or nu100 >= nu40 or nu100 <= 0.3:
        return []
    rho = oil.get("density_kg_m3")
    if rho is None:
        rho = oil_density_kg_m3(rho15, t)
        if not (math.isfinite(rho) and rho > 0):
            return ["oil.temperature_c"]
    if oil.get("viscosity_pa_s") is None:
        mu = walther_viscosity_mm2_s(nu40, nu100, t) * 1e-6 * rho
        if not (math.isfinite(mu) and mu > 0):
            return ["oil.temperature_c"]
    return []


def design_fields(design: Mapping[str, Any]) -> Fields:
    """Cross-field and physics rules of one design, fields relative to the design."""
    fields: Fields = []
    geometry = design["geometry"]
    r_i, r_o = geometry.get("inner_radius_mm"), geometry.get("outer_radius_mm")
    radii_ok = finite(r_i, r_o) and r_i > 0 and r_o > 0
    if radii_ok and r_o <= r_i:
        fields.append("geometry.outer_radius_mm")
        radii_ok = False
    plates, clearances = geometry.get("friction_plates"), geometry.get("clearances_mm")
    if isinstance(clearances, list) and isinstance(plates, int) and len(clearances) != 2 * plates:
        fields.append("geometry.clearances_mm")
    grooves = design["grooves"]
    if isinstance(grooves, dict) and radii_ok:
        count, width, dam = grooves.get("count"), grooves.get("width_mm"), grooves.get("dam_ratio")
        initial = grooves["profile"].get("initial")
        if finite(count, width, dam) and 0.0 <= dam < 1.0:
            r_g = r_i + dam * (r_o - r_i)
            if count * width >= 2 * math.pi * r_g:
                fields.append("grooves.width_mm")
            if isinstance(initial, list) and len(initial) >= 2 and all(
                isinstance(n, list) and len(n) == 2 and finite(*n) for n in initial
            ):
                radii = [n[0] for n in initial]
                bad = next((i for i in range(1, len(radii)) if radii[i] <= radii[i - 1]), None)
                if bad is not None:
                    fields.append(f"grooves.profile.initial[{bad}][0]")
                elif radii[0] > r_g + 1e-9 * r_o or radii[-1] < r_o - 1e-9 * r_o:
                    fields.append("grooves.profile.initial")
            if "grooves.width_mm" not in fields and not any(
                f.startswith("grooves.profile.initial") for f in fields
            ):
                gamma = max_groove_fraction(grooves, r_i, r_o)
                if gamma is not None and gamma >= 1.0 - GAMMA_TOLERANCE:
                    fields.append("grooves.width_mm")
    oil = design["oil"]
    nu40, nu100 = oil.get("nu40_mm2_s"), oil.get("nu100_mm2_s")
    if finite(nu40, nu100) and nu40 > 0.3 and nu100 > 0.3 and nu100 >= nu40:
        fields.append("oil.nu100_mm2_s")
    fields.extend(oil_grade_fields(oil))
    return fields


def grid_budget_fields(design: Mapping[str, Any] | None, points: int) -> Fields:
    """README: radial_nodes × strips × speed points at most 10⁸ per sweep."""
    if design is None:
        return []
    nodes, strips = design["model"].get("radial_nodes"), design["model"].get("strips")
    if isinstance(nodes, int) and isinstance(strips, int) and nodes * strips * points > MAX_GRID_WORK:
        return ["design.model"]
    return []


def range_points(start: float, stop: float, step: float) -> int:
    return math.floor((stop - start) / step + 1e-9) + 1


def speed_count(body: Mapping[str, Any]) -> int | None:
    """The number of speed points of a request's speeds, None when they break a rule."""
    speeds = body.get("speeds_rpm")
    if isinstance(speeds, list):
        return len(speeds)
    values = {k: body.get(k) if body.get(k) is not None else v
              for k, v in SPEED_RANGE_DEFAULTS.items()}
    start, stop, step = values["from_rpm"], values["to_rpm"], values["step_rpm"]
    if not (finite(start, stop, step) and start > 0 and stop >= start and step > 0):
        return None
    if not math.isfinite((stop - start) / step):
        return None
    points = range_points(start, stop, step)
    return points if points <= MAX_SPEED_POINTS else None


def sweep_fields(body: Mapping[str, Any]) -> Fields:
    fields: Fields = []
    speeds = body.get("speeds_rpm")
    # A list together with range fields is not schema-valid (the document states it): only the
    # list's budget is judged here.
    if isinstance(speeds, list):
        return grid_budget_fields(resolve_design(body), len(speeds))
    values = {k: body.get(k) if body.get(k) is not None else v
              for k, v in SPEED_RANGE_DEFAULTS.items()}
    start, stop, step = values["from_rpm"], values["to_rpm"], values["step_rpm"]
    if not (finite(start, stop, step) and start > 0 and stop > 0 and step > 0):
        return fields
    if stop < start:
        return ["to_rpm"]
    if not math.isfinite((stop - start) / step):
        return ["step_rpm"]
    points = range_points(start, stop, step)
    if points > MAX_SPEED_POINTS:
        return ["step_rpm"]
    return grid_budget_fields(resolve_design(body), points)


def optimization_fields(body: Mapping[str, Any]) -> Fields:
    fields: Fields = []
    mode = body.get("mode") or OPTIMIZATION_DEFAULTS["mode"]
    population = body.get("population") or OPTIMIZATION_DEFAULTS["population"]
    generations = body.get("generations") or OPTIMIZATION_DEFAULTS["generations"]
    if (
        isinstance(population, int)
        and isinstance(generations, int)
        and mode in MAX_BUDGET
        and population * generations > MAX_BUDGET[mode]
    ):
        fields += ["population", "generations"]
    constraints = body.get("constraints") or {}
    objectives = body.get("objectives") or {}
    low = constraints.get("contact_area_min", OPTIMIZATION_DEFAULTS["contact_area_min"])
    high = constraints.get("contact_area_max", OPTIMIZATION_DEFAULTS["contact_area_max"])
    if finite(low, high) and low >= high:
        fields.append("constraints.contact_area_max")
    max_rpm = objectives.get("max_rpm", OPTIMIZATION_DEFAULTS["max_rpm"])
    for name in ("critical_rubbing_min_rpm", "sustained_rubbing_min_rpm"):
        limit = constraints.get(name)
        if finite(limit, max_rpm) and limit > max_rpm:
            fields.append(f"constraints.{name}")
    bounds = body.get("bounds") or {}
    for name in BOUND_NAMES:
        pair = bounds.get(name)
        if isinstance(pair, list) and len(pair) == 2 and finite(*pair):
            low_b, high_b = pair
            if low_b >= high_b or (
                name == "groove_count" and math.floor(high_b) < math.ceil(low_b)
            ):
                fields.append(f"bounds.{name}")
                break
    if finite(max_rpm) and max_rpm > 0:
        fields += grid_budget_fields(
            resolve_design(body), math.floor(max_rpm / REPORT_GRID_STEP_RPM)
        )
    return fields + robust_fields(body, objectives, constraints)


def sobol_size(n: object, most: int) -> bool:
    """A scrambled Sobol' sample's size: a power of two from 2 to `most`."""
    return isinstance(n, int) and 2 <= n <= most and n & (n - 1) == 0


def robust_budget(body: Mapping[str, Any], samples: int, study_samples: int) -> int:
    """src/schema/robust.rs: (candidates × samples + stages × population × study samples) ×
    speeds, the candidates those of surrogate mode (its samples and one verified population per
    stage) or direct mode (population × (generations + 1) per stage), the speeds the 100 rpm
    reporting grid's up to max_rpm."""
    stages = 1 if body.get("strategy") == "joint" else 2
    population = body.get("population") or OPTIMIZATION_DEFAULTS["population"]
    if (body.get("mode") or OPTIMIZATION_DEFAULTS["mode"]) == "direct":
        generations = body.get("generations") or OPTIMIZATION_DEFAULTS["generations"]
        candidates = stages * population * (generations + 1)
    else:
        candidates = stages * ((body.get("samples") or OPTIMIZATION_DEFAULTS["samples"]) + population)
    objectives = body.get("objectives") or {}
    max_rpm = objectives.get("max_rpm", OPTIMIZATION_DEFAULTS["max_rpm"])
    speeds = max(math.floor(max_rpm / REPORT_GRID_STEP_RPM), 0)
    return (candidates * samples + stages * population * study_samples) * speeds


def coldest_temperature(spec: Mapping[str, Any], design: Mapping[str, Any]) -> float | None:
    """The lowest oil temperature a distribution of `oil.temperature_c` may draw [°C] (a
    normal is truncated to the field's range only, so it may reach the range's end)."""
    low, _ = INPUT_RANGES["oil.temperature_c"]
    kind = spec.get("distribution")
    if kind in ("uniform", "triangular"):
        return spec.get("low")
    if kind == "normal":
        return low if spec.get("sd") else (spec.get("mean") or design["oil"]["temperature_c"])
    if kind == "lognormal":
        median = spec.get("median") or design["oil"]["temperature_c"]
        sigma = spec.get("sigma_log")
        return median * math.exp(LOGNORMAL_Z[0] * sigma) if finite(median, sigma) else None
    return None


def robust_fields(
    body: Mapping[str, Any], objectives: Mapping[str, Any], constraints: Mapping[str, Any]
) -> Fields:
    """Robust optimisation's rules (src/schema/robust.rs, optimization.rs). Without `tolerances`:
    a sample count applies only with them, a statistic other than `nominal` and the chance
    constraint need them. With them: a statistic names one of the run's objectives, the chance
    constraint needs a sustained limit, both sample counts are Sobol' sizes and then the robust
    budget holds (named `tolerances_samples`), the inputs as a study's (tolerance_rules.py,
    named under `tolerances`), and every sample design valid: a drawn oil temperature where the
    grade has no finite viscosity is named `tolerances`."""
    statistics = objectives.get("statistics") or {}
    tolerances = body.get("tolerances")
    if tolerances is not None:
        fields: Fields = []
        names = objectives.get("names") or OPTIMIZATION_DEFAULTS["objectives"]
        if isinstance(statistics, Mapping):
            fields += [f"objectives.statistics.{n}" for n in statistics if n not in names]
        if constraints.get("rubbing_probability_max") is not None and (
            "sustained_rubbing_min_rpm" in constraints
            and constraints["sustained_rubbing_min_rpm"] is None
        ):
            fields.append("constraints.rubbing_probability_max")
        samples = body.get("tolerances_samples")
        samples = ROBUST_DEFAULTS["samples"] if samples is None else samples
        study_samples = body.get("tolerances_study_samples")
        study_samples = ROBUST_DEFAULTS["study_samples"] if study_samples is None else study_samples
        sizes_ok = True
        if not sobol_size(samples, MAX_SEARCH_SAMPLES):
            fields.append("tolerances_samples")
            sizes_ok = False
        if not sobol_size(study_samples, MAX_STUDY_SAMPLES):
            fields.append("tolerances_study_samples")
            sizes_ok = False
        if sizes_ok and robust_budget(body, samples, study_samples) > MAX_ROBUST_SPEED_POINTS:
            fields.append("tolerances_samples")
        design = resolve_design(body)
        fields += input_fields(tolerances, design, "tolerances")
        spec = tolerances.get("oil.temperature_c") if isinstance(tolerances, Mapping) else None
        if isinstance(spec, Mapping):
            coldest = None if design is None else coldest_temperature(spec, design)
            if coldest is None or oil_grade_fields({**design["oil"], "temperature_c": coldest}):
                fields.append("tolerances")
        return fields
    fields = [
        name
        for name in ("tolerances_samples", "tolerances_study_samples")
        if body.get(name) is not None
    ]
    if isinstance(statistics, Mapping):
        fields += [
            f"objectives.statistics.{name}"
            for name, statistic in statistics.items()
            if statistic != "nominal"
        ]
    if constraints.get("rubbing_probability_max") is not None:
        fields.append("constraints.rubbing_probability_max")
    return fields


def tolerance_study_fields(body: Mapping[str, Any]) -> Fields:
    """A tolerance study's rules (src/schema/tolerance_study.rs): its speeds as a sweep's, a
    power-of-two sample count with `sobol`, its inputs (tolerance_rules.py) on a valid design,
    and (N, or N·(factors + 2) with sensitivity, + 1 nominal sweep) × speeds ≤ 250 000, named
    `samples`."""
    fields = sweep_fields(body)
    samples = body.get("samples")
    samples = STUDY_DEFAULTS["samples"] if samples is None else samples
    method = body.get("method") or STUDY_DEFAULTS["method"]
    if method == "sobol" and isinstance(samples, int) and samples & (samples - 1) != 0:
        fields.append("samples")
    design = resolve_design(body)
    inputs = body.get("inputs")
    if design is not None and design_fields(design):
        return fields
    fields += input_fields(inputs, design, "inputs")
    points = speed_count(body)
    if points is None or not isinstance(samples, int) or not isinstance(inputs, Mapping):
        return fields
    sweeps = samples
    if body.get("sensitivity"):
        if design is None:
            # The factors count each gap of a stored design, unknown here.
            return fields + ["samples"]
        sweeps = samples * (factor_count(inputs, design) + 2)
    if (sweeps + 1) * points > MAX_STUDY_SPEED_POINTS:
        fields.append("samples")
    return fields


def first_not_increasing(values: object) -> int | None:
    """The first index whose value is not above the one before it."""
    if not isinstance(values, list):
        return None
    return next((i for i in range(1, len(values)) if values[i] <= values[i - 1]), None)


def map_fields(body: Mapping[str, Any]) -> Fields:
    """A drag map's rules (src/schema/map.rs, MODEL.md §11): its speeds as a sweep's, every axis
    strictly increasing (naming the first item that is not), speeds × temperatures × flows ≤
    50 000 (named after the last axis given), and the oil grade finite at every temperature of
    the grid (MODEL.md §1; named after that temperature)."""
    fields = sweep_fields(body)
    for axis in ("speeds_rpm", "oil_temperatures_c", "supply_flows_l_min"):
        bad = first_not_increasing(body.get(axis))
        if bad is not None:
            fields.append(f"{axis}[{bad}]")
    temperatures = body.get("oil_temperatures_c")
    temperatures = temperatures if isinstance(temperatures, list) else []
    flows = body.get("supply_flows_l_min")
    points = speed_count(body)
    if points is not None:
        count = points * len(temperatures) * (len(flows) if isinstance(flows, list) else 1)
        if count > MAX_MAP_GRID_POINTS:
            fields.append("supply_flows_l_min" if isinstance(flows, list) else "oil_temperatures_c")
    design = resolve_design(body)
    for i, t in enumerate(temperatures):
        if design is None:
            # A stored design's grade is unknown here: any temperature may be the one.
            fields.append(f"oil_temperatures_c[{i}]")
        elif oil_grade_fields({**design["oil"], "temperature_c": t}):
            fields.append(f"oil_temperatures_c[{i}]")
    return fields


DESIGN_ROUTES = (
    "/v1/designs",
    "/v1/evaluate",
    "/v1/sweeps",
    "/v1/optimizations",
    "/v1/tolerance-studies",
    "/v1/maps",
)


def violations(path: str, body: object) -> set[str]:
    """The fields of a POST body to `path` that break a rule JSON Schema cannot express."""
    if not isinstance(body, Mapping):
        return set()
    fields: Fields = []
    if path in DESIGN_ROUTES:
        design = resolve_design(body)
        if design is not None:
            fields += [f"design.{f}" for f in design_fields(design)]
    if path == "/v1/sweeps":
        fields += sweep_fields(body)
    elif path == "/v1/optimizations":
        fields += optimization_fields(body)
    elif path == "/v1/tolerance-studies":
        fields += tolerance_study_fields(body)
    elif path == "/v1/maps":
        fields += map_fields(body)
    return set(fields)
