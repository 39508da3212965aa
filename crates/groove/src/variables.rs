//! The eight groove variables X = [N_g, h_g, w_g, δ_r, φ₁, φ₂, φ₃, φ₄] of docs/model.md §7.
//!
//! The optimisers see them in the units engineers read (count, mm, mm, ratio, degrees), so that
//! stored samples, sensitivities and fronts need no conversion; [`GrooveVector::grooves`]
//! converts to the engine's SI once.

use serde::{Deserialize, Serialize};
use wetclutch_engine::{Grooves, InitialProfile};
use wetclutch_optim::Variable;

/// Names of the variables, in vector order, as they appear in CSV headers and JSON.
pub const VARIABLE_NAMES: [&str; 8] = [
    "groove_count",
    "groove_depth_mm",
    "groove_width_mm",
    "dam_ratio",
    "offset1_deg",
    "offset2_deg",
    "offset3_deg",
    "offset4_deg",
];

/// Bounds `[lower, upper]` of the groove variables (docs/model.md §7 defaults). The service's
/// optimisation request takes them as they are (schema `BoundsSpec`), a missing pair the
/// default's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema), schema(as = BoundsSpec))]
#[serde(deny_unknown_fields, default)]
pub struct GrooveBounds {
    /// Groove count N_g (an integer variable).
    pub groove_count: [f64; 2],
    /// Groove depth h_g [mm].
    pub groove_depth_mm: [f64; 2],
    /// Groove width w_g [mm].
    pub groove_width_mm: [f64; 2],
    /// Dam ratio δ_r.
    pub dam_ratio: [f64; 2],
    /// Offsets φ₁..φ₄ of the profile nodes [deg], one pair for all four.
    pub offset_deg: [f64; 2],
}

impl Default for GrooveBounds {
    fn default() -> Self {
        Self {
            groove_count: [12.0, 36.0],
            groove_depth_mm: [0.2, 0.8],
            groove_width_mm: [1.5, 4.0],
            dam_ratio: [0.0, 0.5],
            offset_deg: [-45.0, 45.0],
        }
    }
}

impl GrooveBounds {
    /// The optimiser variables of all eight components (N_g is an integer).
    pub fn variables(&self) -> [Variable; 8] {
        let c = |b: [f64; 2]| Variable::continuous(b[0], b[1]);
        [
            Variable::integer(self.groove_count[0], self.groove_count[1]),
            c(self.groove_depth_mm),
            c(self.groove_width_mm),
            c(self.dam_ratio),
            c(self.offset_deg),
            c(self.offset_deg),
            c(self.offset_deg),
            c(self.offset_deg),
        ]
    }

    /// Checks the bounds themselves; returns the offending field and why.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let pairs = [
            ("groove_count", self.groove_count, 1.0, 200.0),
            ("groove_depth_mm", self.groove_depth_mm, 1e-3, 20.0),
            ("groove_width_mm", self.groove_width_mm, 1e-3, 50.0),
            ("dam_ratio", self.dam_ratio, 0.0, 0.95),
            ("offset_deg", self.offset_deg, -89.0, 89.0),
        ];
        for (name, [lo, hi], min, max) in pairs {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err((name, "bounds must be finite".into()));
            }
            if lo >= hi {
                return Err((
                    name,
                    format!("lower bound {lo} must be below upper bound {hi}"),
                ));
            }
            if lo < min || hi > max {
                return Err((name, format!("bounds must lie within [{min}, {max}]")));
            }
        }
        if self.groove_count[1].floor() < self.groove_count[0].ceil() {
            return Err(("groove_count", "bounds contain no integer".into()));
        }
        Ok(())
    }
}

/// A full groove vector in optimiser units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GrooveVector(pub [f64; 8]);

impl GrooveVector {
    /// The vector of an engine groove (inverse of [`Self::grooves`] for the offsets).
    pub fn from_grooves(g: &Grooves) -> Self {
        let o = g.offsets_rad.map(f64::to_degrees);
        Self([
            f64::from(g.count),
            g.depth_m * 1e3,
            g.width_m * 1e3,
            g.dam_ratio,
            o[0],
            o[1],
            o[2],
            o[3],
        ])
    }

    /// The groove this vector stands for, in the variables' own units: the one mapping from
    /// the eight variables to a groove (N_g rounded to the nearest count, at least 1), which
    /// both the engine's grooves ([`Self::grooves`]) and the service's user-unit designs read.
    pub fn values(&self) -> GrooveValues {
        let x = self.0;
        GrooveValues {
            count: x[0].round().max(1.0) as u32,
            depth_mm: x[1],
            width_mm: x[2],
            dam_ratio: x[3],
            offsets_deg: [x[4], x[5], x[6], x[7]],
        }
    }

    /// The engine groove for this vector on the initial profile θ⁰ (docs/model.md §2).
    pub fn grooves(&self, initial: &InitialProfile) -> Grooves {
        let v = self.values();
        Grooves {
            count: v.count,
            depth_m: v.depth_mm * 1e-3,
            width_m: v.width_mm * 1e-3,
            dam_ratio: v.dam_ratio,
            initial: initial.clone(),
            offsets_rad: v.offsets_deg.map(f64::to_radians),
        }
    }
}

/// A groove in the variables' units (count, mm, mm, ratio, degrees), as [`GrooveVector::values`]
/// maps the eight variables to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrooveValues {
    pub count: u32,
    pub depth_mm: f64,
    pub width_mm: f64,
    pub dam_ratio: f64,
    pub offsets_deg: [f64; 4],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_the_count_and_keep_the_rest() {
        let v = GrooveVector([19.5, 0.4, 2.5, 0.1, -10.0, 5.0, 30.0, -45.0]).values();
        assert_eq!(v.count, 20, "half rounds away from zero");
        assert_eq!(
            (v.depth_mm, v.width_mm, v.dam_ratio, v.offsets_deg),
            (0.4, 2.5, 0.1, [-10.0, 5.0, 30.0, -45.0])
        );
        assert_eq!(
            GrooveVector([0.2, 0.4, 2.5, 0.0, 0.0, 0.0, 0.0, 0.0])
                .values()
                .count,
            1
        );
    }

    #[test]
    fn vector_round_trips_through_engine_grooves() {
        let v = GrooveVector([20.0, 0.4, 2.5, 0.1, -10.0, 5.0, 30.0, -45.0]);
        let g = v.grooves(&InitialProfile::Radial);
        let back = GrooveVector::from_grooves(&g);
        for (a, b) in v.0.iter().zip(back.0) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn bounds_are_checked() {
        assert!(GrooveBounds::default().validate().is_ok());
        let reversed = GrooveBounds {
            groove_width_mm: [4.0, 1.5],
            ..Default::default()
        };
        assert_eq!(reversed.validate().unwrap_err().0, "groove_width_mm");
        let nan = GrooveBounds {
            dam_ratio: [f64::NAN, 0.5],
            ..Default::default()
        };
        assert_eq!(nan.validate().unwrap_err().0, "dam_ratio");
        let no_integer = GrooveBounds {
            groove_count: [12.2, 12.8],
            ..Default::default()
        };
        assert_eq!(no_integer.validate().unwrap_err().0, "groove_count");
    }
}
