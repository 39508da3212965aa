//! The table's resource text reads back bit for bit, names what is malformed, and its
//! fingerprint (the FMU's GUID) changes with any value.

use wetclutch_fmu::{fingerprint, DragTable, TableError};

fn table() -> DragTable {
    DragTable {
        speeds_rpm: vec![100.0, 1e3 / 3.0, 2500.5],
        temperatures_c: vec![-10.0, 80.0],
        flows_l_min: vec![],
        torque_nm: vec![0.1, 1.0 / 7.0, 2.5e-12, 3.0, f64::MIN_POSITIVE, 1e300],
        power_loss_w: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        in_contact: vec![false, false, true, false, true, true],
    }
}

#[test]
fn the_resource_reads_back_bit_for_bit() {
    let t = table();
    let back = DragTable::from_resource(&t.to_resource()).unwrap();
    assert_eq!(back, t);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&back.torque_nm), bits(&t.torque_nm));
    let mut with_flow = t.clone();
    with_flow.flows_l_min = vec![1.5];
    assert_eq!(
        DragTable::from_resource(&with_flow.to_resource()).unwrap(),
        with_flow
    );
}

#[test]
fn a_malformed_resource_names_its_line_and_row() {
    let text = table().to_resource();
    let err = |s: &str| DragTable::from_resource(s).unwrap_err().to_string();
    assert_eq!(
        err("nonsense\n"),
        "line 1: expected `wetclutch-drag-table 1`"
    );
    assert_eq!(
        err(&text.replace("power_loss_w", "power")),
        "line 6: expected the row `power_loss_w`"
    );
    assert_eq!(
        err(&text.replace(" 2500.5", " fast")),
        "line 2: speeds_rpm: `fast` is not a number"
    );
    assert_eq!(
        err(&text.replace("in_contact 0", "in_contact 2")),
        "line 7: in_contact: `2` is neither 0 nor 1"
    );
    assert_eq!(
        err(&format!("{text}extra\n")),
        "line 8: unexpected text after the last row"
    );
    // A well-formed text of an invalid table is refused by validation.
    assert_eq!(
        DragTable::from_resource(&text.replace("torque_nm 0.1 ", "torque_nm ")).unwrap_err(),
        TableError::Size {
            field: "torque_nm",
            expected: 6,
            actual: 5
        }
    );
}

#[test]
fn the_fingerprint_is_a_guid_that_changes_with_any_value() {
    let t = table();
    let g = fingerprint(&t.to_resource());
    assert_eq!(g.len(), 38);
    assert!(g.starts_with('{') && g.ends_with('}'));
    assert_eq!(
        g.split('-').map(str::len).collect::<Vec<_>>(),
        [9, 4, 4, 4, 13]
    );
    assert_eq!(g, fingerprint(&t.to_resource()));
    let mut other = t.clone();
    other.power_loss_w[5] = 6.000000000000001;
    assert_ne!(g, fingerprint(&other.to_resource()));
    // FNV-1a 128 of the empty string is its offset basis (the published constant).
    assert_eq!(fingerprint(""), "{6c62272e-07bb-0142-62b8-21756295c58d}");
    // The published FNV-1a 128 test vector of "a".
    assert_eq!(fingerprint("a"), "{d228cb69-6f1a-8caf-7891-2b704e4a8964}");
}
