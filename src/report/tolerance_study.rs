//! The results of a tolerance study (docs/model.md §10) in user units: the statistics of each
//! sweep metric, the quantile bands of the curve per speed with `P_contact(n)`, the Sobol'
//! indices, and the samples table as CSV. Built from the samples' sweeps in sample order, so
//! the numbers do not depend on the threads that computed them.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_tolerance::{quantile, summarize, FactorIndices, Interval, Summary};

use super::{PointRecord, SweepReport};

/// The scalar metrics of a sweep (its summary's names, docs/model.md §6) that a study reports.
pub const METRICS: [&str; 6] = [
    "peak_low_speed_torque_nm",
    "peak_low_speed_rpm",
    "torque_at_max_speed_nm",
    "mean_power_loss_w",
    "critical_rubbing_rpm",
    "sustained_rubbing_rpm",
];

/// Index of the first rubbing speed in [`METRICS`]; the rubbing speeds are the last two.
const FIRST_RUBBING: usize = 4;

/// A sweep's [`METRICS`], a rubbing speed that does not occur up to the top speed as +∞ (§10).
pub fn metrics_of(report: &SweepReport) -> [f64; 6] {
    let s = &report.summary;
    [
        s.peak_low_speed_torque_nm,
        s.peak_low_speed_rpm,
        s.torque_at_max_speed_nm,
        s.mean_power_loss_w,
        s.critical_rubbing_rpm.unwrap_or(f64::INFINITY),
        s.sustained_rubbing_rpm.unwrap_or(f64::INFINITY),
    ]
}

/// A number, or null where it is not finite (a quantile that falls on a rubbing speed that
/// never occurs is +∞).
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// A 90 % confidence interval (bootstrap, docs/model.md §10); an end that is not finite is null.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct IntervalView {
    pub low: Option<f64>,
    pub high: Option<f64>,
}

impl From<Interval> for IntervalView {
    fn from(i: Interval) -> Self {
        Self {
            low: finite(i.low),
            high: finite(i.high),
        }
    }
}

/// The statistics of one metric over the samples (docs/model.md §10): quantiles by linear
/// interpolation between order statistics (numpy's default), 90 % bootstrap intervals of the
/// mean, p05, p50 and p95 (1000 seeded resamples). A value that is not finite is null: a
/// rubbing speed that never occurs counts as +∞, so its mean, sd and max are null as soon as
/// one sample does not rub.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MetricStatistics {
    pub mean: Option<f64>,
    pub sd: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub p05: Option<f64>,
    pub p25: Option<f64>,
    pub p50: Option<f64>,
    pub p75: Option<f64>,
    pub p95: Option<f64>,
    pub mean_ci: IntervalView,
    pub p05_ci: IntervalView,
    pub p50_ci: IntervalView,
    pub p95_ci: IntervalView,
    /// For the rubbing speeds only: the share of samples that do not rub up to the top speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub no_rubbing_probability: Option<f64>,
}

impl MetricStatistics {
    /// The view of `s`; `no_rubbing_probability` for the rubbing speeds of a study that has
    /// its samples.
    pub fn new(s: Summary, no_rubbing_probability: Option<f64>) -> Self {
        Self {
            mean: finite(s.mean),
            sd: finite(s.sd),
            min: finite(s.min),
            max: finite(s.max),
            p05: finite(s.p05),
            p25: finite(s.p25),
            p50: finite(s.p50),
            p75: finite(s.p75),
            p95: finite(s.p95),
            mean_ci: s.mean_ci.into(),
            p05_ci: s.p05_ci.into(),
            p50_ci: s.p50_ci.into(),
            p95_ci: s.p95_ci.into(),
            no_rubbing_probability,
        }
    }
}

/// The mean and quantiles of one quantity at one speed over the samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct QuantileBand {
    pub mean: f64,
    pub p05: f64,
    pub p25: f64,
    pub p50: f64,
    pub p75: f64,
    pub p95: f64,
}

impl QuantileBand {
    /// The band of `values`. The mean is taken about the first value, so that equal values
    /// give that value exactly (a plain sum of N equal values may round).
    fn of(values: &mut [f64]) -> Self {
        let first = values[0];
        let mean = first + values.iter().map(|v| v - first).sum::<f64>() / values.len() as f64;
        values.sort_by(f64::total_cmp);
        let q = |p| quantile(values, p);
        Self {
            mean,
            p05: q(0.05),
            p25: q(0.25),
            p50: q(0.5),
            p75: q(0.75),
            p95: q(0.95),
        }
    }
}

/// The spread of the curve at one sweep speed (docs/model.md §10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SpeedBand {
    pub speed_rpm: f64,
    pub torque_total_nm: QuantileBand,
    pub torque_viscous_nm: QuantileBand,
    pub torque_collision_nm: QuantileBand,
    /// P_contact(n): the share of samples in contact at this speed (k/N).
    #[schema(minimum = 0, maximum = 1)]
    pub contact_probability: f64,
}

/// A factor's Sobol' indices for one metric (Saltelli 2010 first order, Jansen 1999 total, with
/// 90 % bootstrap intervals); null where not finite.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SensitivityIndices {
    pub first_order: Option<f64>,
    pub first_order_ci: IntervalView,
    pub total: Option<f64>,
    pub total_ci: IntervalView,
}

impl From<&FactorIndices> for SensitivityIndices {
    fn from(f: &FactorIndices) -> Self {
        Self {
            first_order: finite(f.first_order),
            first_order_ci: f.first_order_ci.into(),
            total: finite(f.total),
            total_ci: f.total_ci.into(),
        }
    }
}

/// `sensitivity[metric][factor]`.
pub type Sensitivity = BTreeMap<String, BTreeMap<String, SensitivityIndices>>;

/// What a study found (the stored JSON; the API serves it with the request beside it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ToleranceStudyResult {
    /// Samples the statistics and bands are taken over.
    pub samples: usize,
    /// Engine sweeps run, the nominal one and Saltelli's extra rows included.
    pub sweeps: usize,
    /// The inputs' columns of the samples table: each input's path,
    /// `geometry.clearances_mm[k]` per gap.
    pub columns: Vec<String>,
    /// The nominal design's sweep.
    pub nominal: SweepReport,
    /// Keyed by the sweep summary's metric names.
    #[schema(value_type = BTreeMap<String, MetricStatistics>)]
    pub statistics: BTreeMap<String, MetricStatistics>,
    /// One per sweep speed, ascending.
    pub bands: Vec<SpeedBand>,
    /// `sensitivity[metric][factor]`, the factors being the inputs, each gap of
    /// `geometry.clearances_mm` and the gaps as a group; null unless requested.
    #[schema(value_type = Option<BTreeMap<String, BTreeMap<String, SensitivityIndices>>>)]
    pub sensitivity: Option<Sensitivity>,
}

/// One sample's outcome: its inputs' values (in column order) and its sweep.
#[derive(Debug, Clone)]
pub struct SampleOutcome {
    pub values: Vec<f64>,
    pub sweep: SweepReport,
}

/// The statistics of every metric over `samples` (bootstrap seeded with `seed`).
pub fn statistics(
    samples: &[SampleOutcome],
    seed: u64,
) -> Result<BTreeMap<String, MetricStatistics>, String> {
    let metrics: Vec<[f64; 6]> = samples.iter().map(|s| metrics_of(&s.sweep)).collect();
    let mut out = BTreeMap::new();
    for (m, name) in METRICS.iter().enumerate() {
        let values: Vec<f64> = metrics.iter().map(|v| v[m]).collect();
        let summary = summarize(&values, seed).map_err(|e| format!("{name}: {e}"))?;
        let no_rubbing = (m >= FIRST_RUBBING).then(|| {
            values.iter().filter(|v| v.is_infinite()).count() as f64 / values.len() as f64
        });
        out.insert(name.to_string(), MetricStatistics::new(summary, no_rubbing));
    }
    Ok(out)
}

/// The bands of every speed over `samples`, whose sweeps share the nominal's speeds.
pub fn bands(samples: &[SampleOutcome]) -> Vec<SpeedBand> {
    let Some(first) = samples.first() else {
        return Vec::new();
    };
    let n = samples.len() as f64;
    (0..first.sweep.points.len())
        .map(|j| {
            let column = |f: fn(&PointRecord) -> f64| -> Vec<f64> {
                samples.iter().map(|s| f(&s.sweep.points[j])).collect()
            };
            let contacts = samples
                .iter()
                .filter(|s| s.sweep.points[j].contact == 1)
                .count();
            SpeedBand {
                speed_rpm: first.sweep.points[j].speed_rpm,
                torque_total_nm: QuantileBand::of(&mut column(|p| p.torque_total_nm)),
                torque_viscous_nm: QuantileBand::of(&mut column(|p| p.torque_viscous_nm)),
                torque_collision_nm: QuantileBand::of(&mut column(|p| p.torque_collision_nm)),
                contact_probability: contacts as f64 / n,
            }
        })
        .collect()
}

/// A metric as the sensitivity analysis reads it: a rubbing speed capped at the top speed
/// (docs/model.md §10), so that "never rubs" is a finite value.
pub fn capped(metrics: &[f64; 6], top_rpm: f64) -> [f64; 6] {
    let mut out = *metrics;
    for v in &mut out[FIRST_RUBBING..] {
        *v = v.min(top_rpm);
    }
    out
}

/// The samples table: one row per sample, its inputs and its metrics (a rubbing speed that does
/// not occur is an empty cell). Units are in the column names.
pub fn samples_csv(columns: &[String], samples: &[SampleOutcome]) -> String {
    let mut out = String::from("sample");
    for c in columns.iter().map(String::as_str).chain(METRICS) {
        out.push(',');
        out.push_str(c);
    }
    out.push('\n');
    for (i, s) in samples.iter().enumerate() {
        let _ = write!(out, "{i}");
        for v in &s.values {
            let _ = write!(out, ",{v}");
        }
        for v in metrics_of(&s.sweep) {
            out.push(',');
            if v.is_finite() {
                let _ = write!(out, "{v}");
            }
        }
        out.push('\n');
    }
    out
}

/// What a study job stores: the result and the rendered samples table.
#[derive(Debug, Clone)]
pub struct ToleranceArtefacts {
    pub result: ToleranceStudyResult,
    pub samples_csv: String,
}
