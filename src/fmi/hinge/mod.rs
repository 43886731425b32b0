//! A hinge FMU (`jaw.fmu`): a rigid body on a hinge ([`crate::hinge`])
//! driven by the tissue's reaction, with the pose as output. It shares the
//! FMI glue of the tissue FMUs (`ffi`, the state machine, the logger, the
//! session, the variable types, the saved-state framing and the
//! `modelDescription.xml` writer); its variable table is its own.
//!
//! | value reference | variable | causality | unit |
//! |---|---|---|---|
//! | 1 | `h`: internal RK4 step, ≤ 1 ms | parameter (tunable) | s |
//! | 2 | `drive_on`: the jaw.json drive acts (false: free swing) | parameter (tunable) | |
//! | 3 … 7 | `drive.amplitude`, `drive.start`, `drive.duration`, `drive.kp`, `drive.kd` | parameter (tunable) | rad, s, s, N.m/rad, N.m.s/rad |
//! | 100 | `<f>.angle` q | output | rad |
//! | 101 | `<f>.angular_velocity` q̇ | output | rad/s |
//! | 102 | `<f>.angle_ref` q_r(t) of the drive | output | rad |
//! | 103 | `<f>.drive_torque` τ_drive | output | N.m |
//! | 104 | `<f>.gravity_torque` τ_w(q) | output | N.m |
//! | 105 | `<f>.load_torque` τ_ext from the current inputs | output | N.m |
//! | 5 000 000 + c | `<f>.position.x|y|z` = the hinge point (constant) | output | m |
//! | 5 000 000 + 3 + c | `<f>.rotation.x|y|z` = q · axis | output | rad |
//! | 5 000 000 + 6 + c | `<f>.force.x|y|z`: force of the tissue on the bone | input | N |
//! | 5 000 000 + 9 + c | `<f>.moment.x|y|z`: its moment about `<f>.position` | input | N.m |
//! | 5 000 000 + 12 + c | `<f>.rotation_rate.x|y|z` = q̇ · axis (the rotation's derivative, for a master's input derivatives) | output | rad/s |
//!
//! `<f>` is the FMU's name (`jaw`), so the pose outputs and wrench inputs
//! have the names (and value references) of the tongue FMU's `jaw` frame
//! ports, with the causalities swapped, and connect one to one.
//!
//! Stepping: `fmi2DoStep(t, H)` holds the inputs over [t, t + H]
//! (they are the tissue's means over its last step) and integrates with
//! RK4 in ⌈H/h⌉ equal steps; the outputs are the state at t + H. The FMU
//! does not interpolate inputs (`canInterpolateInputs = false`).
//!
//! FMU state: everything that changes (state, time, inputs, parameters,
//! the experiment, the state-machine state), serialised with the tissue's
//! framing and its own magic `HSTATHNG` ([`saved_state`]).
//!
//! | module | what |
//! |---|---|
//! | [`variables`] | the parameters, the bindings and the variable table |
//! | [`definition`] | the FMU's configuration, hinge, table, GUID and `modelDescription.xml` |
//! | [`instance`] | the instance: values, stepping, FMU states |
//! | [`saved_state`] | the FMU state and its serialised form |

#![forbid(unsafe_code)]

pub mod definition;
pub mod instance;
pub mod saved_state;
pub mod variables;

pub use definition::{HingeDefinition, HINGE_LAYOUT_VERSION};
pub use instance::HingeInstance;
pub use saved_state::{HingeSavedState, HINGE_FORMAT_VERSION, HINGE_MAGIC};
pub use variables::*;
