//! The FMI front end every kind of instance shares: the instance name, the
//! logger, the state machine's state and the experiment's clock (start,
//! stop and last successful time), with the logic that does not depend on
//! the model: [`call`] (state-machine check, error logging, the next state
//! of an error), panics, `fmi2SetDebugLogging`, the checks of
//! `fmi2SetupExperiment` and `fmi2DoStep`, the life-cycle transitions and
//! the `fmi2Get*Status` answers. The [`super::component::Component`]
//! trait's default methods use it, so an instance writes only its model.
//!
//! Errors come in three kinds ([`FmiError`]):
//! - *rejected* calls (wrong state, unknown value reference, wrong type, a
//!   NaN or infinite value, a NULL pointer, a bad argument): fmi2Error with
//!   a message, and **nothing changes**: the instance stays in its state
//!   and can be used with valid arguments;
//! - *discarded* steps (the step diverged or could not be completed):
//!   fmi2Discard, state stepFailed, the outputs and
//!   `fmi2GetRealStatus(fmi2LastSuccessfulTime)` show the last good state;
//!   restore a saved state or call fmi2Reset to go on;
//! - *failures* (an internal error or panic): fmi2Error and state error;
//!   fmi2Reset or fmi2SetFMUstate bring the instance back.

#![forbid(unsafe_code)]

use super::logger::{Category, Logger};
use super::state_machine::{Function, MachineState};
use super::types::{Status, StatusKind};

/// Why a call did not return fmi2OK.
#[derive(Clone, Debug, PartialEq)]
pub struct FmiError {
    pub status: Status,
    pub message: String,
    /// the state the instance goes to (`None`: unchanged)
    pub next: Option<MachineState>,
}

impl FmiError {
    /// Refused without any change.
    pub fn rejected(message: impl Into<String>) -> FmiError {
        FmiError {
            status: Status::Error,
            message: message.into(),
            next: None,
        }
    }

    /// Failed: the instance goes to the error state.
    pub fn failed(message: impl Into<String>) -> FmiError {
        FmiError {
            status: Status::Error,
            message: message.into(),
            next: Some(MachineState::Error),
        }
    }

    /// Not supported in this situation (e.g. a status kind): fmi2Discard, no change.
    pub fn discard(message: impl Into<String>) -> FmiError {
        FmiError {
            status: Status::Discard,
            message: message.into(),
            next: None,
        }
    }

    /// A step that was not completed: fmi2Discard, state stepFailed.
    pub fn step_failed(message: impl Into<String>) -> FmiError {
        FmiError {
            status: Status::Discard,
            message: message.into(),
            next: Some(MachineState::StepFailed),
        }
    }
}

pub type FmiResult<T> = Result<T, FmiError>;

/// Relative tolerance on communication points, × max(1 s, |t|): 1e-9
/// (masters pass step sizes as differences of times and count time in
/// their own sums, which drift from the FMU's by round-off).
pub const TIME_TOLERANCE: f64 = 1e-9;

/// The most a communication point may be off, as a fraction of the step:
/// 1e-3. It caps [`TIME_TOLERANCE`], which alone grows with t (at t =
/// 1e7 s it would pass a point 10 ms off, a whole step skipped in
/// silence), and stays far above round-off where a step is resolved at
/// all (at t = 1e7 s, 10 ms steps: 1e-5 s, 5000 units of the last place).
pub const STEP_TOLERANCE: f64 = 1e-3;

/// Two times equal within [`TIME_TOLERANCE`], at most [`STEP_TOLERANCE`]
/// of `step` (s) apart.
pub fn close(a: f64, b: f64, step: f64) -> bool {
    let relative = TIME_TOLERANCE * 1f64.max(a.abs()).max(b.abs());
    (a - b).abs() <= relative.min(STEP_TOLERANCE * step)
}

/// What of a [`Session`] an FMU state saves and restores.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    pub machine: MachineState,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub last_successful_time: f64,
}

/// The model-independent part of an instance.
pub struct Session {
    pub name: String,
    pub logger: Logger,
    pub machine: MachineState,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub last_successful_time: f64,
}

/// Runs `body` if `f` is allowed in the current state; logs and applies
/// the outcome of an error (its message prefixed with the function's name,
/// the state it names).
pub fn call<C: ?Sized>(
    c: &mut C,
    session: fn(&mut C) -> &mut Session,
    f: Function,
    body: impl FnOnce(&mut C) -> FmiResult<Status>,
) -> Status {
    {
        let s = session(c);
        if let Err(m) = f.check(s.machine) {
            s.logger.status(Status::Error, &m);
            return Status::Error;
        }
    }
    match body(c) {
        Ok(s) => s,
        Err(e) => {
            let s = session(c);
            s.logger
                .status(e.status, &format!("{}: {}", f.name(), e.message));
            if let Some(next) = e.next {
                s.machine = next;
            }
            e.status
        }
    }
}

impl Session {
    /// A new instance's session: state instantiated, no experiment yet.
    pub fn new(name: &str, logger: Logger) -> Session {
        Session {
            name: name.to_string(),
            logger,
            machine: MachineState::Instantiated,
            start_time: 0.0,
            stop_time: None,
            last_successful_time: 0.0,
        }
    }

    /// Logs an event (category `logEvents`).
    pub fn event(&self, message: &str) {
        self.logger.log(Status::Ok, Category::Events, message);
    }

    /// After a panic inside a call: error state and a message.
    pub fn on_panic(&mut self, f: Function, message: &str) {
        self.machine = MachineState::Error;
        self.logger.status(
            Status::Error,
            &format!(
                "{}: internal error (panic: {message}); the instance is in the error state: call fmi2Reset or restore a saved FMU state",
                f.name()
            ),
        );
    }

    /// Logs an error that happened before the instance could be reached
    /// (e.g. a NULL argument found by `ffi`).
    pub fn log_error(&self, message: &str) {
        self.logger.status(Status::Error, message);
    }

    /// `fmi2SetDebugLogging`; unknown categories are a warning (which lists
    /// the known ones when `list_known`).
    pub fn set_debug_logging(
        &mut self,
        on: bool,
        categories: &[&str],
        list_known: bool,
    ) -> FmiResult<Status> {
        let unknown = self.logger.set_debug_logging(on, categories);
        if unknown.is_empty() {
            return Ok(Status::Ok);
        }
        let mut msg = format!(
            "fmi2SetDebugLogging: unknown log categories ignored: {}",
            unknown.join(", ")
        );
        if list_known {
            msg.push_str(&format!(
                " (known: {}, {})",
                Category::ALL
                    .iter()
                    .map(|c| c.name())
                    .collect::<Vec<_>>()
                    .join(", "),
                Category::ALL_NAME
            ));
        }
        self.logger.status(Status::Warning, &msg);
        Ok(Status::Warning)
    }

    /// `fmi2SetupExperiment`'s checks and the clock; the instance sets its
    /// model's time to `start`.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> FmiResult<()> {
        if !start.is_finite() {
            return Err(FmiError::rejected(format!(
                "startTime {start} is not finite"
            )));
        }
        if let Some(s) = stop {
            if !(s.is_finite() && s >= start) {
                return Err(FmiError::rejected(format!(
                    "stopTime {s} is not finite or before startTime {start}"
                )));
            }
        }
        self.start_time = start;
        self.stop_time = stop;
        self.last_successful_time = start;
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self) {
        self.machine = MachineState::InitializationMode;
        self.event("entered initialization mode");
    }

    /// At the model's time `t`; `summary` names the settings in force.
    pub fn exit_initialization_mode(&mut self, t: f64, summary: &str) {
        self.machine = MachineState::StepComplete;
        self.last_successful_time = t;
        self.event(&format!(
            "exited initialization mode at t = {t} s: {summary}"
        ));
    }

    pub fn terminate(&mut self, t: f64, steps: u64) {
        self.machine = MachineState::Terminated;
        self.event(&format!(
            "terminated at t = {t} s after {steps} internal steps"
        ));
    }

    /// After the model went back to its start values.
    pub fn reset(&mut self) {
        self.start_time = 0.0;
        self.stop_time = None;
        self.last_successful_time = 0.0;
        self.machine = MachineState::Instantiated;
        self.event("reset: back to the instantiated state with the start values");
    }

    /// `fmi2DoStep`'s checks: finite arguments, a positive step that moves
    /// the clock at `now`, `t` the model's time `now` ([`close`]), the
    /// step's end not beyond the stop time.
    pub fn check_step(&self, t: f64, step: f64, now: f64) -> FmiResult<()> {
        if !(t.is_finite() && step.is_finite() && step > 0.0) {
            return Err(FmiError::rejected(format!(
                "currentCommunicationPoint = {t} s and communicationStepSize = {step} s: both must be finite and the step positive"
            )));
        }
        if !close(t, now, step) {
            return Err(FmiError::rejected(format!(
                "currentCommunicationPoint {t} s is not the FMU's time {now} s (a master that wants to go back restores a saved FMU state)"
            )));
        }
        // the clock must move (at 1e17 s a 10 ms step left it where it was
        // while the tissue moved on)
        if now + step == now {
            return Err(FmiError::rejected(format!(
                "communicationStepSize {step} s is below the resolution of the time {now} s: the clock would not advance"
            )));
        }
        if let Some(stop) = self.stop_time {
            if !(t + step <= stop || close(t + step, stop, step)) {
                return Err(FmiError::rejected(format!(
                    "the step to {} s goes beyond the stopTime {stop} s",
                    t + step
                )));
            }
        }
        Ok(())
    }

    pub fn get_status(&self, kind: StatusKind) -> FmiResult<Status> {
        Err(FmiError::discard(format!(
            "{} is not available: this FMU steps synchronously (fmi2GetStatus)",
            kind.name()
        )))
    }

    pub fn get_real_status(&self, kind: StatusKind) -> FmiResult<f64> {
        match kind {
            StatusKind::LastSuccessfulTime => Ok(self.last_successful_time),
            k => Err(FmiError::discard(format!(
                "{} is not a Real status",
                k.name()
            ))),
        }
    }

    pub fn get_boolean_status(&self, kind: StatusKind) -> FmiResult<bool> {
        match kind {
            StatusKind::Terminated => Ok(false),
            k => Err(FmiError::discard(format!(
                "{} is not a Boolean status",
                k.name()
            ))),
        }
    }

    /// What an FMU state keeps of the session.
    pub fn clock(&self) -> Clock {
        Clock {
            machine: self.machine,
            start_time: self.start_time,
            stop_time: self.stop_time,
            last_successful_time: self.last_successful_time,
        }
    }

    /// Back to a saved clock, the model already restored (its time `t`).
    pub fn restore(&mut self, c: &Clock, t: f64) {
        self.start_time = c.start_time;
        self.stop_time = c.stop_time;
        self.last_successful_time = c.last_successful_time;
        self.machine = c.machine;
        self.event(&format!(
            "FMU state restored: t = {t} s, state {}",
            self.machine.name()
        ));
    }
}
