//! Semi-implicit constrained backward Euler: one linearised KKT solve per
//! step.
//!
//! Backward Euler on M u̇ = f(q, u, a), linearised at (q_k, u_k):
//! f(q_{k+1}, u_{k+1}) ≈ f(q_k) − K h u_{k+1} − D u_{k+1} + Λ(q_k) a, with
//! the volume constraints g(q) = V(q) − V₀ = 0 enforced at velocity level,
//! g(q_{k+1}) ≈ g(q_k) + h G u_{k+1} = 0:
//!
//! ```text
//!   [ M + hD + h²K   Gᵀ ] [ u_{k+1} ]   [ M u_k + h f(q_k) + h Λ a ]
//!   [ G              0  ] [ μ       ] = [ −g(q_k)/h                 ]
//!   q_{k+1} = q_k + h u_{k+1}
//! ```
//!
//! (μ = −hλ: the constraint impulse with the symmetric sign convention.)
//! See [`crate::assembly`] for the blocks. The fibre tangent inside K uses
//! the previous step's activations, in forward and inverse mode alike.
//!
//! **Post-stabilisation** (hard incompressibility): the linearised
//! constraint leaves a second-order volume error g(q_{k+1}); the positions
//! are projected back onto the constraints by mass-weighted Gauss–Newton
//! iterations with the current gradients ([`crate::projection`]).
//! Velocities are not changed.
//!
//! **Attachments**: the nodes attached to a frame end the step exactly at
//! their frame's pose [`Integrator::frames_end`] (default: where the frames
//! are); their velocities over the step are prescribed and the wrench the
//! tissue exerts on each frame is computed from the eliminated rows
//! ([`crate::attachment`]).
//!
//! A step is a list of stages: [`Integrator::prepare`] (prescribe the
//! attached nodes' motion, assemble, factorise),
//! a solve for u_{k+1} ([`Integrator::solve_velocities`], or the inverse
//! controller's sensitivities), [`Integrator::commit`] (positions,
//! post-stabilisation, frame wrenches, time).

#![forbid(unsafe_code)]

use crate::assembly::{Assembly, StepParams};
use crate::frame::{Pose, Wrench};
use crate::kkt::KktError;
use crate::model::{Incompressibility, Model};
use crate::projection::VolumeProjection;
use crate::state::State;
use faer::Mat;
use nalgebra::Vector3;
use std::time::Instant;

/// Why a step failed. The state is left as it was before the step.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    Factorisation(KktError),
    /// The new state would not be finite (the step diverged).
    Diverged(String),
    /// An input was unusable (NaN activation, wrong length…).
    BadInput(String),
    /// The requested interval needs more internal steps than allowed; nothing
    /// was done (retry with a shorter communication step).
    TooLong(String),
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::Factorisation(e) => write!(f, "step failed: {e}"),
            StepError::Diverged(m) => write!(f, "step diverged: {m}"),
            StepError::BadInput(m) => write!(f, "bad input: {m}"),
            StepError::TooLong(m) => write!(f, "step too long: {m}"),
        }
    }
}

impl std::error::Error for StepError {}

impl From<KktError> for StepError {
    fn from(e: KktError) -> Self {
        StepError::Factorisation(e)
    }
}

/// Wall-clock seconds spent in each stage of the last step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimings {
    pub assembly: f64,
    pub factorisation: f64,
    pub solve: f64,
    pub sensitivities: f64,
    pub qp: f64,
    pub other: f64,
}

/// What the last step measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepReport {
    /// relative residual of the velocity solve
    pub kkt_residual: f64,
    pub timings: StepTimings,
}

/// The integrator: step parameters, the assembly with its factorisation.
pub struct Integrator {
    pub params: StepParams,
    pub assembly: Assembly,
    /// the volume projection (hard incompressibility only)
    projection: Option<VolumeProjection>,
    pub timings: StepTimings,
    /// The frames' poses at the end of the next step (one per model frame;
    /// empty: the frames stay where they are). Set before each step.
    pub frames_end: Vec<Pose>,
    /// The wrench the tissue exerted on each frame in the last step.
    pub wrenches: Vec<Wrench>,
}

impl Integrator {
    pub fn new(model: &Model, params: StepParams) -> Result<Integrator, KktError> {
        let assembly = Assembly::new(model, params.incompressibility)?;
        let projection = match params.incompressibility {
            Incompressibility::Hard => {
                Some(VolumeProjection::new(model).map_err(KktError::Symbolic)?)
            }
            Incompressibility::Soft => None,
        };
        Ok(Integrator {
            params,
            assembly,
            projection,
            timings: StepTimings::default(),
            frames_end: Vec::new(),
            wrenches: vec![Wrench::default(); model.frames.len()],
        })
    }

    /// Number of velocity unknowns plus constraint rows.
    pub fn dim(&self) -> usize {
        self.assembly.kkt.dim()
    }

    /// The frames' poses at the end of the next step.
    pub fn end_poses<'a>(&'a self, state: &'a State) -> &'a [Pose] {
        if self.frames_end.len() == state.frames.len() {
            &self.frames_end
        } else {
            &state.frames
        }
    }

    /// Stage 1: prescribe the attached nodes' velocities, assemble at
    /// (q_k, u_k) and factorise.
    pub fn prepare(&mut self, model: &Model, state: &State) -> Result<(), StepError> {
        self.timings = StepTimings::default();
        let t0 = Instant::now();
        if let Some(i) = self.frames_end.iter().position(|p| !p.is_finite()) {
            return Err(StepError::BadInput(format!(
                "the pose of frame {:?} is not finite",
                model.frames[i].name
            )));
        }
        let end = self.end_poses(state).to_vec();
        self.assembly
            .attachment
            .prescribe(model, &state.q, &end, self.params.h);
        self.assembly.assemble(model, state, &self.params);
        let t1 = Instant::now();
        self.assembly.kkt.factorise()?;
        self.timings.assembly = (t1 - t0).as_secs_f64();
        self.timings.factorisation = t1.elapsed().as_secs_f64();
        Ok(())
    }

    /// The right-hand side [b₀ + hΛa; c] for activations a.
    pub fn rhs(&self, a: &[f64]) -> Mat<f64> {
        let h = self.params.h;
        let mut rhs = Mat::from_fn(self.dim(), 1, |i, _| self.assembly.rhs0[i]);
        for (col, &aj) in self.assembly.exciter_columns.iter().zip(a) {
            if aj != 0.0 {
                for &(d, f) in col {
                    rhs[(d, 0)] += h * aj * f;
                }
            }
        }
        rhs
    }

    /// Solves the system in place (one column per right-hand side), with
    /// iterative refinement, or, with `refine` false, by one
    /// back-substitution (relative error ≈ 1e-9, see [`crate::kkt`]).
    pub fn solve_in_place_with(&mut self, rhs: faer::MatMut<'_, f64>, refine: bool) {
        if refine {
            self.assembly.kkt.solve_in_place(rhs);
        } else {
            self.assembly.kkt.back_substitute(rhs);
        }
    }

    /// Stage 2 (forward): [u_{k+1}; μ] for activations a, and the solve's
    /// relative residual.
    pub fn solve_velocities(&mut self, a: &[f64]) -> (Vec<f64>, f64) {
        self.velocities_from(a, None)
    }

    /// Stage 2 from an approximate solution for activations a (such as a
    /// combination of unrefined sensitivity columns): refined against the
    /// right-hand side, which saves the first back-substitution of
    /// [`Integrator::solve_velocities`]; the same accuracy.
    pub fn refine_velocities(&mut self, a: &[f64], x0: Mat<f64>) -> (Vec<f64>, f64) {
        self.velocities_from(a, Some(x0))
    }

    fn velocities_from(&mut self, a: &[f64], x0: Option<Mat<f64>>) -> (Vec<f64>, f64) {
        let t0 = Instant::now();
        let b = self.rhs(a);
        let kkt = &mut self.assembly.kkt;
        let x = match x0 {
            Some(mut x) => {
                assert_eq!(x.shape(), b.shape(), "one value per KKT row");
                kkt.refine_in_place(x.as_mut(), b.as_ref());
                x
            }
            None => {
                let mut x = b.clone();
                kkt.solve_in_place(x.as_mut());
                x
            }
        };
        let residual = kkt.relative_residual(x.as_ref(), b.as_ref());
        self.timings.solve += t0.elapsed().as_secs_f64();
        (x.col(0).iter().copied().collect(), residual)
    }

    /// Stage 3: q_{k+1} = q_k + h u_{k+1} (attached nodes: at their
    /// frame's end pose), post-stabilisation, the frames' wrenches, time
    /// and activations. `x` is the solution [u_{k+1}; μ] (length
    /// [`Integrator::dim`]). On error the state is unchanged.
    pub fn commit(
        &mut self,
        model: &Model,
        state: &mut State,
        x: &[f64],
        a: &[f64],
    ) -> Result<(), StepError> {
        let t0 = Instant::now();
        let h = self.params.h;
        assert_eq!(x.len(), self.dim(), "commit takes [u; μ]");
        let end = self.end_poses(state).to_vec();
        let mut q = state.q.clone();
        let mut u = state.u.clone();
        for (n, base) in model.dof_base.iter().enumerate() {
            if let Some(b) = *base {
                u[n] = Vector3::new(x[b], x[b + 1], x[b + 2]);
                q[n] += u[n] * h;
            }
        }
        let attachment = &self.assembly.attachment;
        for frame in &model.frames {
            for &n in &frame.nodes {
                u[n] = attachment.velocity[n];
                q[n] = attachment.position[n];
            }
        }
        if let Some(projection) = self
            .projection
            .as_mut()
            .filter(|_| self.params.post_stabilisation)
        {
            projection.project(model, &mut q);
        }
        let finite = |v: &[Vector3<f64>]| v.iter().all(|x| x.iter().all(|c| c.is_finite()));
        if !finite(&q) || !finite(&u) {
            return Err(StepError::Diverged(format!(
                "non-finite positions or velocities at t = {:.6} s",
                state.time + h
            )));
        }
        self.wrenches = self.assembly.attachment.wrenches(
            model,
            h,
            self.params.rayleigh_mass,
            &u,
            &x[self.assembly.n_u..],
            a,
            &q,
            &end,
        );
        state.q = q;
        state.u = u;
        state.frames = end;
        state.activation.copy_from_slice(a);
        state.steps += 1;
        state.time += h;
        self.timings.other += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// One forward step with the given activations (one per exciter).
    pub fn forward_step(
        &mut self,
        model: &Model,
        state: &mut State,
        a: &[f64],
    ) -> Result<StepReport, StepError> {
        if a.len() != model.n_exciters() {
            return Err(StepError::BadInput(format!(
                "{} activations for {} exciters",
                a.len(),
                model.n_exciters()
            )));
        }
        if let Some(j) = a.iter().position(|v| !v.is_finite()) {
            return Err(StepError::BadInput(format!(
                "activation of exciter {:?} is not finite",
                model.exciters[j].name
            )));
        }
        self.prepare(model, state)?;
        let (x, kkt_residual) = self.solve_velocities(a);
        self.commit(model, state, &x, a)?;
        Ok(StepReport {
            kkt_residual,
            timings: self.timings,
        })
    }
}
