//! A drag map's results (docs/model.md §11): the JSON shape, the long-form CSV, the Modelica
//! table text and the FMU's table and unit.
//!
//! Slices are ordered temperature outer, flow inner (slice `k = i_t · n_f + i_f`, `n_f` = 1
//! without a flow axis) and a grid value's flat index is `k · n_s + i_s`.

use std::fmt::Write;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use wetclutch_fmu::DragTable;

use super::csv::write_row;
use super::fmu::{drag_fmu, FmuError, FmuProvenance};
use super::{PointRecord, SummaryRecord, SweepReport, CSV_HEADER};
use crate::schema::DesignSpec;

/// One (temperature, flow) slice: the inputs it was swept with and its sweep (§6), exactly as
/// a sweep of the design with those inputs reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MapSlice {
    /// The slice's oil temperature [°C].
    pub oil_temperature_c: f64,
    /// The supply flow used [L/min]: the axis value, or the design's own without a flow axis.
    pub supply_flow_l_min: f64,
    pub summary: SummaryRecord,
    /// One point per speed of the map, in its order.
    pub points: Vec<PointRecord>,
}

impl MapSlice {
    pub fn new(oil_temperature_c: f64, supply_flow_l_min: f64, sweep: SweepReport) -> Self {
        Self {
            oil_temperature_c,
            supply_flow_l_min,
            summary: sweep.summary,
            points: sweep.points,
        }
    }
}

/// A map's axes and slices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MapResult {
    /// Speeds [rpm], strictly increasing.
    pub speeds_rpm: Vec<f64>,
    /// Oil temperatures [°C], strictly increasing.
    pub oil_temperatures_c: Vec<f64>,
    /// Supply flows [L/min], strictly increasing; null without a flow axis.
    pub supply_flows_l_min: Option<Vec<f64>>,
    /// One per (temperature, flow), temperature outer, flow inner.
    pub slices: Vec<MapSlice>,
}

/// The map as the FMU's table (docs/model.md §11), in the flat order of the module doc: speeds
/// [rpm], temperatures [°C], flows [L/min] (empty without a flow axis), then per grid point the
/// total drag torque [N·m], the power loss [W] and the contact flag.
pub fn drag_table(map: &MapResult) -> DragTable {
    let points = || map.slices.iter().flat_map(|s| s.points.iter());
    DragTable {
        speeds_rpm: map.speeds_rpm.clone(),
        temperatures_c: map.oil_temperatures_c.clone(),
        flows_l_min: map.supply_flows_l_min.clone().unwrap_or_default(),
        torque_nm: points().map(|p| p.torque_total_nm).collect(),
        power_loss_w: points().map(|p| p.power_loss_w).collect(),
        in_contact: points().map(|p| p.contact != 0).collect(),
    }
}

/// The map's FMU (docs/model.md §11): its table, the design every slice swept and the
/// provenance (this service's version, the model's, the job).
pub fn map_fmu(
    map: &MapResult,
    design: &DesignSpec,
    job_id: Option<&str>,
) -> Result<Vec<u8>, FmuError> {
    let design_json = serde_json::to_string_pretty(design)
        .map_err(|e| FmuError::DesignJson(format!("cannot be written: {e}")))?;
    let provenance = FmuProvenance {
        job_id: job_id.map(str::to_owned),
        service_version: env!("CARGO_PKG_VERSION").to_string(),
        model_version: wetclutch_engine::MODEL_VERSION.to_string(),
        design_json,
    };
    drag_fmu(&drag_table(map), &provenance)
}

/// One quantity of a grid point, as a table holds it.
type PointValue = fn(&PointRecord) -> f64;

/// The long-form CSV's first two columns, before the sweep CSV's.
pub const MAP_CSV_PREFIX: &str = "oil_temperature_c,supply_flow_l_min";

/// The long-form CSV: one row per grid point (slice order, then speed order), the slice's
/// temperature and flow, then the sweep CSV's columns (units in every name). Numbers are the
/// shortest text that reads back as the same `f64`.
pub fn map_csv(map: &MapResult) -> String {
    let rows: usize = map.slices.iter().map(|s| s.points.len()).sum();
    let mut out = String::with_capacity(300 * (rows + 1));
    let _ = writeln!(out, "{MAP_CSV_PREFIX},{CSV_HEADER}");
    for s in &map.slices {
        for p in &s.points {
            let _ = write!(out, "{},{},", s.oil_temperature_c, s.supply_flow_l_min);
            write_row(&mut out, p);
            out.push('\n');
        }
    }
    out
}

/// The name of a Modelica table of `quantity` (`drag_torque_nm` or `power_loss_w`): the
/// quantity alone without a flow axis, else with `_flow<j>` for the j-th flow (1-based, as
/// Modelica counts).
pub fn modelica_table_name(quantity: &str, flow: Option<usize>) -> String {
    match flow {
        None => quantity.to_string(),
        Some(j) => format!("{quantity}_flow{}", j + 1),
    }
}

/// The Modelica table text file of docs/model.md §11, read by
/// `Modelica.Blocks.Tables.CombiTable2Ds` (`tableOnFile = true`, `fileName`, `tableName`) or,
/// for one temperature, `CombiTable1Ds`: the line `#1`, then per flow a `double NAME(rows,
/// cols)` block of the total drag torque [N·m] and one of the power loss [W] (names from
/// [`modelica_table_name`]). A 2-D table has the temperatures [°C] in its first row (after an
/// unused corner) and the speeds [rpm] in its first column; a 1-D table (one temperature) has
/// the speeds in its first column and the values in its second. Comment lines (`#`) say what
/// each table holds.
pub fn modelica_tables(map: &MapResult) -> String {
    let n_s = map.speeds_rpm.len();
    let n_t = map.oil_temperatures_c.len();
    let flows: Vec<Option<usize>> = match &map.supply_flows_l_min {
        None => vec![None],
        Some(f) => (0..f.len()).map(Some).collect(),
    };
    let n_f = flows.len();
    let mut out = String::from("#1\n");
    let _ = writeln!(
        out,
        "# wetclutch drag map (docs/model.md section 11): rows are speeds [rpm] (friction plates relative to steel plates){}",
        if n_t > 1 {
            ", columns oil temperatures [degC]"
        } else {
            ""
        }
    );
    let quantities: [(&str, &str, PointValue); 2] = [
        ("drag_torque_nm", "total drag torque [N.m]", |p| {
            p.torque_total_nm
        }),
        ("power_loss_w", "power loss [W]", |p| p.power_loss_w),
    ];
    for flow in &flows {
        let i_f = flow.unwrap_or(0);
        let flow_l_min = map
            .slices
            .get(i_f)
            .map_or(f64::NAN, |s| s.supply_flow_l_min);
        for (quantity, what, value) in quantities {
            let name = modelica_table_name(quantity, *flow);
            let at_temperature = if n_t == 1 {
                format!(" at {} degC", map.oil_temperatures_c[0])
            } else {
                String::new()
            };
            let _ = writeln!(
                out,
                "# {name}: {what}{at_temperature}, supply flow {flow_l_min} L/min"
            );
            let slice = |i_t: usize| &map.slices[i_t * n_f + i_f];
            if n_t == 1 {
                let _ = writeln!(out, "double {name}({n_s},2)");
                for (i_s, speed) in map.speeds_rpm.iter().enumerate() {
                    let _ = writeln!(out, "{speed} {}", value(&slice(0).points[i_s]));
                }
            } else {
                let _ = writeln!(out, "double {name}({},{})", n_s + 1, n_t + 1);
                out.push('0');
                for t in &map.oil_temperatures_c {
                    let _ = write!(out, " {t}");
                }
                out.push('\n');
                for (i_s, speed) in map.speeds_rpm.iter().enumerate() {
                    let _ = write!(out, "{speed}");
                    for i_t in 0..n_t {
                        let _ = write!(out, " {}", value(&slice(i_t).points[i_s]));
                    }
                    out.push('\n');
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::RubSolverCounts;

    fn point(speed: f64, torque: f64) -> PointRecord {
        PointRecord {
            torque_total_nm: torque,
            torque_viscous_nm: torque,
            power_loss_w: torque * speed,
            contact: u8::from(torque > 10.0),
            ..PointRecord::zero_at(speed)
        }
    }

    fn summary() -> SummaryRecord {
        SummaryRecord {
            peak_low_speed_torque_nm: 0.0,
            peak_low_speed_rpm: 0.0,
            critical_rubbing_rpm: None,
            sustained_rubbing_rpm: None,
            contact_bands: vec![],
            torque_at_max_speed_nm: 0.0,
            mean_power_loss_w: 0.0,
            contact_area_coefficient: 1.0,
            rub_solver_counts: RubSolverCounts::default(),
        }
    }

    /// Torque `100·i_t + 10·i_f + i_s` at (speed i_s, temperature i_t, flow i_f): every cell
    /// tells where it came from.
    fn map(n_t: usize, flows: Option<Vec<f64>>) -> MapResult {
        let speeds = vec![100.0, 200.0, 300.0];
        let n_f = flows.as_ref().map_or(1, Vec::len);
        let temperatures: Vec<f64> = (0..n_t).map(|i| 20.0 * (i + 1) as f64).collect();
        let mut slices = Vec::new();
        for (i_t, &t) in temperatures.iter().enumerate() {
            for i_f in 0..n_f {
                let q = flows.as_ref().map_or(1.5, |f| f[i_f]);
                let points = speeds
                    .iter()
                    .enumerate()
                    .map(|(i_s, &s)| point(s, (100 * i_t + 10 * i_f + i_s) as f64))
                    .collect();
                slices.push(MapSlice {
                    oil_temperature_c: t,
                    supply_flow_l_min: q,
                    summary: summary(),
                    points,
                });
            }
        }
        MapResult {
            speeds_rpm: speeds,
            oil_temperatures_c: temperatures,
            supply_flows_l_min: flows,
            slices,
        }
    }

    #[test]
    fn drag_table_is_in_the_flat_order() {
        let table = drag_table(&map(2, Some(vec![1.0, 2.0])));
        table.validate().unwrap();
        let (s, torque, power, contact) = (
            &table.speeds_rpm,
            &table.torque_nm,
            &table.power_loss_w,
            &table.in_contact,
        );
        assert_eq!(
            (s.len(), table.temperatures_c.len(), table.flows_l_min.len()),
            (3, 2, 2)
        );
        // Index (k · n_s) + i_s with k = i_t · n_f + i_f.
        for i_t in 0..2 {
            for i_f in 0..2 {
                for (i_s, speed) in s.iter().enumerate() {
                    let idx = (i_t * 2 + i_f) * 3 + i_s;
                    assert_eq!(torque[idx], (100 * i_t + 10 * i_f + i_s) as f64);
                    assert_eq!(power[idx], torque[idx] * speed);
                    assert_eq!(contact[idx], torque[idx] > 10.0);
                }
            }
        }
        assert!(drag_table(&map(1, None)).flows_l_min.is_empty());
    }

    #[test]
    fn a_two_dimensional_table_has_temperatures_across_and_speeds_down() {
        let text = modelica_tables(&map(2, Some(vec![1.0, 2.0])));
        let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(text.lines().next(), Some("#1"));
        assert_eq!(lines[0], "double drag_torque_nm_flow1(4,3)");
        assert_eq!(lines[1], "0 20 40");
        assert_eq!(lines[2], "100 0 100");
        assert_eq!(lines[4], "300 2 102");
        assert_eq!(lines[5], "double power_loss_w_flow1(4,3)");
        assert_eq!(lines[10], "double drag_torque_nm_flow2(4,3)");
        assert_eq!(lines[12], "100 10 110");
    }

    #[test]
    fn one_temperature_gives_one_dimensional_tables() {
        let text = modelica_tables(&map(1, None));
        let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(
            lines,
            [
                "double drag_torque_nm(3,2)",
                "100 0",
                "200 1",
                "300 2",
                "double power_loss_w(3,2)",
                "100 0",
                "200 200",
                "300 600"
            ]
        );
    }

    #[test]
    fn the_csv_has_one_row_per_grid_point() {
        let m = map(2, None);
        let csv = map_csv(&m);
        let mut lines = csv.lines();
        assert_eq!(
            lines.next().unwrap(),
            format!("{MAP_CSV_PREFIX},{CSV_HEADER}")
        );
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 6);
        assert!(rows[4].starts_with("40,1.5,200,101,"), "{}", rows[4]);
    }
}
