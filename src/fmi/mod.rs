//! FMI 2.0 co-simulation interface: the shared library this crate builds is
//! an FMU binary.
//!
//! | module | what |
//! |---|---|
//! | [`ffi`] | the 34 exported `fmi2…` functions (the only `unsafe` code) |
//! | [`registry`] | the live instances and FMU states by address, which `ffi` looks every pointer up in |
//! | [`types`] | the C types of the standard |
//! | [`state_machine`] | allowed states per function |
//! | [`component`] | the [`component::Component`] trait `ffi` calls, and the choice of instance by `fmu.json`'s `kind` |
//! | [`session`] | what every instance shares: name, logger, machine state, clock, [`session::FmiError`] and the model-independent logic |
//! | [`instance`] | one tissue instance: the simulation, parameters, inputs, stepping, FMU states |
//! | [`hinge`] | a hinge FMU (`jaw.fmu`): a rigid body on a hinge (variables, definition, instance, FMU state) |
//! | [`variables`] | the variable type and table (single source of truth) |
//! | [`settings`] | the tissue FMU's parameters and their values |
//! | [`ports`] | the frames' pose inputs and wrench outputs (coupling with bones) |
//! | [`model_description`] | `modelDescription.xml` generated from the table |
//! | [`definition`] | an FMU's configuration, model, variable table and GUID |
//! | [`config`] | `resources/fmu.json` and the catalogue of FMUs |
//! | [`resources`] | `fmuResourceLocation` URIs and loading the resources |
//! | [`saved_state`] | FMU states, and the versioned, checked framing every kind's serialised form uses |
//! | [`logger`] | log categories and message escaping |
//!
//! Every instance owns its model, simulation and logger, so instances in
//! one process (also in different threads) are independent; the only
//! global state is the [`registry`] of live pointers, locked only to look
//! one up.

#![deny(unsafe_code)]

pub mod component;
pub mod config;
pub mod definition;
pub mod ffi;
pub mod hinge;
pub mod instance;
pub mod logger;
pub mod model_description;
pub mod ports;
pub mod registry;
pub mod resources;
pub mod saved_state;
pub mod session;
pub mod settings;
pub mod state_machine;
pub mod types;
pub mod variables;

pub use config::{
    Catalogue, CatalogueEntry, Exciters, FmuConfig, HingeConfig, HingeEntry, Kind, SystemEntry,
};
pub use definition::FmuDefinition;
pub use hinge::HingeDefinition;
pub use model_description::model_description;
