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
    DesignMetrics, Mode, Objective, OptimizationResult, Outcome, ParetoDesign, Rejection,
    RubbingLimitsReport, StageResult, Strategy, VerificationSummary, VARIABLE_NAMES,
};

use wetclutch_optim::operators::BOUNDARY_CROWDING;

use super::plots::{comparison_svg, pareto_svg, pareto_title};
use super::ContactBandRecord;

/// True-model columns of the Pareto CSV, after `stage,index,status` and the eight variables.
/// `reporting_sweep` is 1 where the design's reporting sweep was computed (the served front):
/// only then are `critical_rubbing_rpm` and `mean_power_loss_w` known.
/// `transient_contact_width_rpm` is W_t (docs/model.md §7 guard), where it was searched.
const METRIC_COLUMNS: [&str; 7] = [
    "peak_low_speed_torque_nm",
    "torque_high_nm",
    "sustained_rubbing_rpm",
    "reporting_sweep",
    "critical_rubbing_rpm",
    "transient_contact_width_rpm",
    "mean_power_loss_w",
];

/// Constraint and search columns, after the surrogate columns.
const TAIL_COLUMNS: [&str; 8] = [
    "contact_area_coefficient",
    "groove_fraction",
    "groove_angle_deg",
    "constraint_violation",
    "rank",
    "crowding",
    "feasible",
    "dominates_base",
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
    cell(out, m.and_then(|m| m.transient_contact_width_rpm));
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
    if p.crowding < BOUNDARY_CROWDING {
        cell(out, Some(p.crowding));
    } else {
        out.push_str(",inf");
    }
    let _ = write!(
        out,
        ",{},{}",
        u8::from(p.design.feasible()),
        u8::from(p.dominates_base)
    );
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

/// A stage of an optimisation (docs/model.md §7, paper §4.3): the sequential strategy runs
/// `structure` [N_g, h_g, w_g, δ_r] and then `profile` [φ₁..φ₄]; the joint strategy runs one
/// `joint` stage over all eight variables.
// The library names its stages with these words (`StageResult.name`); the views read them
// through `StageName::parse`, so that a name the service does not know is an internal error
// and never reaches a client as an undocumented value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum StageName {
    Structure,
    Profile,
    Joint,
}

impl StageName {
    pub const ALL: [StageName; 3] = [StageName::Structure, StageName::Profile, StageName::Joint];

    /// The word the library and the store use.
    pub fn as_str(self) -> &'static str {
        match self {
            StageName::Structure => "structure",
            StageName::Profile => "profile",
            StageName::Joint => "joint",
        }
    }

    /// The stage a library or stored name denotes.
    pub fn parse(name: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|s| s.as_str() == name)
            .ok_or_else(|| format!("unknown stage name `{name}`"))
    }
}

/// What a surrogate output stands for: one of the run's objectives, or a rubbing speed that a
/// constraint limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SurrogateRole {
    Objective,
    Constraint,
}

impl SurrogateRole {
    pub const ALL: [SurrogateRole; 2] = [SurrogateRole::Objective, SurrogateRole::Constraint];

    /// The word the library uses (`SurrogateOutput.role`).
    pub fn as_str(self) -> &'static str {
        match self {
            SurrogateRole::Objective => "objective",
            SurrogateRole::Constraint => "constraint",
        }
    }

    pub fn parse(role: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|r| r.as_str() == role)
            .ok_or_else(|| format!("unknown surrogate role `{role}`"))
    }
}

/// Cross-validated fit of one surrogate output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SurrogateFit {
    /// The objective's column name, or the rubbing speed a constraint limits.
    pub output: String,
    pub role: SurrogateRole,
    /// k-fold cross-validated R².
    pub cv_r2: f64,
    /// k-fold cross-validated RMSE, in the output's unit.
    pub cv_rmse: f64,
    pub folds: usize,
}

/// One stage in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StageSummary {
    pub name: StageName,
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

/// The eight groove variables by name (docs/model.md §7 units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GrooveVariables {
    /// N_g, an integer variable (the optimisers carry it as a number and round it).
    #[serde(deserialize_with = "whole_count")]
    pub groove_count: u32,
    pub groove_depth_mm: f64,
    pub groove_width_mm: f64,
    pub dam_ratio: f64,
    pub offset1_deg: f64,
    pub offset2_deg: f64,
    pub offset3_deg: f64,
    pub offset4_deg: f64,
}

/// Reads a groove count stored as an integer or, by summaries written before it was one, as a
/// whole float.
fn whole_count<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let n = f64::deserialize(d)?;
    if n.fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&n) {
        Ok(n as u32)
    } else {
        Err(serde::de::Error::custom(format!(
            "groove count {n} is not a whole number"
        )))
    }
}

impl From<[f64; 8]> for GrooveVariables {
    fn from(x: [f64; 8]) -> Self {
        Self {
            groove_count: x[0].round().max(0.0) as u32,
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
    /// W_t, the total width of the contact bands that close below max_rpm [rpm] (the
    /// transient-contact guard, docs/model.md §7); null in runs stored before model v4.
    #[serde(default)]
    #[schema(required = true)]
    pub transient_contact_width_rpm: Option<f64>,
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
            transient_contact_width_rpm: m.transient_contact_width_rpm,
            mean_power_loss_w: sweep.mean_power_loss_w,
            contact_area_coefficient: m.contact_area_coefficient,
            feasible: m.feasible,
        }
    }
}

/// The answer of the final stage: the knee of its front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct KneeSummary {
    pub stage: StageName,
    /// Index in the final stage's front (`POST …/pareto/{index}/design` saves it).
    pub index: Option<usize>,
    pub variables: GrooveVariables,
    pub metrics: MetricsSummary,
    /// The surrogate's objectives, in the run's order (null in direct mode).
    pub surrogate_objectives: Option<Vec<f64>>,
    /// (surrogate − true)/true per objective (null in direct mode).
    pub relative_error: Option<Vec<f64>>,
}

/// With outcome `no_feasible_design`: the verified design that violates the constraints least,
/// and which ones it violates (docs/model.md §7 "Outcome").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct NoFeasibleHintSummary {
    pub stage: StageName,
    pub variables: GrooveVariables,
    pub metrics: MetricsSummary,
    /// The names of the constraints it violates (as `constraints` names them).
    pub violated: Vec<String>,
}

/// Whether the base design took part in the search (docs/model.md §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BaseCandidateSummary {
    /// Its variables were the first Latin-hypercube sample and a member of every initial
    /// NSGA-II population.
    pub seeded: bool,
    /// Why not (a smooth plate, another initial profile, variables outside the bounds).
    #[schema(required = true)]
    pub reason: Option<String>,
}

/// One design of the comparison (paper Table 4) and the % change of the optimum against it:
/// 100·(optimum − this)/this, null without an optimum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ComparisonSummary {
    /// `optimum` (absent without a feasible design), `base` (the design as given), `radial`,
    /// `spiral70`, `random-1` … `random-5`.
    pub label: String,
    pub peak_low_speed_torque_nm: f64,
    pub torque_high_nm: f64,
    pub mean_power_loss_w: f64,
    #[schema(required = true)]
    pub critical_rubbing_rpm: Option<f64>,
    /// W_t [rpm]; null in runs stored before model v4.
    #[serde(default)]
    #[schema(required = true)]
    pub transient_contact_width_rpm: Option<f64>,
    #[schema(required = true)]
    pub sustained_rubbing_rpm: Option<f64>,
    #[schema(required = true)]
    pub change_peak_low_speed_torque_pct: Option<f64>,
    #[schema(required = true)]
    pub change_torque_high_pct: Option<f64>,
    #[schema(required = true)]
    pub change_mean_power_loss_pct: Option<f64>,
    /// Null where either side does not touch up to max_rpm.
    pub change_critical_rubbing_speed_pct: Option<f64>,
    /// Null where either side does not rub at max_rpm.
    pub change_sustained_rubbing_speed_pct: Option<f64>,
}

/// The stored summary of a run (everything the `GET /v1/optimizations/{id}` view shows apart
/// from the job's state and the links).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OptimizationSummary {
    pub strategy: Strategy,
    pub mode: Mode,
    pub seed: u64,
    /// The optimised objectives, in order.
    pub objectives: Vec<Objective>,
    /// Names of the constraint violations, in order.
    pub constraints: Vec<String>,
    /// The rubbing limits the run used, and where they came from.
    pub rubbing_limits: RubbingLimitsReport,
    /// The base design with its own grooves.
    pub base: MetricsSummary,
    /// Whether the base design took part in the search; null in runs stored before model v4.
    #[serde(default)]
    #[schema(required = true)]
    pub base_candidate: Option<BaseCandidateSummary>,
    pub stages: Vec<StageSummary>,
    /// `improved` (a feasible front design dominates the base design), `base_is_best` (none
    /// does) or `no_feasible_design` (the verified front is empty: no knee, no optimum);
    /// null in runs stored before model v4.
    #[serde(default)]
    #[schema(required = true)]
    pub outcome: Option<Outcome>,
    /// The knee of the final stage's front; null with `no_feasible_design`.
    #[schema(required = true)]
    pub knee: Option<KneeSummary>,
    /// With `no_feasible_design`, the least-violating verified design; null otherwise.
    #[serde(default)]
    #[schema(required = true)]
    pub hint: Option<NoFeasibleHintSummary>,
    pub comparison: Vec<ComparisonSummary>,
    /// True-model evaluations spent.
    pub true_evaluations: usize,
}

fn stage_summary(s: &StageResult) -> Result<StageSummary, String> {
    let surrogate = match &s.surrogate {
        Some(q) => q
            .outputs
            .iter()
            .map(|o| {
                Ok(SurrogateFit {
                    output: o.name.clone(),
                    role: SurrogateRole::parse(&o.role)?,
                    cv_r2: o.quality.cv_r2,
                    cv_rmse: o.quality.cv_rmse,
                    folds: o.quality.folds,
                })
            })
            .collect::<Result<_, String>>()?,
        None => Vec::new(),
    };
    Ok(StageSummary {
        name: StageName::parse(&s.name)?,
        variables: s.variables.clone(),
        samples: s.samples.len(),
        screened_out: s.screened_out,
        front_size: s.pareto.len(),
        verification: s.verification,
        knee_index: s.knee,
        surrogate,
        generations: s.history.len(),
        final_hypervolume: s.history.last().and_then(|h| h.hypervolume),
    })
}

impl OptimizationSummary {
    /// The strategy's word, as the summary's JSON and the `strategy` column store it.
    pub fn strategy_word(&self) -> &'static str {
        match self.strategy {
            Strategy::Sequential => "sequential",
            Strategy::Joint => "joint",
        }
    }

    /// The mode's word, as the summary's JSON and the `mode` column store it.
    pub fn mode_word(&self) -> &'static str {
        match self.mode {
            Mode::Surrogate => "surrogate",
            Mode::Direct => "direct",
        }
    }

    pub fn new(r: &OptimizationResult) -> Result<Self, String> {
        let last = r.final_stage();
        let last_name = StageName::parse(&last.name)?;
        let reported = |p: &ParetoDesign, what: &str| {
            p.design
                .metrics
                .as_ref()
                .map(MetricsSummary::from)
                .ok_or_else(|| format!("the {what} has no true-model metrics"))
        };
        let knee = match &r.knee {
            Some(knee) => Some(KneeSummary {
                stage: last_name,
                index: last.knee,
                variables: knee.design.variables.0.into(),
                metrics: reported(knee, "knee")?,
                surrogate_objectives: knee.surrogate_objectives.clone(),
                relative_error: knee.relative_error.clone(),
            }),
            None => None,
        };
        let hint = match &r.hint {
            Some(hint) => Some(NoFeasibleHintSummary {
                stage: last_name,
                variables: hint.design.design.variables.0.into(),
                metrics: reported(&hint.design, "least-violating design")?,
                violated: hint.violated.clone(),
            }),
            None => None,
        };
        Ok(Self {
            strategy: r.strategy,
            mode: r.mode,
            seed: r.seed,
            objectives: r.objectives.clone(),
            constraints: r.constraints.clone(),
            rubbing_limits: r.rubbing_limits,
            base: (&r.base).into(),
            base_candidate: Some(BaseCandidateSummary {
                seeded: r.base_candidate.seeded,
                reason: r.base_candidate.reason.clone(),
            }),
            stages: r
                .stages
                .iter()
                .map(stage_summary)
                .collect::<Result<_, String>>()?,
            outcome: Some(r.outcome),
            knee,
            hint,
            comparison: r
                .comparison
                .iter()
                .map(|c| {
                    let change = c.optimum_change_pct.as_ref();
                    ComparisonSummary {
                        label: c.label.clone(),
                        peak_low_speed_torque_nm: c.metrics.peak_low_speed_torque_nm,
                        torque_high_nm: c.metrics.torque_high_nm,
                        mean_power_loss_w: c.metrics.reported().mean_power_loss_w,
                        critical_rubbing_rpm: c.metrics.critical_rubbing_rpm(),
                        transient_contact_width_rpm: c.metrics.transient_contact_width_rpm,
                        sustained_rubbing_rpm: c.metrics.sustained_rubbing_rpm,
                        change_peak_low_speed_torque_pct: change.map(|d| d.peak_low_speed_torque),
                        change_torque_high_pct: change.map(|d| d.torque_high),
                        change_mean_power_loss_pct: change.map(|d| d.mean_power_loss),
                        change_critical_rubbing_speed_pct: change
                            .and_then(|d| d.critical_rubbing_speed),
                        change_sustained_rubbing_speed_pct: change
                            .and_then(|d| d.sustained_rubbing_speed),
                    }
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

    /// A summary as stored before model v4 (the shape of `OptimizationSummary` then: no
    /// `base_candidate`, `outcome` or `hint`, no W_t, a knee always present, the change
    /// percentages always numbers), with the closed sets written as the words they were.
    const STORED_BEFORE_V4: &str = r#"{
        "strategy": "sequential",
        "mode": "surrogate",
        "seed": 7,
        "objectives": ["peak_low_speed_torque", "torque_high"],
        "constraints": ["contact_area_min", "valid_model", "sustained_rubbing_min_rpm"],
        "rubbing_limits": {
            "critical_rubbing_min_rpm": null,
            "critical_source": "off",
            "sustained_rubbing_min_rpm": 3254.0,
            "sustained_source": "base_design"
        },
        "base": {
            "peak_low_speed_torque_nm": 4.21, "peak_low_speed_rpm": 620.0,
            "torque_high_nm": 1.08, "critical_rubbing_rpm": 3100.0,
            "sustained_rubbing_rpm": 3254.0,
            "contact_bands": [
                {"from_rpm": 3100.0, "to_rpm": 3180.0},
                {"from_rpm": 3254.0, "to_rpm": 5000.0}
            ],
            "mean_power_loss_w": 455.6, "contact_area_coefficient": 0.8, "feasible": true
        },
        "stages": [
            {
                "name": "structure",
                "variables": ["groove_count", "groove_depth_mm", "groove_width_mm", "dam_ratio"],
                "samples": 40, "screened_out": 2, "front_size": 5,
                "verification": {"candidates": 8, "on_front": 5, "infeasible": 2, "dominated": 1, "invalid": 0},
                "knee_index": 2,
                "surrogate": [
                    {"output": "peak_low_speed_torque_nm", "role": "objective", "cv_r2": 0.97, "cv_rmse": 0.1, "folds": 5},
                    {"output": "torque_high_nm", "role": "objective", "cv_r2": 0.95, "cv_rmse": 0.02, "folds": 5},
                    {"output": "sustained_rubbing_rpm", "role": "constraint", "cv_r2": 0.9, "cv_rmse": 40.0, "folds": 5}
                ],
                "generations": 11, "final_hypervolume": 0.42
            },
            {
                "name": "profile",
                "variables": ["offset1_deg", "offset2_deg", "offset3_deg", "offset4_deg"],
                "samples": 40, "screened_out": 0, "front_size": 4,
                "verification": {"candidates": 6, "on_front": 4, "infeasible": 1, "dominated": 1, "invalid": 0},
                "knee_index": 1, "surrogate": [], "generations": 11, "final_hypervolume": null
            }
        ],
        "knee": {
            "stage": "profile",
            "index": 1,
            "variables": {
                "groove_count": 34.0, "groove_depth_mm": 0.4, "groove_width_mm": 3.71,
                "dam_ratio": 0.1, "offset1_deg": 0.0, "offset2_deg": 10.0,
                "offset3_deg": 20.0, "offset4_deg": 30.0
            },
            "metrics": {
                "peak_low_speed_torque_nm": 3.9, "peak_low_speed_rpm": 600.0,
                "torque_high_nm": 0.98, "critical_rubbing_rpm": null,
                "sustained_rubbing_rpm": null, "contact_bands": [],
                "mean_power_loss_w": 401.0, "contact_area_coefficient": 0.75, "feasible": true
            },
            "surrogate_objectives": [3.8, 0.97],
            "relative_error": [-0.02, -0.01]
        },
        "comparison": [
            {
                "label": "radial", "peak_low_speed_torque_nm": 4.5, "torque_high_nm": 1.1,
                "mean_power_loss_w": 470.0, "critical_rubbing_rpm": 3000.0,
                "sustained_rubbing_rpm": 3200.0, "change_peak_low_speed_torque_pct": -13.3,
                "change_torque_high_pct": -10.9, "change_mean_power_loss_pct": -14.7,
                "change_critical_rubbing_speed_pct": null, "change_sustained_rubbing_speed_pct": null
            }
        ],
        "true_evaluations": 120
    }"#;

    #[test]
    fn a_summary_stored_before_model_v4_reads_back_with_its_words() {
        let summary: OptimizationSummary = serde_json::from_str(STORED_BEFORE_V4).unwrap();
        assert_eq!(summary.strategy, Strategy::Sequential);
        assert_eq!(summary.mode, Mode::Surrogate);
        let names: Vec<StageName> = summary.stages.iter().map(|s| s.name).collect();
        assert_eq!(names, [StageName::Structure, StageName::Profile]);
        let roles: Vec<SurrogateRole> =
            summary.stages[0].surrogate.iter().map(|f| f.role).collect();
        assert_eq!(
            roles,
            [
                SurrogateRole::Objective,
                SurrogateRole::Objective,
                SurrogateRole::Constraint
            ]
        );
        let knee = summary.knee.as_ref().expect("a knee");
        assert_eq!(knee.stage, StageName::Profile);
        assert_eq!(summary.outcome, None);
        assert_eq!(summary.hint, None);
        // Written again, every word is the one stored.
        let stored: serde_json::Value = serde_json::from_str(STORED_BEFORE_V4).unwrap();
        let again = serde_json::to_value(&summary).unwrap();
        for pointer in [
            "/strategy",
            "/mode",
            "/stages/0/name",
            "/stages/1/name",
            "/stages/0/surrogate/0/role",
            "/stages/0/surrogate/2/role",
            "/knee/stage",
        ] {
            assert_eq!(again.pointer(pointer), stored.pointer(pointer), "{pointer}");
        }
    }

    #[test]
    fn a_stored_summary_with_a_word_outside_a_closed_set_is_an_error() {
        for (word, wrong) in [
            (r#""name": "profile""#, r#""name": "polish""#),
            (r#""stage": "profile""#, r#""stage": "polish""#),
            (r#""role": "constraint""#, r#""role": "limit""#),
            (r#""strategy": "sequential""#, r#""strategy": "staged""#),
            (r#""mode": "surrogate""#, r#""mode": "kriging""#),
        ] {
            let text = STORED_BEFORE_V4.replace(word, wrong);
            assert_ne!(text, STORED_BEFORE_V4, "{word} is in the fixture");
            let err = serde_json::from_str::<OptimizationSummary>(&text).unwrap_err();
            let unknown = wrong.rsplit('"').nth(1).unwrap();
            assert!(err.to_string().contains(unknown), "{err}");
        }
    }

    #[test]
    fn the_stored_strategy_and_mode_words_are_the_jsons() {
        let mut summary: OptimizationSummary = serde_json::from_str(STORED_BEFORE_V4).unwrap();
        for strategy in [Strategy::Sequential, Strategy::Joint] {
            for mode in [Mode::Surrogate, Mode::Direct] {
                (summary.strategy, summary.mode) = (strategy, mode);
                let json = serde_json::to_value(&summary).unwrap();
                assert_eq!(json["strategy"], summary.strategy_word());
                assert_eq!(json["mode"], summary.mode_word());
            }
        }
    }

    #[test]
    fn stage_names_and_surrogate_roles_parse_the_words_they_write() {
        for stage in StageName::ALL {
            assert_eq!(serde_json::to_value(stage).unwrap(), stage.as_str());
            assert_eq!(StageName::parse(stage.as_str()), Ok(stage));
        }
        for role in SurrogateRole::ALL {
            assert_eq!(serde_json::to_value(role).unwrap(), role.as_str());
            assert_eq!(SurrogateRole::parse(role.as_str()), Ok(role));
        }
        assert_eq!(
            StageName::parse("Profile"),
            Err("unknown stage name `Profile`".to_string())
        );
        assert_eq!(
            SurrogateRole::parse(""),
            Err("unknown surrogate role ``".to_string())
        );
    }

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
