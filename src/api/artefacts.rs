//! The typed views of an optimisation's stored artefacts (docs/model.md §7): samples,
//! sensitivities, fronts, histories and the comparison, one shape per concept.
//!
//! The store keeps serde's rendering of `wetclutch_groove`'s types, exactly as the run produced
//! them. What a client reads differs from it in three ways, all decided here so that every route
//! says the same thing: the eight variables are an object keyed by name with an integer
//! `groove_count` (the library keeps a vector, which the optimisers work on); an infinite
//! crowding distance (an end of the front, stored as optim's finite stand-in) is `null`; and a
//! constraint is named by the request field that sets its limit, with its value and limit in
//! that field's unit (the library works in radians; the request says `groove_angle_max_deg`).
//! Every field is always present (`null` where there is no value), and the schemas say so, so
//! that generated clients need not tell a missing field from a null one.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;
use wetclutch_groove::robust::DesignStudy;
use wetclutch_groove::{
    CandidateOrigin, ChangePct, ComparisonEntry, Constraint, CurvePoint, DesignMetrics,
    EvaluatedGroove, GrooveVector, ParetoDesign, Rejection, ScalarisedOptimum, SensitivityReport,
};
use wetclutch_optim::operators::BOUNDARY_CROWDING;
use wetclutch_optim::GenerationRecord;

use super::error::ApiError;
use crate::report::pareto::{GrooveVariables, StageName};
use crate::report::tolerance_study::MetricStatistics;
use crate::report::ContactBandRecord;
use crate::schema::{
    DesignSpec, GroovesSpec, InitialProfileSpec, OptimizationJobRequest, ProfileSpec,
};
use crate::store::optimizations::StageRow;

/// The library's name of the groove-angle constraint, whose value and limit are radians.
const GROOVE_ANGLE_CONSTRAINT: &str = "groove_angle_max";

/// The name of a constraint as a client sees it: the `constraints` request field that sets its
/// limit (`valid_model` has none and keeps its name).
pub fn constraint_name(library_name: &str) -> String {
    if library_name == GROOVE_ANGLE_CONSTRAINT {
        "groove_angle_max_deg".to_string()
    } else {
        library_name.to_string()
    }
}

/// One constraint of a design: value and limit in the unit of the request field `name`;
/// `violation` is dimensionless (0 = met).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ConstraintView {
    /// `contact_area_min`, `contact_area_max`, `groove_fraction_max`, `groove_angle_max_deg`,
    /// `valid_model`, `critical_rubbing_min_rpm`, `sustained_rubbing_min_rpm` or
    /// `transient_contact_max_rpm`.
    pub name: String,
    /// Null for a rubbing speed when the design does not touch up to max_rpm.
    #[schema(required = true)]
    pub value: Option<f64>,
    pub limit: f64,
    pub violation: f64,
}

impl From<&Constraint> for ConstraintView {
    fn from(c: &Constraint) -> Self {
        let degrees = c.name == GROOVE_ANGLE_CONSTRAINT;
        let unit = |v: f64| if degrees { v.to_degrees() } else { v };
        Self {
            name: constraint_name(&c.name),
            value: c.value.map(unit),
            limit: unit(c.limit),
            violation: c.violation,
        }
    }
}

/// The figures of a design's reporting sweep (docs/model.md §5.3 step 4, §6).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SweepFiguresView {
    /// n_c, the first speed with contact up to max_rpm [rpm]; null if nothing touches.
    #[schema(required = true)]
    pub critical_rubbing_rpm: Option<f64>,
    pub contact_bands: Vec<ContactBandRecord>,
    /// Mean power loss over the reporting grid [W].
    pub mean_power_loss_w: f64,
}

/// The true-model figures of a design.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct DesignMetricsView {
    /// T_s [N·m].
    pub peak_low_speed_torque_nm: f64,
    pub peak_low_speed_rpm: f64,
    /// T_high, the total torque at max_rpm [N·m].
    pub torque_high_nm: f64,
    /// Start of the contact band open at max_rpm [rpm]; null if max_rpm does not rub.
    #[schema(required = true)]
    pub sustained_rubbing_rpm: Option<f64>,
    /// The reporting sweep's figures; null where it was not computed (designs off the front).
    #[schema(required = true)]
    pub sweep: Option<SweepFiguresView>,
    /// W_t, the total width of the contact bands that close below max_rpm [rpm] (the
    /// transient-contact guard, docs/model.md §7): from the reporting sweep's bands, or in a
    /// guarded run's search as far as the guard needs it; null where neither asked for it.
    #[schema(required = true)]
    pub transient_contact_width_rpm: Option<f64>,
    /// W_t is only a lower bound, from the 100 rpm grid's contact flags, already above the
    /// guard (the bands were not refined).
    pub transient_contact_width_is_bound: bool,
    /// ψ.
    pub contact_area_coefficient: f64,
    /// The geometric constraints and model validity, then the active rubbing constraints.
    pub constraints: Vec<ConstraintView>,
    pub feasible: bool,
}

impl From<&DesignMetrics> for DesignMetricsView {
    fn from(m: &DesignMetrics) -> Self {
        Self {
            peak_low_speed_torque_nm: m.peak_low_speed_torque_nm,
            peak_low_speed_rpm: m.peak_low_speed_rpm,
            torque_high_nm: m.torque_high_nm,
            sustained_rubbing_rpm: m.sustained_rubbing_rpm,
            sweep: m.sweep.as_ref().map(|s| SweepFiguresView {
                critical_rubbing_rpm: s.critical_rubbing_rpm,
                contact_bands: s
                    .contact_bands
                    .iter()
                    .map(|b| ContactBandRecord {
                        from_rpm: b.from_rpm,
                        to_rpm: b.to_rpm,
                    })
                    .collect(),
                mean_power_loss_w: s.mean_power_loss_w,
            }),
            transient_contact_width_rpm: m.transient_contact_width_rpm,
            transient_contact_width_is_bound: m.transient_contact_width_is_bound,
            contact_area_coefficient: m.contact_area_coefficient,
            constraints: m.constraints.iter().map(ConstraintView::from).collect(),
            feasible: m.feasible,
        }
    }
}

/// One design evaluated on the true model.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct EvaluatedDesignView {
    pub variables: GrooveVariables,
    /// Null when the model rejects the design; see `error`.
    #[schema(required = true)]
    pub metrics: Option<DesignMetricsView>,
    /// The run's objectives in their units, in the run's order (a rubbing speed without contact
    /// up to max_rpm scored as max_rpm + 100 rpm); null with `metrics`.
    #[schema(required = true)]
    pub objectives: Option<Vec<f64>>,
    #[schema(required = true)]
    pub error: Option<String>,
}

impl From<&EvaluatedGroove> for EvaluatedDesignView {
    fn from(d: &EvaluatedGroove) -> Self {
        Self {
            variables: d.variables.0.into(),
            metrics: d.metrics.as_ref().map(DesignMetricsView::from),
            objectives: d.objectives.clone(),
            error: d.error.clone(),
        }
    }
}

/// A verified design of a stage: true metrics, and in surrogate mode the prediction.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FrontDesignView {
    pub variables: GrooveVariables,
    /// The whole design the variables stand for: the run's base design with their groove, its
    /// initial profile and the objectives' low-speed scan, exactly what
    /// `POST /v1/optimizations/{id}/pareto/{k}/design` stores for a design of the final front
    /// (so a client draws or sweeps it without mapping the variables itself). Null only for a
    /// run stored by a version whose request this one cannot read.
    #[schema(required = true)]
    pub design: Option<DesignSpec>,
    #[schema(required = true)]
    pub metrics: Option<DesignMetricsView>,
    #[schema(required = true)]
    pub objectives: Option<Vec<f64>>,
    #[schema(required = true)]
    pub error: Option<String>,
    /// The surrogate's objectives (null in direct mode).
    #[schema(required = true)]
    pub surrogate_objectives: Option<Vec<f64>>,
    /// (surrogate − true)/true per objective (null in direct mode).
    #[schema(required = true)]
    pub relative_error: Option<Vec<f64>>,
    /// The surrogate's rubbing speeds of the active rubbing constraints (null in direct mode).
    #[schema(required = true)]
    pub surrogate_rubbing_rpm: Option<Vec<f64>>,
    /// NSGA-II's rank of the design in the search.
    pub rank: usize,
    /// NSGA-II's crowding distance; null where it is infinite (an end of the front).
    #[schema(required = true)]
    pub crowding: Option<f64>,
    /// Null on the served front; why not otherwise.
    #[schema(required = true)]
    pub rejected: Option<Rejection>,
    /// Feasible, better than the base design in one of the run's objectives on the true model
    /// and worse in none (docs/model.md §7 "Outcome").
    pub dominates_base: bool,
    /// `search`: the stage's NSGA-II front, re-evaluated on the true model; `sample`: a feasible
    /// Latin-hypercube sample no other feasible sample dominates (rank and crowding 0).
    pub origin: CandidateOrigin,
    /// A robust run's full tolerance study of this design (docs/model.md §10), beside its search
    /// values; null without `tolerances`.
    #[schema(required = true)]
    pub study: Option<FrontDesignStudy>,
}

/// A served front design's tolerance study: the statistics of the study's metrics as a
/// tolerance study serves them (a value that is not finite, a rubbing speed that never occurs,
/// is null), and the run's objectives' statistics over the study's samples.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FrontDesignStudy {
    /// Sample points of the study (`tolerances_study_samples`).
    pub samples: usize,
    /// Per metric (`peak_low_speed_torque_nm`, …, `sustained_rubbing_rpm`).
    pub statistics: BTreeMap<String, MetricStatistics>,
    /// Each objective's statistic over the study's samples, in the run's order: what the
    /// search estimated on its `tolerances_samples`.
    pub objectives: Vec<f64>,
    /// The share of the study's samples that start sustained rubbing below the run's sustained
    /// limit; null without one.
    #[schema(required = true)]
    pub sustained_rubbing_probability: Option<f64>,
}

impl From<&DesignStudy> for FrontDesignStudy {
    fn from(s: &DesignStudy) -> Self {
        Self {
            samples: s.samples,
            statistics: s
                .statistics
                .iter()
                .map(|(metric, summary)| {
                    (metric.clone(), MetricStatistics::new(summary.clone(), None))
                })
                .collect(),
            objectives: s.objectives.clone(),
            sustained_rubbing_probability: s.sustained_rubbing_probability,
        }
    }
}

impl FrontDesignView {
    /// The view of `p`, a design of a run that ran `request` (`None`: not readable).
    fn new(p: &ParetoDesign, request: Option<&OptimizationJobRequest>) -> Self {
        let d = EvaluatedDesignView::from(&p.design);
        Self {
            variables: d.variables,
            design: request.map(|r| front_design(r, p.design.variables)),
            metrics: d.metrics,
            objectives: d.objectives,
            error: d.error,
            surrogate_objectives: p.surrogate_objectives.clone(),
            relative_error: p.relative_error.clone(),
            surrogate_rubbing_rpm: p.surrogate_rubbing_rpm.clone(),
            rank: p.rank,
            crowding: (p.crowding < BOUNDARY_CROWDING).then_some(p.crowding),
            rejected: p.rejected,
            dominates_base: p.dominates_base,
            origin: p.origin,
            study: p.study.as_ref().map(FrontDesignStudy::from),
        }
    }
}

/// The single-objective optimum of one scalarisation (the island GA), verified on the true
/// model.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ScalarisedView {
    /// Weights of the normalised objectives.
    pub weights: Vec<f64>,
    pub surrogate_objectives: Vec<f64>,
    pub variables: GrooveVariables,
    #[schema(required = true)]
    pub metrics: Option<DesignMetricsView>,
    #[schema(required = true)]
    pub objectives: Option<Vec<f64>>,
    #[schema(required = true)]
    pub error: Option<String>,
}

impl From<&ScalarisedOptimum> for ScalarisedView {
    fn from(s: &ScalarisedOptimum) -> Self {
        let d = EvaluatedDesignView::from(&s.design);
        Self {
            weights: s.weights.clone(),
            surrogate_objectives: s.surrogate_objectives.clone(),
            variables: d.variables,
            metrics: d.metrics,
            objectives: d.objectives,
            error: d.error,
        }
    }
}

/// Sensitivities `[output][variable]`: standardised regression coefficients and Spearman rank
/// correlations, for every objective and constrained rubbing speed.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SensitivityView {
    pub variables: Vec<String>,
    /// The outputs (rows): the objectives, then the constrained rubbing speeds.
    pub objectives: Vec<String>,
    pub src: Vec<Vec<f64>>,
    pub spearman: Vec<Vec<f64>>,
    /// R² of the linear fit behind the SRCs, per output.
    pub linear_r2: Vec<f64>,
}

impl From<&SensitivityReport> for SensitivityView {
    fn from(s: &SensitivityReport) -> Self {
        Self {
            variables: s.variables.clone(),
            objectives: s.objectives.clone(),
            src: s.values.src.clone(),
            spearman: s.values.spearman.clone(),
            linear_r2: s.values.linear_r2.clone(),
        }
    }
}

/// One NSGA-II generation.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct GenerationView {
    /// 1 for the initial population.
    pub generation: usize,
    /// Evaluations so far.
    pub evaluations: usize,
    /// Feasible members of the population.
    pub feasible: usize,
    /// Members of the first feasible front.
    pub front_size: usize,
    /// Hypervolume of the first feasible front (against the stage's reference point).
    #[schema(required = true)]
    pub hypervolume: Option<f64>,
}

impl From<&GenerationRecord> for GenerationView {
    fn from(g: &GenerationRecord) -> Self {
        Self {
            generation: g.generation,
            evaluations: g.evaluations,
            feasible: g.feasible,
            front_size: g.front_size,
            hypervolume: g.hypervolume,
        }
    }
}

/// The samples of one stage.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StageSamples {
    pub stage: StageName,
    /// The variables this stage optimised.
    pub variables: Vec<String>,
    /// Latin-hypercube samples on the true model (empty in direct mode).
    pub samples: Vec<EvaluatedDesignView>,
    /// Sampled designs discarded by geometry before evaluation (grooves overlap).
    pub screened_out: usize,
}

/// The sensitivities of one stage.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StageSensitivity {
    pub stage: StageName,
    pub variables: Vec<String>,
    /// Null in direct mode (no samples).
    #[schema(required = true)]
    pub sensitivity: Option<SensitivityView>,
}

/// The verified front of one stage.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StageFront {
    pub stage: StageName,
    pub variables: Vec<String>,
    /// Feasible and non-dominated on the true model, sorted by the first objective.
    pub pareto: Vec<FrontDesignView>,
    /// Index of the knee in `pareto`; null when no verified design is feasible.
    #[schema(required = true)]
    pub knee: Option<usize>,
    /// The other verified candidates, each with why it is not on the front.
    pub rejected: Vec<FrontDesignView>,
    /// The hypervolume reference point, in minimised objectives.
    pub hypervolume_reference: Vec<f64>,
    pub scalarised: Vec<ScalarisedView>,
}

/// The NSGA-II history of one stage.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StageHistory {
    pub stage: StageName,
    pub variables: Vec<String>,
    pub history: Vec<GenerationView>,
}

/// `GET /v1/optimizations/{id}/samples`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SamplesView {
    pub id: String,
    pub stages: Vec<StageSamples>,
}

/// `GET /v1/optimizations/{id}/sensitivity`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SensitivitiesView {
    pub id: String,
    pub stages: Vec<StageSensitivity>,
}

/// `GET /v1/optimizations/{id}/pareto`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ParetoView {
    pub id: String,
    pub stages: Vec<StageFront>,
}

/// `GET /v1/optimizations/{id}/history`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct HistoryView {
    pub id: String,
    pub stages: Vec<StageHistory>,
}

/// One speed point of a comparison curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
pub struct ComparisonPointView {
    pub speed_rpm: f64,
    pub torque_total_nm: f64,
    pub torque_viscous_nm: f64,
    pub torque_collision_nm: f64,
}

impl From<&CurvePoint> for ComparisonPointView {
    fn from(p: &CurvePoint) -> Self {
        Self {
            speed_rpm: p.speed_rpm,
            torque_total_nm: p.torque_total_nm,
            torque_viscous_nm: p.torque_viscous_nm,
            torque_collision_nm: p.torque_collision_nm,
        }
    }
}

/// % change of the optimum against one entry, 100·(optimum − entry)/entry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
pub struct ChangePctView {
    pub peak_low_speed_torque: f64,
    pub torque_high: f64,
    pub mean_power_loss: f64,
    /// Null where either side does not touch up to max_rpm.
    #[schema(required = true)]
    pub critical_rubbing_speed: Option<f64>,
    /// Null where either side does not rub at max_rpm.
    #[schema(required = true)]
    pub sustained_rubbing_speed: Option<f64>,
}

impl From<&ChangePct> for ChangePctView {
    fn from(c: &ChangePct) -> Self {
        Self {
            peak_low_speed_torque: c.peak_low_speed_torque,
            torque_high: c.torque_high,
            mean_power_loss: c.mean_power_loss,
            critical_rubbing_speed: c.critical_rubbing_speed,
            sustained_rubbing_speed: c.sustained_rubbing_speed,
        }
    }
}

/// One curve of the comparison (paper Table 4, Figure 12).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ComparisonEntryView {
    /// `optimum` (absent without a feasible design), `base` (the design as given), `radial`,
    /// `spiral70` or `random-1` … `random-5`.
    pub label: String,
    /// Null for the presets, and for a base design that is not a point of the search space.
    #[schema(required = true)]
    pub variables: Option<GrooveVariables>,
    pub metrics: DesignMetricsView,
    pub curve: Vec<ComparisonPointView>,
    /// Null when the run has no optimum (outcome `no_feasible_design`).
    #[schema(required = true)]
    pub optimum_change_pct: Option<ChangePctView>,
}

impl From<&ComparisonEntry> for ComparisonEntryView {
    fn from(c: &ComparisonEntry) -> Self {
        Self {
            label: c.label.clone(),
            variables: c.variables.map(|v| v.0.into()),
            metrics: (&c.metrics).into(),
            curve: c.curve.iter().map(ComparisonPointView::from).collect(),
            optimum_change_pct: c.optimum_change_pct.as_ref().map(ChangePctView::from),
        }
    }
}

/// `GET /v1/optimizations/{id}/comparison`: `optimum` first when there is one, then `base`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ComparisonView {
    pub id: String,
    pub comparison: Vec<ComparisonEntryView>,
}

/// Reads a stored artefact back as the library type it was rendered from.
fn stored<T: for<'de> Deserialize<'de>>(value: Value, what: &str) -> Result<T, ApiError> {
    serde_json::from_value(value).map_err(|e| ApiError::Internal(format!("stored {what}: {e}")))
}

fn stage_variables(row: &StageRow) -> Result<Vec<String>, ApiError> {
    stored(row.variables.clone(), "stage variables")
}

/// The stored stage's name as the views type it.
fn stage_name(row: &StageRow) -> Result<StageName, ApiError> {
    StageName::parse(&row.name).map_err(|e| ApiError::Internal(format!("stored stage: {e}")))
}

fn count(n: i64) -> usize {
    usize::try_from(n).unwrap_or(0)
}

pub fn samples(row: StageRow) -> Result<StageSamples, ApiError> {
    let samples: Vec<EvaluatedGroove> = stored(row.value.clone(), "samples")?;
    Ok(StageSamples {
        stage: stage_name(&row)?,
        variables: stage_variables(&row)?,
        samples: samples.iter().map(EvaluatedDesignView::from).collect(),
        screened_out: count(row.screened_out),
    })
}

pub fn sensitivity(row: StageRow) -> Result<StageSensitivity, ApiError> {
    let sensitivity: Option<SensitivityReport> = stored(row.value.clone(), "sensitivity")?;
    Ok(StageSensitivity {
        stage: stage_name(&row)?,
        variables: stage_variables(&row)?,
        sensitivity: sensitivity.as_ref().map(SensitivityView::from),
    })
}

/// The base design of `req` with the groove of `x` (docs/model.md §7 units, mapped by
/// [`GrooveVector::values`], the one mapping), the base's initial profile, and the objectives'
/// low-speed scan, so that a sweep of it reproduces the stored T_s.
pub fn front_design(req: &OptimizationJobRequest, x: GrooveVector) -> DesignSpec {
    let mut design = req.design.clone();
    let initial = design
        .grooves
        .as_ref()
        .map_or(InitialProfileSpec::Radial, |g| g.profile.initial.clone());
    let groove = x.values();
    design.grooves = Some(GroovesSpec {
        count: groove.count,
        depth_mm: groove.depth_mm,
        width_mm: groove.width_mm,
        dam_ratio: groove.dam_ratio,
        profile: ProfileSpec {
            initial,
            offsets_deg: groove.offsets_deg,
        },
    });
    design.model.low_speed_max_rpm = req.settings.objectives.low_speed_max_rpm;
    design
}

/// The stored front of one stage of a run that ran `request` (`None`: not readable), each
/// design with the whole design it stands for.
pub fn front(
    row: StageRow,
    request: Option<&OptimizationJobRequest>,
) -> Result<StageFront, ApiError> {
    let designs = |value: Value, what| -> Result<Vec<FrontDesignView>, ApiError> {
        let designs: Vec<ParetoDesign> = stored(value, what)?;
        Ok(designs
            .iter()
            .map(|p| FrontDesignView::new(p, request))
            .collect())
    };
    let extra = row
        .extra
        .clone()
        .ok_or_else(|| ApiError::Internal("a stored front without its extras".into()))?;
    let scalarised: Vec<ScalarisedOptimum> = stored(extra.scalarised, "scalarised optima")?;
    Ok(StageFront {
        stage: stage_name(&row)?,
        variables: stage_variables(&row)?,
        pareto: designs(row.value, "front")?,
        knee: row.knee.map(count),
        rejected: designs(extra.rejected, "rejected candidates")?,
        hypervolume_reference: stored(extra.hypervolume_reference, "hypervolume reference")?,
        scalarised: scalarised.iter().map(ScalarisedView::from).collect(),
    })
}

pub fn history(row: StageRow) -> Result<StageHistory, ApiError> {
    let history: Vec<GenerationRecord> = stored(row.value.clone(), "history")?;
    Ok(StageHistory {
        stage: stage_name(&row)?,
        variables: stage_variables(&row)?,
        history: history.iter().map(GenerationView::from).collect(),
    })
}

/// The stored comparison (a JSON text) as its view.
pub fn comparison(text: &str) -> Result<Vec<ComparisonEntryView>, ApiError> {
    let entries: Vec<ComparisonEntry> = serde_json::from_str(text)
        .map_err(|e| ApiError::Internal(format!("stored comparison: {e}")))?;
    Ok(entries.iter().map(ComparisonEntryView::from).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robust run's front-design study as it is stored (serde's JSON, +∞ as null) reads back
    /// and is served with the tolerance study's statistics: a rubbing speed that some samples
    /// never reach has a null mean, max and p95 and its finite min.
    #[test]
    fn a_stored_front_design_study_with_a_rubbing_speed_that_never_occurs_is_served() {
        let inf = f64::INFINITY;
        let summary = wetclutch_tolerance::summarize(&[3000.0, 3400.0, inf, inf], 5).unwrap();
        let study = DesignStudy {
            samples: 4,
            statistics: BTreeMap::from([("sustained_rubbing_rpm".to_string(), summary)]),
            objectives: vec![4.1, 1.2],
            sustained_rubbing_probability: Some(0.25),
        };
        let stored = serde_json::to_value(&study).unwrap();
        let read: DesignStudy =
            serde_json::from_value(stored).expect("the stored study reads back");
        let served = serde_json::to_value(FrontDesignStudy::from(&read)).unwrap();
        let rubbing = &served["statistics"]["sustained_rubbing_rpm"];
        assert_eq!(rubbing["min"], 3000.0);
        assert!(rubbing["mean"].is_null() && rubbing["max"].is_null() && rubbing["p95"].is_null());
        assert_eq!(served["samples"], 4);
        assert_eq!(served["objectives"], serde_json::json!([4.1, 1.2]));
        assert_eq!(served["sustained_rubbing_probability"], 0.25);
    }

    #[test]
    fn the_groove_angle_is_reported_in_the_degrees_of_its_request_field() {
        let c = Constraint {
            name: GROOVE_ANGLE_CONSTRAINT.into(),
            value: Some(std::f64::consts::FRAC_PI_4),
            limit: std::f64::consts::FRAC_PI_2,
            violation: 0.0,
        };
        let v = ConstraintView::from(&c);
        assert_eq!(v.name, "groove_angle_max_deg");
        assert!((v.value.unwrap() - 45.0).abs() < 1e-12);
        assert!((v.limit - 90.0).abs() < 1e-12);
        let other = Constraint {
            name: "groove_fraction_max".into(),
            value: Some(0.5),
            limit: 0.9,
            violation: 0.0,
        };
        assert_eq!(ConstraintView::from(&other).limit, 0.9);
    }
}
