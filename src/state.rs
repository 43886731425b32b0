//! The mutable simulation state: what changes from step to step.
//!
//! Positions q and velocities u of every node (m, m/s; attached nodes
//! included, they follow their frame), the simulated time (s), the step
//! count, the activations applied in the last step (they enter the next
//! step's fibre tangent, so they are part of the state), the pose of
//! every attachment frame (see [`crate::frame`]), and, when the step matrix
//! is reused across steps, the point it was assembled at
//! ([`Linearisation`]).

#![forbid(unsafe_code)]

use crate::frame::Pose;
use crate::model::Model;
use nalgebra::Vector3;

#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// s
    pub time: f64,
    pub steps: u64,
    /// m, one per node
    pub q: Vec<Vector3<f64>>,
    /// m/s, one per node
    pub u: Vec<Vector3<f64>>,
    /// the activations of the last step, one per exciter
    pub activation: Vec<f64>,
    /// the pose of each frame of `model.frames` now
    pub frames: Vec<Pose>,
    /// The point the step matrix of the coming steps is assembled at, when
    /// it is reused across steps (`None`: the next step assembles a fresh
    /// one at q_k). Part of the state so that a restored state steps
    /// exactly as the original did.
    pub linearisation: Option<Linearisation>,
    /// Where the volume projection's matrix S was last assembled, when it
    /// may serve the coming projections ([`crate::projection`]); part of
    /// the state for the same reason.
    pub projection: Option<ProjectionBasis>,
}

/// Where the volume projection's factorised S was assembled.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionBasis {
    /// m, the positions then, one per node
    pub q: Vec<Vector3<f64>>,
    /// projections it has served so far
    pub age: u32,
}

/// Where a reused step matrix was assembled ([`crate::integrator`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Linearisation {
    /// m, the positions then, one per node
    pub q: Vec<Vector3<f64>>,
    /// the activations then (the fibre tangent's and the stiffening's)
    pub activation: Vec<f64>,
    /// s, the step length it was assembled for: only steps of this length
    /// reuse it (the internal step changes for the halves of a refused
    /// step, and with the length of the communication step, which is split
    /// into equal internal steps)
    pub h: f64,
    /// steps taken with this matrix so far
    pub age: u32,
}

impl State {
    /// At rest in the reference configuration, all activations zero.
    pub fn rest(model: &Model) -> State {
        State {
            time: 0.0,
            steps: 0,
            q: model.rest.clone(),
            u: vec![Vector3::zeros(); model.rest.len()],
            activation: vec![0.0; model.n_exciters()],
            frames: model.frames.iter().map(Pose::rest).collect(),
            linearisation: None,
            projection: None,
        }
    }

    /// Kinetic energy ½ Σ m |u|², J.
    pub fn kinetic_energy(&self, model: &Model) -> f64 {
        0.5 * self
            .u
            .iter()
            .zip(&model.mass)
            .map(|(u, m)| m * u.norm_squared())
            .sum::<f64>()
    }

    /// Current volume of every element, m³.
    pub fn element_volumes(&self, model: &Model) -> Vec<f64> {
        model
            .elements
            .iter()
            .map(|e| {
                let x: Vec<_> = e.nodes.iter().map(|&n| self.q[n]).collect();
                crate::element::exact_volume(e.kind, &e.quadrature, &x)
            })
            .collect()
    }

    /// max_e |V_e / V_e,0 − 1|.
    pub fn max_volume_error(&self, model: &Model) -> f64 {
        self.element_volumes(model)
            .iter()
            .zip(&model.elements)
            .map(|(v, e)| (v / e.rest_volume - 1.0).abs())
            .fold(0.0, f64::max)
    }

    /// true when every position, velocity and activation is finite.
    pub fn is_finite(&self) -> bool {
        finite_vectors(&self.q)
            && finite_vectors(&self.u)
            && self.activation.iter().all(|a| a.is_finite())
            && self.frames.iter().all(Pose::is_finite)
    }
}

/// Whether every component of every vector is finite.
pub fn finite_vectors(v: &[Vector3<f64>]) -> bool {
    v.iter().all(|p| p.iter().all(|c| c.is_finite()))
}
