//! The engine coefficients a calibration can fit, their units, default bounds and where each
//! lives in a [`Design`].
//!
//! Values are in the unit the parameter's name carries (`wobble_mrad` in mrad,
//! `contact_angle_deg` in degrees, the others dimensionless); [`Parameter::apply`] converts to
//! the engine's SI fields.

use serde::{Deserialize, Serialize};
use wetclutch_engine::Design;

/// A coefficient of the model that no drawing gives and a rig measurement can.
///
/// Its word in requests and results is [`Parameter::name`]; the service's document calls the
/// schema `ParameterName`, the description below (the doc comment here says more).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(
    feature = "schema",
    derive(utoipa::ToSchema),
    schema(
        as = ParameterName,
        description = "A coefficient a calibration can fit (a key of the request's `parameters`)."
    )
)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// c_pump of docs/model.md §3 (`design.model.pump_coefficient`).
    PumpCoefficient,
    /// ε of docs/model.md §5.2 in mrad (`design.dynamics.wobble_rad` × 1e3).
    WobbleMrad,
    /// f of docs/model.md §5.2 (`design.dynamics.friction_coefficient`).
    FrictionCoefficient,
    /// θ_c of docs/model.md §1 in degrees (`design.oil.contact_angle_rad`).
    ContactAngleDeg,
    /// Multiplies every experiment's `design.oil.viscosity_pa_s`: the oil temperature the rig
    /// did not control (docs/model.md §1).
    ViscosityFactor,
}

/// The values a parameter may take at all; bounds must lie inside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Domain {
    pub min: f64,
    /// Whether `min` itself is allowed (a viscosity factor of 0 is not).
    pub min_inclusive: bool,
    pub max: f64,
}

impl Parameter {
    pub const ALL: [Parameter; 5] = [
        Parameter::PumpCoefficient,
        Parameter::WobbleMrad,
        Parameter::FrictionCoefficient,
        Parameter::ContactAngleDeg,
        Parameter::ViscosityFactor,
    ];

    /// The name used in requests and results.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::PumpCoefficient => "pump_coefficient",
            Parameter::WobbleMrad => "wobble_mrad",
            Parameter::FrictionCoefficient => "friction_coefficient",
            Parameter::ContactAngleDeg => "contact_angle_deg",
            Parameter::ViscosityFactor => "viscosity_factor",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Default bounds, in the parameter's unit, each with its physical reason:
    /// - `pump_coefficient` 0–1: 1 is pure narrow-groove theory, which over-predicts the
    ///   pumping of a few open grooves (docs/model.md §3); 0 switches pumping off, and a negative
    ///   value would make the grooves pump against their geometry.
    /// - `wobble_mrad` 0–30: ε ≥ 0 by definition; rubbing from unbalance needs ε > h₀/r_o
    ///   (2 mrad on the reference pack, §5.2), and 30 mrad (1.7°) is an order of magnitude
    ///   above the default, far beyond a plate anyone would fit.
    /// - `friction_coefficient` 0.01–0.5: oil-wetted paper-based linings on steel run at
    ///   0.05–0.15, dry contact reaches about 0.5; below 0.01 is full-film lubrication, not
    ///   rubbing.
    /// - `contact_angle_deg` 0–89: oil wets the friction material (θ_c < 90°); at 90° the
    ///   meniscus pressure of §4 vanishes and beyond it changes sign (de-wetting).
    /// - `viscosity_factor` 0.3–3: for the reference ATF at 40 °C this spans about 14–82 °C
    ///   (Walther, §1), a sump the rig held within ±25–40 °C of its nominal temperature.
    pub fn default_bounds(self) -> (f64, f64) {
        match self {
            Parameter::PumpCoefficient => (0.0, 1.0),
            Parameter::WobbleMrad => (0.0, 30.0),
            Parameter::FrictionCoefficient => (0.01, 0.5),
            Parameter::ContactAngleDeg => (0.0, 89.0),
            Parameter::ViscosityFactor => (0.3, 3.0),
        }
    }

    /// What the engine accepts (its own validation, docs/model.md §2) plus the definition of the
    /// factor (a viscosity must stay positive).
    pub(crate) fn domain(self) -> Domain {
        let (min, min_inclusive, max) = match self {
            Parameter::PumpCoefficient => (f64::NEG_INFINITY, true, f64::INFINITY),
            Parameter::WobbleMrad | Parameter::FrictionCoefficient => (0.0, true, f64::INFINITY),
            Parameter::ContactAngleDeg => (0.0, true, 180.0),
            Parameter::ViscosityFactor => (0.0, false, f64::INFINITY),
        };
        Domain {
            min,
            min_inclusive,
            max,
        }
    }

    /// The value `design` has, in the parameter's unit (1 for the viscosity factor, which
    /// is relative to the design's own viscosity).
    pub fn design_value(self, design: &Design) -> f64 {
        match self {
            Parameter::PumpCoefficient => design.model.pump_coefficient,
            Parameter::WobbleMrad => design.dynamics.wobble_rad * 1e3,
            Parameter::FrictionCoefficient => design.dynamics.friction_coefficient,
            Parameter::ContactAngleDeg => design.oil.contact_angle_rad.to_degrees(),
            Parameter::ViscosityFactor => 1.0,
        }
    }

    /// Sets the parameter to `value` (its unit) on `design`, a copy of an experiment's base
    /// design: the viscosity factor multiplies the viscosity the copy has, so it must be
    /// applied once to a fresh copy.
    pub fn apply(self, value: f64, design: &mut Design) {
        match self {
            Parameter::PumpCoefficient => design.model.pump_coefficient = value,
            Parameter::WobbleMrad => design.dynamics.wobble_rad = value * 1e-3,
            Parameter::FrictionCoefficient => design.dynamics.friction_coefficient = value,
            Parameter::ContactAngleDeg => design.oil.contact_angle_rad = value.to_radians(),
            Parameter::ViscosityFactor => design.oil.viscosity_pa_s *= value,
        }
    }
}

impl std::fmt::Display for Parameter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A copy of `base` with every `(parameter, value)` applied.
pub fn apply_all(base: &Design, values: &[(Parameter, f64)]) -> Design {
    let mut design = base.clone();
    for &(parameter, value) in values {
        parameter.apply(value, &mut design);
    }
    design
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_serde_uses_them() {
        for p in Parameter::ALL {
            assert_eq!(Parameter::from_name(p.name()), Some(p));
            assert_eq!(
                serde_json::to_string(&p).expect("serialisable"),
                format!("\"{}\"", p.name())
            );
        }
        assert_eq!(Parameter::from_name("pump"), None);
    }

    #[test]
    fn apply_reads_back_the_value_and_converts_to_si() {
        let base = Design::default();
        for p in Parameter::ALL {
            let (lo, hi) = p.default_bounds();
            let value = lo + 0.37 * (hi - lo);
            let design = apply_all(&base, &[(p, value)]);
            let read = match p {
                Parameter::ViscosityFactor => design.oil.viscosity_pa_s / base.oil.viscosity_pa_s,
                _ => p.design_value(&design),
            };
            assert!(
                (read - value).abs() <= 1e-12 * value.abs(),
                "{p}: {read} vs {value}"
            );
        }
        let d = apply_all(
            &base,
            &[
                (Parameter::WobbleMrad, 6.0),
                (Parameter::ContactAngleDeg, 45.0),
            ],
        );
        assert_eq!(d.dynamics.wobble_rad, 6.0e-3);
        assert!((d.oil.contact_angle_rad - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    }

    #[test]
    fn default_bounds_lie_in_the_domain_and_hold_the_reference_value() {
        let reference = Design::default();
        for p in Parameter::ALL {
            let (lo, hi) = p.default_bounds();
            let d = p.domain();
            assert!(lo < hi && lo >= d.min && hi <= d.max, "{p}");
            let v = p.design_value(&reference);
            assert!(
                (lo..=hi).contains(&v),
                "{p}: reference {v} outside [{lo}, {hi}]"
            );
        }
    }
}
