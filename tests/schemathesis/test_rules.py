"""The rules that decide schemathesis's only accepted failures (rules.py), held to closed forms
and to the limits the README documents, so that an exception never hides more than it says."""

from __future__ import annotations

import math

from rules import (
    max_groove_fraction,
    oil_density_kg_m3,
    resolve_design,
    violations,
    walther_viscosity_mm2_s,
)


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
