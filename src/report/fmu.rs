//! The drag FMU (MODEL.md §11) as a `.fmu` archive: modelDescription.xml written from the
//! table, the shared library compiled from `crates/fmu` by build.rs and embedded here, and
//! under `resources/` the table, the design it came from and its provenance.

mod model_description;
mod zip;

use serde::Serialize;
use wetclutch_fmu::fmi2::TABLE_RESOURCE;
use wetclutch_fmu::{fingerprint, DragTable, TableError};

pub use model_description::model_description;
use zip::stored_zip;

/// The FMU's binary for x86_64 Linux, built by build.rs from `crates/fmu`.
pub const DRAG_SO: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/wetclutch_drag.so"));

/// Where the binary sits in the archive (FMI 2.0 §2.3: `binaries/<platform>/<modelIdentifier>`).
pub const BINARY_PATH: &str = "binaries/linux64/wetclutch_drag.so";

/// Where a drag map's FMU came from, written to `resources/provenance.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FmuProvenance {
    /// The map job's id, when the map came from a job.
    pub job_id: Option<String>,
    pub service_version: String,
    pub model_version: String,
    /// The design the map was computed for, as JSON: `resources/design.json` verbatim.
    pub design_json: String,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FmuError {
    #[error("the drag table is invalid: {0}")]
    Table(#[from] TableError),
    #[error("provenance.design_json: {0}")]
    DesignJson(String),
    #[error("the FMU's files exceed what a zip without zip64 holds")]
    TooLarge,
}

/// `resources/provenance.json`: the provenance without the design (beside it, in design.json),
/// and the GUID and table file it belongs to.
#[derive(Serialize)]
struct ProvenanceFile<'a> {
    job_id: Option<&'a str>,
    service_version: &'a str,
    model_version: &'a str,
    fmu_guid: &'a str,
    table: &'a str,
    design: &'a str,
}

/// The `.fmu` archive of `table`: its files in a fixed order, so the same table and provenance
/// give the same bytes. Errors name what is wrong: an invalid table, a design that is not JSON.
pub fn drag_fmu(table: &DragTable, provenance: &FmuProvenance) -> Result<Vec<u8>, FmuError> {
    table.validate()?;
    serde_json::from_str::<serde_json::Value>(&provenance.design_json)
        .map_err(|e| FmuError::DesignJson(format!("is not JSON: {e}")))?;
    let resource = table.to_resource();
    let guid = fingerprint(&resource);
    let tool = format!("wetclutch {}", provenance.service_version);
    let description = model_description(table, &guid, &tool);
    let provenance_file = ProvenanceFile {
        job_id: provenance.job_id.as_deref(),
        service_version: &provenance.service_version,
        model_version: &provenance.model_version,
        fmu_guid: &guid,
        table: TABLE_RESOURCE,
        design: "design.json",
    };
    // Serializing a struct of strings cannot fail.
    let provenance_json = serde_json::to_string_pretty(&provenance_file).unwrap_or_default();
    let table_path = format!("resources/{TABLE_RESOURCE}");
    let files: [(&str, &[u8]); 5] = [
        ("modelDescription.xml", description.as_bytes()),
        (BINARY_PATH, DRAG_SO),
        (&table_path, resource.as_bytes()),
        ("resources/design.json", provenance.design_json.as_bytes()),
        ("resources/provenance.json", provenance_json.as_bytes()),
    ];
    stored_zip(&files).ok_or(FmuError::TooLarge)
}

#[cfg(test)]
mod tests {
    use std::ffi::{c_char, c_int, c_uint, c_void, CString};

    use wetclutch_fmu::fmi2::{Fmi2CallbackFunctions, FMI2_CO_SIMULATION, FMI2_OK};
    use wetclutch_fmu::variables::{
        DRAG_TORQUE, IN_CONTACT, OIL_TEMPERATURE, OUT_OF_RANGE, POWER_LOSS, SPEED,
    };

    use super::*;

    fn table(flows: Vec<f64>) -> DragTable {
        let n = 4 * 3 * flows.len().max(1);
        DragTable {
            speeds_rpm: vec![100.0, 900.0, 2500.0, 6000.0],
            temperatures_c: vec![20.0, 60.0, 100.0],
            flows_l_min: flows,
            torque_nm: (0..n).map(|k| 0.5 + (k as f64 * 0.7).sin().abs()).collect(),
            power_loss_w: (0..n).map(|k| 3.0 * k as f64).collect(),
            in_contact: (0..n).map(|k| k % 3 == 0).collect(),
        }
    }

    fn provenance() -> FmuProvenance {
        FmuProvenance {
            job_id: Some("0190-job".to_string()),
            service_version: "0.1.0".to_string(),
            model_version: "4".to_string(),
            design_json: r#"{"preset": "radial"}"#.to_string(),
        }
    }

    /// The FMI 2.0 functions a co-simulation importer resolves (FMI 2.0 §2.1 and §4.2).
    const FMI2_CS_FUNCTIONS: [&str; 34] = [
        "fmi2GetTypesPlatform",
        "fmi2GetVersion",
        "fmi2SetDebugLogging",
        "fmi2Instantiate",
        "fmi2FreeInstance",
        "fmi2SetupExperiment",
        "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode",
        "fmi2Terminate",
        "fmi2Reset",
        "fmi2GetReal",
        "fmi2GetInteger",
        "fmi2GetBoolean",
        "fmi2GetString",
        "fmi2SetReal",
        "fmi2SetInteger",
        "fmi2SetBoolean",
        "fmi2SetString",
        "fmi2GetFMUstate",
        "fmi2SetFMUstate",
        "fmi2FreeFMUstate",
        "fmi2SerializedFMUstateSize",
        "fmi2SerializeFMUstate",
        "fmi2DeSerializeFMUstate",
        "fmi2GetDirectionalDerivative",
        "fmi2SetRealInputDerivatives",
        "fmi2GetRealOutputDerivatives",
        "fmi2DoStep",
        "fmi2CancelStep",
        "fmi2GetStatus",
        "fmi2GetRealStatus",
        "fmi2GetIntegerStatus",
        "fmi2GetBooleanStatus",
        "fmi2GetStringStatus",
    ];

    type Instantiate = unsafe extern "C" fn(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const Fmi2CallbackFunctions,
        c_int,
        c_int,
    ) -> *mut c_void;
    type SetReal = unsafe extern "C" fn(*mut c_void, *const c_uint, usize, *const f64) -> c_int;
    type GetReal = unsafe extern "C" fn(*mut c_void, *const c_uint, usize, *mut f64) -> c_int;
    type GetBoolean = unsafe extern "C" fn(*mut c_void, *const c_uint, usize, *mut c_int) -> c_int;
    type FreeInstance = unsafe extern "C" fn(*mut c_void);

    /// The embedded shared library itself, loaded as a tool loads it, answers as the table.
    #[test]
    fn the_embedded_binary_exports_fmi2_and_evaluates_the_table() {
        let t = table(vec![]);
        let dir = tempfile::tempdir().unwrap();
        let so = dir.path().join("wetclutch_drag.so");
        std::fs::write(&so, DRAG_SO).unwrap();
        let resources = dir.path().join("resources");
        std::fs::create_dir(&resources).unwrap();
        std::fs::write(resources.join(TABLE_RESOURCE), t.to_resource()).unwrap();
        let uri = CString::new(format!("file://{}", resources.display())).unwrap();
        let guid = CString::new(fingerprint(&t.to_resource())).unwrap();
        let path = CString::new(so.to_str().unwrap()).unwrap();
        unsafe {
            let lib = libc::dlopen(path.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL);
            assert!(!lib.is_null(), "dlopen failed");
            let sym = |name: &str| {
                let n = CString::new(name).unwrap();
                let p = libc::dlsym(lib, n.as_ptr());
                assert!(!p.is_null(), "{name} is not exported");
                p
            };
            for name in FMI2_CS_FUNCTIONS {
                sym(name);
            }
            let instantiate =
                std::mem::transmute::<*mut c_void, Instantiate>(sym("fmi2Instantiate"));
            let set_real = std::mem::transmute::<*mut c_void, SetReal>(sym("fmi2SetReal"));
            let get_real = std::mem::transmute::<*mut c_void, GetReal>(sym("fmi2GetReal"));
            let get_boolean = std::mem::transmute::<*mut c_void, GetBoolean>(sym("fmi2GetBoolean"));
            let free = std::mem::transmute::<*mut c_void, FreeInstance>(sym("fmi2FreeInstance"));
            let callbacks = Fmi2CallbackFunctions {
                logger: None,
                allocate_memory: None,
                free_memory: None,
                step_finished: None,
                component_environment: std::ptr::null_mut(),
            };
            let c = instantiate(
                c"t".as_ptr(),
                FMI2_CO_SIMULATION,
                guid.as_ptr(),
                uri.as_ptr(),
                &callbacks,
                0,
                0,
            );
            assert!(!c.is_null());
            for (speed, temp) in [(50.0, 300.0), (-420.0, 340.0), (700.0, 380.0), (9.0, 200.0)] {
                let inputs = [speed, temp];
                assert_eq!(
                    set_real(c, [SPEED, OIL_TEMPERATURE].as_ptr(), 2, inputs.as_ptr()),
                    FMI2_OK
                );
                let mut reals = [0.0; 2];
                assert_eq!(
                    get_real(c, [DRAG_TORQUE, POWER_LOSS].as_ptr(), 2, reals.as_mut_ptr()),
                    FMI2_OK
                );
                let mut flags = [0; 2];
                assert_eq!(
                    get_boolean(
                        c,
                        [IN_CONTACT, OUT_OF_RANGE].as_ptr(),
                        2,
                        flags.as_mut_ptr()
                    ),
                    FMI2_OK
                );
                let e = t.evaluate(speed, temp, 0.0);
                assert_eq!(reals, [e.drag_torque_nm, e.power_loss_w]);
                assert_eq!(
                    flags,
                    [c_int::from(e.in_contact), c_int::from(e.out_of_range)]
                );
            }
            free(c);
            libc::dlclose(lib);
        }
    }

    #[test]
    fn the_model_description_declares_the_variables_of_section_11() {
        for flows in [vec![], vec![1.0, 2.5]] {
            let t = table(flows.clone());
            let guid = fingerprint(&t.to_resource());
            let xml = model_description(&t, &guid, "wetclutch test");
            let doc = roxmltree::Document::parse(&xml).unwrap();
            let root = doc.root_element();
            assert_eq!(root.attribute("fmiVersion"), Some("2.0"));
            assert_eq!(root.attribute("guid"), Some(guid.as_str()));
            let cs = root
                .children()
                .find(|n| n.has_tag_name("CoSimulation"))
                .unwrap();
            assert_eq!(cs.attribute("modelIdentifier"), Some("wetclutch_drag"));
            let vars: Vec<_> = root
                .descendants()
                .filter(|n| n.has_tag_name("ScalarVariable"))
                .map(|n| {
                    let ty = n.first_element_child().unwrap();
                    (
                        n.attribute("name").unwrap().to_string(),
                        n.attribute("causality").unwrap().to_string(),
                        ty.tag_name().name().to_string(),
                        ty.attribute("unit").map(str::to_string),
                        ty.attribute("start").map(|s| s.parse::<f64>().unwrap()),
                    )
                })
                .collect();
            let mut expected = vec![
                (
                    "speed",
                    "input",
                    "Real",
                    Some("rad/s"),
                    Some(100.0 * std::f64::consts::PI / 30.0),
                ),
                ("oil_temperature", "input", "Real", Some("K"), Some(293.15)),
            ];
            if !flows.is_empty() {
                expected.push((
                    "supply_flow",
                    "parameter",
                    "Real",
                    Some("m3/s"),
                    Some(1.0 / 60_000.0),
                ));
            }
            expected.extend([
                ("drag_torque", "output", "Real", Some("N.m"), None),
                ("power_loss", "output", "Real", Some("W"), None),
                ("in_contact", "output", "Boolean", None, None),
                ("out_of_range", "output", "Boolean", None, None),
            ]);
            let expected: Vec<_> = expected
                .into_iter()
                .map(|(n, c, ty, u, s)| {
                    (
                        n.to_string(),
                        c.to_string(),
                        ty.to_string(),
                        u.map(str::to_string),
                        s,
                    )
                })
                .collect();
            assert_eq!(vars, expected);
            // rpm = factor · rad/s: 1000 rpm back from its rad/s.
            let rpm = root
                .descendants()
                .find(|n| n.has_tag_name("DisplayUnit") && n.attribute("name") == Some("rpm"))
                .unwrap();
            let factor: f64 = rpm.attribute("factor").unwrap().parse().unwrap();
            assert!((factor * 1000.0 * std::f64::consts::PI / 30.0 - 1000.0).abs() < 1e-9);
            let outputs: Vec<_> = root
                .descendants()
                .filter(|n| n.has_tag_name("Outputs"))
                .flat_map(|n| n.children().filter(|c| c.has_tag_name("Unknown")))
                .map(|u| u.attribute("index").unwrap().parse::<usize>().unwrap())
                .collect();
            let first = if flows.is_empty() { 3 } else { 4 };
            assert_eq!(outputs, (first..first + 4).collect::<Vec<_>>());
        }
    }

    #[test]
    fn the_archive_holds_the_fmus_files_in_order() {
        let t = table(vec![1.5]);
        let zip = drag_fmu(&t, &provenance()).unwrap();
        assert_eq!(zip, drag_fmu(&t, &provenance()).unwrap(), "deterministic");
        assert_eq!(&zip[30..50], b"modelDescription.xml");
        let end = &zip[zip.len() - 22..];
        assert_eq!(&end[10..12], &5u16.to_le_bytes());
        let text = String::from_utf8_lossy(&zip);
        for name in [
            BINARY_PATH,
            "resources/drag_table.txt",
            "resources/design.json",
            "resources/provenance.json",
        ] {
            assert!(text.contains(name), "{name}");
        }
        assert!(text.contains(r#""job_id": "0190-job""#));
        assert!(text.contains(&t.to_resource()));
    }

    #[test]
    fn bad_input_is_an_error_naming_what_is_wrong() {
        let mut t = table(vec![]);
        t.temperatures_c[1] = 10.0;
        assert_eq!(
            drag_fmu(&t, &provenance()).unwrap_err().to_string(),
            "the drag table is invalid: temperatures_c[1]: must be greater than the value before it"
        );
        let mut p = provenance();
        p.design_json = "{oops".to_string();
        let e = drag_fmu(&table(vec![]), &p).unwrap_err().to_string();
        assert!(e.starts_with("provenance.design_json: is not JSON"), "{e}");
    }
}
