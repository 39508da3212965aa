//! The objectives a groove optimisation may name (docs/model.md §7): two or three of the low-speed
//! drag peak T_s, the high-speed drag T_high, the mean power loss and the critical rubbing
//! speed n_c. The optimisers minimise, so a maximised objective enters with its sign flipped.

use serde::{Deserialize, Serialize};

use crate::metrics::DesignMetrics;

/// One objective of docs/model.md §7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// T_s, the viscous peak of the low-speed scan (minimised).
    PeakLowSpeedTorque,
    /// T_high = T(max_rpm), the total torque at max_rpm (minimised).
    TorqueHigh,
    /// The mean power loss over the 100 rpm grid up to max_rpm (minimised).
    MeanPowerLoss,
    /// n_c, the first-contact speed up to max_rpm (maximised; no contact ranks above every
    /// speed).
    CriticalRubbingSpeed,
    /// The sustained rubbing speed, the paper's critical rubbing speed (maximised; a design
    /// without sustained rubbing up to max_rpm scores max_rpm, docs/model.md §7 v4).
    SustainedRubbingSpeed,
}

/// The paper's two objectives (Eq. 30), the default.
pub const DEFAULT_OBJECTIVES: [Objective; 2] =
    [Objective::PeakLowSpeedTorque, Objective::TorqueHigh];

/// The request's name.
impl std::fmt::Display for Objective {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Objective {
    pub const ALL: [Objective; 5] = [
        Objective::PeakLowSpeedTorque,
        Objective::TorqueHigh,
        Objective::MeanPowerLoss,
        Objective::CriticalRubbingSpeed,
        Objective::SustainedRubbingSpeed,
    ];

    /// The request's name of the objective.
    pub fn name(self) -> &'static str {
        match self {
            Objective::PeakLowSpeedTorque => "peak_low_speed_torque",
            Objective::TorqueHigh => "torque_high",
            Objective::MeanPowerLoss => "mean_power_loss",
            Objective::CriticalRubbingSpeed => "critical_rubbing_speed",
            Objective::SustainedRubbingSpeed => "sustained_rubbing_speed",
        }
    }

    pub fn from_name(name: &str) -> Option<Objective> {
        Self::ALL.into_iter().find(|o| o.name() == name)
    }

    /// The name with its unit, as reports and CSV columns print it.
    pub fn column(self) -> &'static str {
        match self {
            Objective::PeakLowSpeedTorque => "peak_low_speed_torque_nm",
            Objective::TorqueHigh => "torque_high_nm",
            Objective::MeanPowerLoss => "mean_power_loss_w",
            Objective::CriticalRubbingSpeed => "critical_rubbing_rpm",
            Objective::SustainedRubbingSpeed => "sustained_rubbing_rpm",
        }
    }

    /// Unit of the objective's value.
    pub fn unit(self) -> &'static str {
        match self {
            Objective::PeakLowSpeedTorque | Objective::TorqueHigh => "N·m",
            Objective::MeanPowerLoss => "W",
            Objective::CriticalRubbingSpeed | Objective::SustainedRubbingSpeed => "rpm",
        }
    }

    pub fn is_maximised(self) -> bool {
        matches!(
            self,
            Objective::CriticalRubbingSpeed | Objective::SustainedRubbingSpeed
        )
    }

    /// Whether evaluating it needs the contact bands (docs/model.md §5.3 step 4).
    pub fn needs_bands(self) -> bool {
        self == Objective::CriticalRubbingSpeed
    }

    /// The objective's value in its unit; n_c without contact up to `max_rpm` is reported as
    /// [`no_contact_score`]. The mean power loss and n_c need the design's reporting sweep.
    pub fn value(self, m: &DesignMetrics, max_rpm: f64) -> f64 {
        match self {
            Objective::PeakLowSpeedTorque => m.peak_low_speed_torque_nm,
            Objective::TorqueHigh => m.torque_high_nm,
            Objective::MeanPowerLoss => m.reported().mean_power_loss_w,
            Objective::CriticalRubbingSpeed => m
                .reported()
                .critical_rubbing_rpm
                .unwrap_or_else(|| no_contact_score(max_rpm)),
            Objective::SustainedRubbingSpeed => m.sustained_rubbing_rpm.unwrap_or(max_rpm),
        }
    }

    /// The value the optimisers minimise: the value, or minus it when maximised.
    pub fn minimised(self, value: f64) -> f64 {
        if self.is_maximised() {
            -value
        } else {
            value
        }
    }
}

/// The score of "no such contact up to max_rpm" for a rubbing speed: one reporting-grid step
/// above max_rpm, so that it ranks above every speed the bands can give (they end at max_rpm)
/// and stays finite for the surrogate, the hypervolume and the knee.
pub fn no_contact_score(max_rpm: f64) -> f64 {
    max_rpm + crate::metrics::REPORT_GRID_STEP_RPM
}

/// Checks an objective list: two or three distinct names (docs/model.md §7).
pub fn validate_objectives(objectives: &[Objective]) -> Result<(), String> {
    if !(2..=3).contains(&objectives.len()) {
        return Err(format!(
            "needs two or three objectives, got {}",
            objectives.len()
        ));
    }
    for (i, o) in objectives.iter().enumerate() {
        if objectives[..i].contains(o) {
            return Err(format!("{} is named twice", o.name()));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_lists_are_checked() {
        for o in Objective::ALL {
            assert_eq!(Objective::from_name(o.name()), Some(o));
            assert_eq!(
                serde_json::to_string(&o).unwrap(),
                format!("\"{}\"", o.name())
            );
        }
        assert_eq!(Objective::from_name("peak"), None);
        assert!(validate_objectives(&DEFAULT_OBJECTIVES).is_ok());
        assert!(validate_objectives(&[Objective::TorqueHigh]).is_err());
        assert!(validate_objectives(&Objective::ALL).is_err());
        let twice = [Objective::TorqueHigh, Objective::TorqueHigh];
        assert!(validate_objectives(&twice)
            .unwrap_err()
            .contains("named twice"));
    }

    #[test]
    fn the_rubbing_speed_is_maximised_and_no_contact_ranks_first() {
        let o = Objective::CriticalRubbingSpeed;
        let none = o.minimised(no_contact_score(5000.0));
        for rpm in [100.0, 3000.0, 5000.0] {
            assert!(none < o.minimised(rpm));
        }
        assert_eq!(Objective::TorqueHigh.minimised(2.0), 2.0);
    }

    #[test]
    fn the_sustained_rubbing_speed_is_maximised_and_scores_max_rpm_without_rubbing() {
        use crate::metrics::DesignMetrics;
        let metrics = |sustained: Option<f64>| DesignMetrics {
            peak_low_speed_torque_nm: 4.0,
            peak_low_speed_rpm: 600.0,
            torque_high_nm: 1.0,
            sustained_rubbing_rpm: sustained,
            sweep: None,
            transient_contact_width_rpm: None,
            transient_contact_width_is_bound: false,
            contact_area_coefficient: 0.8,
            constraints: Vec::new(),
            feasible: true,
            robust: None,
        };
        let o = Objective::SustainedRubbingSpeed;
        assert!(o.is_maximised());
        assert!(!o.needs_bands(), "known from the top-down search alone");
        assert_eq!(o.value(&metrics(Some(3362.0)), 5000.0), 3362.0);
        assert_eq!(o.value(&metrics(None), 5000.0), 5000.0);
        assert_eq!(o.minimised(3362.0), -3362.0);
    }
}
