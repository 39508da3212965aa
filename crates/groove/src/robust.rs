//! Robust optimisation (docs/model.md §10 "Robust optimisation"): an objective may be a statistic
//! of its value over the tolerances instead of its nominal value, and the sustained-rubbing limit
//! may be a chance constraint P(sustained rubbing speed < limit) ≤ p.
//!
//! The tolerances reach this crate as designs, not as distributions: the caller (the service)
//! draws the sample points and sets each sample's inputs (clearances, wobble, oil, closures) on
//! the base design, once per run. Every candidate is then evaluated on the same sample bases
//! with its own grooves (common random numbers, §10), so that two candidates differ by their
//! grooves, not by their draws. What a tolerance is, and how it is drawn, stays with the caller.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{Design, Grooves, SweepError};

use crate::metrics::{evaluate_metrics, DesignMetrics, Detail, ObjectiveSettings, RubbingLimits};
use crate::objectives::Objective;

/// What an objective takes of its values over the samples (docs/model.md §10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    /// The nominal design's value (no tolerances).
    #[default]
    Nominal,
    /// The mean over the samples.
    Mean,
    /// The 90 % quantile on the objective's unfavourable side: the value 90 % of the samples
    /// are at least as good as (the 90th percentile of a minimised objective, the 10th of a
    /// maximised one).
    P90,
    /// As `p90`, at 95 %.
    P95,
}

impl Statistic {
    /// The statistic of `values` (in sample order) for an objective that is maximised or not.
    /// Quantiles are numpy's linear definition ([`wetclutch_tolerance::quantile`]); the mean is
    /// the shifted mean, exact on a constant sample ([`wetclutch_tolerance::shifted_mean`]).
    /// `nominal` is the nominal design's value.
    pub fn of(self, values: &[f64], maximised: bool, nominal: f64) -> f64 {
        // The unfavourable side's probability as a literal on either side: 1 − 0.9 in floating
        // point is 0.09999999999999998, which numpy's 10th percentile is not.
        let (upper, lower) = match self {
            Statistic::Nominal => return nominal,
            Statistic::Mean => return wetclutch_tolerance::shifted_mean(values),
            Statistic::P90 => (0.90, 0.10),
            Statistic::P95 => (0.95, 0.05),
        };
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let p = if maximised { lower } else { upper };
        wetclutch_tolerance::quantile(&sorted, p)
    }
}

/// The tolerances of a robust run: the sample bases every candidate is evaluated on, the
/// statistic of each objective (in the run's order) and the chance constraint's probability.
#[derive(Debug, Clone, PartialEq)]
pub struct Robustness {
    /// The base design with each sample's inputs set (its grooves are replaced by each
    /// candidate's); the same for every candidate of the run.
    pub samples: Vec<Design>,
    /// One per objective of the run, in its order.
    pub statistics: Vec<Statistic>,
    /// P(sustained rubbing speed < limit) ≤ this, instead of the nominal limit; `None` keeps
    /// the nominal sustained-rubbing constraint.
    pub rubbing_probability_max: Option<f64>,
}

impl Robustness {
    /// The detail each sample needs: the reporting sweep when an objective whose statistic is
    /// taken over the samples needs it (mean power loss, first contact), else the search level.
    pub fn sample_detail(&self, objectives: &[Objective]) -> Detail {
        let needs_sweep = objectives.iter().zip(&self.statistics).any(|(o, s)| {
            *s != Statistic::Nominal && (*o == Objective::MeanPowerLoss || o.needs_bands())
        });
        if needs_sweep {
            Detail::Report
        } else {
            Detail::Search
        }
    }
}

/// A candidate's figures over the samples (docs/model.md §10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustFigures {
    /// Sample points evaluated.
    pub samples: usize,
    /// Each objective's statistic over the samples (its nominal value for `nominal`), in the
    /// run's order and units: what the optimisers see.
    pub objectives: Vec<f64>,
    /// The share of samples whose sustained rubbing speed is below the sustained limit;
    /// `None` where no limit is active (the base design's own evaluation, which sets it).
    pub sustained_rubbing_probability: Option<f64>,
}

/// The figures of `grooves` (`None`: a smooth plate) on each sample base, in sample order, at
/// `detail`, in parallel. The samples' own constraints are not checked (the nominal design's
/// are the candidate's), so no rubbing limits apply to them.
pub fn sample_metrics(
    grooves: Option<&Grooves>,
    samples: &[Design],
    settings: &ObjectiveSettings,
    limits: &GrooveLimits,
    detail: Detail,
) -> Result<Vec<DesignMetrics>, SweepError> {
    samples
        .par_iter()
        .map(|base| {
            let mut design = base.clone();
            design.grooves = grooves.cloned();
            design.model.low_speed_max_rpm = settings.low_speed_max_rpm;
            evaluate_metrics(&design, settings, limits, &RubbingLimits::default(), detail)
        })
        .collect()
}

/// The share of `samples` whose sustained rubbing starts below `limit_rpm` (a sample without
/// sustained rubbing up to max_rpm does not): the estimate of P(sustained rubbing speed <
/// limit) of docs/model.md §10; `None` without a limit. `samples` is not empty
/// ([`crate::pipeline::validate`]).
pub fn rubbing_probability(samples: &[DesignMetrics], limit_rpm: Option<f64>) -> Option<f64> {
    limit_rpm.map(|limit| {
        let below = samples
            .iter()
            .filter(|m| m.sustained_rubbing_rpm.is_some_and(|s| s < limit))
            .count();
        below as f64 / samples.len() as f64
    })
}

/// The robust figures of a candidate from its nominal figures and its samples' (in sample
/// order): each objective's statistic, beside the sustained-rubbing probability.
pub fn robust_figures(
    robustness: &Robustness,
    objectives: &[Objective],
    max_rpm: f64,
    nominal: &DesignMetrics,
    samples: &[DesignMetrics],
    sustained_rubbing_probability: Option<f64>,
) -> RobustFigures {
    let values = objectives
        .iter()
        .zip(&robustness.statistics)
        .map(|(&o, &s)| {
            let nominal_value = o.value(nominal, max_rpm);
            if s == Statistic::Nominal {
                return nominal_value;
            }
            let sampled: Vec<f64> = samples.iter().map(|m| o.value(m, max_rpm)).collect();
            s.of(&sampled, o.is_maximised(), nominal_value)
        })
        .collect();
    RobustFigures {
        samples: samples.len(),
        objectives: values,
        sustained_rubbing_probability,
    }
}

/// The metrics a front design's study summarises: the run's objectives and the sustained
/// rubbing speed (scored max_rpm without sustained rubbing, as the objective scores it).
fn study_metrics(objectives: &[Objective]) -> Vec<Objective> {
    let mut out = objectives.to_vec();
    if !out.contains(&Objective::SustainedRubbingSpeed) {
        out.push(Objective::SustainedRubbingSpeed);
    }
    out
}

/// A served front design's full tolerance study (docs/model.md §10): its figures over the
/// study's sample points, beside the search's values of the same design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignStudy {
    /// Sample points of the study.
    pub samples: usize,
    /// Per metric, keyed by its column name (`peak_low_speed_torque_nm`, …,
    /// `sustained_rubbing_rpm`): mean, sd, min, max, quantiles and their 90 % intervals.
    pub statistics: std::collections::BTreeMap<String, wetclutch_tolerance::Summary>,
    /// Each objective's statistic over the study's samples, in the run's order: what the
    /// search's `robust.objectives` estimated on fewer samples.
    pub objectives: Vec<f64>,
    /// The share of the study's samples that start sustained rubbing below the run's
    /// sustained limit; `None` without one.
    pub sustained_rubbing_probability: Option<f64>,
}

/// The studies of every served front design of `result` (and of its knee), on `samples`, in
/// parallel over each design's samples. Deterministic: each figure is a pure function of the
/// design and the sample, summarised in sample order with the bootstrap seeded by `seed`.
pub fn study_fronts(
    request: &crate::OptimizationRequest,
    result: &mut crate::OptimizationResult,
    samples: &[Design],
    seed: u64,
) -> Result<(), String> {
    let Some(robustness) = &request.robust else {
        return Ok(());
    };
    let limit = result.rubbing_limits.sustained_rubbing_min_rpm;
    let study = |p: &crate::ParetoDesign| -> Result<DesignStudy, String> {
        let grooves = p.design.variables.grooves(&request.initial);
        let nominal = p
            .design
            .metrics
            .as_ref()
            .ok_or("a served front design has metrics")?;
        let detail = robustness.sample_detail(&request.objectives);
        let figures = sample_metrics(
            Some(&grooves),
            samples,
            &request.settings,
            &request.limits,
            detail,
        )
        .map_err(|e| format!("the study of a front design failed: {e}"))?;
        let max_rpm = request.settings.max_rpm;
        let mut statistics = std::collections::BTreeMap::new();
        for o in study_metrics(&request.objectives) {
            let values: Vec<f64> = figures.iter().map(|m| o.value(m, max_rpm)).collect();
            let summary = wetclutch_tolerance::summarize(&values, seed)
                .map_err(|e| format!("the study's {}: {e}", o.column()))?;
            statistics.insert(o.column().to_string(), summary);
        }
        let probability = rubbing_probability(&figures, limit);
        let r = robust_figures(
            robustness,
            &request.objectives,
            max_rpm,
            nominal,
            &figures,
            probability,
        );
        Ok(DesignStudy {
            samples: figures.len(),
            statistics,
            objectives: r.objectives,
            sustained_rubbing_probability: probability,
        })
    };
    for stage in &mut result.stages {
        for p in &mut stage.pareto {
            p.study = Some(study(p)?);
        }
    }
    // The knee is a copy of a member of the last stage's front: the same study.
    if let (Some(knee), Some(last)) = (&mut result.knee, result.stages.last()) {
        if let Some(p) = last
            .pareto
            .iter()
            .find(|p| p.design.variables == knee.design.variables)
        {
            knee.study = p.study.clone();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_on_the_unfavourable_side() {
        // 0, 1, …, 10: numpy's linear quantile at 0.9 is 9, at 0.95 is 9.5, at 0.05 is 0.5.
        let values: Vec<f64> = (0..=10).rev().map(f64::from).collect();
        assert_eq!(Statistic::P90.of(&values, false, -1.0), 9.0);
        assert_eq!(Statistic::P95.of(&values, false, -1.0), 9.5);
        assert_eq!(Statistic::P90.of(&values, true, -1.0), 1.0);
        assert_eq!(Statistic::P95.of(&values, true, -1.0), 0.5);
        assert_eq!(Statistic::Mean.of(&values, true, -1.0), 5.0);
        assert_eq!(Statistic::Nominal.of(&values, true, -1.0), -1.0);
    }

    #[test]
    fn a_constant_sample_gives_its_value_bit_for_bit() {
        let x = 0.1 + 0.2;
        let values = vec![x; 32];
        for s in [Statistic::Mean, Statistic::P90, Statistic::P95] {
            for maximised in [false, true] {
                assert_eq!(s.of(&values, maximised, 0.0).to_bits(), x.to_bits());
            }
        }
    }
}
