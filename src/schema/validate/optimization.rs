//! The optimisation settings' ranges and budgets.

use wetclutch_groove::objectives::validate_objectives;

use crate::schema::optimization::{OptimizationSettings, MAX_DIRECT_BUDGET, MAX_SURROGATE_BUDGET};
use crate::schema::ranges::{field_range, FieldRange};
use crate::schema::FieldError;

impl OptimizationSettings {
    /// Every offending setting, named by its field (budget limits included).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut errors = Vec::new();
        let surrogate = self.mode == wetclutch_groove::Mode::Surrogate;
        let samples = field_range!(Optimization, "samples");
        // Direct mode draws no samples: only the upper end applies there.
        if surrogate && !samples.contains(f64::from(self.samples)) {
            errors.push(FieldError::new(
                samples.path,
                format!(
                    "must be between {} and {} in surrogate mode",
                    samples.min(),
                    samples.max()
                ),
            ));
        } else if f64::from(self.samples) > samples.max() {
            errors.push(FieldError::new(
                samples.path,
                format!("must be at most {}", samples.max()),
            ));
        }
        check_count(
            &mut errors,
            field_range!(Optimization, "population"),
            self.population,
        );
        check_count(
            &mut errors,
            field_range!(Optimization, "generations"),
            self.generations,
        );
        let budget = u64::from(self.population) * u64::from(self.generations);
        let (limit, what) = if surrogate {
            (
                MAX_SURROGATE_BUDGET,
                "surrogate evaluations in surrogate mode",
            )
        } else {
            (MAX_DIRECT_BUDGET, "true-model evaluations in direct mode")
        };
        if errors.is_empty() && budget > limit {
            let message = format!(
                "budget exceeded: population × generations = {} × {} = {budget}, the limit is {limit} {what}",
                self.population, self.generations
            );
            errors.push(FieldError::new("population", message.clone()));
            errors.push(FieldError::new("generations", message));
        }
        let c = &self.constraints;
        check_range(
            &mut errors,
            field_range!(Optimization, "constraints.contact_area_min"),
            c.contact_area_min,
        );
        check_range(
            &mut errors,
            field_range!(Optimization, "constraints.contact_area_max"),
            c.contact_area_max,
        );
        if c.contact_area_min >= c.contact_area_max {
            errors.push(FieldError::new(
                "constraints.contact_area_max",
                "must be greater than constraints.contact_area_min",
            ));
        }
        let fraction = field_range!(Optimization, "constraints.groove_fraction_max");
        if !fraction.contains(c.groove_fraction_max) {
            errors.push(FieldError::new(
                fraction.path,
                format!("must be greater than 0 and at most {}", fraction.max()),
            ));
        }
        let angle = field_range!(Optimization, "constraints.groove_angle_max_deg");
        if !angle.contains(c.groove_angle_max_deg) {
            errors.push(FieldError::new(
                angle.path,
                format!("must be between 0 and {} degrees (exclusive)", angle.max()),
            ));
        }
        let o = &self.objectives;
        check_range(
            &mut errors,
            field_range!(Optimization, "objectives.low_speed_max_rpm"),
            o.low_speed_max_rpm,
        );
        check_range(
            &mut errors,
            field_range!(Optimization, "objectives.max_rpm"),
            o.max_rpm,
        );
        if let Err(reason) = validate_objectives(&o.names) {
            errors.push(FieldError::new("objectives.names", reason));
        }
        let limits = [
            (
                "constraints.critical_rubbing_min_rpm",
                c.critical_rubbing_min_rpm,
            ),
            (
                "constraints.sustained_rubbing_min_rpm",
                c.sustained_rubbing_min_rpm.0.rpm(),
            ),
        ];
        for (field, limit) in limits {
            let Some(rpm) = limit else { continue };
            if !(rpm.is_finite() && rpm > 0.0) {
                errors.push(FieldError::new(field, "must be a positive speed [rpm]"));
            } else if o.max_rpm.is_finite() && rpm > o.max_rpm {
                errors.push(FieldError::new(
                    field,
                    format!(
                        "must be at most objectives.max_rpm ({} rpm): rubbing is only known up to there",
                        o.max_rpm
                    ),
                ));
            }
        }
        if let Some(width) = c.transient_contact_max_rpm.0.rpm() {
            if !(width.is_finite() && width >= 0.0) {
                errors.push(FieldError::new(
                    "constraints.transient_contact_max_rpm",
                    "must be a width of at least 0 rpm, \"base_design\" or null",
                ));
            }
        }
        let i = &self.islands;
        check_count(
            &mut errors,
            field_range!(Optimization, "islands.islands"),
            i.islands,
        );
        // Its upper end is the type's: only the lower one can be broken.
        let interval = field_range!(Optimization, "islands.migration_interval");
        if f64::from(i.migration_interval) < interval.min() {
            errors.push(FieldError::new(
                interval.path,
                format!("must be at least {}", interval.min()),
            ));
        }
        check_range(
            &mut errors,
            field_range!(Optimization, "islands.migration_rate"),
            i.migration_rate,
        );
        if let Err((field, reason)) = self.bounds.validate() {
            errors.push(FieldError::new(format!("bounds.{field}"), reason));
        }
        self.robust_errors(&mut errors);
        errors
    }
}

/// `value` must lie in the closed range `r`.
fn check_range(errors: &mut Vec<FieldError>, r: &FieldRange, value: f64) {
    if !r.contains(value) {
        errors.push(FieldError::new(
            r.path,
            format!("must be between {} and {}, got {value}", r.min(), r.max()),
        ));
    }
}

/// The count `value` must lie in `r`.
fn check_count(errors: &mut Vec<FieldError>, r: &FieldRange, value: u32) {
    if !r.contains(f64::from(value)) {
        errors.push(FieldError::new(
            r.path,
            format!("must be between {} and {}", r.min(), r.max()),
        ));
    }
}
