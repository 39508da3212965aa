//! Validation of a design: every offending field is named by its path in the
//! design schema (`geometry.outer_radius_mm`), with a reason a user can act on.
//!
//! The limits here are "sane ranges": they keep the engine's formulas defined and its cost
//! bounded. Physical feasibility beyond that (γ < 1 along a curved groove, …) is the engine's
//! call, reported as `wetclutch_engine::DesignError` with a field in the same terms.

use super::{limits, Errors};
use crate::schema::ranges::{design_range, FieldRange, High, Low, PROFILE_NODE};
use crate::schema::{DesignSpec, FieldError, InitialProfileSpec};

/// A number with 12 significant digits at most, so that 0.07 × 1000 reads 70.
fn tidy(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// The field of `r` checked against its range, its message naming the unit; a value that
/// would be in range 1000× smaller or larger gets the unit it was probably given in
/// ("must be at most 10 mm; did you mean 0.2 mm (200 µm)?"). Returns whether it passed.
fn quantity(e: &mut Errors, r: &FieldRange, v: f64) -> bool {
    quantity_at(e, r.path, r, v)
}

/// [`quantity`] for the field `field` (an item of the list `r` bounds).
fn quantity_at(e: &mut Errors, field: &str, r: &FieldRange, v: f64) -> bool {
    let u = r.unit.symbol;
    let fits = |x: f64| r.contains(x);
    let message = if !v.is_finite() {
        format!("must be a finite number ({u})")
    } else if !fits(v) {
        let above = v > r.max() || (matches!(r.high, High::Below(_)) && v >= r.max());
        let bound = match (above, r.high, r.low) {
            (true, High::At(max), _) => format!("must be at most {max} {u}"),
            (true, High::Below(max), _) => format!("must be less than {max} {u}"),
            (false, _, Low::Positive) => {
                format!("must be positive, at least {} {u}", limits::POSITIVE_FLOOR)
            }
            (false, _, Low::Above(min)) => format!("must be greater than {min} {u}"),
            (false, _, Low::At(min)) => format!("must be at least {min} {u}"),
        };
        let guess = match (above, r.unit.milli, r.unit.kilo) {
            (true, Some(milli), _) if fits(v / 1e3) => {
                Some(format!("{} {u} ({v} {milli})", tidy(v / 1e3)))
            }
            (false, _, Some(kilo)) if v > 0.0 && fits(v * 1e3) => {
                Some(format!("{} {u} ({v} {kilo})", tidy(v * 1e3)))
            }
            _ => None,
        };
        match guess {
            Some(g) => format!("{bound}; did you mean {g}?"),
            None => bound,
        }
    } else {
        return true;
    };
    e.push(field, message);
    false
}

impl DesignSpec {
    /// Checks every field; paths are relative to the design object (`geometry.clearance_mm`).
    pub fn validate(&self) -> Result<(), Vec<FieldError>> {
        use limits::FRICTION_PLATES;
        let mut e = Errors::default();
        let g = &self.geometry;
        let ri_ok = quantity(
            &mut e,
            design_range!("geometry.inner_radius_mm"),
            g.inner_radius_mm,
        );
        let ro_ok = quantity(
            &mut e,
            design_range!("geometry.outer_radius_mm"),
            g.outer_radius_mm,
        );
        let radii_ok = ri_ok && ro_ok && {
            if g.outer_radius_mm <= g.inner_radius_mm {
                e.push(
                    "geometry.outer_radius_mm",
                    format!(
                        "must be greater than geometry.inner_radius_mm ({} mm)",
                        g.inner_radius_mm
                    ),
                );
                false
            } else {
                true
            }
        };
        let plates_ok = e.count(design_range!("geometry.friction_plates"), g.friction_plates);
        quantity(
            &mut e,
            design_range!("geometry.clearance_mm"),
            g.clearance_mm,
        );
        if let Some(list) = &g.clearances_mm {
            if plates_ok && list.len() != 2 * g.friction_plates as usize {
                e.push(
                    "geometry.clearances_mm",
                    format!(
                        "must have 2 × geometry.friction_plates = {} values, has {}",
                        2 * g.friction_plates,
                        list.len()
                    ),
                );
            }
            for (i, &h) in list
                .iter()
                .enumerate()
                .take(2 * FRICTION_PLATES.1 as usize + 1)
            {
                let clearances = design_range!("geometry.clearances_mm");
                quantity_at(&mut e, &format!("{}[{i}]", clearances.path), clearances, h);
            }
        }
        quantity(
            &mut e,
            design_range!("geometry.plate_thickness_mm"),
            g.plate_thickness_mm,
        );
        quantity(
            &mut e,
            design_range!("geometry.plate_density_kg_m3"),
            g.plate_density_kg_m3,
        );

        if let Some(gr) = &self.grooves {
            e.count(design_range!("grooves.count"), gr.count);
            quantity(&mut e, design_range!("grooves.depth_mm"), gr.depth_mm);
            let width_ok = quantity(&mut e, design_range!("grooves.width_mm"), gr.width_mm);
            let dam_ok = quantity(&mut e, design_range!("grooves.dam_ratio"), gr.dam_ratio);
            if radii_ok && dam_ok {
                let r_g =
                    g.inner_radius_mm + gr.dam_ratio * (g.outer_radius_mm - g.inner_radius_mm);
                // γ(r_g) ≥ N_g·w_g/(2π·r_g) whatever the groove angle, so this is necessary for γ < 1.
                if width_ok && f64::from(gr.count) * gr.width_mm >= std::f64::consts::TAU * r_g {
                    e.push(
                        "grooves.width_mm",
                        format!(
                            "grooves.count × width_mm must be less than the circumference at the groove root ({:.3} mm)",
                            std::f64::consts::TAU * r_g
                        ),
                    );
                }
                if let InitialProfileSpec::Nodes(nodes) = &gr.profile.initial {
                    validate_nodes(&mut e, nodes, r_g, g.outer_radius_mm);
                }
            } else if let InitialProfileSpec::Nodes(nodes) = &gr.profile.initial {
                validate_nodes(&mut e, nodes, f64::NAN, f64::NAN);
            }
            for (i, &phi) in gr.profile.offsets_deg.iter().enumerate() {
                let offsets = design_range!("grooves.profile.offsets_deg");
                quantity_at(&mut e, &format!("{}[{i}]", offsets.path), offsets, phi);
            }
        }

        let o = &self.oil;
        quantity(&mut e, design_range!("oil.temperature_c"), o.temperature_c);
        let nu40_ok = quantity(&mut e, design_range!("oil.nu40_mm2_s"), o.nu40_mm2_s);
        let nu100_ok = quantity(&mut e, design_range!("oil.nu100_mm2_s"), o.nu100_mm2_s);
        if nu40_ok && nu100_ok && o.nu100_mm2_s >= o.nu40_mm2_s {
            e.push("oil.nu100_mm2_s", "must be less than oil.nu40_mm2_s");
        }
        quantity(
            &mut e,
            design_range!("oil.density15_kg_m3"),
            o.density15_kg_m3,
        );
        if let Some(mu) = o.viscosity_pa_s {
            quantity(&mut e, design_range!("oil.viscosity_pa_s"), mu);
        }
        if let Some(rho) = o.density_kg_m3 {
            quantity(&mut e, design_range!("oil.density_kg_m3"), rho);
        }
        quantity(
            &mut e,
            design_range!("oil.surface_tension_n_m"),
            o.surface_tension_n_m,
        );
        quantity(
            &mut e,
            design_range!("oil.contact_angle_deg"),
            o.contact_angle_deg,
        );
        quantity(
            &mut e,
            design_range!("oil.air_viscosity_pa_s"),
            o.air_viscosity_pa_s,
        );

        let op = &self.operation;
        quantity(
            &mut e,
            design_range!("operation.supply_flow_l_min"),
            op.supply_flow_l_min,
        );
        quantity(
            &mut e,
            design_range!("operation.steel_speed_rpm"),
            op.steel_speed_rpm,
        );

        let d = &self.dynamics;
        quantity(&mut e, design_range!("dynamics.wobble_mrad"), d.wobble_mrad);
        quantity(
            &mut e,
            design_range!("dynamics.axial_force_n"),
            d.axial_force_n,
        );
        quantity(&mut e, design_range!("dynamics.axial_order"), d.axial_order);
        quantity(
            &mut e,
            design_range!("dynamics.contact_stiffness_n_m"),
            d.contact_stiffness_n_m,
        );
        quantity(
            &mut e,
            design_range!("dynamics.contact_damping_n_s_m"),
            d.contact_damping_n_s_m,
        );
        quantity(
            &mut e,
            design_range!("dynamics.friction_coefficient"),
            d.friction_coefficient,
        );

        let m = &self.model;
        quantity(
            &mut e,
            design_range!("model.pump_coefficient"),
            m.pump_coefficient,
        );
        e.count(design_range!("model.radial_nodes"), m.radial_nodes);
        e.count(design_range!("model.strips"), m.strips);
        e.count(design_range!("model.revolutions"), m.revolutions);
        quantity(
            &mut e,
            design_range!("model.low_speed_max_rpm"),
            m.low_speed_max_rpm,
        );

        if e.0.is_empty() {
            // Quantities derived from several fields must be usable too.
            let oil = self.engine_oil();
            if !(oil.viscosity_pa_s.is_finite() && oil.viscosity_pa_s > 0.0) {
                e.push(
                    "oil.temperature_c",
                    "the oil grade gives no finite positive viscosity at this temperature",
                );
            }
            if !(oil.density_kg_m3.is_finite() && oil.density_kg_m3 > 0.0) {
                e.push(
                    "oil.temperature_c",
                    "the oil grade gives no positive density at this temperature",
                );
            }
        }
        if e.0.is_empty() {
            Ok(())
        } else {
            Err(e.0)
        }
    }
}

fn validate_nodes(e: &mut Errors, nodes: &[[f64; 2]], r_g: f64, r_o: f64) {
    use limits::MAX_PROFILE_NODES;
    let field = "grooves.profile.initial";
    if nodes.len() < 2 {
        e.push(
            field,
            "a general curve needs at least 2 [r_mm, theta_deg] nodes",
        );
        return;
    }
    if nodes.len() > MAX_PROFILE_NODES {
        e.push(field, format!("at most {MAX_PROFILE_NODES} nodes"));
        return;
    }
    let mut ok = true;
    for (i, n) in nodes.iter().enumerate() {
        ok &= quantity_at(e, &format!("{field}[{i}][0]"), &PROFILE_NODE[0], n[0]);
        ok &= quantity_at(e, &format!("{field}[{i}][1]"), &PROFILE_NODE[1], n[1]);
    }
    if !ok {
        return;
    }
    if let Some(i) = nodes.windows(2).position(|w| w[1][0] <= w[0][0]) {
        e.push(
            format!("{field}[{}][0]", i + 1),
            "radii must be strictly increasing",
        );
        return;
    }
    if r_g.is_finite() && r_o.is_finite() {
        let (first, last) = (nodes[0][0], nodes[nodes.len() - 1][0]);
        let tol = 1e-9 * r_o;
        if first > r_g + tol || last < r_o - tol {
            e.push(
                field,
                format!("must cover the grooved band [{r_g} mm, {r_o} mm]; covers [{first} mm, {last} mm]"),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::{GroovesSpec, ProfileSpec};

    fn fields(d: &DesignSpec) -> Vec<String> {
        d.validate()
            .err()
            .unwrap_or_default()
            .into_iter()
            .map(|e| e.field)
            .collect()
    }

    #[test]
    fn presets_are_valid() {
        for p in crate::schema::Preset::ALL {
            assert_eq!(p.design().validate(), Ok(()), "{p}");
        }
    }

    #[test]
    fn reversed_radii_name_the_outer_radius() {
        let mut d = DesignSpec::default();
        d.geometry.outer_radius_mm = 60.0;
        let errs = d.validate().unwrap_err();
        assert_eq!(errs[0].field, "geometry.outer_radius_mm");
        assert_eq!(
            errs[0].message,
            "must be greater than geometry.inner_radius_mm (70 mm)"
        );
    }

    /// The message of `field` in the errors of `d`.
    fn message(d: &DesignSpec, field: &str) -> String {
        let errs = d.validate().unwrap_err();
        errs.into_iter()
            .find(|e| e.field == field)
            .unwrap_or_else(|| panic!("no error on {field}"))
            .message
    }

    #[test]
    fn a_clearance_in_micrometres_is_recognised() {
        let mut d = DesignSpec::default();
        d.geometry.clearance_mm = 200.0;
        assert_eq!(
            message(&d, "geometry.clearance_mm"),
            "must be at most 10 mm; did you mean 0.2 mm (200 µm)?"
        );
        // 20 000 µm is 20 mm, still beyond the limit: no guess.
        d.geometry.clearance_mm = 20_000.0;
        assert_eq!(
            message(&d, "geometry.clearance_mm"),
            "must be at most 10 mm"
        );
    }

    #[test]
    fn radii_in_metres_are_blamed_on_the_radii() {
        let mut d = DesignSpec::default();
        d.geometry.inner_radius_mm = 0.07;
        d.geometry.outer_radius_mm = 0.1;
        let errs = d.validate().unwrap_err();
        let named: Vec<&str> = errs.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(
            named,
            ["geometry.inner_radius_mm", "geometry.outer_radius_mm"]
        );
        assert_eq!(
            errs[0].message,
            "must be at least 1 mm; did you mean 70 mm (0.07 m)?"
        );
        assert_eq!(
            errs[1].message,
            "must be at least 1 mm; did you mean 100 mm (0.1 m)?"
        );
    }

    #[test]
    fn every_range_message_names_its_unit() {
        let mut d = DesignSpec::default();
        d.oil.temperature_c = 500.0;
        d.operation.supply_flow_l_min = 0.0;
        d.dynamics.wobble_mrad = -1.0;
        d.oil.viscosity_pa_s = Some(2000.0);
        d.model.pump_coefficient = 200.0;
        assert_eq!(message(&d, "oil.temperature_c"), "must be at most 400 °C");
        assert_eq!(
            message(&d, "operation.supply_flow_l_min"),
            "must be at least 0.000001 L/min"
        );
        assert_eq!(
            message(&d, "dynamics.wobble_mrad"),
            "must be at least 0 mrad"
        );
        assert_eq!(
            message(&d, "oil.viscosity_pa_s"),
            "must be at most 1000 Pa·s; did you mean 2 Pa·s (2000 mPa·s)?"
        );
        assert_eq!(
            message(&d, "model.pump_coefficient"),
            "must be at most 100 (dimensionless)"
        );
    }

    #[test]
    fn every_offending_field_is_named() {
        let mut d = DesignSpec::default();
        d.geometry.clearance_mm = 0.0;
        d.model.radial_nodes = 2;
        d.oil.nu40_mm2_s = f64::NAN;
        d.geometry.clearances_mm = Some(vec![0.2; 3]);
        let f = fields(&d);
        for want in [
            "geometry.clearance_mm",
            "model.radial_nodes",
            "oil.nu40_mm2_s",
            "geometry.clearances_mm",
        ] {
            assert!(f.iter().any(|x| x == want), "{want} missing from {f:?}");
        }
    }

    #[test]
    fn general_curve_must_cover_the_band() {
        let mut d = DesignSpec {
            grooves: Some(GroovesSpec {
                profile: ProfileSpec {
                    initial: InitialProfileSpec::Nodes(vec![[70.0, 0.0], [90.0, 5.0]]),
                    offsets_deg: [0.0; 4],
                },
                ..GroovesSpec::default()
            }),
            ..DesignSpec::default()
        };
        assert_eq!(fields(&d), vec!["grooves.profile.initial"]);
        if let Some(g) = d.grooves.as_mut() {
            g.profile.initial =
                InitialProfileSpec::Nodes(vec![[70.0, 0.0], [85.0, 1.0], [100.0, 5.0]]);
        }
        assert_eq!(d.validate(), Ok(()));
    }

    #[test]
    fn too_many_grooves_for_the_circumference() {
        let mut d = DesignSpec::default();
        if let Some(g) = d.grooves.as_mut() {
            g.count = 200;
            g.width_mm = 3.0;
        }
        assert_eq!(fields(&d), vec!["grooves.width_mm"]);
    }
}

#[cfg(test)]
mod props {
    use proptest::prelude::*;

    use crate::schema::{DesignSpec, GroovesSpec, InitialProfileSpec, ProfileSpec};

    /// Ordinary values, boundaries and the non-finite ones.
    fn num(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
        prop_oneof![
            6 => lo..hi,
            1 => Just(0.0),
            1 => Just(-0.0),
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => Just(f64::NEG_INFINITY),
            1 => any::<f64>(),
        ]
    }

    const SECTIONS: [&str; 6] = [
        "geometry.",
        "grooves.",
        "oil.",
        "operation.",
        "dynamics.",
        "model.",
    ];

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        /// Validation never panics; a rejection names fields of the schema; an accepted design
        /// converts to an engine design with finite, positive scales.
        #[test]
        fn validation_is_total_and_names_fields(
            ri in num(0.0, 200.0), ro in num(0.0, 200.0), h in num(0.0, 2.0),
            plates in 0u32..25, list_len in prop::option::of(0usize..50),
            count in 0u32..250, width in num(0.0, 20.0), depth in num(0.0, 2.0), dam in num(-0.2, 1.2),
            nodes in prop::option::of(prop::collection::vec((num(0.0, 200.0), num(-90.0, 90.0)), 0..6)),
            nu40 in num(0.0, 100.0), nu100 in num(0.0, 100.0), temp in num(-80.0, 450.0),
            radial_nodes in 0u32..5000, strips in 0u32..800, revolutions in 0u32..1200,
            flow in num(0.0, 10.0), smooth in any::<bool>(),
        ) {
            let mut d = DesignSpec::default();
            d.geometry.inner_radius_mm = ri;
            d.geometry.outer_radius_mm = ro;
            d.geometry.clearance_mm = h;
            d.geometry.friction_plates = plates;
            d.geometry.clearances_mm = list_len.map(|n| vec![0.2; n]);
            d.grooves = (!smooth).then(|| GroovesSpec {
                count,
                width_mm: width,
                depth_mm: depth,
                dam_ratio: dam,
                profile: ProfileSpec {
                    initial: nodes.map_or(InitialProfileSpec::Radial, |n| {
                        InitialProfileSpec::Nodes(n.into_iter().map(|(r, t)| [r, t]).collect())
                    }),
                    offsets_deg: [0.0; 4],
                },
            });
            d.oil.nu40_mm2_s = nu40;
            d.oil.nu100_mm2_s = nu100;
            d.oil.temperature_c = temp;
            d.model.radial_nodes = radial_nodes;
            d.model.strips = strips;
            d.model.revolutions = revolutions;
            d.operation.supply_flow_l_min = flow;
            match d.to_engine() {
                Ok(e) => {
                    prop_assert!(e.geometry.inner_radius_m > 0.0);
                    prop_assert!(e.geometry.outer_radius_m > e.geometry.inner_radius_m);
                    prop_assert!(e.geometry.clearance_m > 0.0 && e.geometry.clearance_m.is_finite());
                    prop_assert!(e.oil.viscosity_pa_s > 0.0 && e.oil.viscosity_pa_s.is_finite());
                    prop_assert!(e.oil.density_kg_m3 > 0.0 && e.oil.density_kg_m3.is_finite());
                    prop_assert!(e.operation.supply_flow_m3_s > 0.0);
                    prop_assert!((3..=4001).contains(&e.model.radial_nodes));
                }
                Err(errors) => {
                    prop_assert!(!errors.is_empty());
                    for err in errors {
                        prop_assert!(SECTIONS.iter().any(|s| err.field.starts_with(s)), "{}", err);
                        prop_assert!(!err.message.is_empty());
                    }
                }
            }
        }
    }
}
