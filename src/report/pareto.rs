//! The stored artefacts of an optimisation (docs/model.md §7): the summary, per-stage JSON, the
//! Pareto front as CSV, and the SVG plots of the front and of the comparison curves
//! ([`super::plots`]).
//!
//! Everything is rendered once, when the job succeeds, and stored: a front can be audited and
//! downloaded later exactly as it was computed, without re-running or re-rendering anything.
//! JSON is serde's rendering of `wetclutch_groove`'s types, as `wetclutch optimize` prints it;
//! an infinite crowding distance (the ends of a front) becomes `null` there and `inf` in CSV.

use std::fmt::Write;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_groove::{
    DesignMetrics, Objective, OptimizationResult, ParetoDesign, Rejection, RubbingLimitsReport,
    StageResult, VerificationSummary, VARIABLE_NAMES,
};

use super::plots::{comparison_svg, pareto_svg, pareto_title};
use super::ContactBandRecord;

/// True-model columns of the Pareto CSV, after `stage,index,status` and the eight variables.
/// `reporting_sweep` is 1 where the design's reporting sweep was computed (the served front):
/// only then are `critical_rubbing_rpm` and `mean_power_loss_w` known.
const METRIC_COLUMNS: [&str; 6] = [
    "peak_low_speed_torque_nm",
    "torque_high_nm",
    "sustained_rubbing_rpm",
    "reporting_sweep",
    "critical_rubbing_rpm",
    "mean_power_loss_w",
];

/// Constraint and search columns, after the surrogate columns.
const TAIL_COLUMNS: [&str; 7] = [
    "contact_area_coefficient",
    "groove_fraction",
    "groove_angle_deg",
    "constraint_violation",
    "rank",
    "crowding",
    "feasible",
];

/// The header of `/pareto.csv` and `wetclutch optimize --format csv` for a run with these
/// objectives: `stage,index,status`, the eight variables, the true metrics, the surrogate's
/// value and its relative error for each objective, then the constraints, rank, crowding and
/// feasibility.
pub fn pareto_csv_header(objectives: &[Objective]) -> String {
    let mut cols: Vec<String> = ["stage", "index", "status"].map(String::from).to_vec();
    cols.extend(VARIABLE_NAMES.map(String::from));
    cols.extend(METRIC_COLUMNS.map(String::from));
    cols.extend(
        objectives
            .iter()
            .map(|o| format!("surrogate_{}", o.column())),
    );
    cols.extend(
        objectives
            .iter()
            .map(|o| format!("relative_error_{}", o.name())),
    );
    cols.extend(TAIL_COLUMNS.map(String::from));
    cols.join(",")
}

/// Writes an optional number: empty when absent, `inf` for an infinite value.
fn cell(out: &mut String, v: Option<f64>) {
    out.push(',');
    if let Some(v) = v {
        let _ = write!(out, "{v}");
    }
}

/// The status column of a verified design: on the front, or why not.
fn status(p: &ParetoDesign) -> &'static str {
    match p.rejected {
        None => "front",
        Some(Rejection::Infeasible) => "infeasible",
        Some(Rejection::Dominated) => "dominated",
        Some(Rejection::Invalid) => "invalid",
    }
}

fn csv_row(out: &mut String, stage: &str, index: usize, p: &ParetoDesign, k: usize) {
    let _ = write!(out, "{stage},{index},{}", status(p));
    for v in p.design.variables.0 {
        cell(out, Some(v));
    }
    let m = p.design.metrics.as_ref();
    let constraint = |name: &str| {
        m.and_then(|m| m.constraints.iter().find(|c| c.name == name))
            .and_then(|c| c.value)
    };
    let sweep = m.and_then(|m| m.sweep.as_ref());
    cell(out, m.map(|m| m.peak_low_speed_torque_nm));
    cell(out, m.map(|m| m.torque_high_nm));
    cell(out, m.and_then(|m| m.sustained_rubbing_rpm));
    let _ = write!(out, ",{}", u8::from(sweep.is_some()));
    cell(out, sweep.and_then(|s| s.critical_rubbing_rpm));
    cell(out, sweep.map(|s| s.mean_power_loss_w));
    for j in 0..k {
        cell(out, p.surrogate_objectives.as_ref().map(|s| s[j]));
    }
    for j in 0..k {
        cell(out, p.relative_error.as_ref().map(|e| e[j]));
    }
    cell(out, m.map(|m| m.contact_area_coefficient));
    cell(out, constraint("groove_fraction_max"));
    cell(out, constraint("groove_angle_max").map(f64::to_degrees));
    cell(
        out,
        m.map(|m| m.constraints.iter().map(|c| c.violation).sum()),
    );
    let _ = write!(out, ",{}", p.rank);
    cell(out, Some(p.crowding));
    let _ = write!(out, ",{}", u8::from(p.design.feasible()));
    out.push('\n');
}

/// Every stage's verified designs, one row each: the served front in stored order
/// (`status` = `front`, `index` its position in the stage's front), then the other verified
/// candidates (`infeasible`, `dominated` or `invalid`, `index` their position among them).
/// A rubbing speed is empty when the design does not touch up to max_rpm; the first contact and
/// the mean power loss are empty too where `reporting_sweep` is 0 (not computed).
pub fn pareto_csv(result: &OptimizationResult) -> String {
    let k = result.objectives.len();
    let mut out = pareto_csv_header(&result.objectives);
    out.push('\n');
    for stage in &result.stages {
        for (i, p) in stage.pareto.iter().enumerate() {
            csv_row(&mut out, &stage.name, i, p, k);
        }
        for (i, p) in stage.rejected.iter().enumerate() {
            csv_row(&mut out, &stage.name, i, p, k);
        }
    }
    out
}

/// Cross-validated fit of one surrogate output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SurrogateFit {
    /// The objective's column name, or the rubbing speed a constraint limits.
    pub output: String,
    /// `objective` or `constraint`.
    pub role: String,
    /// k-fold cross-validated R².
    pub cv_r2: f64,
    /// k-fold cross-validated RMSE, in the output's unit.
    pub cv_rmse: f64,
    pub folds: usize,
}

/// One stage in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StageSummary {
    /// `structure`, `profile` or `joint`.
    pub name: String,
    /// The variables this stage optimised.
    pub variables: Vec<String>,
    /// Latin-hypercube samples evaluated on the true model (0 in direct mode).
    pub samples: usize,
    /// Sampled designs discarded by geometry before evaluation (grooves overlap).
    pub screened_out: usize,
    /// Verified designs on the served front (feasible and non-dominated on the true model).
    pub front_size: usize,
    /// How the verification of the search's candidates went.
    pub verification: VerificationSummary,
    /// Index of the knee in this stage's front; null when no verified design is feasible.
    pub knee_index: Option<usize>,
    /// Surrogate quality per objective and constrained rubbing speed (empty in direct mode).
    pub surrogate: Vec<SurrogateFit>,
    /// NSGA-II generations recorded (the initial population included).
    pub generations: usize,
    /// Hypervolume of the last generation's front.
    pub final_hypervolume: Option<f64>,
}

/// The eight groove variables by name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GrooveVariables {
    pub groove_count: f64,
    pub groove_depth_mm: f64,
    pub groove_width_mm: f64,
    pub dam_ratio: f64,
    pub offset1_deg: f64,
    pub offset2_deg: f64,
    pub offset3_deg: f64,
    pub offset4_deg: f64,
}

impl From<[f64; 8]> for GrooveVariables {
    fn from(x: [f64; 8]) -> Self {
        Self {
            groove_count: x[0],
            groove_depth_mm: x[1],
            groove_width_mm: x[2],
            dam_ratio: x[3],
            offset1_deg: x[4],
            offset2_deg: x[5],
            offset3_deg: x[6],
            offset4_deg: x[7],
        }
    }
}

/// True-model figures of a design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MetricsSummary {
    /// T_s, the viscous peak up to low_speed_max_rpm [N·m].
    pub peak_low_speed_torque_nm: f64,
    pub peak_low_speed_rpm: f64,
    /// T_high, the total torque at max_rpm [N·m].
    pub torque_high_nm: f64,
    /// n_c, the first speed with contact up to max_rpm [rpm]; null if nothing touches.
    pub critical_rubbing_rpm: Option<f64>,
    /// Start of the contact band open at max_rpm [rpm]; null if max_rpm does not rub.
    pub sustained_rubbing_rpm: Option<f64>,
    /// Every contact band up to max_rpm.
    pub contact_bands: Vec<ContactBandRecord>,
    /// Mean power loss over the 100 rpm grid up to max_rpm [W].
    pub mean_power_loss_w: f64,
    /// ψ.
    pub contact_area_coefficient: f64,
    pub feasible: bool,
}

impl From<&DesignMetrics> for MetricsSummary {
    /// The summary of a reported design (the knee and the base design always are).
    fn from(m: &DesignMetrics) -> Self {
        let sweep = m.reported();
        Self {
            peak_low_speed_torque_nm: m.peak_low_speed_torque_nm,
            peak_low_speed_rpm: m.peak_low_speed_rpm,
            torque_high_nm: m.torque_high_nm,
            critical_rubbing_rpm: sweep.critical_rubbing_rpm,
            sustained_rubbing_rpm: m.sustained_rubbing_rpm,
            contact_bands: sweep
                .contact_bands
                .iter()
                .map(|b| ContactBandRecord {
                    from_rpm: b.from_rpm,
                    to_rpm: b.to_rpm,
                })
                .collect(),
            mean_power_loss_w: sweep.mean_power_loss_w,
            contact_area_coefficient: m.contact_area_coefficient,
            feasible: m.feasible,
        }
    }
}

/// The answer of the final stage: the knee of its front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct KneeSummary {
    pub stage: String,
    /// Index in the final stage's front (`POST …/pareto/{index}/design` saves it); null when
    /// no verified design is feasible and the answer is the least-violating one.
    pub index: Option<usize>,
    pub variables: GrooveVariables,
    pub metrics: MetricsSummary,
    /// The surrogate's objectives, in the run's order (null in direct mode).
    pub surrogate_objectives: Option<Vec<f64>>,
    /// (surrogate − true)/true per objective (null in direct mode).
    pub relative_error: Option<Vec<f64>>,
}

/// One design of the comparison (paper Table 4) and the % change of the optimum against it:
/// 100·(optimum − this)/this.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ComparisonSummary {
    /// `optimum`, `radial`, `spiral70`, `random-1` … `random-5`.
    pub label: String,
    pub peak_low_speed_torque_nm: f64,
    pub torque_high_nm: f64,
    pub mean_power_loss_w: f64,
    pub critical_rubbing_rpm: Option<f64>,
    pub sustained_rubbing_rpm: Option<f64>,
    pub change_peak_low_speed_torque_pct: f64,
    pub change_torque_high_pct: f64,
    pub change_mean_power_loss_pct: f64,
    /// Null where either side does not touch up to max_rpm.
    pub change_critical_rubbing_speed_pct: Option<f64>,
    /// Null where either side does not rub at max_rpm.
    pub change_sustained_rubbing_speed_pct: Option<f64>,
}

/// The stored summary of a run (everything the `GET /v1/optimizations/{id}` view shows apart
/// from the job's state and the links).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OptimizationSummary {
    /// `sequential` or `joint`.
    pub strategy: String,
    /// `surrogate` or `direct`.
    pub mode: String,
    pub seed: u64,
    /// The optimised objectives, in order.
    pub objectives: Vec<Objective>,
    /// Names of the constraint violations, in order.
    pub constraints: Vec<String>,
    /// The rubbing limits the run used, and where they came from.
    pub rubbing_limits: RubbingLimitsReport,
    /// The base design with its own grooves.
    pub base: MetricsSummary,
    pub stages: Vec<StageSummary>,
    pub knee: KneeSummary,
    pub comparison: Vec<ComparisonSummary>,
    /// True-model evaluations spent.
    pub true_evaluations: usize,
}

fn enum_name<T: Serialize>(v: &T) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn stage_summary(s: &StageResult) -> StageSummary {
    StageSummary {
        name: s.name.clone(),
        variables: s.variables.clone(),
        samples: s.samples.len(),
        screened_out: s.screened_out,
        front_size: s.pareto.len(),
        verification: s.verification,
        knee_index: s.knee,
        surrogate: s
            .surrogate
            .as_ref()
            .map(|q| {
                q.outputs
                    .iter()
                    .map(|o| SurrogateFit {
                        output: o.name.clone(),
                        role: o.role.clone(),
                        cv_r2: o.quality.cv_r2,
                        cv_rmse: o.quality.cv_rmse,
                        folds: o.quality.folds,
                    })
                    .collect()
            })
            .unwrap_or_default(),
        generations: s.history.len(),
        final_hypervolume: s.history.last().and_then(|h| h.hypervolume),
    }
}

impl OptimizationSummary {
    pub fn new(r: &OptimizationResult) -> Result<Self, String> {
        let last = r.final_stage();
        let knee_metrics = r
            .knee
            .design
            .metrics
            .as_ref()
            .map(MetricsSummary::from)
            .ok_or_else(|| "the knee has no true-model metrics".to_string())?;
        Ok(Self {
            strategy: enum_name(&r.strategy),
            mode: enum_name(&r.mode),
            seed: r.seed,
            objectives: r.objectives.clone(),
            constraints: r.constraints.clone(),
            rubbing_limits: r.rubbing_limits,
            base: (&r.base).into(),
            stages: r.stages.iter().map(stage_summary).collect(),
            knee: KneeSummary {
                stage: last.name.clone(),
                index: last.knee,
                variables: r.knee.design.variables.0.into(),
                metrics: knee_metrics,
                surrogate_objectives: r.knee.surrogate_objectives.clone(),
                relative_error: r.knee.relative_error.clone(),
            },
            comparison: r
                .comparison
                .iter()
                .map(|c| ComparisonSummary {
                    label: c.label.clone(),
                    peak_low_speed_torque_nm: c.metrics.peak_low_speed_torque_nm,
                    torque_high_nm: c.metrics.torque_high_nm,
                    mean_power_loss_w: c.metrics.reported().mean_power_loss_w,
                    critical_rubbing_rpm: c.metrics.critical_rubbing_rpm(),
                    sustained_rubbing_rpm: c.metrics.sustained_rubbing_rpm,
                    change_peak_low_speed_torque_pct: c.optimum_change_pct.peak_low_speed_torque,
                    change_torque_high_pct: c.optimum_change_pct.torque_high,
                    change_mean_power_loss_pct: c.optimum_change_pct.mean_power_loss,
                    change_critical_rubbing_speed_pct: c.optimum_change_pct.critical_rubbing_speed,
                    change_sustained_rubbing_speed_pct: c
                        .optimum_change_pct
                        .sustained_rubbing_speed,
                })
                .collect(),
            true_evaluations: r.true_evaluations,
        })
    }
}

/// The JSON artefacts of one stage.
#[derive(Debug, Clone)]
pub struct StageArtefacts {
    pub name: String,
    pub variables_json: String,
    pub samples_json: String,
    pub screened_out: usize,
    pub sensitivity_json: String,
    pub surrogate_json: String,
    pub pareto_json: String,
    /// The verified candidates not on the front, each with its rejection (JSON).
    pub rejected_json: String,
    pub history_json: String,
    pub hypervolume_reference_json: String,
    pub scalarised_json: String,
    pub knee: Option<usize>,
}

/// Everything stored for a succeeded optimisation.
#[derive(Debug, Clone)]
pub struct Artefacts {
    pub summary: OptimizationSummary,
    pub stages: Vec<StageArtefacts>,
    pub knee_json: String,
    pub comparison_json: String,
    pub pareto_csv: String,
    pub pareto_svg: String,
    pub comparison_svg: String,
}

fn json<T: Serialize + ?Sized>(v: &T) -> Result<String, String> {
    serde_json::to_string(v).map_err(|e| e.to_string())
}

impl Artefacts {
    /// Renders every artefact of a run (CPU work: call it off the async reactor).
    pub fn new(r: &OptimizationResult) -> Result<Self, String> {
        let stages = r
            .stages
            .iter()
            .map(|s| {
                Ok(StageArtefacts {
                    name: s.name.clone(),
                    variables_json: json(&s.variables)?,
                    samples_json: json(&s.samples)?,
                    screened_out: s.screened_out,
                    sensitivity_json: json(&s.sensitivity)?,
                    surrogate_json: json(&s.surrogate)?,
                    pareto_json: json(&s.pareto)?,
                    rejected_json: json(&s.rejected)?,
                    history_json: json(&s.history)?,
                    hypervolume_reference_json: json(&s.hypervolume_reference)?,
                    scalarised_json: json(&s.scalarised)?,
                    knee: s.knee,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Self {
            summary: OptimizationSummary::new(r)?,
            stages,
            knee_json: json(&r.knee)?,
            comparison_json: json(&r.comparison)?,
            pareto_csv: pareto_csv(r),
            pareto_svg: pareto_svg(r, &pareto_title(&r.objectives))?,
            comparison_svg: comparison_svg(
                &r.comparison,
                "Drag torque of the optimum against known and random grooves",
            )?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_names_the_variables_and_follows_the_objectives() {
        let objectives = [
            Objective::PeakLowSpeedTorque,
            Objective::TorqueHigh,
            Objective::CriticalRubbingSpeed,
        ];
        let h = pareto_csv_header(&objectives);
        let cols: Vec<&str> = h.split(',').collect();
        assert_eq!(
            cols.len(),
            3 + 8 + METRIC_COLUMNS.len() + 2 * objectives.len() + TAIL_COLUMNS.len()
        );
        assert_eq!(&cols[..3], &["stage", "index", "status"]);
        assert_eq!(&cols[3..11], &VARIABLE_NAMES);
        assert!(cols.contains(&"surrogate_critical_rubbing_rpm"));
        assert!(cols.contains(&"relative_error_critical_rubbing_speed"));
        assert!(!pareto_csv_header(&objectives[..2]).contains("critical_rubbing_speed"));
    }
}
