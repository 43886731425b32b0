//! What `ffi` calls on an FMU instance, whatever model it is: the
//! [`Component`] trait. One library serves every FMU of this crate;
//! `fmi2Instantiate` reads `resources/fmu.json` and builds the instance its
//! `kind` names ([`instantiate`]):
//!
//! | kind | instance | model |
//! |---|---|---|
//! | `tissue` (default) | [`super::instance::Instance`] | the FEM tissue and its controller |
//! | `hinge` | [`super::hinge::HingeInstance`] | a rigid body on a hinge (`jaw.fmu`) |
//!
//! The shared glue stays in one place: `ffi` (pointers, panics, FMU state
//! boxes), the state machine, the logger, the [`Session`] (name, logger,
//! state, clock, and the model-independent logic) and the variable types.
//! The methods mirror the FMI functions. An instance writes its model's
//! part (the required methods: its session, time, values, stepping and FMU
//! states); the default methods do the rest through its [`Session`].

#![forbid(unsafe_code)]

use super::config::{kind_of, Kind, CONFIG_FILE};
use super::hinge::{HingeInstance, HingeSavedState};
use super::instance::Instance;
use super::logger::{LogSink, Logger};
use super::resources;
use super::saved_state::SavedState;
use super::session::{FmiResult, Session};
use super::state_machine::{Function, MachineState};
use super::types::{Status, StatusKind};
use super::variables::{Value, VarType};

/// A saved FMU state of either kind of instance.
#[derive(Clone, Debug, PartialEq)]
pub enum ComponentState {
    Tissue(Box<SavedState>),
    Hinge(HingeSavedState),
}

impl ComponentState {
    /// The serialised form (each kind has its own magic, version, model
    /// hash and checksum, see `saved_state`).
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
    // ----- what each model writes ---------------------------------------

    fn session(&self) -> &Session;
    fn session_mut(&mut self) -> &mut Session;
    /// Runs `body` if `f` is allowed in the current state; logs and applies
    /// the outcome of an error (through [`super::session::call`]).
    fn call(&mut self, f: Function, body: Body<'_>) -> Status;

    /// The model's time (s).
    fn time(&self) -> f64;
    /// Internal steps taken since the start.
    fn internal_steps(&self) -> u64;
    /// `fmi2SetupExperiment` after the checks: the model's clock to `start`.
    fn start_clock(&mut self, start: f64);
    /// The settings in force, for the log of `fmi2ExitInitializationMode`.
    fn settings_summary(&self) -> String;
    /// `fmi2Reset`: the model back to its start values (the session follows).
    fn reset_model(&mut self) -> FmiResult<()>;

    /// The values of variables of type `ty`, refusing any other.
    fn get_values(&self, vrs: &[u32], ty: VarType) -> FmiResult<Vec<Value>>;
    /// Sets variables (all of the values' type), all or none.
    fn set_values(&mut self, vrs: &[u32], values: Vec<Value>) -> FmiResult<Status>;
    /// There are no String variables: refuses any value reference.
    fn no_strings(&mut self, vrs: &[u32]) -> FmiResult<Status>;
    fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> FmiResult<Status>;

    fn do_step(&mut self, t: f64, step: f64) -> FmiResult<Status>;

    fn save(&self) -> ComponentState;
    fn restore(&mut self, s: &ComponentState) -> FmiResult<Status>;
    fn deserialize(&self, bytes: &[u8]) -> FmiResult<ComponentState>;

    // ----- shared (the session) -----------------------------------------

    /// The current state of the FMI state machine.
    fn machine_state(&self) -> MachineState {
        self.session().machine
    }
    /// After a panic inside a call: error state and a message.
    fn on_panic(&mut self, f: Function, message: &str) {
        self.session_mut().on_panic(f, message)
    }
    /// Logs an error found before the instance could act on it.
    fn log_error(&self, message: &str) {
        self.session().log_error(message)
    }
    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> FmiResult<Status> {
        self.session_mut().set_debug_logging(on, categories, true)
    }
    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> FmiResult<Status> {
        self.session_mut().setup_experiment(start, stop)?;
        self.start_clock(start);
        Ok(Status::Ok)
    }
    fn enter_initialization_mode(&mut self) -> FmiResult<Status> {
        self.session_mut().enter_initialization_mode();
        Ok(Status::Ok)
    }
    fn exit_initialization_mode(&mut self) -> FmiResult<Status> {
        let (t, summary) = (self.time(), self.settings_summary());
        self.session_mut().exit_initialization_mode(t, &summary);
        Ok(Status::Ok)
    }
    fn terminate(&mut self) -> FmiResult<Status> {
        let (t, steps) = (self.time(), self.internal_steps());
        self.session_mut().terminate(t, steps);
        Ok(Status::Ok)
    }
    fn reset(&mut self) -> FmiResult<Status> {
        self.reset_model()?;
        self.session_mut().reset();
        Ok(Status::Ok)
    }

    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> FmiResult<Status> {
        for (o, v) in out.iter_mut().zip(self.get_values(vrs, VarType::Real)?) {
            if let Value::Real(x) = v {
                *o = x;
            }
        }
        Ok(Status::Ok)
    }
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> FmiResult<Status> {
        for (o, v) in out.iter_mut().zip(self.get_values(vrs, VarType::Integer)?) {
            if let Value::Integer(x) = v {
                *o = x;
            }
        }
        Ok(Status::Ok)
    }
    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> FmiResult<Status> {
        for (o, v) in out.iter_mut().zip(self.get_values(vrs, VarType::Boolean)?) {
            if let Value::Boolean(x) = v {
                *o = x;
            }
        }
        Ok(Status::Ok)
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmiResult<Status> {
        self.set_values(vrs, values.iter().map(|&x| Value::Real(x)).collect())
    }
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> FmiResult<Status> {
        self.set_values(vrs, values.iter().map(|&x| Value::Integer(x)).collect())
    }
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> FmiResult<Status> {
        self.set_values(vrs, values.iter().map(|&x| Value::Boolean(x)).collect())
    }

    fn get_status(&mut self, kind: StatusKind) -> FmiResult<Status> {
        self.session().get_status(kind)
    }
    fn get_real_status(&mut self, kind: StatusKind) -> FmiResult<f64> {
        self.session().get_real_status(kind)
    }
    fn get_boolean_status(&mut self, kind: StatusKind) -> FmiResult<bool> {
        self.session().get_boolean_status(kind)
    }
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
        let text = resources::read_resource(&path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        kind_of(&text)
            .map_err(|e| format!("{} is not a valid FMU configuration: {e}", path.display()))
    });
    let logger = Logger::new(sink, logging_on);
    match kind {
        // a missing or unreadable fmu.json is reported by the tissue loader
        Ok(Kind::Tissue) | Err(_) => Instance::instantiate(name, guid, resource_location, logger)
            .map(|i| Box::new(i) as Box<dyn Component>),
        Ok(Kind::Hinge) => HingeInstance::instantiate(name, guid, resource_location, logger)
            .map(|i| Box::new(i) as Box<dyn Component>),
    }
}
