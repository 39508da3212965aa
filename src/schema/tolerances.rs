//! Tolerance inputs (docs/model.md §10): which design fields may vary, their distributions as a
//! request states them, and how a unit-sample row becomes a design. One parsing for both users:
//! a tolerance study's `inputs` and a robust optimisation's `tolerances` (the same object,
//! the same checks, errors named under each request's own field).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_tolerance::Distribution;

use super::ranges::{self, Scope};
use super::{DesignSpec, FieldError};

/// A lognormal input is truncated to its quantiles [p, 1 − p] with this p (4.75 σ_log either
/// side of the median): an untruncated lognormal reaches +∞, which no input's range holds.
/// The truncated tails' mass (2·10⁻⁶) is below what 4096 samples can resolve.
pub const LOGNORMAL_TAIL: f64 = 1e-6;

/// An input's distribution as sent (docs/model.md §10). A missing `mean` or `median` is the
/// design's value (for `geometry.clearances_mm`, each gap's own).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "distribution", rename_all = "snake_case", deny_unknown_fields)]
pub enum DistributionSpec {
    /// Normal, truncated to the input's valid range.
    Normal {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mean: Option<f64>,
        sd: f64,
    },
    Uniform {
        low: f64,
        high: f64,
    },
    Triangular {
        low: f64,
        mode: f64,
        high: f64,
    },
    /// Lognormal, truncated to its quantiles [1e-6, 1 − 1e-6].
    Lognormal {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        median: Option<f64>,
        sigma_log: f64,
    },
}

/// A design field a study may vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Input {
    /// `geometry.clearance_mm`: every gap moved together by one offset from its nominal.
    CommonClearance,
    /// `geometry.clearances_mm`: each gap drawn on its own around its nominal.
    GapClearances,
    Wobble,
    SupplyFlow,
    Temperature,
    PumpCoefficient,
    ContactAngle,
    FrictionCoefficient,
    SurfaceTension,
}

impl Input {
    /// Every input, in the order of the unit sample's columns and of the results.
    pub const ALL: [Input; 9] = [
        Input::CommonClearance,
        Input::GapClearances,
        Input::Wobble,
        Input::SupplyFlow,
        Input::Temperature,
        Input::PumpCoefficient,
        Input::ContactAngle,
        Input::FrictionCoefficient,
        Input::SurfaceTension,
    ];

    /// The key of `inputs`: the design field's path.
    pub fn path(self) -> &'static str {
        match self {
            Input::CommonClearance => "geometry.clearance_mm",
            Input::GapClearances => "geometry.clearances_mm",
            Input::Wobble => "dynamics.wobble_mrad",
            Input::SupplyFlow => "operation.supply_flow_l_min",
            Input::Temperature => "oil.temperature_c",
            Input::PumpCoefficient => "model.pump_coefficient",
            Input::ContactAngle => "oil.contact_angle_deg",
            Input::FrictionCoefficient => "dynamics.friction_coefficient",
            Input::SurfaceTension => "oil.surface_tension_n_m",
        }
    }

    pub fn from_path(path: &str) -> Option<Input> {
        Input::ALL.into_iter().find(|i| i.path() == path)
    }

    /// The range of values the design validator accepts for the field (a clearance's is
    /// every gap's), read from the one range table ([`super::ranges`]): a normal is truncated
    /// to it, any other distribution must lie in it. Every input's path has an entry (a test
    /// below holds each to the validator), so the lookup cannot fail.
    pub fn range(self) -> (f64, f64) {
        let r = ranges::find(Scope::Design, self.path());
        (r.min(), r.max())
    }

    /// The design's value of a scalar input (the common clearance's is h₀: the mean of the
    /// clearance list when there is one, docs/model.md §0).
    fn nominal(self, d: &DesignSpec) -> f64 {
        match self {
            Input::CommonClearance | Input::GapClearances => mean_clearance(d),
            Input::Wobble => d.dynamics.wobble_mrad,
            Input::SupplyFlow => d.operation.supply_flow_l_min,
            Input::Temperature => d.oil.temperature_c,
            Input::PumpCoefficient => d.model.pump_coefficient,
            Input::ContactAngle => d.oil.contact_angle_deg,
            Input::FrictionCoefficient => d.dynamics.friction_coefficient,
            Input::SurfaceTension => d.oil.surface_tension_n_m,
        }
    }

    /// Sets a scalar input other than the clearances.
    pub(super) fn set(self, d: &mut DesignSpec, v: f64) {
        match self {
            Input::Wobble => d.dynamics.wobble_mrad = v,
            Input::SupplyFlow => d.operation.supply_flow_l_min = v,
            Input::Temperature => d.oil.temperature_c = v,
            Input::PumpCoefficient => d.model.pump_coefficient = v,
            Input::ContactAngle => d.oil.contact_angle_deg = v,
            Input::FrictionCoefficient => d.dynamics.friction_coefficient = v,
            Input::SurfaceTension => d.oil.surface_tension_n_m = v,
            Input::CommonClearance | Input::GapClearances => {}
        }
    }
}

/// h₀ of docs/model.md §0: the mean of the clearance list if given, else `clearance_mm` [mm].
fn mean_clearance(d: &DesignSpec) -> f64 {
    match &d.geometry.clearances_mm {
        Some(list) if !list.is_empty() => list.iter().sum::<f64>() / list.len() as f64,
        _ => d.geometry.clearance_mm,
    }
}

/// Each gap's nominal clearance [mm]: the list, or `clearance_mm` for every gap.
fn gap_clearances(d: &DesignSpec) -> Vec<f64> {
    match &d.geometry.clearances_mm {
        Some(list) => list.clone(),
        None => vec![d.geometry.clearance_mm; 2 * d.geometry.friction_plates as usize],
    }
}

/// One varying input of a study: its distributions (one, or one per gap for
/// `geometry.clearances_mm`, each centred on the gap's own nominal) and the first column of the
/// unit sample they read.
#[derive(Debug, Clone)]
pub struct PlannedInput {
    pub input: Input,
    pub distributions: Vec<Distribution>,
    pub first_column: usize,
}

/// The name of each unit-sample column: the input's path, `geometry.clearances_mm[k]` for
/// gap k (the CSV's input columns; the units are in the names).
pub fn column_names(inputs: &[PlannedInput], dims: usize) -> Vec<String> {
    let mut names = Vec::with_capacity(dims);
    for p in inputs {
        if p.input == Input::GapClearances {
            names.extend((0..p.distributions.len()).map(|k| format!("{}[{k}]", p.input.path())));
        } else {
            names.push(p.input.path().to_string());
        }
    }
    names
}

/// The inputs' values at a unit-sample row, in column order (each inverse CDF at its
/// coordinate; a zero-width distribution gives its value exactly).
pub fn values_at(inputs: &[PlannedInput], dims: usize, row: &[f64]) -> Vec<f64> {
    let mut values = Vec::with_capacity(dims);
    for p in inputs {
        for (k, d) in p.distributions.iter().enumerate() {
            values.push(value_at(d, row[p.first_column + k]));
        }
    }
    values
}

/// The design of a sample with the inputs' `values` (in column order, from
/// [`values_at`]). A value equal to the design's own leaves the field as it is, bit for
/// bit (and a clearance list is written only when some gap moves).
pub fn sample_design(design: &DesignSpec, inputs: &[PlannedInput], values: &[f64]) -> DesignSpec {
    let mut d = design.clone();
    for p in inputs {
        let v = &values[p.first_column..p.first_column + p.distributions.len()];
        match p.input {
            Input::CommonClearance => {
                let offset = v[0] - mean_clearance(design);
                if let Some(list) = &mut d.geometry.clearances_mm {
                    if offset != 0.0 {
                        for h in list.iter_mut() {
                            *h += offset;
                        }
                    }
                }
                d.geometry.clearance_mm = if d.geometry.clearances_mm.is_some() {
                    design.geometry.clearance_mm + offset
                } else {
                    v[0]
                };
            }
            Input::GapClearances => {
                let nominal = gap_clearances(design);
                if d.geometry.clearances_mm.is_some() || v != nominal.as_slice() {
                    d.geometry.clearances_mm = Some(v.to_vec());
                }
            }
            other => other.set(&mut d, v[0]),
        }
    }
    d
}

/// The inverse CDF of `d` at `u`, a lognormal's tails cut at [`LOGNORMAL_TAIL`].
fn value_at(d: &Distribution, u: f64) -> f64 {
    match d {
        Distribution::Lognormal { .. } => {
            d.inverse_cdf(LOGNORMAL_TAIL + (1.0 - 2.0 * LOGNORMAL_TAIL) * u)
        }
        _ => d.inverse_cdf(u),
    }
}

/// The values `d` can produce, as the study draws them (a lognormal's truncated).
fn drawn_support(d: &Distribution) -> (f64, f64) {
    match d {
        Distribution::Lognormal { .. } if d.fixed_value().is_none() => (
            d.inverse_cdf(LOGNORMAL_TAIL),
            d.inverse_cdf(1.0 - LOGNORMAL_TAIL),
        ),
        _ => d.support(),
    }
}

/// The library distribution of `spec` for a field whose design value is `nominal` and whose
/// valid range is `range`; for one gap of `geometry.clearances_mm`, `shift` moves the stated
/// distribution (given for a gap at h₀) to the gap's own nominal (its clearance − h₀; a
/// lognormal is scaled by the gap's clearance / h₀ instead, keeping its relative width).
fn library_distribution(
    spec: &DistributionSpec,
    nominal: f64,
    range: (f64, f64),
    shift: Option<(f64, f64)>,
) -> Distribution {
    let (offset, scale) = shift.unwrap_or((0.0, 1.0));
    let at = |x: f64| if offset == 0.0 { x } else { x + offset };
    match *spec {
        DistributionSpec::Normal { mean, sd } => Distribution::Normal {
            mean: mean.map_or(nominal, at),
            sd,
            low: range.0,
            high: range.1,
        },
        DistributionSpec::Uniform { low, high } => Distribution::Uniform {
            low: at(low),
            high: at(high),
        },
        DistributionSpec::Triangular { low, mode, high } => Distribution::Triangular {
            low: at(low),
            mode: at(mode),
            high: at(high),
        },
        DistributionSpec::Lognormal { median, sigma_log } => Distribution::Lognormal {
            median: median.map_or(nominal, |m| if scale == 1.0 { m } else { m * scale }),
            sigma_log,
        },
    }
}

/// The parameter of `spec` that lies outside `range` at the low or high end of the support.
fn range_error(spec: &DistributionSpec, low_out: bool) -> &'static str {
    match (spec, low_out) {
        (DistributionSpec::Normal { .. }, _) => "mean",
        (DistributionSpec::Lognormal { .. }, _) => "median",
        (_, true) => "low",
        (_, false) => "high",
    }
}

/// One distribution of an input: the nominal it is centred on, the (offset, scale) that moves
/// the stated distribution to it (a gap's), and how messages name it.
type Target = (f64, Option<(f64, f64)>, String);

/// Checks one input's distribution(s) and returns them, one per gap for the clearance list.
fn plan_input(
    input: Input,
    spec: &DistributionSpec,
    design: &DesignSpec,
    prefix: &str,
    errors: &mut Vec<FieldError>,
) -> Option<Vec<Distribution>> {
    let field = format!("{prefix}.{}", input.path());
    let range = input.range();
    let h0 = mean_clearance(design);
    // Per distribution to build: the field's nominal, the shift to it, how messages name it.
    let targets: Vec<Target> = if input == Input::GapClearances {
        gap_clearances(design)
            .into_iter()
            .enumerate()
            .map(|(k, h)| {
                (
                    h,
                    Some((h - h0, h / h0)),
                    format!(" (gap {k}, nominal {h} mm)"),
                )
            })
            .collect()
    } else {
        vec![(input.nominal(design), None, String::new())]
    };
    let before = errors.len();
    let mut out = Vec::with_capacity(targets.len());
    for (nominal, shift, which) in targets {
        let d = library_distribution(spec, nominal, range, shift);
        // A normal's mean first: outside the range, the truncation interval is what the
        // library would blame, and the request has no such parameter.
        if let Distribution::Normal { mean, .. } = d {
            if !(range.0..=range.1).contains(&mean) {
                errors.push(FieldError::new(
                    format!("{field}.mean"),
                    format!(
                        "{mean}{which} is outside the input's valid range [{}, {}]",
                        range.0, range.1
                    ),
                ));
                break;
            }
        }
        if let Err(e) = d.validate() {
            errors.push(FieldError::new(
                format!("{field}.{}", e.parameter),
                e.message,
            ));
            break;
        }
        let (lo, hi) = drawn_support(&d);
        if lo < range.0 || hi > range.1 {
            errors.push(FieldError::new(
                format!("{field}.{}", range_error(spec, lo < range.0)),
                format!(
                    "the distribution reaches [{lo}, {hi}]{which}, outside the input's valid range [{}, {}]",
                    range.0, range.1
                ),
            ));
            break;
        }
        out.push(d);
    }
    (errors.len() == before).then_some(out)
}

/// The inputs of `inputs` (the request's `field`: a study's `inputs`, an optimisation's
/// `tolerances`) on `design`, in column order with their distributions, and every error,
/// each named under `field`.
pub fn plan_inputs(
    inputs: &BTreeMap<String, DistributionSpec>,
    design: &DesignSpec,
    field: &str,
) -> Result<(Vec<PlannedInput>, usize), Vec<FieldError>> {
    let mut errors = Vec::new();
    if inputs.is_empty() {
        errors.push(FieldError::new(
            field,
            "must name at least one input (e.g. `oil.temperature_c`)",
        ));
    }
    for key in inputs.keys() {
        if Input::from_path(key).is_none() {
            let known: Vec<&str> = Input::ALL.iter().map(|i| i.path()).collect();
            errors.push(FieldError::new(
                format!("{field}.{key}"),
                format!("unknown input; the inputs are {}", known.join(", ")),
            ));
        }
    }
    let common = Input::CommonClearance.path();
    let gaps = Input::GapClearances.path();
    if inputs.contains_key(common) && inputs.contains_key(gaps) {
        errors.push(FieldError::new(
            format!("{field}.{gaps}"),
            format!("give either {common} (every gap moved together) or {gaps} (each gap on its own), not both"),
        ));
    }
    let mut planned = Vec::new();
    let mut column = 0;
    for input in Input::ALL {
        let Some(spec) = inputs.get(input.path()) else {
            continue;
        };
        if let Some(distributions) = plan_input(input, spec, design, field, &mut errors) {
            let width = distributions.len();
            planned.push(PlannedInput {
                input,
                distributions,
                first_column: column,
            });
            column += width;
        }
    }
    if errors.is_empty() {
        Ok((planned, column))
    } else {
        Err(errors)
    }
}
