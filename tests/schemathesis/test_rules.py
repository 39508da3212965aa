"""The rules that decide schemathesis's only accepted failures (rules.py), held to closed forms
and to the limits the README documents, so that an exception never hides more than it says."""

from __future__ import annotations

import math

from rules import (
    max_groove_fraction,
    oil_density_kg_m3,
    resolve_design,
    robust_budget,
    violations,
    walther_viscosity_mm2_s,
)
from tolerance_rules import LOGNORMAL_Z


def test_the_reference_design_and_the_presets_break_no_rule() -> None:
    assert violations("/v1/designs", {}) == set()
    for preset in ("smooth", "radial", "spiral70"):
        assert violations("/v1/sweeps", {"preset": preset}) == set()
    assert violations("/v1/optimizations", {}) == set()


def test_reversed_radii_name_the_outer_radius() -> None:
    body = {"design": {"geometry": {"inner_radius_mm": 80, "outer_radius_mm": 75}}}
    assert violations("/v1/evaluate", body) == {"design.geometry.outer_radius_mm"}


def test_a_clearance_list_has_two_values_per_plate() -> None:
    body = {"design": {"geometry": {"friction_plates": 3, "clearances_mm": [0.2] * 4}}}
    assert violations("/v1/designs", body) == {"design.geometry.clearances_mm"}
    body["design"]["geometry"]["clearances_mm"] = [0.2] * 6
    assert violations("/v1/designs", body) == set()


def test_radial_grooves_cover_n_w_over_2_pi_r_at_the_root() -> None:
    # β = 0 everywhere: γ(r) = N·w/(2π·r), largest at r_g = r_i (MODEL.md §2).
    design = resolve_design({"preset": "radial"})
    assert design is not None
    gamma = max_groove_fraction(design["grooves"], 70.0, 100.0)
    assert gamma is not None
    assert math.isclose(gamma, 18 * 3.0 / (2 * math.pi * 70.0), rel_tol=1e-12)


def test_a_70_degree_spiral_widens_the_groove_by_one_over_cos_70() -> None:
    # MODEL.md §2: β ≈ −70° (−69.4…−70.4°) on the spline through the log spiral's nodes.
    design = resolve_design({"preset": "spiral70"})
    assert design is not None
    gamma = max_groove_fraction(design["grooves"], 70.0, 100.0)
    assert gamma is not None
    low = 18 * 3.0 / (2 * math.pi * 70.0 * math.cos(math.radians(69.4)))
    high = 18 * 3.0 / (2 * math.pi * 70.0 * math.cos(math.radians(70.4)))
    assert low * 0.99 <= gamma <= high * 1.01, (low, gamma, high)


def test_grooves_wider_than_the_circumference_name_the_width() -> None:
    body = {"design": {"grooves": {"count": 200, "width_mm": 3}}}
    assert violations("/v1/designs", body) == {"design.grooves.width_mm"}
    # On a steep spiral a width that fits radially covers the circumference: γ ≥ 1 only there.
    steep = {"preset": "spiral70", "design": {"grooves": {"count": 55, "width_mm": 3.0}}}
    assert 55 * 3.0 < 2 * math.pi * 70.0
    assert violations("/v1/sweeps", steep) == {"design.grooves.width_mm"}


def test_a_general_curve_must_increase_and_cover_the_band() -> None:
    body = {"design": {"grooves": {"profile": {"initial": [[70, 0], [90, 5]]}}}}
    assert violations("/v1/designs", body) == {"design.grooves.profile.initial"}
    body["design"]["grooves"]["profile"]["initial"] = [[70, 0], [60, 1], [100, 5]]
    assert violations("/v1/designs", body) == {"design.grooves.profile.initial[1][0]"}
    body["design"]["grooves"]["profile"]["initial"] = [[70, 0], [85, 1], [100, 5]]
    assert violations("/v1/designs", body) == set()


def test_walther_passes_through_its_two_grade_points() -> None:
    assert math.isclose(walther_viscosity_mm2_s(35.0, 7.5, 40.0), 35.0, rel_tol=1e-9)
    assert math.isclose(walther_viscosity_mm2_s(35.0, 7.5, 100.0), 7.5, rel_tol=1e-9)
    assert math.isclose(oil_density_kg_m3(850.0, 15.0), 850.0)


def test_an_oil_grade_must_thin_with_temperature() -> None:
    body = {"design": {"oil": {"nu40_mm2_s": 10, "nu100_mm2_s": 12}}}
    assert violations("/v1/designs", body) == {"design.oil.nu100_mm2_s"}


def test_an_oil_too_hot_for_its_density_names_the_temperature() -> None:
    # ρ₁₅·(1 − 0.00065·(T − 15)) ≤ 0 above T = 15 + 1/0.00065 ≈ 1553 °C.
    body = {"design": {"oil": {"temperature_c": 1600}}}
    assert violations("/v1/designs", body) == {"design.oil.temperature_c"}
    body["design"]["oil"]["density_kg_m3"] = 800
    assert violations("/v1/designs", body) == set()


def test_speed_ranges_are_ordered_and_bounded() -> None:
    assert violations("/v1/sweeps", {"from_rpm": 500, "to_rpm": 100}) == {"to_rpm"}
    # (100 000 − 1)/1 + 1 = 100 000 points > 10 000.
    assert violations("/v1/sweeps", {"from_rpm": 1, "to_rpm": 100000, "step_rpm": 1}) == {
        "step_rpm"
    }
    assert violations("/v1/sweeps", {"from_rpm": 1, "to_rpm": 10000, "step_rpm": 1}) == set()


def test_the_grid_budget_multiplies_nodes_strips_and_points() -> None:
    fine = {"design": {"model": {"radial_nodes": 4001, "strips": 720}}}
    # 4001 × 720 × 34 = 97 944 480 ≤ 10⁸ < 4001 × 720 × 35.
    assert violations("/v1/sweeps", {**fine, "speeds_rpm": list(range(1, 35))}) == set()
    assert violations("/v1/sweeps", {**fine, "speeds_rpm": list(range(1, 36))}) == {
        "design.model"
    }
    # An optimisation sweeps max_rpm/100 points per evaluation: 5000 rpm is 50 points.
    assert violations("/v1/optimizations", fine) == {"design.model"}


def test_optimisation_budgets_and_bounds() -> None:
    assert violations("/v1/optimizations", {"population": 500, "generations": 1000}) == {
        "population",
        "generations",
    }
    direct = {"mode": "direct", "population": 200, "generations": 200}
    assert violations("/v1/optimizations", direct) == {"population", "generations"}
    assert violations("/v1/optimizations", {"bounds": {"groove_count": [36, 12]}}) == {
        "bounds.groove_count"
    }
    assert violations("/v1/optimizations", {"bounds": {"groove_count": [12.2, 12.8]}}) == {
        "bounds.groove_count"
    }
    assert violations(
        "/v1/optimizations", {"constraints": {"contact_area_min": 0.9, "contact_area_max": 0.8}}
    ) == {"constraints.contact_area_max"}
    assert violations(
        "/v1/optimizations",
        {"constraints": {"critical_rubbing_min_rpm": 6000}, "objectives": {"max_rpm": 5000}},
    ) == {"constraints.critical_rubbing_min_rpm"}


def test_a_stored_design_is_not_judged_here() -> None:
    body = {"design_id": "x", "from_rpm": 500, "to_rpm": 100}
    assert violations("/v1/sweeps", body) == {"to_rpm"}


def test_a_band_too_narrow_for_distinct_nodes_is_left_to_the_server() -> None:
    grooves = {"count": 1, "width_mm": 1.0, "dam_ratio": 1.0 - 1e-16,
               "profile": {"initial": "radial", "offsets_deg": [0.0, 0.0, 0.0, 0.0]}}
    assert max_groove_fraction(grooves, 70.0, 100.0) is None


# Tolerance studies (MODEL.md §10; src/schema/tolerance_study.rs, tolerances.rs).

STUDY = "/v1/tolerance-studies"


def study(inputs: dict, **rest: object) -> set[str]:
    return violations(STUDY, {"inputs": inputs, **rest})


def test_a_distributions_parameters_are_ordered() -> None:
    t = "oil.temperature_c"
    assert study({t: {"distribution": "uniform", "low": 35, "high": 45}}) == set()
    # Zero width is a fixed value, which the server accepts.
    assert study({t: {"distribution": "uniform", "low": 45, "high": 45}}) == set()
    assert study({t: {"distribution": "uniform", "low": 45, "high": 35}}) == {f"inputs.{t}.high"}
    tri = {"distribution": "triangular", "low": 35, "mode": 50, "high": 45}
    assert study({t: tri}) == {f"inputs.{t}.mode"}
    tri = {"distribution": "triangular", "low": 45, "mode": 40, "high": 35}
    assert study({t: tri}) == {f"inputs.{t}.high"}


def test_the_lognormal_reach_is_the_median_times_exp_of_4_7534_sigma() -> None:
    # Φ⁻¹(10⁻⁶) = −4.753424308822899 (published tables); the wobble's range is [0, 1000]
    # mrad, so a median of 8 mrad reaches 1000 at σ* = ln(125)/4.7534243.
    assert math.isclose(LOGNORMAL_Z[0], -4.753424308822899, rel_tol=1e-12)
    assert math.isclose(LOGNORMAL_Z[1], 4.753424308822899, rel_tol=1e-11)
    edge = math.log(1000 / 8) / 4.753424308822899
    w = "dynamics.wobble_mrad"
    assert study({w: {"distribution": "lognormal", "sigma_log": 0.99 * edge}}) == set()
    assert study({w: {"distribution": "lognormal", "sigma_log": 1.01 * edge}}) == {
        f"inputs.{w}.median"
    }
    # The temperature's range [−60, 400] °C: a lognormal of median 40 °C reaches 400 at
    # σ* = ln(10)/4.7534243; its lower tail stays positive, inside the range.
    t = "oil.temperature_c"
    edge = math.log(10) / 4.753424308822899
    assert study({t: {"distribution": "lognormal", "sigma_log": 0.99 * edge}}) == set()
    assert study({t: {"distribution": "lognormal", "sigma_log": 1.01 * edge}}) == {
        f"inputs.{t}.median"
    }


def test_each_gap_carries_the_stated_distribution_by_its_offset_from_h0() -> None:
    # Gaps 0.05, 0.35, 0.2, 0.2: h₀ = 0.2, offsets −0.15, +0.15, 0, 0. A uniform stated on
    # [0.1, 0.3] is [−0.05, 0.15] on gap 0, below the range's 1e-9 mm.
    geometry = {"design": {"geometry": {"clearances_mm": [0.05, 0.35, 0.2, 0.2]}}}
    g = "geometry.clearances_mm"
    wide = {"distribution": "uniform", "low": 0.1, "high": 0.3}
    assert study({g: wide}, **geometry) == {f"inputs.{g}.low"}
    narrow = {"distribution": "uniform", "low": 0.16, "high": 0.24}
    assert study({g: narrow}, **geometry) == set()
    # The common mode moves every gap by one offset, checked on h₀ alone.
    assert study({"geometry.clearance_mm": wide}, **geometry) == set()
    # A stated mean is moved too: 0.1 on gap 0 is −0.05.
    normal = {"distribution": "normal", "mean": 0.1, "sd": 0.01}
    assert study({g: normal}, **geometry) == {f"inputs.{g}.mean"}
    # A gap near the 10 mm top: gaps 9.9, 0.1, 0.2, 0.2, h₀ = 2.6; [2.5, 2.75] is
    # [9.8, 10.05] on gap 0.
    near_top = {"design": {"geometry": {"clearances_mm": [9.9, 0.1, 0.2, 0.2]}}}
    high = {"distribution": "uniform", "low": 2.5, "high": 2.75}
    assert study({g: high}, **near_top) == {f"inputs.{g}.high"}
    # A lognormal is scaled by h/h₀ instead: a median of 2.6 is each gap's own clearance.
    lognormal = {"distribution": "lognormal", "median": 2.6, "sigma_log": 0.0}
    assert study({g: lognormal}, **near_top) == set()


def test_sobol_samples_are_a_power_of_two() -> None:
    t = {"oil.temperature_c": {"distribution": "normal", "sd": 2}}
    assert study(t, samples=24) == {"samples"}
    assert study(t, samples=24, method="random") == set()
    assert study(t, samples=32) == set()


def test_the_study_budget_counts_every_sweep_and_speed() -> None:
    t = {"oil.temperature_c": {"distribution": "normal", "sd": 2}}
    # 4096 samples + the nominal sweep over the default 60 speeds: 245 820 ≤ 250 000.
    assert study(t, samples=4096) == set()
    # With 250 speeds: 4097 × 250 > 250 000.
    speeds = [float(s) for s in range(10, 2510, 10)]
    assert study(t, samples=4096, method="random", speeds_rpm=speeds) == {"samples"}
    # Sensitivity: N·(factors + 2) + 1 sweeps, a factor per input, per gap and for the gaps.
    others = {
        p: {"distribution": "normal", "sd": 0.0}
        for p in (
            "dynamics.wobble_mrad", "operation.supply_flow_l_min", "oil.temperature_c",
            "model.pump_coefficient", "oil.contact_angle_deg", "dynamics.friction_coefficient",
            "oil.surface_tension_n_m",
        )
    }
    inputs = {**others, "geometry.clearances_mm": {"distribution": "normal", "sd": 0.0}}
    # 3 plates: 6 gaps + the group + 7 = 14 factors, (256·16 + 1)·60 = 245 820.
    three = {"design": {"geometry": {"friction_plates": 3}}}
    assert study(inputs, sensitivity=True, **three) == set()
    # 4 plates: 16 factors, (256·18 + 1)·60 = 276 540.
    four = {"design": {"geometry": {"friction_plates": 4}}}
    assert study(inputs, sensitivity=True, **four) == {"samples"}
    assert study(inputs, sensitivity=False, **four) == set()


def test_a_stored_designs_inputs_may_name_any_of_their_parameters() -> None:
    body = {"design_id": "x", "inputs": {"oil.temperature_c": {"distribution": "normal", "sd": 1}}}
    assert violations(STUDY, body) == {"inputs.oil.temperature_c.mean", "inputs.oil.temperature_c.sd"}


# Drag maps (MODEL.md §11; src/schema/map.rs).

MAP = "/v1/maps"


def test_map_axes_strictly_increase() -> None:
    assert violations(MAP, {"oil_temperatures_c": [20, 40, 80]}) == set()
    assert violations(MAP, {"oil_temperatures_c": [20, 80, 40]}) == {"oil_temperatures_c[2]"}
    body = {"oil_temperatures_c": [40], "supply_flows_l_min": [2, 1], "speeds_rpm": [100, 300, 200]}
    assert violations(MAP, body) == {"supply_flows_l_min[1]", "speeds_rpm[2]"}


def test_the_map_grid_budget_multiplies_its_axes() -> None:
    # 60 default speeds × 833 temperatures = 49 980 ≤ 50 000 < 60 × 834.
    temperatures = [-60 + 0.5 * i for i in range(834)]
    assert violations(MAP, {"oil_temperatures_c": temperatures[:833]}) == set()
    assert violations(MAP, {"oil_temperatures_c": temperatures}) == {"oil_temperatures_c"}
    # With a flow axis the budget names it: 60 × 100 × 9 = 54 000.
    body = {"oil_temperatures_c": temperatures[:100], "supply_flows_l_min": list(range(1, 10))}
    assert violations(MAP, body) == {"supply_flows_l_min"}


def test_every_map_temperature_needs_a_finite_viscosity() -> None:
    # Walther (MODEL.md §1) for ν₄₀ = 10⁶, ν₁₀₀ = 1 mm²/s overflows below 0 °C (inf at −20 °C,
    # 1.4·10⁷⁶ mm²/s at 0 °C), as walther_viscosity_mm2_s computes it.
    oil = {"design": {"oil": {"nu40_mm2_s": 1e6, "nu100_mm2_s": 1}}}
    assert math.isinf(walther_viscosity_mm2_s(1e6, 1, -20))
    assert math.isfinite(walther_viscosity_mm2_s(1e6, 1, 0))
    body = {**oil, "oil_temperatures_c": [-40, -20, 0, 20]}
    assert violations(MAP, body) == {"oil_temperatures_c[0]", "oil_temperatures_c[1]"}


# Robust optimisation with tolerances (MODEL.md §10; src/schema/robust.rs).

OPT = "/v1/optimizations"
T = {"oil.temperature_c": {"distribution": "normal", "sd": 2.0}}


def test_the_robust_budget_counts_candidates_samples_and_studies() -> None:
    # Surrogate, sequential: 2·(150 + 100) candidates × 32 samples + 2·100 designs × 256 study
    # samples, over 50 reporting speeds: 3 360 000 ≤ 5 000 000.
    assert robust_budget({}, 32, 256) == 3_360_000
    assert violations(OPT, {"tolerances": T}) == set()
    # 128 samples: 2·250·128·50 + 2·100·256·50 = 5 760 000.
    assert violations(OPT, {"tolerances": T, "tolerances_samples": 128}) == {"tolerances_samples"}
    # Direct, joint: 1·8·(4 + 1) candidates × 256 + 8 × 4096, × 50 = 2 150 400.
    direct = {"mode": "direct", "strategy": "joint", "population": 8, "generations": 4}
    assert robust_budget(direct, 256, 4096) == 2_150_400


def test_robust_sample_counts_are_sobol_sizes() -> None:
    assert violations(OPT, {"tolerances": T, "tolerances_samples": 24}) == {"tolerances_samples"}
    assert violations(OPT, {"tolerances": T, "tolerances_study_samples": 100}) == {
        "tolerances_study_samples"
    }
    assert violations(OPT, {"tolerances": T, "tolerances_samples": 16}) == set()


def test_robust_statistics_and_the_chance_constraint() -> None:
    body = {"tolerances": T, "objectives": {"statistics": {"mean_power_loss": "mean"}}}
    assert violations(OPT, body) == {"objectives.statistics.mean_power_loss"}
    body = {"tolerances": T, "objectives": {"statistics": {"torque_high": "p95"}}}
    assert violations(OPT, body) == set()
    off = {"rubbing_probability_max": 0.1, "sustained_rubbing_min_rpm": None}
    assert violations(OPT, {"tolerances": T, "constraints": off}) == {
        "constraints.rubbing_probability_max"
    }
    assert violations(OPT, {"tolerances": T, "constraints": {"rubbing_probability_max": 0.1}}) == set()


def test_robust_inputs_are_named_under_tolerances() -> None:
    t = "oil.temperature_c"
    bad = {t: {"distribution": "uniform", "low": 45, "high": 35}}
    assert violations(OPT, {"tolerances": bad}) == {f"tolerances.{t}.high"}
    # A sample drawn where the grade has no finite viscosity (ν₄₀ = 10⁶, ν₁₀₀ = 1 mm²/s is
    # infinite at −20 °C, MODEL.md §1) is a sample design the server refuses.
    cold = {t: {"distribution": "uniform", "low": -20, "high": 40}}
    oil = {"design": {"oil": {"nu40_mm2_s": 1e6, "nu100_mm2_s": 1, "temperature_c": 40}}}
    assert violations(OPT, {"tolerances": cold, **oil}) == {"tolerances"}
    warm = {t: {"distribution": "uniform", "low": 20, "high": 40}}
    assert violations(OPT, {"tolerances": warm, **oil}) == set()
