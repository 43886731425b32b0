//! The 34 exported FMI 2.0 co-simulation functions: the only code of the
//! crate with `extern "C"`, raw pointers and `unsafe`.
//!
//! Every function
//! - is wrapped in `catch_unwind`: a panic becomes fmi2Error, a log message
//!   and the error state, never an abort of the master's process;
//! - checks its pointers: a NULL `fmi2Component` returns fmi2Error (there
//!   is no logger to tell), any other NULL pointer where the standard
//!   allows none returns fmi2Error with a message; a component or FMU
//!   state pointer is a handle, never an address, looked up in
//!   [`super::registry`]: one that is not live (never made, or freed: a
//!   handle is never given out twice) is refused;
//! - turns the C arguments into slices and strings and calls the safe
//!   [`Component`] (a tissue [`super::instance::Instance`] or a hinge
//!   [`super::hinge::HingeInstance`], chosen at `fmi2Instantiate`
//!   by `resources/fmu.json`'s `kind`) through [`Component::call`] (state
//!   machine first).
//!
//! An instance is a registered `InstanceCell` (a mutex around the
//! `Box<dyn Component>`), an FMU state a registered `StateCell`; the
//! mutexes only serialise a master that calls one instance from several
//! threads at once (`fmi2FreeInstance` waits for such a call to end; a
//! master that frees an instance from its own logger callback during a
//! call on it would wait forever). Instances share nothing but the
//! registry's lock, held only to look a handle up.
//!
//! # Safety
//! The functions are `unsafe extern "C"`: the master must pass the pointers
//! the FMI 2.0 standard describes where the library cannot check them
//! (arrays of the announced lengths, strings with their terminating zero,
//! the callback functions). Components and FMU states are handles it
//! checks itself.

#![allow(unsafe_code)]
#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use super::component::{Component, ComponentState};
use super::logger::LogSink;
use super::registry::{self, Registry};
use super::session::{FmiError, FmiResult};
use super::state_machine::Function;
use super::types::*;
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Mutex};

/// An instance, behind its `fmi2Component`.
type InstanceCell = Mutex<Box<dyn Component>>;
/// An FMU state, behind its `fmi2FMUstate`.
type StateCell = Mutex<ComponentState>;

/// Every live instance and state of the process.
static LIVE: Mutex<Registry<InstanceCell, StateCell>> = Mutex::new(Registry::new());

fn live() -> std::sync::MutexGuard<'static, Registry<InstanceCell, StateCell>> {
    registry::lock(&LIVE)
}

/// The master's logger with its environment and our instance name.
struct CLogger {
    f: unsafe extern "C" fn(
        Fmi2ComponentEnvironment,
        Fmi2String,
        c_int,
        Fmi2String,
        Fmi2String,
        ...
    ),
    env: Fmi2ComponentEnvironment,
    name: CString,
}

// The environment pointer is the master's: we only hand it back to its logger.
unsafe impl Send for CLogger {}

fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).expect("no NUL left")
}

impl LogSink for CLogger {
    fn log(&self, status: Status, category: &str, message: &str) {
        let category = c_string(category);
        let message = c_string(message);
        unsafe {
            (self.f)(
                self.env,
                self.name.as_ptr(),
                status as c_int,
                category.as_ptr(),
                message.as_ptr(),
            )
        }
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".into()
    }
}

/// The instance behind a component pointer, locked, and the call through
/// the state machine, with panics caught.
unsafe fn with_instance(
    c: Fmi2Component,
    f: Function,
    body: impl FnOnce(&mut dyn Component) -> FmiResult<Status>,
) -> Status {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        // (NULL and pointers that are not live instances: not found)
        let Some(cell) = live().instance(c as usize) else {
            return Status::Error;
        };
        let mut guard = registry::lock(&cell);
        let inst: &mut dyn Component = &mut **guard;
        let mut body = Some(body);
        let mut once = |c: &mut dyn Component| match body.take() {
            Some(b) => b(c),
            None => Err(FmiError::failed("internal error: a call body ran twice")),
        };
        match catch_unwind(AssertUnwindSafe(|| inst.call(f, &mut once))) {
            Ok(s) => s,
            Err(payload) => {
                inst.on_panic(f, &panic_message(payload.as_ref()));
                Status::Error
            }
        }
    }));
    outcome.unwrap_or(Status::Error)
}

fn null(what: &str) -> FmiError {
    FmiError::rejected(format!("{what} is NULL"))
}

unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> FmiResult<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(FmiError::rejected(format!(
            "{what} is NULL but {n} values were announced"
        )));
    }
    if n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(FmiError::rejected(format!(
            "{what}: {n} values is an impossible length"
        )));
    }
    Ok(std::slice::from_raw_parts(p, n))
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> FmiResult<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(FmiError::rejected(format!(
            "{what} is NULL but {n} values were announced"
        )));
    }
    if n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(FmiError::rejected(format!(
            "{what}: {n} values is an impossible length"
        )));
    }
    Ok(std::slice::from_raw_parts_mut(p, n))
}

/// The live FMU state behind `s`.
fn saved(s: Fmi2FmuState) -> FmiResult<Arc<StateCell>> {
    if s.is_null() {
        return Err(null("the FMU state"));
    }
    live().state(s as usize).ok_or_else(not_a_state)
}

fn not_a_state() -> FmiError {
    FmiError::rejected("the pointer is not an FMU state of this FMU (or it was freed)")
}

/// Stores a state of the instance `owner` into `*out`: a new one when
/// `*out` is NULL, else in place.
unsafe fn put_state(
    owner: Fmi2Component,
    out: *mut Fmi2FmuState,
    state: ComponentState,
) -> FmiResult<()> {
    if (*out).is_null() {
        *out = live().add_state(owner as usize, Mutex::new(state)) as Fmi2FmuState;
    } else {
        // (written by `owner`, it now goes with `owner`)
        let adopted = live().adopt_state(*out as usize, owner as usize);
        let cell = adopted.ok_or_else(not_a_state)?;
        *registry::lock(&cell) = state;
    }
    Ok(())
}

fn status_kind(kind: c_int) -> FmiResult<StatusKind> {
    StatusKind::from_c(kind)
        .ok_or_else(|| FmiError::rejected(format!("{kind} is not an fmi2StatusKind")))
}

// ----- functions without an instance ------------------------------------

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    TYPES_PLATFORM.as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    FMI_VERSION.as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    fmu_resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let made = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // the struct is only valid during this call: copy what we keep
        let callbacks: Fmi2CallbackFunctions = *functions;
        let name = if instance_name.is_null() {
            None
        } else {
            Some(CStr::from_ptr(instance_name).to_string_lossy().into_owned())
        };
        let sink = callbacks.logger.map(|f| {
            Box::new(CLogger {
                f,
                env: callbacks.component_environment,
                name: c_string(name.as_deref().unwrap_or("")),
            }) as Box<dyn LogSink>
        });
        let logger = super::logger::Logger::new(sink, logging_on != FMI2_FALSE);
        let fail = |msg: String| -> Fmi2Component {
            logger.status(Status::Error, &format!("fmi2Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        let Some(name) = name else {
            return fail("instanceName is NULL".into());
        };
        if name.trim().is_empty() {
            return fail(format!(
                "instanceName {name:?} is empty: FMI 2.0 asks for at least one character that is not white space"
            ));
        }
        if fmu_type != FMI2_CO_SIMULATION {
            return fail(format!(
                "fmuType {fmu_type} is not fmi2CoSimulation ({FMI2_CO_SIMULATION}): this FMU supports co-simulation only"
            ));
        }
        if fmu_guid.is_null() {
            return fail("fmuGUID is NULL".into());
        }
        if fmu_resource_location.is_null() {
            return fail("fmuResourceLocation is NULL: this FMU needs its resources folder".into());
        }
        let guid = CStr::from_ptr(fmu_guid).to_string_lossy().into_owned();
        let location = CStr::from_ptr(fmu_resource_location)
            .to_string_lossy()
            .into_owned();
        let sink = callbacks.logger.map(|f| {
            Box::new(CLogger {
                f,
                env: callbacks.component_environment,
                name: c_string(&name),
            }) as Box<dyn LogSink>
        });
        match super::component::instantiate(&name, &guid, &location, sink, logging_on != FMI2_FALSE)
        {
            Ok(inst) => live().add_instance(Mutex::new(inst)) as Fmi2Component,
            Err((message, logger)) => {
                logger.status(Status::Error, &message);
                std::ptr::null_mut()
            }
        }
    }));
    made.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // (NULL, or not a live instance: nothing to free)
        let Some((instance, states)) = live().remove_instance(c as usize) else {
            return;
        };
        // a call still running on the instance in another thread (a
        // master error) ends before the instance goes, and with it the
        // master's logger callbacks; then the instance and the states its
        // master did not free are dropped, after the registry's lock
        drop(registry::lock(&instance));
        drop((instance, states));
    }));
}

// ----- life cycle --------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n_categories: usize,
    categories: *const Fmi2String,
) -> Status {
    with_instance(c, Function::SetDebugLogging, |inst| {
        let cats = slice(categories, n_categories, "categories[]")?;
        let mut names = Vec::with_capacity(cats.len());
        for (k, &p) in cats.iter().enumerate() {
            if p.is_null() {
                return Err(FmiError::rejected(format!("categories[{k}] is NULL")));
            }
            names.push(CStr::from_ptr(p).to_string_lossy().into_owned());
        }
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        inst.set_debug_logging(logging_on != FMI2_FALSE, &refs)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    _tolerance_defined: Fmi2Boolean,
    _tolerance: Fmi2Real,
    start_time: Fmi2Real,
    stop_time_defined: Fmi2Boolean,
    stop_time: Fmi2Real,
) -> Status {
    with_instance(c, Function::SetupExperiment, |inst| {
        inst.setup_experiment(
            start_time,
            (stop_time_defined != FMI2_FALSE).then_some(stop_time),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Status {
    with_instance(c, Function::EnterInitializationMode, |inst| {
        inst.enter_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Status {
    with_instance(c, Function::ExitInitializationMode, |inst| {
        inst.exit_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Status {
    with_instance(c, Function::Terminate, |inst| inst.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Status {
    with_instance(c, Function::Reset, |inst| inst.reset())
}

// ----- getters and setters ----------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Real,
) -> Status {
    with_instance(c, Function::GetReal, |inst| {
        let vr = slice(vr, nvr, "vr[]")?;
        let out = slice_mut(value, nvr, "value[]")?;
        inst.get_real(vr, out)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Integer,
) -> Status {
    with_instance(c, Function::GetInteger, |inst| {
        let vr = slice(vr, nvr, "vr[]")?;
        let out = slice_mut(value, nvr, "value[]")?;
        inst.get_integer(vr, out)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Status {
    with_instance(c, Function::GetBoolean, |inst| {
        let vr = slice(vr, nvr, "vr[]")?;
        let out = slice_mut(value, nvr, "value[]")?;
        let mut b = vec![false; nvr];
        let s = inst.get_boolean(vr, &mut b)?;
        for (o, x) in out.iter_mut().zip(b) {
            *o = if x { FMI2_TRUE } else { FMI2_FALSE };
        }
        Ok(s)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Status {
    with_instance(c, Function::GetString, |inst| {
        let vr = slice(vr, nvr, "vr[]")?;
        slice_mut(value, nvr, "value[]")?;
        inst.no_strings(vr)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Real,
) -> Status {
    with_instance(c, Function::SetReal, |inst| {
        let vr = slice(vr, nvr, "vr[]")?;
        let v = slice(value, nvr, "value[]")?;
        inst.set_real(vr, v)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Integer,
) -> Status {
    with_instance(c, Function::SetInteger, |inst| {
        let vr = slice(vr, nvr, "vr[]")?;
        let v = slice(value, nvr, "value[]")?;
        inst.set_integer(vr, v)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Status {
    with_instance(c, Function::SetBoolean, |inst| {
        let vr = slice(vr, nvr, "vr[]")?;
        let v = slice(value, nvr, "value[]")?;
        let b: Vec<bool> = v.iter().map(|&x| x != FMI2_FALSE).collect();
        inst.set_boolean(vr, &b)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Status {
    with_instance(c, Function::SetString, |inst| {
        let vr = slice(vr, nvr, "vr[]")?;
        slice(value, nvr, "value[]")?;
        inst.no_strings(vr)
    })
}

// ----- FMU state ---------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Status {
    with_instance(c, Function::GetFmuState, |inst| {
        if state.is_null() {
            return Err(null("FMUstate (the pointer to store the state in)"));
        }
        put_state(c, state, inst.save())?;
        Ok(Status::Ok)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Status {
    with_instance(c, Function::SetFmuState, |inst| {
        let s = saved(state)?;
        let s = registry::lock(&s);
        inst.restore(&s)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Status {
    with_instance(c, Function::FreeFmuState, |_| {
        if state.is_null() {
            return Err(null("FMUstate (the pointer to the state to free)"));
        }
        if (*state).is_null() {
            return Ok(Status::Ok);
        }
        let removed = live().remove_state(*state as usize);
        removed.ok_or_else(not_a_state)?;
        *state = std::ptr::null_mut();
        Ok(Status::Ok)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Status {
    with_instance(c, Function::SerializedFmuStateSize, |_| {
        let s = saved(state)?;
        if size.is_null() {
            return Err(null("size"));
        }
        *size = registry::lock(&s).to_bytes().len();
        Ok(Status::Ok)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FmuState,
    serialized_state: *mut Fmi2Byte,
    size: usize,
) -> Status {
    with_instance(c, Function::SerializeFmuState, |_| {
        let s = saved(state)?;
        let bytes = registry::lock(&s).to_bytes();
        if size < bytes.len() {
            return Err(FmiError::rejected(format!(
                "the buffer of {size} bytes is smaller than the {} bytes of the state (see fmi2SerializedFMUstateSize)",
                bytes.len()
            )));
        }
        let out = slice_mut(
            serialized_state as *mut u8,
            bytes.len(),
            "serializedState[]",
        )?;
        out.copy_from_slice(&bytes);
        Ok(Status::Ok)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    serialized_state: *const Fmi2Byte,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Status {
    with_instance(c, Function::DeSerializeFmuState, |inst| {
        if state.is_null() {
            return Err(null("FMUstate (the pointer to store the state in)"));
        }
        if serialized_state.is_null() {
            return Err(null("serializedState[]"));
        }
        let bytes = slice(serialized_state as *const u8, size, "serializedState[]")?;
        let s = inst.deserialize(bytes)?;
        put_state(c, state, s)?;
        Ok(Status::Ok)
    })
}

// ----- not supported -------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _v_unknown_ref: *const Fmi2ValueReference,
    _n_unknown: usize,
    _v_known_ref: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const Fmi2Real,
    _dv_unknown: *mut Fmi2Real,
) -> Status {
    with_instance(c, Function::GetDirectionalDerivative, |_| {
        Err(FmiError::rejected(
            "directional derivatives are not provided (providesDirectionalDerivative = false)",
        ))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const Fmi2Integer,
    _value: *mut Fmi2Real,
) -> Status {
    with_instance(c, Function::GetRealOutputDerivatives, |_| {
        Err(FmiError::rejected(
            "output derivatives are not provided (maxOutputDerivativeOrder = 0)",
        ))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Status {
    // never in stepInProgress: this FMU steps synchronously
    with_instance(c, Function::CancelStep, |_| {
        Err(FmiError::rejected(
            "there is no asynchronous step to cancel",
        ))
    })
}

// ----- co-simulation -----------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    order: *const Fmi2Integer,
    value: *const Fmi2Real,
) -> Status {
    with_instance(c, Function::SetRealInputDerivatives, |inst| {
        let vr = slice(vr, nvr, "vr[]")?;
        let order = slice(order, nvr, "order[]")?;
        let value = slice(value, nvr, "value[]")?;
        inst.set_real_input_derivatives(vr, order, value)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: Fmi2Real,
    communication_step_size: Fmi2Real,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Status {
    with_instance(c, Function::DoStep, |inst| {
        inst.do_step(current_communication_point, communication_step_size)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, kind: c_int, value: *mut c_int) -> Status {
    with_instance(c, Function::GetStatus, |inst| {
        let kind = status_kind(kind)?;
        if value.is_null() {
            return Err(null("value"));
        }
        inst.get_status(kind)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Real,
) -> Status {
    with_instance(c, Function::GetRealStatus, |inst| {
        let kind = status_kind(kind)?;
        if value.is_null() {
            return Err(null("value"));
        }
        *value = inst.get_real_status(kind)?;
        Ok(Status::Ok)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Integer,
) -> Status {
    with_instance(c, Function::GetIntegerStatus, |_| {
        let kind = status_kind(kind)?;
        if value.is_null() {
            return Err(null("value"));
        }
        Err(FmiError::discard(format!(
            "{} is not an Integer status",
            kind.name()
        )))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Status {
    with_instance(c, Function::GetBooleanStatus, |inst| {
        let kind = status_kind(kind)?;
        if value.is_null() {
            return Err(null("value"));
        }
        *value = if inst.get_boolean_status(kind)? {
            FMI2_TRUE
        } else {
            FMI2_FALSE
        };
        Ok(Status::Ok)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2String,
) -> Status {
    with_instance(c, Function::GetStringStatus, |_| {
        let kind = status_kind(kind)?;
        if value.is_null() {
            return Err(null("value"));
        }
        Err(FmiError::discard(format!(
            "{} is not available: this FMU steps synchronously",
            kind.name()
        )))
    })
}
