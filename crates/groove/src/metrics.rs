//! Everything reported for one groove design (docs/model.md §7 "Objectives", "Rubbing threshold"):
//! T_s, T_high, the sustained rubbing speed, ψ and the constraint values; and, from the
//! reporting sweep on a 100 rpm grid up to max_rpm, the contact bands with the first-contact
//! speed and the mean power loss.
//!
//! Two levels of detail ([`Detail`]), because the reporting sweep's band search can cost a
//! design a second where T_s, T_high and the sustained rubbing speed cost milliseconds: the
//! band search must simulate the plate wherever it is unstable (at the rupture folds, and over
//! wide unstable bands of designs with a dam), and a design can have dozens of such points.
//! The sustained rubbing speed is exact at both levels (a top-down band search, docs/model.md §5.3
//! step 4). A run asks for the reporting sweep of every design whenever its objectives or
//! constraints need the first contact or the mean power loss, and otherwise of the designs it
//! reports as results: the served fronts, the knee and the comparison.

use crate::robust::RobustFigures;
use serde::{Deserialize, Serialize};
use wetclutch_engine::groove::{GrooveLimits, GrooveShape};
use wetclutch_engine::{
    speed_grid, transient_width, ContactBand, Design, Pack, SweepError, TransientWidth,
};

/// Step of the reporting sweep that gives the bands and the mean power loss (docs/model.md §7).
pub const REPORT_GRID_STEP_RPM: f64 = 100.0;

/// Speeds at which the objectives are taken.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectiveSettings {
    /// T_s is the viscous peak on 10…low_speed_max_rpm (docs/model.md §6); default 2000.
    pub low_speed_max_rpm: f64,
    /// T_high = T(max_rpm), and the top of the reporting sweep; default 5000.
    pub max_rpm: f64,
}

impl Default for ObjectiveSettings {
    fn default() -> Self {
        Self {
            low_speed_max_rpm: 2000.0,
            max_rpm: 5000.0,
        }
    }
}

impl ObjectiveSettings {
    /// The reporting grid 100, 200, … max_rpm.
    pub fn report_grid(&self) -> Vec<f64> {
        speed_grid(REPORT_GRID_STEP_RPM, self.max_rpm, REPORT_GRID_STEP_RPM)
    }
}

/// The rubbing-threshold constraints of docs/model.md §7, resolved: a design's rubbing speed
/// must be at least its limit (a speed that does not exist up to max_rpm satisfies every
/// limit), and the total width of its transient contact bands at most the guard's; `None`
/// switches a constraint off.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RubbingLimits {
    /// On the first-contact speed n_c.
    pub critical_min_rpm: Option<f64>,
    /// On the sustained rubbing speed.
    pub sustained_min_rpm: Option<f64>,
    /// The transient-contact guard (docs/model.md §7, v4): at most this total width W_t [rpm]
    /// of the contact bands that close below max_rpm.
    #[serde(default)]
    pub transient_max_rpm: Option<f64>,
    /// The chance constraint of a robust run (docs/model.md §10): with it, the sustained limit
    /// holds as P(sustained rubbing speed < `sustained_min_rpm`) ≤ this, over the tolerance
    /// samples, instead of on the nominal design. Absent (and not serialised) otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sustained_probability_max: Option<f64>,
}

/// A design's rubbing figures up to max_rpm (docs/model.md §5.3 step 4); `None` where there is no
/// such contact, or, for the transient width, where the bands were not searched.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RubbingSpeeds {
    /// n_c, the first speed with contact.
    pub critical_rpm: Option<f64>,
    /// The start of the band open at max_rpm.
    pub sustained_rpm: Option<f64>,
    /// W_t, the total width of the bands that close below max_rpm [rpm].
    pub transient_width_rpm: Option<f64>,
    /// A robust run's share of tolerance samples that start sustained rubbing below the limit.
    pub sustained_probability: Option<f64>,
}

/// Name of the first-contact constraint.
pub const CRITICAL_RUBBING_CONSTRAINT: &str = "critical_rubbing_min_rpm";
/// Name of the sustained-rubbing constraint.
pub const SUSTAINED_RUBBING_CONSTRAINT: &str = "sustained_rubbing_min_rpm";
/// Name of the transient-contact guard.
pub const TRANSIENT_CONTACT_CONSTRAINT: &str = "transient_contact_max_rpm";
/// Name of the sustained-rubbing chance constraint (docs/model.md §10).
pub const RUBBING_PROBABILITY_CONSTRAINT: &str = "rubbing_probability_max";

/// The guard's floor in its default (docs/model.md §7: max(the base's own W_t, 25 rpm)), and the
/// width a violation is measured in when the limit is smaller (a limit of 0 rpm is allowed).
pub const TRANSIENT_CONTACT_FLOOR_RPM: f64 = 25.0;

/// W_t of a design's contact bands (docs/model.md §7, v4): the total width of the bands that close
/// below `max_rpm`; the band open at max_rpm is the sustained rubbing, not a transient one.
pub fn transient_contact_width(bands: &[Band], max_rpm: f64) -> f64 {
    let bands: Vec<ContactBand> = bands
        .iter()
        .map(|b| ContactBand {
            from_rpm: b.from_rpm,
            to_rpm: b.to_rpm,
        })
        .collect();
    transient_width(&bands, max_rpm)
}

impl RubbingLimits {
    /// The active constraints' names, in the order of [`Self::constraints`].
    pub fn names(&self) -> Vec<&'static str> {
        [
            (self.critical_min_rpm, CRITICAL_RUBBING_CONSTRAINT),
            (self.sustained_min_rpm, self.sustained_name()),
            (self.transient_max_rpm, TRANSIENT_CONTACT_CONSTRAINT),
        ]
        .into_iter()
        .filter_map(|(limit, name)| limit.map(|_| name))
        .collect()
    }

    /// The sustained limit's constraint: the chance constraint when a probability is set.
    fn sustained_name(&self) -> &'static str {
        if self.sustained_probability_max.is_some() {
            RUBBING_PROBABILITY_CONSTRAINT
        } else {
            SUSTAINED_RUBBING_CONSTRAINT
        }
    }

    /// The active constraints at the given figures: violation (limit − speed)/limit where a
    /// speed is below its limit, (W_t − limit)/max(limit, 25 rpm) where the transient width is
    /// above the guard, 0 otherwise (relative, so that each weighs like the geometric
    /// constraints in constraint-domination). A guard without a searched width is a bug of the
    /// caller: [`Self::needs_bands`] says when the bands are needed.
    pub fn constraints(&self, speeds: RubbingSpeeds) -> Vec<Constraint> {
        let mut constraints: Vec<Constraint> = [
            (
                self.critical_min_rpm,
                speeds.critical_rpm,
                CRITICAL_RUBBING_CONSTRAINT,
            ),
            (
                self.sustained_min_rpm
                    .filter(|_| self.sustained_probability_max.is_none()),
                speeds.sustained_rpm,
                SUSTAINED_RUBBING_CONSTRAINT,
            ),
        ]
        .into_iter()
        .filter_map(|(limit, speed, name)| {
            let limit = limit?;
            Some(Constraint {
                name: name.to_string(),
                value: speed,
                limit,
                violation: speed.map_or(0.0, |s| ((limit - s) / limit).max(0.0)),
            })
        })
        .collect();
        if let (Some(_), Some(p_max)) = (self.sustained_min_rpm, self.sustained_probability_max) {
            // docs/model.md §10: P(sustained < limit) ≤ p, its violation relative to p like the
            // speeds' to their limits. A probability not computed is a bug of the caller: a
            // robust run computes it for every candidate checked against a sustained limit.
            let p = speeds
                .sustained_probability
                .expect("a robust run's candidates carry their sustained-rubbing probability");
            constraints.push(Constraint {
                name: RUBBING_PROBABILITY_CONSTRAINT.to_string(),
                value: Some(p),
                limit: p_max,
                violation: ((p - p_max) / p_max).max(0.0),
            });
        }
        if let Some(limit) = self.transient_max_rpm {
            let width = speeds
                .transient_width_rpm
                .expect("the guard's constraint is checked on a design whose bands were searched");
            constraints.push(Constraint {
                name: TRANSIENT_CONTACT_CONSTRAINT.to_string(),
                value: Some(width),
                limit,
                violation: ((width - limit) / limit.max(TRANSIENT_CONTACT_FLOOR_RPM)).max(0.0),
            });
        }
        constraints
    }

    /// Whether any constraint needs the first-contact speed (the reporting sweep's band
    /// search); the guard's width is searched at the search level, as far as it needs.
    pub fn needs_critical(&self) -> bool {
        self.critical_min_rpm.is_some()
    }
}

/// One constraint with its value, limit and violation (0 = met). Geometric constraints
/// (docs/model.md §2) always have a value; a rubbing speed has none when the design does not touch
/// up to max_rpm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Constraint {
    pub name: String,
    pub value: Option<f64>,
    pub limit: f64,
    pub violation: f64,
}

/// A band of speeds with contact (docs/model.md §5.3 step 4) [rpm].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Band {
    pub from_rpm: f64,
    pub to_rpm: f64,
}

/// How much of a design's figures to compute (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Detail {
    /// T_s, T_high, the sustained rubbing speed, ψ and the constraints.
    Search,
    /// Also the reporting sweep: contact bands, first contact, mean power loss.
    Report,
}

/// The figures of the reporting sweep (docs/model.md §5.3 step 4, §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepFigures {
    /// n_c, the first speed with contact up to max_rpm; `None` if nothing touches.
    pub critical_rubbing_rpm: Option<f64>,
    /// Every contact band up to max_rpm.
    pub contact_bands: Vec<Band>,
    /// Mean power loss over the reporting grid.
    pub mean_power_loss_w: f64,
}

/// The true-model figures of one design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignMetrics {
    pub peak_low_speed_torque_nm: f64,
    pub peak_low_speed_rpm: f64,
    /// Total torque at max_rpm.
    pub torque_high_nm: f64,
    /// Start of the contact band open at max_rpm; `None` if max_rpm does not rub.
    pub sustained_rubbing_rpm: Option<f64>,
    /// The reporting sweep's figures; `None` for a design evaluated at [`Detail::Search`].
    pub sweep: Option<SweepFigures>,
    /// W_t, the total width of the contact bands that close below max_rpm
    /// ([`transient_contact_width`]): exact from the reporting sweep's bands, or, at the search
    /// level of a guarded run, as far as the guard needs it (see `transient_contact_width_is_bound`);
    /// `None` where neither asked for it (and in artefacts stored before model v4).
    #[serde(default)]
    pub transient_contact_width_rpm: Option<f64>,
    /// `true` when W_t is a lower bound from the reporting grid's contact flags alone, already
    /// above the guard's limit, so that its bands were not refined (docs/model.md §7 guard).
    #[serde(default)]
    pub transient_contact_width_is_bound: bool,
    pub contact_area_coefficient: f64,
    /// The geometric constraints, then the active rubbing constraints.
    pub constraints: Vec<Constraint>,
    pub feasible: bool,
    /// A robust run's figures over the tolerance samples (docs/model.md §10); absent in a run
    /// without tolerances, whose artefacts stay as they were.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustFigures>,
}

impl DesignMetrics {
    /// n_c, known only with the reporting sweep.
    pub fn critical_rubbing_rpm(&self) -> Option<f64> {
        self.sweep.as_ref().and_then(|s| s.critical_rubbing_rpm)
    }

    /// The reporting sweep's figures; a formulation that needs them asks for them
    /// ([`crate::problem::Formulation::detail`]), so a missing sweep there is a bug.
    pub fn reported(&self) -> &SweepFigures {
        self.sweep
            .as_ref()
            .expect("the formulation computes the reporting sweep of every design it needs it for")
    }
}

/// The geometric constraint values of a design's grooves (docs/model.md §2; a smooth plate has
/// ψ = 1 and no groove, hence none).
pub fn constraints(design: &Design, limits: &GrooveLimits) -> Vec<Constraint> {
    let Some(g) = &design.grooves else {
        return Vec::new();
    };
    let geometry = &design.geometry;
    match GrooveShape::geometry_only(g, geometry.inner_radius_m, geometry.outer_radius_m) {
        Ok(shape) => shape
            .constraints(limits)
            .into_iter()
            .map(|c| Constraint {
                name: c.name.to_string(),
                value: Some(c.value),
                limit: c.limit,
                violation: c.violation,
            })
            .collect(),
        Err(e) => vec![Constraint {
            name: format!("valid_geometry ({e})"),
            value: Some(1.0),
            limit: 0.0,
            violation: 1.0,
        }],
    }
}

/// T_s (and its speed) and T_high of a pack (the paper's two objectives, docs/model.md §7).
pub fn objectives(
    pack: &Pack,
    settings: &ObjectiveSettings,
) -> Result<(f64, f64, f64), SweepError> {
    let (peak, peak_rpm) = pack.peak_low_speed();
    let high = pack.evaluate(settings.max_rpm)?.torque_total_nm;
    Ok((peak, peak_rpm, high))
}

/// The figures of `design` (which already carries `low_speed_max_rpm` in its model options)
/// at `detail`: T_s from its dedicated scan, T_high at max_rpm, the sustained rubbing speed up
/// to max_rpm, ψ, the geometric and rubbing constraints, and with [`Detail::Report`] the
/// reporting sweep. The figures the two levels share are the same numbers.
pub fn evaluate_metrics(
    design: &Design,
    settings: &ObjectiveSettings,
    limits: &GrooveLimits,
    rubbing: &RubbingLimits,
    detail: Detail,
) -> Result<DesignMetrics, SweepError> {
    evaluate_metrics_with(design, settings, limits, rubbing, detail, None)
}

/// [`evaluate_metrics`] with the share of tolerance samples that start sustained rubbing below
/// the limit, which a robust run's chance constraint checks (docs/model.md §10; computed
/// over the samples first, [`crate::robust`]).
pub fn evaluate_metrics_with(
    design: &Design,
    settings: &ObjectiveSettings,
    limits: &GrooveLimits,
    rubbing: &RubbingLimits,
    detail: Detail,
    sustained_probability: Option<f64>,
) -> Result<DesignMetrics, SweepError> {
    let pack = Pack::new(design)?;
    let grid = settings.report_grid();
    let (peak, peak_rpm) = pack.peak_low_speed();
    let torque_high_nm = pack.evaluate(settings.max_rpm)?.torque_total_nm;
    let (sustained, sweep, transient) = match detail {
        Detail::Search => {
            let sustained = pack.sustained_rubbing_speed(&grid, &())?;
            let transient = match rubbing.transient_max_rpm {
                Some(limit) => Some(pack.transient_contact_width(&grid, limit, sustained, &())?),
                None => None,
            };
            (sustained, None, transient)
        }
        Detail::Report => {
            let s = pack.sweep(&grid, &())?.summary;
            let contact_bands: Vec<Band> = s
                .contact_bands
                .iter()
                .map(|b| Band {
                    from_rpm: b.from_rpm,
                    to_rpm: b.to_rpm,
                })
                .collect();
            let width = transient_contact_width(&contact_bands, settings.max_rpm);
            let figures = SweepFigures {
                critical_rubbing_rpm: s.critical_rubbing_rpm,
                contact_bands,
                mean_power_loss_w: s.mean_power_loss_w,
            };
            (
                s.sustained_rubbing_rpm,
                Some(figures),
                Some(TransientWidth::Exact(width)),
            )
        }
    };
    let mut constraints = constraints(design, limits);
    constraints.extend(rubbing.constraints(RubbingSpeeds {
        critical_rpm: sweep.as_ref().and_then(|s| s.critical_rubbing_rpm),
        sustained_rpm: sustained,
        transient_width_rpm: transient.map(TransientWidth::rpm),
        sustained_probability,
    }));
    let feasible = constraints.iter().all(|c| c.violation == 0.0);
    Ok(DesignMetrics {
        peak_low_speed_torque_nm: peak,
        peak_low_speed_rpm: peak_rpm,
        torque_high_nm,
        sustained_rubbing_rpm: sustained,
        sweep,
        transient_contact_width_rpm: transient.map(TransientWidth::rpm),
        transient_contact_width_is_bound: matches!(transient, Some(TransientWidth::AtLeast(_))),
        contact_area_coefficient: pack.contact_area_coefficient(),
        constraints,
        feasible,
        robust: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rubbing_constraints_are_relative_and_no_contact_meets_any_limit() {
        let limits = RubbingLimits {
            critical_min_rpm: None,
            sustained_min_rpm: Some(3000.0),
            transient_max_rpm: None,
            sustained_probability_max: None,
        };
        assert_eq!(limits.names(), vec![SUSTAINED_RUBBING_CONSTRAINT]);
        let speeds = |c: Option<f64>, s: Option<f64>| RubbingSpeeds {
            critical_rpm: c,
            sustained_rpm: s,
            transient_width_rpm: None,
            sustained_probability: None,
        };
        let c = limits.constraints(speeds(Some(600.0), Some(2400.0)));
        assert_eq!(c.len(), 1);
        assert!((c[0].violation - 0.2).abs() < 1e-15);
        assert_eq!(
            limits.constraints(speeds(Some(600.0), Some(3500.0)))[0].violation,
            0.0
        );
        assert_eq!(limits.constraints(speeds(None, None))[0].violation, 0.0);
        assert_eq!(limits.constraints(speeds(None, None))[0].value, None);
        assert!(RubbingLimits::default()
            .constraints(speeds(Some(1.0), Some(1.0)))
            .is_empty());
    }

    #[test]
    fn the_transient_width_sums_the_bands_that_close_below_max_rpm() {
        let bands = [
            Band {
                from_rpm: 391.0,
                to_rpm: 589.0,
            },
            Band {
                from_rpm: 763.0,
                to_rpm: 770.0,
            },
            Band {
                from_rpm: 3608.0,
                to_rpm: 5000.0,
            },
        ];
        assert_eq!(transient_contact_width(&bands, 5000.0), 198.0 + 7.0);
        assert_eq!(transient_contact_width(&bands[2..], 5000.0), 0.0);
        let guard = |limit: f64, width: f64| {
            RubbingLimits {
                transient_max_rpm: Some(limit),
                ..RubbingLimits::default()
            }
            .constraints(RubbingSpeeds {
                transient_width_rpm: Some(width),
                ..RubbingSpeeds::default()
            })[0]
                .clone()
        };
        let met = guard(25.0, 21.0);
        assert_eq!(
            (met.name.as_str(), met.violation),
            (TRANSIENT_CONTACT_CONSTRAINT, 0.0)
        );
        assert_eq!(met.value, Some(21.0));
        // Relative to the limit, or to the 25 rpm floor below it (a limit of 0 is allowed).
        assert_eq!(guard(100.0, 205.0).violation, 1.05);
        assert_eq!(guard(0.0, 5.0).violation, 0.2);
    }

    #[test]
    fn metrics_carry_the_reporting_sweep_of_the_engine() {
        let mut d = Design::default();
        d.model.radial_nodes = 61;
        d.model.strips = 12;
        let settings = ObjectiveSettings::default();
        let limits = RubbingLimits {
            critical_min_rpm: Some(1000.0),
            sustained_min_rpm: Some(4000.0),
            transient_max_rpm: None,
            sustained_probability_max: None,
        };
        let m = evaluate_metrics(
            &d,
            &settings,
            &GrooveLimits::default(),
            &limits,
            Detail::Report,
        )
        .unwrap();
        let pack = Pack::new(&d).unwrap();
        let sweep = pack.sweep(&settings.report_grid(), &()).unwrap();
        let r = m.reported();
        assert_eq!(r.critical_rubbing_rpm, sweep.summary.critical_rubbing_rpm);
        assert_eq!(m.sustained_rubbing_rpm, sweep.summary.sustained_rubbing_rpm);
        assert_eq!(r.contact_bands.len(), sweep.summary.contact_bands.len());
        assert_eq!(r.mean_power_loss_w, sweep.summary.mean_power_loss_w);
        assert_eq!(
            m.peak_low_speed_torque_nm,
            sweep.summary.peak_low_speed_torque_nm
        );
        assert_eq!(
            m.torque_high_nm,
            pack.evaluate(5000.0).unwrap().torque_total_nm
        );
        // The search level shares every figure it has, and omits the reporting sweep.
        let search = evaluate_metrics(
            &d,
            &settings,
            &GrooveLimits::default(),
            &RubbingLimits {
                critical_min_rpm: None,
                ..limits
            },
            Detail::Search,
        )
        .unwrap();
        assert_eq!(search.sweep, None);
        assert_eq!(search.peak_low_speed_torque_nm, m.peak_low_speed_torque_nm);
        assert_eq!(search.torque_high_nm, m.torque_high_nm);
        assert_eq!(search.sustained_rubbing_rpm, m.sustained_rubbing_rpm);
        // radial touches at its fold (≈ 620 rpm) and from ≈ 3300 rpm: both limits are violated.
        let rubbing: Vec<&Constraint> = m
            .constraints
            .iter()
            .filter(|c| c.name.contains("rubbing"))
            .collect();
        assert_eq!(rubbing.len(), 2);
        assert!(rubbing.iter().all(|c| c.violation > 0.0), "{rubbing:?}");
        assert!(!m.feasible);
    }
}
