//! Writes synthetic drag maps for tests/fmu/check_fmu.py, until the `map` job kind serves real
//! ones: `cargo run --example synthetic_drag_map -- DIR` writes, for a map without a flow axis
//! and one with, `DIR/<name>.json` shaped like the `GET /v1/maps/{id}` body and
//! `DIR/<name>.fmu` packaged by `report::fmu::drag_fmu` from the same numbers.
//!
//! The values are a smooth closed form far from bilinear (so interpolation is tested between
//! grid points), with a contact band, on a non-uniform speed grid.

use serde_json::{json, Value};
use wetclutch::report::fmu::{drag_fmu, FmuProvenance};
use wetclutch_fmu::DragTable;

const SPEEDS_RPM: [f64; 9] = [
    100.0, 350.0, 700.0, 1200.0, 2000.0, 2600.0, 3500.0, 4700.0, 6000.0,
];
const TEMPS_C: [f64; 4] = [20.0, 40.0, 60.0, 100.0];

/// Drag torque [N·m] at (n [rpm], temperature [°C], flow [L/min]).
fn torque(n: f64, c: f64, l: f64) -> f64 {
    (0.2 + 8e-4 * n) * (-(c - 20.0) / 60.0).exp() * (1.0 + 0.3 * l.sqrt())
        + 0.8 * (n / 900.0).sin().powi(2)
}

fn contact(n: f64, c: f64) -> bool {
    (2600.0..=4700.0).contains(&n) && c < 80.0
}

/// The map as `GET /v1/maps/{id}` returns it, and the same numbers as a table.
fn map(flows: Option<&[f64]>) -> (Value, DragTable) {
    let flow_values: Vec<f64> = flows.map_or(vec![1.5], <[f64]>::to_vec);
    let mut table = DragTable {
        speeds_rpm: SPEEDS_RPM.to_vec(),
        temperatures_c: TEMPS_C.to_vec(),
        flows_l_min: flows.map_or(vec![], <[f64]>::to_vec),
        torque_nm: vec![],
        power_loss_w: vec![],
        in_contact: vec![],
    };
    let mut slices = vec![];
    for &c in &TEMPS_C {
        for &l in &flow_values {
            let points: Vec<Value> = SPEEDS_RPM
                .iter()
                .map(|&n| {
                    let t = torque(n, c, l);
                    let p = t * n * std::f64::consts::PI / 30.0;
                    table.torque_nm.push(t);
                    table.power_loss_w.push(p);
                    table.in_contact.push(contact(n, c));
                    json!({"speed_rpm": n, "torque_total_nm": t, "power_loss_w": p,
                           "contact": u8::from(contact(n, c))})
                })
                .collect();
            slices.push(json!({"oil_temperature_c": c, "supply_flow_l_min": l,
                               "summary": {}, "points": points}));
        }
    }
    let body = json!({
        "map_id": "synthetic",
        "speeds_rpm": SPEEDS_RPM,
        "oil_temperatures_c": TEMPS_C,
        "supply_flows_l_min": flows,
        "slices": slices,
    });
    (body, table)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .ok_or("usage: synthetic_drag_map DIR")?;
    let provenance = FmuProvenance {
        job_id: None,
        service_version: env!("CARGO_PKG_VERSION").to_string(),
        model_version: "synthetic".to_string(),
        design_json: r#"{"synthetic": true}"#.to_string(),
    };
    for (name, flows) in [("no_flow", None), ("flow", Some(&[0.5, 1.5, 4.0][..]))] {
        let (body, table) = map(flows);
        std::fs::write(
            format!("{dir}/{name}.json"),
            serde_json::to_string_pretty(&body)?,
        )?;
        std::fs::write(format!("{dir}/{name}.fmu"), drag_fmu(&table, &provenance)?)?;
        println!("{dir}/{name}.fmu {dir}/{name}.json");
    }
    Ok(())
}
