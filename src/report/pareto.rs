//! The stored artefacts of an optimisation (MODEL.md §7): the summary, per-stage JSON, the
//! Pareto front as CSV, and the SVG plots of the front and of the comparison curves (plotters).
//!
//! Everything is rendered once, when the job succeeds, and stored: a front can be audited and
//! downloaded later exactly as it was computed, without re-running or re-rendering anything.
//! JSON is serde's rendering of `wetclutch_design`'s types, as `wetclutch optimize` prints it;
//! an infinite crowding distance (the ends of a front) becomes `null` there and `inf` in CSV.

use std::fmt::Write;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_design::{ComparisonEntry, OptimizationResult, ParetoDesign, VARIABLE_NAMES};

/// Columns of the Pareto CSV after `stage,index` and the eight variables.
const PARETO_VALUE_COLUMNS: [&str; 15] = [
    "peak_low_speed_torque_nm",
    "torque_high_nm",
    "surrogate_peak_low_speed_torque_nm",
    "surrogate_torque_high_nm",
    "relative_error_peak_low_speed_torque",
    "relative_error_torque_high",
    "contact_area_coefficient",
    "groove_fraction",
    "groove_angle_deg",
    "constraint_violation",
    "rank",
    "crowding",
    "critical_rubbing_rpm",
    "mean_power_loss_w",
    "feasible",
];

/// The header of `/pareto.csv` and `wetclutch optimize --format csv`.
pub fn pareto_csv_header() -> String {
    let mut cols = vec!["stage", "index"];
    cols.extend(VARIABLE_NAMES);
    cols.extend(PARETO_VALUE_COLUMNS);
    cols.join(",")
}

/// Writes an optional number: empty when absent, `inf` for an infinite value.
fn cell(out: &mut String, v: Option<f64>) {
    out.push(',');
    if let Some(v) = v {
        let _ = write!(out, "{v}");
    }
}

/// Every stage's front, one row per design in stored order: stage name, index in the stage's
/// front, the eight variables, true and surrogate objectives with the relative error, the
/// constraint values (ψ, γ_max, β_max in degrees, summed violation), rank, crowding, n_c (empty
/// if it never rubs up to max_rpm), mean power loss and feasibility (1/0).
pub fn pareto_csv(result: &OptimizationResult) -> String {
    let mut out = pareto_csv_header();
    out.push('\n');
    for stage in &result.stages {
        for (k, p) in stage.pareto.iter().enumerate() {
            let _ = write!(out, "{},{k}", stage.name);
            for v in p.design.variables.0 {
                cell(&mut out, Some(v));
            }
            let m = p.design.metrics.as_ref();
            let constraint = |name: &str| {
                m.and_then(|m| m.constraints.iter().find(|c| c.name == name))
                    .map(|c| c.value)
            };
            cell(&mut out, m.map(|m| m.peak_low_speed_torque_nm));
            cell(&mut out, m.map(|m| m.torque_high_nm));
            cell(&mut out, p.surrogate_objectives.map(|s| s[0]));
            cell(&mut out, p.surrogate_objectives.map(|s| s[1]));
            cell(&mut out, p.relative_error.map(|e| e[0]));
            cell(&mut out, p.relative_error.map(|e| e[1]));
            cell(&mut out, m.map(|m| m.contact_area_coefficient));
            cell(&mut out, constraint("groove_fraction_max"));
            cell(
                &mut out,
                constraint("groove_angle_max").map(f64::to_degrees),
            );
            cell(
                &mut out,
                m.map(|m| m.constraints.iter().map(|c| c.violation).sum()),
            );
            let _ = write!(out, ",{}", p.rank);
            cell(&mut out, Some(p.crowding));
            cell(&mut out, m.and_then(|m| m.critical_rubbing_rpm));
            cell(&mut out, m.map(|m| m.mean_power_loss_w));
            let _ = write!(out, ",{}", u8::from(p.design.feasible()));
            out.push('\n');
        }
    }
    out
}

/// Surrogate fit of one objective (cross-validated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SurrogateFit {
    pub objective: String,
    /// k-fold cross-validated R².
    pub cv_r2: f64,
    /// k-fold cross-validated RMSE [N·m].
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
    /// Verified, feasible designs of the front.
    pub front_size: usize,
    /// Index of the knee in this stage's front.
    pub knee_index: usize,
    /// Surrogate quality per objective (empty in direct mode).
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
    /// n_c from the 100 rpm reporting sweep; null if it never rubs up to max_rpm.
    pub critical_rubbing_rpm: Option<f64>,
    pub mean_power_loss_w: f64,
    /// ψ.
    pub contact_area_coefficient: f64,
    pub feasible: bool,
}

/// The knee of the final front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct KneeSummary {
    pub stage: String,
    /// Index in the final stage's front (`POST …/pareto/{index}/design` saves it).
    pub index: usize,
    pub variables: GrooveVariables,
    pub metrics: MetricsSummary,
    /// The surrogate's [T_s, T_high] (null in direct mode).
    pub surrogate_objectives: Option<[f64; 2]>,
    /// (surrogate − true)/true per objective (null in direct mode).
    pub relative_error: Option<[f64; 2]>,
}

/// % change of the optimum against one comparison design: 100·(optimum − entry)/entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ComparisonSummary {
    /// `optimum`, `radial`, `spiral70`, `random-1` … `random-5`.
    pub label: String,
    pub peak_low_speed_torque_nm: f64,
    pub torque_high_nm: f64,
    pub critical_rubbing_rpm: Option<f64>,
    pub change_peak_low_speed_torque_pct: f64,
    pub change_torque_high_pct: f64,
    /// Null where n_c is undefined on either side.
    pub change_critical_rubbing_speed_pct: Option<f64>,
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
    /// The two minimised objectives.
    pub objectives: Vec<String>,
    /// Names of the constraint violations.
    pub constraints: Vec<String>,
    pub stages: Vec<StageSummary>,
    pub knee: KneeSummary,
    pub comparison: Vec<ComparisonSummary>,
    /// True-model evaluations spent.
    pub true_evaluations: usize,
}

fn metrics_summary(p: &ParetoDesign) -> Option<MetricsSummary> {
    p.design.metrics.as_ref().map(|m| MetricsSummary {
        peak_low_speed_torque_nm: m.peak_low_speed_torque_nm,
        peak_low_speed_rpm: m.peak_low_speed_rpm,
        torque_high_nm: m.torque_high_nm,
        critical_rubbing_rpm: m.critical_rubbing_rpm,
        mean_power_loss_w: m.mean_power_loss_w,
        contact_area_coefficient: m.contact_area_coefficient,
        feasible: m.feasible,
    })
}

fn enum_name<T: Serialize>(v: &T) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

impl OptimizationSummary {
    pub fn new(r: &OptimizationResult) -> Result<Self, String> {
        let last = r.final_stage();
        let knee_metrics = metrics_summary(&r.knee)
            .ok_or_else(|| "the knee has no true-model metrics".to_string())?;
        Ok(Self {
            strategy: enum_name(&r.strategy),
            mode: enum_name(&r.mode),
            seed: r.seed,
            objectives: r.objectives.clone(),
            constraints: r.constraints.clone(),
            stages: r
                .stages
                .iter()
                .map(|s| StageSummary {
                    name: s.name.clone(),
                    variables: s.variables.clone(),
                    samples: s.samples.len(),
                    screened_out: s.screened_out,
                    front_size: s.pareto.len(),
                    knee_index: s.knee,
                    surrogate: s
                        .surrogate
                        .as_ref()
                        .map(|q| {
                            q.objectives
                                .iter()
                                .zip(&q.quality)
                                .map(|(o, q)| SurrogateFit {
                                    objective: o.clone(),
                                    cv_r2: q.cv_r2,
                                    cv_rmse: q.cv_rmse,
                                    folds: q.folds,
                                })
                                .collect()
                        })
                        .unwrap_or_default(),
                    generations: s.history.len(),
                    final_hypervolume: s.history.last().and_then(|h| h.hypervolume),
                })
                .collect(),
            knee: KneeSummary {
                stage: last.name.clone(),
                index: last.knee,
                variables: r.knee.design.variables.0.into(),
                metrics: knee_metrics,
                surrogate_objectives: r.knee.surrogate_objectives,
                relative_error: r.knee.relative_error,
            },
            comparison: r
                .comparison
                .iter()
                .map(|c| ComparisonSummary {
                    label: c.label.clone(),
                    peak_low_speed_torque_nm: c.metrics.peak_low_speed_torque_nm,
                    torque_high_nm: c.metrics.torque_high_nm,
                    critical_rubbing_rpm: c.metrics.critical_rubbing_rpm,
                    change_peak_low_speed_torque_pct: c.optimum_change_pct.peak_low_speed_torque,
                    change_torque_high_pct: c.optimum_change_pct.torque_high,
                    change_critical_rubbing_speed_pct: c.optimum_change_pct.critical_rubbing_speed,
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
    pub history_json: String,
    pub hypervolume_reference_json: String,
    pub scalarised_json: String,
    pub knee: usize,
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
            pareto_svg: pareto_svg(r, "Pareto front: low-speed peak T_s against T_high")?,
            comparison_svg: comparison_svg(
                &r.comparison,
                "Drag torque of the optimum against known and random grooves",
            )?,
        })
    }
}

/// [T_s, T_high] of a design evaluated on the true model.
fn objectives_of(m: &wetclutch_design::DesignMetrics) -> (f64, f64) {
    (m.peak_low_speed_torque_nm, m.torque_high_nm)
}

/// The final front (T_s against T_high) as points, with the final stage's feasible samples
/// for context, `radial`, `spiral70` and the knee marked.
pub fn pareto_svg(r: &OptimizationResult, title: &str) -> Result<String, String> {
    let last = r.final_stage();
    let front: Vec<(f64, f64)> = last
        .pareto
        .iter()
        .filter_map(|p| p.design.metrics.as_ref().map(objectives_of))
        .collect();
    let samples: Vec<(f64, f64)> = last
        .samples
        .iter()
        .filter(|s| s.feasible())
        .filter_map(|s| s.metrics.as_ref().map(objectives_of))
        .collect();
    let baseline = |label: &str| {
        r.comparison
            .iter()
            .find(|c| c.label == label)
            .map(|c| objectives_of(&c.metrics))
    };
    let radial = baseline("radial");
    let spiral = baseline("spiral70");
    let knee = r.knee.design.metrics.as_ref().map(objectives_of);
    let all: Vec<(f64, f64)> = front
        .iter()
        .chain(&samples)
        .copied()
        .chain(radial)
        .chain(spiral)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let span = |f: fn(&(f64, f64)) -> f64| {
        let lo = all.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = all.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        if !(lo.is_finite() && hi.is_finite()) {
            return (0.0, 1.0);
        }
        let pad = ((hi - lo) * 0.08).max(hi.abs() * 0.02).max(1e-6);
        (lo - pad, hi + pad)
    };
    let (x0, x1) = span(|p| p.0);
    let (y0, y1) = span(|p| p.1);
    let mut out = String::new();
    {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let root = SVGBackend::with_string(&mut out, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("T_s, peak low-speed viscous torque [N·m]")
            .y_desc("T_high, total torque at max speed [N·m]")
            .draw()
            .map_err(|x| e(&x))?;
        let grey = RGBColor(170, 170, 170);
        chart
            .draw_series(samples.iter().map(|&p| Circle::new(p, 2, grey.filled())))
            .map_err(|x| e(&x))?
            .label(format!("feasible samples ({})", last.name))
            .legend(move |(x, y)| Circle::new((x + 9, y), 2, grey.filled()));
        chart
            .draw_series(front.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))
            .map_err(|x| e(&x))?
            .label(format!("verified Pareto front ({} designs)", front.len()))
            .legend(|(x, y)| Circle::new((x + 9, y), 4, BLUE.filled()));
        let marks = [
            (radial, "radial", BLACK),
            (spiral, "spiral70", RGBColor(0, 140, 0)),
        ];
        for (point, label, color) in marks {
            if let Some(p) = point {
                chart
                    .draw_series(std::iter::once(TriangleMarker::new(p, 8, color.filled())))
                    .map_err(|x| e(&x))?
                    .label(label)
                    .legend(move |(x, y)| TriangleMarker::new((x + 9, y), 6, color.filled()));
            }
        }
        if let Some(k) = knee {
            chart
                .draw_series(std::iter::once(Circle::new(k, 8, RED.stroke_width(3))))
                .map_err(|x| e(&x))?
                .label("knee")
                .legend(|(x, y)| Circle::new((x + 9, y), 6, RED.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            // Baselines sit upper right and optima lower left: the free corner is lower right.
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    Ok(out)
}

/// Total drag torque against speed of every comparison entry (paper Figure 12): the optimum
/// thick, the presets in colour, the random feasible designs thin and grey.
pub fn comparison_svg(entries: &[ComparisonEntry], title: &str) -> Result<String, String> {
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let points = || entries.iter().flat_map(|c| c.curve.iter());
    let x0 = points()
        .map(|p| finite(p.speed_rpm))
        .fold(f64::INFINITY, f64::min);
    let x1 = points()
        .map(|p| finite(p.speed_rpm))
        .fold(f64::NEG_INFINITY, f64::max);
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let y1 = points()
        .map(|p| finite(p.torque_total_nm))
        .fold(0.0_f64, f64::max)
        .max(1e-6)
        * 1.08;
    let mut out = String::new();
    {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let root = SVGBackend::with_string(&mut out, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, 0.0..y1)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("friction plate speed [rpm]")
            .y_desc("total drag torque [N·m]")
            .draw()
            .map_err(|x| e(&x))?;
        let mut random_labelled = false;
        // Random designs first, so the optimum and the presets are drawn on top.
        let order = entries
            .iter()
            .filter(|c| c.label.starts_with("random"))
            .chain(entries.iter().filter(|c| !c.label.starts_with("random")));
        for c in order {
            let (color, width) = match c.label.as_str() {
                "optimum" => (RED, 3),
                "radial" => (BLACK, 2),
                "spiral70" => (RGBColor(0, 140, 0), 2),
                _ => (RGBColor(170, 170, 170), 1),
            };
            let series = chart
                .draw_series(LineSeries::new(
                    c.curve
                        .iter()
                        .map(|p| (finite(p.speed_rpm), finite(p.torque_total_nm))),
                    color.stroke_width(width),
                ))
                .map_err(|x| e(&x))?;
            let label = if c.label.starts_with("random") {
                if random_labelled {
                    continue;
                }
                random_labelled = true;
                "random feasible designs".to_string()
            } else {
                c.label.clone()
            };
            series.label(label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(width))
            });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_names_the_eight_variables_in_order() {
        let h = pareto_csv_header();
        let cols: Vec<&str> = h.split(',').collect();
        assert_eq!(cols.len(), 2 + 8 + PARETO_VALUE_COLUMNS.len());
        assert_eq!(&cols[2..10], &VARIABLE_NAMES);
        assert_eq!(cols[0], "stage");
    }

    #[test]
    fn an_empty_comparison_renders() {
        let svg = comparison_svg(&[], "empty").unwrap();
        assert!(svg.starts_with("<svg"));
    }
}
