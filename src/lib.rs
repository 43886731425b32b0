//! hydrostat-fmu: a finite-element simulator of muscle-driven soft tissue
//! (muscular hydrostats: a tentacle, a human tongue) with an inverse-dynamics
//! controller that computes the muscle activations that make the tissue
//! follow a target motion, packaged as an FMI 2.0 co-simulation FMU.
//!
//! Layers, bottom up:
//! - [`element`]: hexahedral and tetrahedral shape functions, quadrature,
//!   element forces, stiffness and volumes;
//! - [`material`]: hyperelastic energy densities (corotated linear,
//!   Mooney-Rivlin);
//! - [`muscle`]: point-to-point fibres, bundles and exciters;
//! - [`model`]: the immutable model and its file format;
//! - [`frame`]: rigid attachment frames (bones): poses and wrenches;
//! - [`state`], [`assembly`], [`attachment`], [`kkt`], [`integrator`]: one
//!   constrained backward-Euler step with moving attachments and their
//!   reactions ([`compression`]: how far one step may compress the tissue);
//! - [`inverse`]: the per-step QP controller;
//! - [`sim`]: model + state + controller, the object the FMU drives;
//! - [`hinge`]: a rigid body on a hinge (the mandible of `jaw.fmu`);
//! - `fmi`: the FMI 2.0 C ABI (the only module with `unsafe`).

pub mod assembly;
pub mod attachment;
pub mod compression;
pub mod element;
pub mod fmi;
pub mod frame;
pub mod hinge;
pub mod integrator;
pub mod inverse;
pub mod kkt;
pub mod lanes;
pub mod material;
pub mod model;
pub mod muscle;
pub mod parallel;
pub mod projection;
pub mod scenario;
pub mod sim;
pub mod state;
