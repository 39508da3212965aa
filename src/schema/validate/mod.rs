//! The one validator of user ranges: the design, the speeds of a sweep, the settings of an
//! optimisation and the grid budget of a job. Every offending field is named by its path in the
//! request (`design.geometry.outer_radius_mm`, `population`), with a reason a user can act on,
//! and every error of a request is reported at once.
//!
//! The library crates check only their own invariants (what they cannot run at all); the
//! ranges users meet, and their messages, are decided here, once, for the API and the CLI.

mod design;
mod optimization;

use super::ranges::{field_range, FieldRange, High, Low};
use super::{DesignSpec, FieldError};

/// Collects field errors while walking a request.
#[derive(Default)]
pub(crate) struct Errors(pub(crate) Vec<FieldError>);

impl Errors {
    pub(crate) fn push(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.0.push(FieldError::new(field, message));
    }

    /// A finite number within the range `r` (for `field`, `r`'s path or an item of it), with a
    /// message that gives the bound it broke. Returns whether the value passed.
    pub(crate) fn number(&mut self, field: &str, v: f64, r: &FieldRange) -> bool {
        if !v.is_finite() {
            self.push(field, "must be a finite number");
            return false;
        }
        if r.contains(v) {
            return true;
        }
        let message = match (r.low, r.high) {
            (_, High::At(max)) if v > max => format!("must be at most {max}"),
            (_, High::Below(max)) if v >= max => format!("must be less than {max}"),
            (Low::Positive, _) => format!("must be positive, at least {}", limits::POSITIVE_FLOOR),
            (Low::Above(min), _) => format!("must be greater than {min}"),
            (Low::At(min), _) => format!("must be at least {min}"),
        };
        self.push(field, message);
        false
    }

    /// A count within the range `r` (the field is `r`'s path).
    pub(crate) fn count(&mut self, r: &FieldRange, v: u32) -> bool {
        if r.contains(f64::from(v)) {
            true
        } else {
            self.push(
                r.path,
                format!("must be between {} and {}", r.min(), r.max()),
            );
            false
        }
    }
}

/// The named ends of ranges, from which `schema::ranges::RANGES` is built (with its doc the
/// reason for the value), and the limits of a job's cost.
pub mod limits {
    /// The smallest value of a quantity that must be positive (a width, a viscosity, a speed):
    /// a floor instead of "greater than 0", because a positive value as small as 5e-324 is 0
    /// once converted to SI, which the engine cannot run.
    pub const POSITIVE_FLOOR: f64 = 1e-9;

    /// Largest dam ratio δ_r: the groove keeps at least 5 % of the band, so its five profile
    /// nodes stay apart in r (as the optimiser's bounds do).
    pub const MAX_DAM_RATIO: f64 = 0.95;

    /// Largest radial_nodes × strips × speed points of one sweep (or of each true-model
    /// evaluation of an optimisation). The engine's work per speed point grows with the grid,
    /// so this bounds a job's cost: the reference grid (201 × 36) may sweep up to ~13 800
    /// speeds (the 10 000-point limit binds first), the finest grid (4001 × 720) ~34.
    pub const MAX_GRID_WORK: u64 = 100_000_000;
    /// The smallest radius of a plate [mm]: no wet clutch is smaller, and a radius below it is
    /// almost always metres typed into a millimetre field (0.07 for 70 mm). Rejecting it
    /// names the radii; otherwise the groove-width check would be the first to fail, blaming
    /// `grooves.width_mm` for a plate a few millimetres round.
    pub const MIN_RADIUS_MM: f64 = 1.0;
    pub const MAX_RADIUS_MM: f64 = 5000.0;
    pub const MAX_CLEARANCE_MM: f64 = 10.0;
    pub const FRICTION_PLATES: (u32, u32) = (1, 20);
    pub const GROOVE_COUNT: (u32, u32) = (1, 200);
    pub const RADIAL_NODES: (u32, u32) = (3, 4001);
    pub const STRIPS: (u32, u32) = (4, 720);
    pub const REVOLUTIONS: (u32, u32) = (1, 1000);
    pub const MAX_PROFILE_NODES: usize = 1000;
    pub const MAX_SPEED_RPM: f64 = 100_000.0;
    /// Smallest supply flow [L/min]: a flow closer to zero converts to 0 m³/s, which the engine
    /// cannot run (a microlitre a minute is far below any pack's supply).
    pub const MIN_SUPPLY_FLOW_L_MIN: f64 = 1e-6;
}

/// The speed of an evaluation, `speed_rpm`, against its range.
pub fn check_evaluation_speed(rpm: f64) -> Result<(), FieldError> {
    let r = field_range!(Evaluate, "speed_rpm");
    if !rpm.is_finite() {
        Err(FieldError::new(r.path, "must be a finite number"))
    } else if !r.contains(rpm) {
        Err(FieldError::new(
            r.path,
            format!("must be greater than 0 and at most {}", r.max()),
        ))
    } else {
        Ok(())
    }
}

/// The grid budget of a sweep of `points` speeds on `design`'s grid.
pub fn check_grid_budget(design: &DesignSpec, points: usize) -> Result<(), FieldError> {
    let work = u64::from(design.model.radial_nodes)
        .saturating_mul(u64::from(design.model.strips))
        .saturating_mul(points as u64);
    if work > limits::MAX_GRID_WORK {
        return Err(FieldError::new(
            "design.model",
            format!(
                "radial_nodes × strips × speed points is {work}; the limit is {} (use fewer speeds or a coarser grid)",
                limits::MAX_GRID_WORK
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_budget_names_the_limit() {
        let mut d = DesignSpec::default();
        assert!(check_grid_budget(&d, 10_000).is_ok());
        d.model.radial_nodes = 4001;
        d.model.strips = 720;
        // 4001 × 720 × 34 = 97 944 480 ≤ 10⁸ < 4001 × 720 × 35 = 100 825 200.
        assert!(check_grid_budget(&d, 34).is_ok());
        let e = check_grid_budget(&d, 35).unwrap_err();
        assert_eq!(e.field, "design.model");
        assert!(e.message.contains("100825200"), "{}", e.message);
        assert!(e.message.contains("100000000"), "{}", e.message);
    }
}
