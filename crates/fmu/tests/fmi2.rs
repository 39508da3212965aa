//! The FMI 2.0 C interface called as a tool calls it, through the rlib: instantiation from a
//! resources directory, the co-simulation calling sequence, the outputs equal to the table's,
//! and the refusals (wrong GUID, model exchange, missing table, unknown value references).

use std::ffi::{c_int, c_uint, c_void, CString};
use std::path::PathBuf;
use std::ptr::{null, null_mut};

use wetclutch_fmu::fmi2::*;
use wetclutch_fmu::variables::*;
use wetclutch_fmu::{celsius_to_k, fingerprint, l_min_to_m3_s, rpm_to_rad_s, DragTable};

fn table(flows: Vec<f64>) -> DragTable {
    let n = 3 * 2 * flows.len().max(1);
    DragTable {
        speeds_rpm: vec![200.0, 800.0, 2000.0],
        temperatures_c: vec![40.0, 80.0],
        flows_l_min: flows,
        torque_nm: (0..n).map(|k| 1.0 + k as f64 * 0.37).collect(),
        power_loss_w: (0..n).map(|k| 10.0 + (k * k) as f64).collect(),
        in_contact: (0..n).map(|k| k % 4 == 1).collect(),
    }
}

/// A fresh `resources/` directory holding the table; returns it and its `file:` URI.
fn resources(t: &DragTable, tag: &str) -> (PathBuf, CString) {
    let dir = std::env::temp_dir().join(format!(
        "wetclutch-fmi2-{}-{tag}/resources dir",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(TABLE_RESOURCE), t.to_resource()).unwrap();
    // The space is percent-encoded, as pathlib's as_uri writes it.
    let uri = format!("file://{}", dir.display()).replace(' ', "%20");
    (dir, CString::new(uri).unwrap())
}

fn callbacks() -> Fmi2CallbackFunctions {
    Fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: null_mut(),
    }
}

unsafe fn instantiate(t: &DragTable, tag: &str, kind: c_int, guid: &str) -> *mut c_void {
    let (_, uri) = resources(t, tag);
    let guid = CString::new(guid).unwrap();
    let f = callbacks();
    fmi2Instantiate(
        c"drag".as_ptr(),
        kind,
        guid.as_ptr(),
        uri.as_ptr(),
        &f,
        0,
        0,
    )
}

unsafe fn reals(c: *mut c_void, vrs: &[c_uint]) -> Vec<f64> {
    let mut v = vec![f64::NAN; vrs.len()];
    assert_eq!(
        fmi2GetReal(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()),
        FMI2_OK
    );
    v
}

unsafe fn booleans(c: *mut c_void, vrs: &[c_uint]) -> Vec<c_int> {
    let mut v = vec![-1; vrs.len()];
    assert_eq!(
        fmi2GetBoolean(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()),
        FMI2_OK
    );
    v
}

#[test]
fn a_co_simulation_run_gives_the_tables_outputs() {
    let t = table(vec![0.5, 3.0]);
    let guid = fingerprint(&t.to_resource());
    unsafe {
        let c = instantiate(&t, "run", FMI2_CO_SIMULATION, &guid);
        assert!(!c.is_null());
        // Start values: the grid's first corner.
        assert_eq!(
            reals(c, &[SPEED, OIL_TEMPERATURE, SUPPLY_FLOW]),
            [rpm_to_rad_s(200.0), celsius_to_k(40.0), l_min_to_m3_s(0.5)]
        );
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 1.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
        let flow = [l_min_to_m3_s(2.0)];
        assert_eq!(
            fmi2SetReal(c, [SUPPLY_FLOW].as_ptr(), 1, flow.as_ptr()),
            FMI2_OK
        );
        assert_eq!(fmi2ExitInitializationMode(c), FMI2_OK);
        let mut time = 0.0;
        for (speed, temp) in [(50.0, 320.0), (-150.0, 350.0), (400.0, 300.0), (0.0, 330.0)] {
            let inputs = [speed, temp];
            assert_eq!(
                fmi2SetReal(c, [SPEED, OIL_TEMPERATURE].as_ptr(), 2, inputs.as_ptr()),
                FMI2_OK
            );
            assert_eq!(fmi2DoStep(c, time, 0.1, 1), FMI2_OK);
            time += 0.1;
            let expected = t.evaluate(speed, temp, flow[0]);
            assert_eq!(
                reals(c, &[DRAG_TORQUE, POWER_LOSS, SPEED]),
                [expected.drag_torque_nm, expected.power_loss_w, speed]
            );
            assert_eq!(
                booleans(c, &[IN_CONTACT, OUT_OF_RANGE]),
                [
                    c_int::from(expected.in_contact),
                    c_int::from(expected.out_of_range)
                ]
            );
        }
        // The fixed parameter cannot change after initialization; outputs are not settable.
        assert_eq!(
            fmi2SetReal(c, [SUPPLY_FLOW].as_ptr(), 1, flow.as_ptr()),
            FMI2_ERROR
        );
        assert_eq!(
            fmi2SetReal(c, [DRAG_TORQUE].as_ptr(), 1, flow.as_ptr()),
            FMI2_ERROR
        );
        let mut v = [0.0];
        assert_eq!(fmi2GetReal(c, [99].as_ptr(), 1, v.as_mut_ptr()), FMI2_ERROR);
        let mut b = [0];
        assert_eq!(
            fmi2GetBoolean(c, [SPEED].as_ptr(), 1, b.as_mut_ptr()),
            FMI2_ERROR
        );
        assert_eq!(
            fmi2GetInteger(c, [0].as_ptr(), 1, b.as_mut_ptr()),
            FMI2_ERROR
        );
        assert_eq!(fmi2GetInteger(c, null(), 0, null_mut()), FMI2_OK);
        assert_eq!(fmi2DoStep(c, time, -1.0, 1), FMI2_ERROR);
        assert_eq!(fmi2GetFMUstate(c, null_mut()), FMI2_ERROR);
        // Reset returns to the start values and allows the parameter again.
        assert_eq!(fmi2Reset(c), FMI2_OK);
        assert_eq!(reals(c, &[SPEED])[0], rpm_to_rad_s(200.0));
        assert_eq!(
            fmi2SetReal(c, [SUPPLY_FLOW].as_ptr(), 1, flow.as_ptr()),
            FMI2_OK
        );
        assert_eq!(fmi2Terminate(c), FMI2_OK);
        fmi2FreeInstance(c);
    }
}

#[test]
fn without_a_flow_axis_there_is_no_supply_flow() {
    let t = table(vec![]);
    let guid = fingerprint(&t.to_resource());
    unsafe {
        let c = instantiate(&t, "noflow", FMI2_CO_SIMULATION, &guid);
        assert!(!c.is_null());
        let mut v = [0.0];
        assert_eq!(
            fmi2GetReal(c, [SUPPLY_FLOW].as_ptr(), 1, v.as_mut_ptr()),
            FMI2_ERROR
        );
        fmi2FreeInstance(c);
    }
    assert!(!variables(&t).iter().any(|v| v.name == "supply_flow"));
    assert!(variables(&table(vec![1.0]))
        .iter()
        .any(|v| v.name == "supply_flow"));
}

#[test]
fn instantiation_refuses_what_it_cannot_honour() {
    let t = table(vec![]);
    let guid = fingerprint(&t.to_resource());
    unsafe {
        assert!(instantiate(&t, "me", 0, &guid).is_null(), "model exchange");
        let other = fingerprint(&table(vec![1.0]).to_resource());
        assert!(
            instantiate(&t, "guid", FMI2_CO_SIMULATION, &other).is_null(),
            "wrong GUID"
        );
        let (dir, uri) = resources(&t, "missing");
        std::fs::remove_file(dir.join(TABLE_RESOURCE)).unwrap();
        let g = CString::new(guid.clone()).unwrap();
        let f = callbacks();
        let c = fmi2Instantiate(
            c"x".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            uri.as_ptr(),
            &f,
            0,
            0,
        );
        assert!(c.is_null(), "missing table");
        let c = fmi2Instantiate(
            c"x".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            c"http://x/".as_ptr(),
            &f,
            0,
            0,
        );
        assert!(c.is_null(), "not a file URI");
        assert_eq!(fmi2Terminate(null_mut()), FMI2_ERROR);
    }
}

#[test]
fn resource_locations_are_decoded() {
    assert_eq!(
        resource_dir("file:///a/b%20c/r").unwrap(),
        PathBuf::from("/a/b c/r")
    );
    assert_eq!(resource_dir("file:/a/r").unwrap(), PathBuf::from("/a/r"));
    assert_eq!(
        resource_dir("file://localhost/a/r").unwrap(),
        PathBuf::from("/a/r")
    );
    assert!(resource_dir("/a/r").is_none());
    assert!(resource_dir("file:///a%2").is_none());
}
