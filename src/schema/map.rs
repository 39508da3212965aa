//! Drag-map requests (docs/model.md §11, issue 24): the body of `POST /v1/maps`, the stored,
//! normalised request a `map` job runs, and the one path from it to the executor's inputs
//! ([`MapJobRequest::prepare`]).
//!
//! A map is a grid of sweeps of one design: speeds (as in a sweep) × oil temperatures ×
//! optionally supply flows. Every (temperature, flow) slice is the design with those two
//! inputs set, swept by §6; what is decided here is which grids are valid: axes strictly
//! increasing, each value in the design field's valid range (read from [`super::ranges`]), each
//! slice's design one the engine accepts, and the whole grid within [`MAX_MAP_GRID_POINTS`].

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_engine::Design;

use super::ranges::field_range;
use super::source::ResolvedDesign;
use super::validate::{check_grid_budget, Errors};
use super::{
    engine_verdict, DesignPatch, DesignSpec, FieldError, JobKind, JobRequest, Preset, SpeedSpec,
};

/// The most grid points (speeds × temperatures × flows) a map may evaluate: each is a speed
/// point of a sweep, so this bounds a map's work as the speed-point budget bounds a tolerance
/// study's. A 60-speed map over 20 temperatures and 10 flows (12 000 points) fits.
pub const MAX_MAP_GRID_POINTS: usize = 50_000;

/// The budget rule as the document and messages state it, from [`MAX_MAP_GRID_POINTS`].
pub fn map_budget_rule() -> String {
    format!(
        "speeds × oil temperatures × supply flows (1 without a flow axis) ≤ {MAX_MAP_GRID_POINTS} grid points"
    )
}

/// `POST /v1/maps`: a design (inline, stored or preset, as for a sweep), its speeds (as for a
/// sweep: default 100…6000 rpm in 100 rpm steps), the oil temperatures and optionally the
/// supply flows of the grid (docs/model.md §11). Every axis is strictly increasing.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MapRequestBody {
    /// Design fields laid over the base (`design_id`, `preset` or the reference design).
    #[schema(value_type = Option<DesignSpec>)]
    pub design: Option<DesignPatch>,
    /// Id of a stored design (the base of `design`; not with `preset`).
    pub design_id: Option<String>,
    /// A preset (the base of `design`; not with `design_id`).
    pub preset: Option<Preset>,
    /// First speed of the range [rpm].
    pub from_rpm: Option<f64>,
    /// Last speed of the range [rpm], included when on the grid.
    pub to_rpm: Option<f64>,
    /// Step of the range [rpm].
    pub step_rpm: Option<f64>,
    /// Explicit speeds [rpm] instead of a range, strictly increasing.
    pub speeds_rpm: Option<Vec<f64>>,
    /// The oil temperatures of the grid [°C], strictly increasing, at least one; each replaces
    /// the design's `oil.temperature_c` in its slices and must lie in that field's range.
    pub oil_temperatures_c: Vec<f64>,
    /// The supply flows of the grid [L/min], strictly increasing; each replaces the design's
    /// `operation.supply_flow_l_min` in its slices. Absent: no flow axis, the design's flow.
    pub supply_flows_l_min: Option<Vec<f64>>,
}

impl MapRequestBody {
    /// The stored request for this body on its resolved design.
    pub fn normalise(self, resolved: ResolvedDesign) -> MapJobRequest {
        MapJobRequest {
            preset: resolved.preset,
            design_id: resolved.design_id,
            design: resolved.design,
            from_rpm: self.from_rpm,
            to_rpm: self.to_rpm,
            step_rpm: self.step_rpm,
            speeds_rpm: self.speeds_rpm,
            oil_temperatures_c: self.oil_temperatures_c,
            supply_flows_l_min: self.supply_flows_l_min,
        }
    }
}

/// The stored, normalised request of a map: the resolved design, where it came from, the
/// speeds as requested and the grid's other axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapJobRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    pub design: DesignSpec,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_rpm: Option<Vec<f64>>,
    pub oil_temperatures_c: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supply_flows_l_min: Option<Vec<f64>>,
}

/// One (temperature, flow) slice of a map: its inputs and the design the engine sweeps.
#[derive(Debug, Clone)]
pub struct MapSlicePlan {
    pub oil_temperature_c: f64,
    /// The flow used: the axis value, or the design's own without a flow axis [L/min].
    pub supply_flow_l_min: f64,
    pub design: Design,
}

/// What a map job runs: the axes and one slice per (temperature, flow), temperature outer and
/// flow inner (slice `k = i_t · n_f + i_f`).
#[derive(Debug, Clone)]
pub struct MapPlan {
    pub speeds_rpm: Vec<f64>,
    pub oil_temperatures_c: Vec<f64>,
    pub supply_flows_l_min: Option<Vec<f64>>,
    pub slices: Vec<MapSlicePlan>,
}

/// Checks that `values` (the list `field`) is strictly increasing, naming the first item that
/// is not.
fn strictly_increasing(e: &mut Errors, field: &str, values: &[f64]) {
    if let Some(i) = (1..values.len()).find(|&i| values[i] <= values[i - 1]) {
        let message = if values[i] == values[i - 1] {
            format!("duplicate value {}", values[i])
        } else {
            format!(
                "must be strictly increasing: {} follows {}",
                values[i],
                values[i - 1]
            )
        };
        e.push(format!("{field}[{i}]"), message);
    }
}

impl MapJobRequest {
    pub fn speed_spec(&self) -> Result<SpeedSpec, Vec<FieldError>> {
        SpeedSpec::from_parts(
            self.from_rpm,
            self.to_rpm,
            self.step_rpm,
            self.speeds_rpm.as_deref(),
        )
    }

    /// The number of flows of the grid (1 without a flow axis).
    fn flow_count(&self) -> usize {
        self.supply_flows_l_min.as_ref().map_or(1, Vec::len)
    }

    /// The axes' own errors: order, emptiness, each value against its design field's range.
    fn axis_errors(&self) -> Vec<FieldError> {
        let mut e = Errors::default();
        if let Some(list) = &self.speeds_rpm {
            strictly_increasing(&mut e, "speeds_rpm", list);
        }
        let temperatures = &self.oil_temperatures_c;
        if temperatures.is_empty() {
            e.push("oil_temperatures_c", "must list at least one temperature");
        }
        let range = field_range!(Design, "oil.temperature_c");
        let before = e.0.len();
        for (i, &t) in temperatures.iter().enumerate() {
            e.number(&format!("oil_temperatures_c[{i}]"), t, range);
        }
        if e.0.len() == before {
            strictly_increasing(&mut e, "oil_temperatures_c", temperatures);
        }
        if let Some(flows) = &self.supply_flows_l_min {
            if flows.is_empty() {
                e.push(
                    "supply_flows_l_min",
                    "must list at least one flow (or be left out: the design's flow)",
                );
            }
            let range = field_range!(Design, "operation.supply_flow_l_min");
            let before = e.0.len();
            for (i, &q) in flows.iter().enumerate() {
                e.number(&format!("supply_flows_l_min[{i}]"), q, range);
            }
            if e.0.len() == before {
                strictly_increasing(&mut e, "supply_flows_l_min", flows);
            }
        }
        e.0
    }

    /// The grid budget: speeds × temperatures × flows, blamed on the last axis given.
    fn budget_error(&self, speeds: usize) -> Option<FieldError> {
        let points = speeds
            .saturating_mul(self.oil_temperatures_c.len())
            .saturating_mul(self.flow_count());
        (points > MAX_MAP_GRID_POINTS).then(|| {
            let field = if self.supply_flows_l_min.is_some() {
                "supply_flows_l_min"
            } else {
                "oil_temperatures_c"
            };
            FieldError::new(
                field,
                format!(
                    "{speeds} speeds × {} temperatures × {} flows is {points} grid points; the limit is {} (use fewer speeds, temperatures or flows)",
                    self.oil_temperatures_c.len(),
                    self.flow_count(),
                    map_budget_rule()
                ),
            )
        })
    }

    /// The design of slice (`i_t`, `i_f`) in user units: the design with its temperature and,
    /// with a flow axis, its flow set.
    fn slice_spec(&self, i_t: usize, i_f: usize) -> DesignSpec {
        let mut d = self.design.clone();
        d.oil.temperature_c = self.oil_temperatures_c[i_t];
        if let Some(flows) = &self.supply_flows_l_min {
            d.operation.supply_flow_l_min = flows[i_f];
        }
        d
    }

    /// Every slice's design, converted; an error of a slice's temperature or flow (the oil
    /// grade has no finite viscosity there, say) names the axis value, not the design field.
    fn slices(&self) -> Result<Vec<MapSlicePlan>, Vec<FieldError>> {
        let mut errors = Vec::new();
        let mut slices = Vec::with_capacity(self.oil_temperatures_c.len() * self.flow_count());
        for i_t in 0..self.oil_temperatures_c.len() {
            for i_f in 0..self.flow_count() {
                let spec = self.slice_spec(i_t, i_f);
                let rename = |mut e: FieldError| {
                    if e.field.starts_with("design.oil.temperature_c") {
                        e.field = format!("oil_temperatures_c[{i_t}]");
                    } else if self.supply_flows_l_min.is_some()
                        && e.field.starts_with("design.operation.supply_flow_l_min")
                    {
                        e.field = format!("supply_flows_l_min[{i_f}]");
                    }
                    e
                };
                let checked = spec
                    .engine_design()
                    .and_then(|d| engine_verdict(&d).map(|()| d).map_err(|e| vec![e]));
                match checked {
                    Ok(design) => slices.push(MapSlicePlan {
                        oil_temperature_c: spec.oil.temperature_c,
                        supply_flow_l_min: spec.operation.supply_flow_l_min,
                        design,
                    }),
                    Err(errs) => {
                        for e in errs.into_iter().map(rename) {
                            if !errors.contains(&e) {
                                errors.push(e);
                            }
                        }
                    }
                }
            }
        }
        if errors.is_empty() {
            Ok(slices)
        } else {
            Err(errors)
        }
    }
}

impl JobRequest for MapJobRequest {
    const KIND: JobKind = JobKind::Map;
    type Plan = MapPlan;

    fn design_id(&self) -> Option<&str> {
        self.design_id.as_deref()
    }

    fn settings_errors(&self) -> Vec<FieldError> {
        let mut errors = self.speed_spec().err().unwrap_or_default();
        errors.extend(self.axis_errors());
        errors
    }

    /// The design's, the speeds' and the axes' errors together, then the budgets (each sweep's
    /// grid, the map's grid points), then every slice's design and the engine's verdict on it.
    fn prepare(&self) -> Result<MapPlan, Vec<FieldError>> {
        let mut errors = Vec::new();
        let design = self.design.engine_design().map_err(|e| errors.extend(e));
        let speeds = self
            .speed_spec()
            .map_err(|e| errors.extend(e))
            .ok()
            .map(|s| s.speeds());
        errors.extend(self.axis_errors());
        let (Ok(_), Some(speeds), true) = (design, speeds, errors.is_empty()) else {
            return Err(errors);
        };
        check_grid_budget(&self.design, speeds.len()).map_err(|e| vec![e])?;
        if let Some(e) = self.budget_error(speeds.len()) {
            return Err(vec![e]);
        }
        let slices = self.slices()?;
        Ok(MapPlan {
            speeds_rpm: speeds,
            oil_temperatures_c: self.oil_temperatures_c.clone(),
            supply_flows_l_min: self.supply_flows_l_min.clone(),
            slices,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(temperatures: &[f64], flows: Option<&[f64]>) -> MapJobRequest {
        MapJobRequest {
            preset: None,
            design_id: None,
            design: DesignSpec::default(),
            from_rpm: None,
            to_rpm: None,
            step_rpm: None,
            speeds_rpm: Some(vec![500.0, 1000.0]),
            oil_temperatures_c: temperatures.to_vec(),
            supply_flows_l_min: flows.map(<[f64]>::to_vec),
        }
    }

    fn fields(r: &MapJobRequest) -> Vec<String> {
        r.prepare()
            .map(|_| ())
            .unwrap_err()
            .into_iter()
            .map(|e| e.field)
            .collect()
    }

    #[test]
    fn slices_are_temperature_outer_flow_inner_with_the_inputs_set() {
        let plan = request(&[20.0, 60.0], Some(&[1.0, 2.0, 3.0]))
            .prepare()
            .unwrap();
        let inputs: Vec<(f64, f64)> = plan
            .slices
            .iter()
            .map(|s| (s.oil_temperature_c, s.supply_flow_l_min))
            .collect();
        assert_eq!(
            inputs,
            [
                (20.0, 1.0),
                (20.0, 2.0),
                (20.0, 3.0),
                (60.0, 1.0),
                (60.0, 2.0),
                (60.0, 3.0)
            ]
        );
        // Without a flow axis the design's own flow is used, one slice per temperature.
        let plan = request(&[40.0], None).prepare().unwrap();
        assert_eq!(plan.slices.len(), 1);
        assert_eq!(
            plan.slices[0].supply_flow_l_min,
            DesignSpec::default().operation.supply_flow_l_min
        );
    }

    #[test]
    fn the_temperature_range_is_the_design_fields() {
        let r = field_range!(Design, "oil.temperature_c");
        assert!(request(&[r.min(), 40.0], None).prepare().is_ok());
        assert_eq!(
            fields(&request(&[20.0, r.max() + 1.0], None)),
            ["oil_temperatures_c[1]"]
        );
        assert_eq!(
            fields(&request(&[r.min() - 1.0], None)),
            ["oil_temperatures_c[0]"]
        );
    }

    #[test]
    fn axes_must_strictly_increase() {
        assert_eq!(
            fields(&request(&[40.0, 20.0], None)),
            ["oil_temperatures_c[1]"]
        );
        assert_eq!(
            fields(&request(&[20.0, 40.0, 40.0], None)),
            ["oil_temperatures_c[2]"]
        );
        assert_eq!(
            fields(&request(&[20.0], Some(&[2.0, 1.0]))),
            ["supply_flows_l_min[1]"]
        );
        let mut r = request(&[20.0], None);
        r.speeds_rpm = Some(vec![1000.0, 500.0]);
        assert_eq!(fields(&r), ["speeds_rpm[1]"]);
    }

    #[test]
    fn the_budget_is_checked_against_its_constant() {
        let mut r = request(&[20.0], None);
        // Exactly at the budget passes the budget check (the slices are then checked); one
        // temperature more is refused naming the last axis.
        r.speeds_rpm = Some((1..=1000).map(f64::from).collect());
        let per_temperature = 1000;
        let n = MAX_MAP_GRID_POINTS / per_temperature;
        r.oil_temperatures_c = (0..n).map(|i| i as f64 * 0.01).collect();
        assert!(r.budget_error(per_temperature).is_none());
        r.oil_temperatures_c.push(n as f64);
        let e = r.budget_error(per_temperature).unwrap();
        assert_eq!(e.field, "oil_temperatures_c");
        assert!(
            e.message.contains(&MAX_MAP_GRID_POINTS.to_string()),
            "{}",
            e.message
        );
        r.supply_flows_l_min = Some(vec![1.0]);
        assert_eq!(
            r.budget_error(per_temperature).unwrap().field,
            "supply_flows_l_min"
        );
    }
}
