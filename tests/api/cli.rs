//! `wetclutch sweep`: exit codes, the CSV header, JSON output and named errors.

use std::process::Command;

use wetclutch::report::CSV_HEADER;

fn wetclutch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(args)
        .env_remove("WETCLUTCH_FORMAT")
        .env_remove("WETCLUTCH_PRESET")
        .env_remove("WETCLUTCH_DESIGN")
        .output()
        .expect("run wetclutch")
}

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> String {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn csv_sweep_prints_the_header_and_one_row_per_speed() {
    let out = wetclutch(&[
        "sweep",
        "--preset",
        "smooth",
        "--from-rpm",
        "100",
        "--to-rpm",
        "500",
        "--step-rpm",
        "200",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines[0], CSV_HEADER);
    assert_eq!(lines.len(), 4);
    let speeds: Vec<f64> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(speeds, [100.0, 300.0, 500.0]);
    for l in &lines[1..] {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells.len(), 19);
        assert!(cells[13] == "0" || cells[13] == "1");
        assert!(["none", "steady_whirl", "periodic_orbit", "simulated"].contains(&cells[18]));
    }
}

#[test]
fn json_sweep_of_a_design_file_has_points_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        &dir,
        "d.json",
        r#"{"model": {"radial_nodes": 51, "strips": 12, "revolutions": 10}}"#,
    );
    let out = wetclutch(&[
        "sweep",
        "--design",
        &f,
        "--from-rpm",
        "400",
        "--to-rpm",
        "800",
        "--step-rpm",
        "400",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["points"].as_array().unwrap().len(), 2);
    assert!(v["summary"]["peak_low_speed_torque_nm"].as_f64().unwrap() > 0.0);
    assert!(v["summary"].get("critical_rubbing_rpm").is_some());
}

#[test]
fn invalid_design_files_name_the_field_and_exit_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, field) in [
        (
            "radii.json",
            r#"{"geometry": {"inner_radius_mm": 100, "outer_radius_mm": 80}}"#,
            "geometry.outer_radius_mm",
        ),
        (
            "nodes.json",
            r#"{"model": {"radial_nodes": 2}}"#,
            "model.radial_nodes",
        ),
        (
            "unknown.json",
            r#"{"geometry": {"outer_radius": 80}}"#,
            "geometry.outer_radius",
        ),
        (
            "type.json",
            r#"{"oil": {"temperature_c": "hot"}}"#,
            "oil.temperature_c",
        ),
        ("syntax.json", r#"{"oil": "#, ""),
    ] {
        let f = write(&dir, name, text);
        let out = wetclutch(&["sweep", "--design", &f]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(out.stdout.is_empty(), "{name}: nothing on stdout");
        assert!(stderr.contains(field), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    let out = wetclutch(&["sweep", "--from-rpm", "500", "--to-rpm", "100"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--to-rpm"));
    let out = wetclutch(&["sweep", "--design", "/nonexistent/design.json"]);
    assert_eq!(out.status.code(), Some(2));
}
