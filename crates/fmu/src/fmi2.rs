//! The FMI 2.0 co-simulation C interface of the drag FMU, model identifier `wetclutch_drag`
//! (MODEL.md §11). An instance reads its table from `fmuResourceLocation` at instantiation and
//! refuses one whose fingerprint is not the GUID it was instantiated with. Outputs are algebraic
//! in the inputs (no states), so `fmi2DoStep` has nothing to integrate and every get evaluates
//! the table at the inputs last set. FMU states, directional derivatives and input derivatives are
//! not provided (modelDescription.xml says so) and answer `fmi2Error`.
//!
//! Model exchange is not offered: its Boolean outputs would change between events without event
//! indicators at every grid line, which the standard forbids.
//!
//! Every function is `unsafe` to call in the sense of the C standard it implements: the pointers
//! must be what FMI 2.0 says they are. None of them panics.

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::path::PathBuf;

use crate::resource::fingerprint;
use crate::table::DragTable;
use crate::variables::{
    start_values, DRAG_TORQUE, IN_CONTACT, OIL_TEMPERATURE, OUT_OF_RANGE, POWER_LOSS, SPEED,
    SUPPLY_FLOW,
};

/// The table's file under `resources/`.
pub const TABLE_RESOURCE: &str = "drag_table.txt";

pub type Fmi2Status = c_int;
pub const FMI2_OK: Fmi2Status = 0;
pub const FMI2_DISCARD: Fmi2Status = 2;
pub const FMI2_ERROR: Fmi2Status = 3;

/// `fmi2Type`: only co-simulation is offered.
pub const FMI2_CO_SIMULATION: c_int = 1;

pub type Fmi2Logger = Option<
    unsafe extern "C" fn(
        env: *mut c_void,
        instance_name: *const c_char,
        status: Fmi2Status,
        category: *const c_char,
        message: *const c_char,
        ...
    ),
>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    pub logger: Fmi2Logger,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    pub component_environment: *mut c_void,
}

/// One instance: its table and the inputs last set (speed [rad/s], oil temperature [K], supply
/// flow [m³/s]).
struct Instance {
    name: CString,
    table: DragTable,
    inputs: [f64; 3],
    initialized: bool,
    logger: Fmi2Logger,
    env: *mut c_void,
}

impl Instance {
    /// Reports an error through the environment's logger (category `logStatusError`).
    fn error(&self, message: &str) -> Fmi2Status {
        log(self.logger, self.env, &self.name, FMI2_ERROR, message);
        FMI2_ERROR
    }

    fn output(&self) -> crate::table::Output {
        self.table
            .evaluate(self.inputs[0], self.inputs[1], self.inputs[2])
    }

    /// The index in `inputs` of a settable Real, if `vr` is one.
    fn input_slot(&self, vr: c_uint) -> Option<usize> {
        match vr {
            SPEED => Some(0),
            OIL_TEMPERATURE => Some(1),
            SUPPLY_FLOW if !self.table.flows_l_min.is_empty() => Some(2),
            _ => None,
        }
    }
}

fn log(logger: Fmi2Logger, env: *mut c_void, name: &CStr, status: Fmi2Status, message: &str) {
    let Some(logger) = logger else { return };
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    // The message is a printf format: pass the text as the argument of "%s".
    unsafe {
        logger(
            env,
            name.as_ptr(),
            status,
            c"logStatusError".as_ptr(),
            c"%s".as_ptr(),
            text.as_ptr(),
        )
    };
}

/// The directory a `file:` URI names (`file:///a/b`, `file:/a/b`, `file://localhost/a/b`),
/// percent-decoded.
pub fn resource_dir(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let path = if let Some(after) = rest.strip_prefix("//") {
        // An authority: empty or `localhost`, then the absolute path.
        &after[after.find('/')?..]
    } else {
        rest
    };
    let bytes = path.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            decoded.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            decoded.push(bytes[i]);
            i += 1;
        }
    }
    Some(PathBuf::from(String::from_utf8(decoded).ok()?))
}

/// # Safety
/// `c` is null or a component from [`fmi2Instantiate`] not yet freed.
unsafe fn instance<'a>(c: *mut c_void) -> Option<&'a mut Instance> {
    (c as *mut Instance).as_mut()
}

/// # Safety
/// `p` is valid for `n` elements when `n > 0`.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

/// # Safety
/// `p` is valid for writing `n` elements when `n > 0`.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// No log categories: errors are always reported, nothing else is.
///
/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    _logging_on: c_int,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Fmi2Status {
    if instance(c).is_some() {
        FMI2_OK
    } else {
        FMI2_ERROR
    }
}

/// Reads `resources/drag_table.txt`, checks it against `fmu_guid`, and sets the inputs to their
/// start values. Null (after logging why) for model exchange, a missing or malformed table or
/// a GUID that is not the table's.
///
/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    fmu_guid: *const c_char,
    fmu_resource_location: *const c_char,
    functions: *const Fmi2CallbackFunctions,
    _visible: c_int,
    _logging_on: c_int,
) -> *mut c_void {
    let (logger, env) = match functions.as_ref() {
        Some(f) => (f.logger, f.component_environment),
        None => (None, std::ptr::null_mut()),
    };
    let name = if instance_name.is_null() {
        CString::default()
    } else {
        CStr::from_ptr(instance_name).to_owned()
    };
    let fail = |message: String| {
        log(logger, env, &name, FMI2_ERROR, &message);
        std::ptr::null_mut()
    };
    if fmu_type != FMI2_CO_SIMULATION {
        return fail("wetclutch_drag is a co-simulation FMU only".to_string());
    }
    let text = |p: *const c_char| (!p.is_null()).then(|| CStr::from_ptr(p).to_string_lossy());
    let Some(location) = text(fmu_resource_location) else {
        return fail("fmuResourceLocation is null".to_string());
    };
    let Some(dir) = resource_dir(&location) else {
        return fail(format!(
            "fmuResourceLocation `{location}` is not a file: URI"
        ));
    };
    let path = dir.join(TABLE_RESOURCE);
    let resource = match std::fs::read_to_string(&path) {
        Ok(r) => r,
        Err(e) => return fail(format!("cannot read {}: {e}", path.display())),
    };
    let guid = fingerprint(&resource);
    if text(fmu_guid).as_deref() != Some(guid.as_str()) {
        return fail(format!(
            "fmuGUID {:?} is not {guid}, the GUID of the table in {}",
            text(fmu_guid).unwrap_or_default(),
            path.display()
        ));
    }
    let table = match DragTable::from_resource(&resource) {
        Ok(t) => t,
        Err(e) => return fail(format!("{}: {e}", path.display())),
    };
    let inputs = start_values(&table);
    Box::into_raw(Box::new(Instance {
        name,
        table,
        inputs,
        initialized: false,
        logger,
        env,
    }))
    .cast()
}

/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if !c.is_null() {
        drop(Box::from_raw(c as *mut Instance));
    }
}

/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    _start_time: f64,
    _stop_time_defined: c_int,
    _stop_time: f64,
) -> Fmi2Status {
    if instance(c).is_some() {
        FMI2_OK
    } else {
        FMI2_ERROR
    }
}

/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Fmi2Status {
    if instance(c).is_some() {
        FMI2_OK
    } else {
        FMI2_ERROR
    }
}

/// After this, `supply_flow` (a fixed parameter) can no longer be set.
///
/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Fmi2Status {
    let Some(i) = instance(c) else {
        return FMI2_ERROR;
    };
    i.initialized = true;
    FMI2_OK
}

/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Fmi2Status {
    if instance(c).is_some() {
        FMI2_OK
    } else {
        FMI2_ERROR
    }
}

/// Back to the state right after instantiation: the start values.
///
/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Fmi2Status {
    let Some(i) = instance(c) else {
        return FMI2_ERROR;
    };
    i.inputs = start_values(&i.table);
    i.initialized = false;
    FMI2_OK
}

/// Inputs as last set, outputs evaluated at them.
///
/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *mut f64,
) -> Fmi2Status {
    let Some(i) = instance(c) else {
        return FMI2_ERROR;
    };
    let (Some(vr), Some(value)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
        return i.error("fmi2GetReal: null array");
    };
    let out = i.output();
    for (r, v) in vr.iter().zip(value.iter_mut()) {
        *v = match (*r, i.input_slot(*r)) {
            (_, Some(slot)) => i.inputs[slot],
            (DRAG_TORQUE, _) => out.drag_torque_nm,
            (POWER_LOSS, _) => out.power_loss_w,
            _ => return i.error(&format!("fmi2GetReal: no Real has value reference {r}")),
        };
    }
    FMI2_OK
}

/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *mut c_int,
) -> Fmi2Status {
    let Some(i) = instance(c) else {
        return FMI2_ERROR;
    };
    let (Some(vr), Some(value)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
        return i.error("fmi2GetBoolean: null array");
    };
    let out = i.output();
    for (r, v) in vr.iter().zip(value.iter_mut()) {
        *v = c_int::from(match *r {
            IN_CONTACT => out.in_contact,
            OUT_OF_RANGE => out.out_of_range,
            _ => {
                return i.error(&format!(
                    "fmi2GetBoolean: no Boolean has value reference {r}"
                ))
            }
        });
    }
    FMI2_OK
}

/// The inputs at any time; `supply_flow` only before the end of initialization.
///
/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *const f64,
) -> Fmi2Status {
    let Some(i) = instance(c) else {
        return FMI2_ERROR;
    };
    let (Some(vr), Some(value)) = (slice(vr, nvr), slice(value, nvr)) else {
        return i.error("fmi2SetReal: null array");
    };
    for (r, v) in vr.iter().zip(value) {
        match i.input_slot(*r) {
            Some(2) if i.initialized => {
                return i.error(
                    "fmi2SetReal: supply_flow is a fixed parameter, set before initialization",
                )
            }
            Some(slot) => i.inputs[slot] = *v,
            None => {
                return i.error(&format!(
                    "fmi2SetReal: value reference {r} is not an input or parameter"
                ))
            }
        }
    }
    FMI2_OK
}

/// No Integers, Strings or settable Booleans: any value reference is an error, none is fine.
macro_rules! no_variables_of_type {
    ($name:ident, $value:ty) => {
        /// # Safety
        /// As FMI 2.0 states.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: *mut c_void,
            _vr: *const c_uint,
            nvr: usize,
            _value: $value,
        ) -> Fmi2Status {
            match instance(c) {
                Some(_) if nvr == 0 => FMI2_OK,
                Some(i) => i.error(concat!(stringify!($name), ": the FMU has no such variable")),
                None => FMI2_ERROR,
            }
        }
    };
}

no_variables_of_type!(fmi2GetInteger, *mut c_int);
no_variables_of_type!(fmi2GetString, *mut *const c_char);
no_variables_of_type!(fmi2SetInteger, *const c_int);
no_variables_of_type!(fmi2SetBoolean, *const c_int);
no_variables_of_type!(fmi2SetString, *const *const c_char);

/// The outputs are algebraic in the inputs: a step has nothing to integrate.
///
/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    _current_communication_point: f64,
    communication_step_size: f64,
    _no_set_prior: c_int,
) -> Fmi2Status {
    let Some(i) = instance(c) else {
        return FMI2_ERROR;
    };
    if communication_step_size.is_nan() || communication_step_size < 0.0 {
        return i.error(&format!(
            "fmi2DoStep: communicationStepSize {communication_step_size} is not a duration"
        ));
    }
    FMI2_OK
}

/// A step never runs asynchronously, so there is none to cancel.
///
/// # Safety
/// As FMI 2.0 states.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> Fmi2Status {
    match instance(c) {
        Some(i) => i.error("fmi2CancelStep: steps are synchronous"),
        None => FMI2_ERROR,
    }
}

/// Functions whose capability modelDescription.xml declares absent.
macro_rules! not_provided {
    ($name:ident ( $($arg:ident : $ty:ty),* )) => {
        /// Not provided (see the capability flags in modelDescription.xml).
        ///
        /// # Safety
        /// As FMI 2.0 states.
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void, $($arg: $ty),*) -> Fmi2Status {
            $(let _ = $arg;)*
            match instance(c) {
                Some(i) => i.error(concat!(stringify!($name), " is not provided by this FMU")),
                None => FMI2_ERROR,
            }
        }
    };
}

not_provided!(fmi2GetFMUstate(state: *mut *mut c_void));
not_provided!(fmi2SetFMUstate(state: *mut c_void));
not_provided!(fmi2FreeFMUstate(state: *mut *mut c_void));
not_provided!(fmi2SerializedFMUstateSize(state: *mut c_void, size: *mut usize));
not_provided!(fmi2SerializeFMUstate(state: *mut c_void, bytes: *mut c_char, size: usize));
not_provided!(fmi2DeSerializeFMUstate(bytes: *const c_char, size: usize, state: *mut *mut c_void));
not_provided!(fmi2GetDirectionalDerivative(
    unknown: *const c_uint,
    n_unknown: usize,
    known: *const c_uint,
    n_known: usize,
    dv_known: *const f64,
    dv_unknown: *mut f64
));
not_provided!(fmi2SetRealInputDerivatives(
    vr: *const c_uint,
    nvr: usize,
    order: *const c_int,
    value: *const f64
));
not_provided!(fmi2GetRealOutputDerivatives(
    vr: *const c_uint,
    nvr: usize,
    order: *const c_int,
    value: *mut f64
));

/// Asynchronous-step status queries: steps are synchronous, so there is no status to give.
macro_rules! no_status {
    ($name:ident, $value:ty) => {
        /// Steps are synchronous: always `fmi2Discard`.
        ///
        /// # Safety
        /// As FMI 2.0 states.
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void, _kind: c_int, _value: $value) -> Fmi2Status {
            if instance(c).is_some() {
                FMI2_DISCARD
            } else {
                FMI2_ERROR
            }
        }
    };
}

no_status!(fmi2GetStatus, *mut Fmi2Status);
no_status!(fmi2GetRealStatus, *mut f64);
no_status!(fmi2GetIntegerStatus, *mut c_int);
no_status!(fmi2GetBooleanStatus, *mut c_int);
no_status!(fmi2GetStringStatus, *mut *const c_char);
