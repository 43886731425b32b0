//! What `ffi` calls on an FMU instance, whatever model it is: the
//! [`Component`] trait. One library serves every FMU of this crate;
//! `fmi2Instantiate` reads `resources/fmu.json` and builds the instance its
//! `kind` names ([`instantiate`]):
//!
//! | kind | instance | model |
//! |---|---|---|
//! | `tissue` (default) | [`super::instance::Instance`] | the FEM tissue and its controller |
//! | `hinge` | [`super::hinge_instance::HingeInstance`] | a rigid body on a hinge (`jaw.fmu`) |
//!
//! The shared glue stays in one place: `ffi` (pointers, panics, FMU state
//! boxes), the state machine, the logger, [`FmiError`] and the variable
//! types. The methods mirror the FMI functions; [`Component::call`] runs a
//! body after the state-machine check and applies the outcome of an error
//! (log, next state), as `Instance::call` does.

#![forbid(unsafe_code)]

use super::config::{kind_of, Kind, CONFIG_FILE};
use super::hinge_instance::{HingeInstance, HingeSavedState};
use super::instance::{FmiError, FmiResult, Instance};
use super::logger::{LogSink, Logger};
use super::resources;
use super::saved_state::SavedState;
use super::state_machine::{Function, MachineState};
use super::types::{Status, StatusKind};

/// A saved FMU state of either kind of instance.
#[derive(Clone, Debug, PartialEq)]
pub enum ComponentState {
    Tissue(SavedState),
    Hinge(HingeSavedState),
}

impl ComponentState {
    /// The serialised form (each kind has its own magic, version, model
    /// hash and checksum, see `saved_state` and `hinge_instance`).
    pub fn to_bytes(&self) -> Vec<u8> {
        match self {
            ComponentState::Tissue(s) => s.to_bytes(),
            ComponentState::Hinge(s) => s.to_bytes(),
        }
    }
}

/// A body run after the state-machine check.
pub type Body<'a> = &'a mut dyn FnMut(&mut dyn Component) -> FmiResult<Status>;

/// An FMU instance as `ffi` sees it.
pub trait Component: Send {
    /// The current state of the FMI state machine.
    fn machine_state(&self) -> MachineState;
    /// Runs `body` if `f` is allowed in the current state; logs and applies
    /// the outcome of an error.
    fn call(&mut self, f: Function, body: Body<'_>) -> Status;
    /// After a panic inside a call: error state and a message.
    fn on_panic(&mut self, f: Function, message: &str);
    /// Logs an error found before the instance could act on it.
    fn log_error(&self, message: &str);

    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> FmiResult<Status>;
    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> FmiResult<Status>;
    fn enter_initialization_mode(&mut self) -> FmiResult<Status>;
    fn exit_initialization_mode(&mut self) -> FmiResult<Status>;
    fn terminate(&mut self) -> FmiResult<Status>;
    fn reset(&mut self) -> FmiResult<Status>;

    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> FmiResult<Status>;
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> FmiResult<Status>;
    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> FmiResult<Status>;
    /// There are no String variables: refuses any value reference.
    fn no_strings(&mut self, vrs: &[u32]) -> FmiResult<Status>;
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmiResult<Status>;
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> FmiResult<Status>;
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> FmiResult<Status>;
    fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> FmiResult<Status>;

    fn do_step(&mut self, t: f64, step: f64) -> FmiResult<Status>;
    fn get_status(&mut self, kind: StatusKind) -> FmiResult<Status>;
    fn get_real_status(&mut self, kind: StatusKind) -> FmiResult<f64>;
    fn get_boolean_status(&mut self, kind: StatusKind) -> FmiResult<bool>;

    fn save(&self) -> ComponentState;
    fn restore(&mut self, s: &ComponentState) -> FmiResult<Status>;
    fn deserialize(&self, bytes: &[u8]) -> FmiResult<ComponentState>;
}

/// `fmi2Instantiate` after the pointer checks: the instance of the kind
/// `resources/fmu.json` names (GUID checked by the instance).
pub fn instantiate(
    name: &str,
    guid: &str,
    resource_location: &str,
    sink: Option<Box<dyn LogSink>>,
    logging_on: bool,
) -> Result<Box<dyn Component>, (String, Logger)> {
    let kind = resources::resource_dir(resource_location).and_then(|dir| {
        let path = dir.join(CONFIG_FILE);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        kind_of(&text).map_err(|e| {
            format!("{} is not a valid FMU configuration: {e}", path.display())
        })
    });
    match kind {
        // a missing or unreadable fmu.json is reported by the tissue loader
        Ok(Kind::Tissue) | Err(_) => {
            Instance::instantiate(name, guid, resource_location, sink, logging_on)
                .map(|i| Box::new(i) as Box<dyn Component>)
        }
        Ok(Kind::Hinge) => {
            HingeInstance::instantiate(name, guid, resource_location, sink, logging_on)
                .map(|i| Box::new(i) as Box<dyn Component>)
        }
    }
}

/// The tissue instance, by forwarding to its own methods.
impl Component for Instance {
    fn machine_state(&self) -> MachineState {
        Instance::state(self)
    }
    fn call(&mut self, f: Function, body: Body<'_>) -> Status {
        Instance::call(self, f, |i| body(i))
    }
    fn on_panic(&mut self, f: Function, message: &str) {
        Instance::on_panic(self, f, message)
    }
    fn log_error(&self, message: &str) {
        Instance::log_error(self, message)
    }
    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> FmiResult<Status> {
        Instance::set_debug_logging(self, on, categories)
    }
    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> FmiResult<Status> {
        Instance::setup_experiment(self, start, stop)
    }
    fn enter_initialization_mode(&mut self) -> FmiResult<Status> {
        Instance::enter_initialization_mode(self)
    }
    fn exit_initialization_mode(&mut self) -> FmiResult<Status> {
        Instance::exit_initialization_mode(self)
    }
    fn terminate(&mut self) -> FmiResult<Status> {
        Instance::terminate(self)
    }
    fn reset(&mut self) -> FmiResult<Status> {
        Instance::reset(self)
    }
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> FmiResult<Status> {
        Instance::get_real(self, vrs, out)
    }
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> FmiResult<Status> {
        Instance::get_integer(self, vrs, out)
    }
    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> FmiResult<Status> {
        Instance::get_boolean(self, vrs, out)
    }
    fn no_strings(&mut self, vrs: &[u32]) -> FmiResult<Status> {
        Instance::no_strings(self, vrs)
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmiResult<Status> {
        Instance::set_real(self, vrs, values)
    }
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> FmiResult<Status> {
        Instance::set_integer(self, vrs, values)
    }
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> FmiResult<Status> {
        Instance::set_boolean(self, vrs, values)
    }
    fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> FmiResult<Status> {
        Instance::set_real_input_derivatives(self, vrs, orders, values)
    }
    fn do_step(&mut self, t: f64, step: f64) -> FmiResult<Status> {
        Instance::do_step(self, t, step)
    }
    fn get_status(&mut self, kind: StatusKind) -> FmiResult<Status> {
        Instance::get_status(self, kind)
    }
    fn get_real_status(&mut self, kind: StatusKind) -> FmiResult<f64> {
        Instance::get_real_status(self, kind)
    }
    fn get_boolean_status(&mut self, kind: StatusKind) -> FmiResult<bool> {
        Instance::get_boolean_status(self, kind)
    }
    fn save(&self) -> ComponentState {
        ComponentState::Tissue(Instance::save(self))
    }
    fn restore(&mut self, s: &ComponentState) -> FmiResult<Status> {
        match s {
            ComponentState::Tissue(s) => Instance::restore(self, s),
            ComponentState::Hinge(_) => Err(FmiError::rejected(
                "the FMU state belongs to another model (a hinge FMU's state given to a tissue FMU)",
            )),
        }
    }
    fn deserialize(&self, bytes: &[u8]) -> FmiResult<ComponentState> {
        Instance::deserialize(self, bytes).map(ComponentState::Tissue)
    }
}
