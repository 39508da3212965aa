//! The optimisation settings' ranges and budgets.

use wetclutch_groove::objectives::validate_objectives;

use crate::schema::optimization::{
    OptimizationSettings, MAX_DIRECT_BUDGET, MAX_GENERATIONS, MAX_ISLANDS, MAX_POPULATION,
    MAX_SAMPLES, MAX_SURROGATE_BUDGET,
};
use crate::schema::FieldError;

impl OptimizationSettings {
    /// Every offending setting, named by its field (budget limits included).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut errors = Vec::new();
        let surrogate = self.mode == wetclutch_groove::Mode::Surrogate;
        if surrogate && !(10..=MAX_SAMPLES).contains(&self.samples) {
            errors.push(FieldError::new(
                "samples",
                format!("must be between 10 and {MAX_SAMPLES} in surrogate mode"),
            ));
        } else if self.samples > MAX_SAMPLES {
            errors.push(FieldError::new(
                "samples",
                format!("must be at most {MAX_SAMPLES}"),
            ));
        }
        if !(4..=MAX_POPULATION).contains(&self.population) {
            errors.push(FieldError::new(
                "population",
                format!("must be between 4 and {MAX_POPULATION}"),
            ));
        }
        if !(1..=MAX_GENERATIONS).contains(&self.generations) {
            errors.push(FieldError::new(
                "generations",
                format!("must be between 1 and {MAX_GENERATIONS}"),
            ));
        }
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
            "constraints.contact_area_min",
            c.contact_area_min,
            0.0,
            1.0,
        );
        check_range(
            &mut errors,
            "constraints.contact_area_max",
            c.contact_area_max,
            0.0,
            1.0,
        );
        if c.contact_area_min >= c.contact_area_max {
            errors.push(FieldError::new(
                "constraints.contact_area_max",
                "must be greater than constraints.contact_area_min",
            ));
        }
        if !(c.groove_fraction_max > 0.0 && c.groove_fraction_max <= 1.0) {
            errors.push(FieldError::new(
                "constraints.groove_fraction_max",
                "must be greater than 0 and at most 1",
            ));
        }
        if !(c.groove_angle_max_deg > 0.0 && c.groove_angle_max_deg < 90.0) {
            errors.push(FieldError::new(
                "constraints.groove_angle_max_deg",
                "must be between 0 and 90 degrees (exclusive)",
            ));
        }
        let o = &self.objectives;
        check_range(
            &mut errors,
            "objectives.low_speed_max_rpm",
            o.low_speed_max_rpm,
            10.0,
            20_000.0,
        );
        check_range(
            &mut errors,
            "objectives.max_rpm",
            o.max_rpm,
            100.0,
            20_000.0,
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
        if !(1..=MAX_ISLANDS).contains(&i.islands) {
            errors.push(FieldError::new(
                "islands.islands",
                format!("must be between 1 and {MAX_ISLANDS}"),
            ));
        }
        if i.migration_interval == 0 {
            errors.push(FieldError::new(
                "islands.migration_interval",
                "must be at least 1",
            ));
        }
        check_range(
            &mut errors,
            "islands.migration_rate",
            i.migration_rate,
            0.0,
            1.0,
        );
        if let Err((field, reason)) = self.groove_bounds().validate() {
            errors.push(FieldError::new(format!("bounds.{field}"), reason));
        }
        errors
    }
}

/// `value` must lie in `[lo, hi]` (finite).
fn check_range(errors: &mut Vec<FieldError>, field: &str, value: f64, lo: f64, hi: f64) {
    if !(value.is_finite() && (lo..=hi).contains(&value)) {
        errors.push(FieldError::new(
            field,
            format!("must be between {lo} and {hi}, got {value}"),
        ));
    }
}
