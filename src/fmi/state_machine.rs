//! The FMI 2.0 co-simulation state machine (standard §4.2.4, "State Machine
//! of Calling Sequence from Master to Slave").
//!
//! Every function has a mask of the states it may be called in; a call in
//! another state is refused with fmi2Error and a message that names the
//! state and the states that would have been allowed. A refused call
//! changes nothing (the instance stays in its state).
//!
//! | function | allowed in |
//! |---|---|
//! | GetTypesPlatform, GetVersion | every state |
//! | SetDebugLogging | all but startAndEnd, fatal |
//! | Instantiate | startAndEnd |
//! | FreeInstance, Reset, Get/Set/FreeFMUstate, (De)Serialize… | instantiated, initializationMode, stepComplete, stepFailed, stepCanceled, terminated, error |
//! | SetupExperiment, EnterInitializationMode | instantiated |
//! | ExitInitializationMode | initializationMode |
//! | Terminate | stepComplete, stepFailed |
//! | GetReal/Integer/Boolean/String, GetDirectionalDerivative | initializationMode, stepComplete, stepFailed, stepCanceled, terminated, error |
//! | SetReal/Integer/Boolean/String | instantiated, initializationMode, stepComplete |
//! | SetRealInputDerivatives | instantiated, initializationMode, stepComplete |
//! | GetRealOutputDerivatives | stepComplete, stepFailed, stepCanceled, terminated, error |
//! | DoStep | stepComplete |
//! | CancelStep | stepInProgress |
//! | GetStatus, Get{Real,Integer,Boolean,String}Status | stepComplete, stepInProgress, stepFailed, terminated |
//!
//! Which *variables* may be set in which state (parameters only before or
//! during initialisation unless tunable, never outputs) is checked by the
//! instance against the variable table.

#![forbid(unsafe_code)]

/// A state of the machine. This FMU steps synchronously, so
/// `StepInProgress` and `StepCanceled` are never entered; they exist for the
/// masks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum MachineState {
    StartAndEnd = 1 << 0,
    Instantiated = 1 << 1,
    InitializationMode = 1 << 2,
    StepComplete = 1 << 3,
    StepInProgress = 1 << 4,
    StepFailed = 1 << 5,
    StepCanceled = 1 << 6,
    Terminated = 1 << 7,
    Error = 1 << 8,
    Fatal = 1 << 9,
}

impl MachineState {
    pub const ALL: [MachineState; 10] = [
        MachineState::StartAndEnd,
        MachineState::Instantiated,
        MachineState::InitializationMode,
        MachineState::StepComplete,
        MachineState::StepInProgress,
        MachineState::StepFailed,
        MachineState::StepCanceled,
        MachineState::Terminated,
        MachineState::Error,
        MachineState::Fatal,
    ];

    /// The name the standard's state diagram uses.
    pub fn name(self) -> &'static str {
        match self {
            MachineState::StartAndEnd => "startAndEnd",
            MachineState::Instantiated => "instantiated",
            MachineState::InitializationMode => "initializationMode",
            MachineState::StepComplete => "stepComplete",
            MachineState::StepInProgress => "stepInProgress",
            MachineState::StepFailed => "stepFailed",
            MachineState::StepCanceled => "stepCanceled",
            MachineState::Terminated => "terminated",
            MachineState::Error => "error",
            MachineState::Fatal => "fatal",
        }
    }

    /// A stable code for saved states.
    pub fn code(self) -> u32 {
        self as u32
    }

    pub fn from_code(code: u32) -> Option<MachineState> {
        MachineState::ALL.into_iter().find(|s| s.code() == code)
    }
}

/// A set of states.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mask(u32);

impl Mask {
    pub const fn of(states: &[MachineState]) -> Mask {
        let mut bits = 0;
        let mut i = 0;
        while i < states.len() {
            bits |= states[i] as u32;
            i += 1;
        }
        Mask(bits)
    }

    pub fn contains(self, s: MachineState) -> bool {
        self.0 & s as u32 != 0
    }

    /// The states of the mask, in the standard's order.
    pub fn states(self) -> impl Iterator<Item = MachineState> {
        MachineState::ALL
            .into_iter()
            .filter(move |&s| self.contains(s))
    }
}

use MachineState as S;

const EVERY: Mask = Mask::of(&MachineState::ALL);
const NOT_START_FATAL: Mask = Mask::of(&[
    S::Instantiated,
    S::InitializationMode,
    S::StepComplete,
    S::StepInProgress,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
]);
const LIVE: Mask = Mask::of(&[
    S::Instantiated,
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
]);
const READABLE: Mask = Mask::of(&[
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
]);
const SETTABLE: Mask = Mask::of(&[S::Instantiated, S::InitializationMode, S::StepComplete]);
const STATUS: Mask = Mask::of(&[
    S::StepComplete,
    S::StepInProgress,
    S::StepFailed,
    S::Terminated,
]);

/// The 34 functions of FMI 2.0 for co-simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Function {
    GetTypesPlatform,
    GetVersion,
    SetDebugLogging,
    Instantiate,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeSerializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Function {
    pub const ALL: [Function; 34] = [
        Function::GetTypesPlatform,
        Function::GetVersion,
        Function::SetDebugLogging,
        Function::Instantiate,
        Function::FreeInstance,
        Function::SetupExperiment,
        Function::EnterInitializationMode,
        Function::ExitInitializationMode,
        Function::Terminate,
        Function::Reset,
        Function::GetReal,
        Function::GetInteger,
        Function::GetBoolean,
        Function::GetString,
        Function::SetReal,
        Function::SetInteger,
        Function::SetBoolean,
        Function::SetString,
        Function::GetFmuState,
        Function::SetFmuState,
        Function::FreeFmuState,
        Function::SerializedFmuStateSize,
        Function::SerializeFmuState,
        Function::DeSerializeFmuState,
        Function::GetDirectionalDerivative,
        Function::SetRealInputDerivatives,
        Function::GetRealOutputDerivatives,
        Function::DoStep,
        Function::CancelStep,
        Function::GetStatus,
        Function::GetRealStatus,
        Function::GetIntegerStatus,
        Function::GetBooleanStatus,
        Function::GetStringStatus,
    ];

    /// The exported C symbol.
    pub fn name(self) -> &'static str {
        match self {
            Function::GetTypesPlatform => "fmi2GetTypesPlatform",
            Function::GetVersion => "fmi2GetVersion",
            Function::SetDebugLogging => "fmi2SetDebugLogging",
            Function::Instantiate => "fmi2Instantiate",
            Function::FreeInstance => "fmi2FreeInstance",
            Function::SetupExperiment => "fmi2SetupExperiment",
            Function::EnterInitializationMode => "fmi2EnterInitializationMode",
            Function::ExitInitializationMode => "fmi2ExitInitializationMode",
            Function::Terminate => "fmi2Terminate",
            Function::Reset => "fmi2Reset",
            Function::GetReal => "fmi2GetReal",
            Function::GetInteger => "fmi2GetInteger",
            Function::GetBoolean => "fmi2GetBoolean",
            Function::GetString => "fmi2GetString",
            Function::SetReal => "fmi2SetReal",
            Function::SetInteger => "fmi2SetInteger",
            Function::SetBoolean => "fmi2SetBoolean",
            Function::SetString => "fmi2SetString",
            Function::GetFmuState => "fmi2GetFMUstate",
            Function::SetFmuState => "fmi2SetFMUstate",
            Function::FreeFmuState => "fmi2FreeFMUstate",
            Function::SerializedFmuStateSize => "fmi2SerializedFMUstateSize",
            Function::SerializeFmuState => "fmi2SerializeFMUstate",
            Function::DeSerializeFmuState => "fmi2DeSerializeFMUstate",
            Function::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Function::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Function::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Function::DoStep => "fmi2DoStep",
            Function::CancelStep => "fmi2CancelStep",
            Function::GetStatus => "fmi2GetStatus",
            Function::GetRealStatus => "fmi2GetRealStatus",
            Function::GetIntegerStatus => "fmi2GetIntegerStatus",
            Function::GetBooleanStatus => "fmi2GetBooleanStatus",
            Function::GetStringStatus => "fmi2GetStringStatus",
        }
    }

    /// The states this function may be called in.
    pub fn allowed(self) -> Mask {
        use Function as F;
        match self {
            F::GetTypesPlatform | F::GetVersion => EVERY,
            F::SetDebugLogging => NOT_START_FATAL,
            F::Instantiate => Mask::of(&[S::StartAndEnd]),
            F::FreeInstance
            | F::Reset
            | F::GetFmuState
            | F::SetFmuState
            | F::FreeFmuState
            | F::SerializedFmuStateSize
            | F::SerializeFmuState
            | F::DeSerializeFmuState => LIVE,
            F::SetupExperiment | F::EnterInitializationMode => Mask::of(&[S::Instantiated]),
            F::ExitInitializationMode => Mask::of(&[S::InitializationMode]),
            F::Terminate => Mask::of(&[S::StepComplete, S::StepFailed]),
            F::GetReal
            | F::GetInteger
            | F::GetBoolean
            | F::GetString
            | F::GetDirectionalDerivative => READABLE,
            F::SetReal
            | F::SetInteger
            | F::SetBoolean
            | F::SetString
            | F::SetRealInputDerivatives => SETTABLE,
            F::GetRealOutputDerivatives => Mask::of(&[
                S::StepComplete,
                S::StepFailed,
                S::StepCanceled,
                S::Terminated,
                S::Error,
            ]),
            F::DoStep => Mask::of(&[S::StepComplete]),
            F::CancelStep => Mask::of(&[S::StepInProgress]),
            F::GetStatus
            | F::GetRealStatus
            | F::GetIntegerStatus
            | F::GetBooleanStatus
            | F::GetStringStatus => STATUS,
        }
    }

    /// `Ok` when the function may be called in `state`, else the reason.
    pub fn check(self, state: MachineState) -> Result<(), String> {
        let mask = self.allowed();
        if mask.contains(state) {
            return Ok(());
        }
        let allowed: Vec<&str> = mask.states().map(MachineState::name).collect();
        let hint = match (self, state) {
            (_, MachineState::Error) => "; after an error only fmi2Reset, fmi2SetFMUstate, the getters and fmi2FreeInstance are allowed",
            (Function::DoStep, MachineState::Instantiated | MachineState::InitializationMode) => {
                "; call fmi2EnterInitializationMode and fmi2ExitInitializationMode first"
            }
            (Function::DoStep, MachineState::StepFailed) => {
                "; the previous step was discarded: restore a saved state with fmi2SetFMUstate, or call fmi2Reset"
            }
            (_, MachineState::Terminated) => "; the instance is terminated: call fmi2Reset to start again",
            _ => "",
        };
        Err(format!(
            "{} is not allowed in state {} (allowed in: {}){hint}",
            self.name(),
            state.name(),
            allowed.join(", ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_four_distinct_functions() {
        let names: std::collections::BTreeSet<_> = Function::ALL.iter().map(|f| f.name()).collect();
        assert_eq!(names.len(), 34);
    }

    #[test]
    fn do_step_only_in_step_complete() {
        for s in MachineState::ALL {
            assert_eq!(
                Function::DoStep.check(s).is_ok(),
                s == MachineState::StepComplete
            );
        }
        let e = Function::DoStep
            .check(MachineState::Instantiated)
            .unwrap_err();
        assert!(
            e.contains("instantiated") && e.contains("stepComplete"),
            "{e}"
        );
    }

    #[test]
    fn codes_round_trip() {
        for s in MachineState::ALL {
            assert_eq!(MachineState::from_code(s.code()), Some(s));
        }
        assert_eq!(MachineState::from_code(3), None);
    }
}
