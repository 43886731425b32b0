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
//! **Reusing the step matrix** ([`StepParams::matrix_reuse`] = N > 1): the
//! matrix [A Gᵀ; G 0] assembled and factorised at (q_w, a_w), the start of
//! a step, serves that step and the N − 1 after it, while the right-hand
//! side is assembled at every step's own q_k (forces, volumes, exciter
//! columns, momentum):
//!
//! ```text
//!   [ A(q_w, a_w)   G(q_k)ᵀ ] [ u_{k+1} ]   [ M u_k + h f(q_k) + h Λ(q_k) a ]
//!   [ G(q_k)        0       ] [ μ       ] = [ −g(q_k)/h                      ]
//! ```
//!
//! with G at q_k too (the factors keep G(q_w), and the solve refines
//! against the system with G(q_k): [`crate::kkt`]). This is the linearly
//! implicit Euler step with a lagged Jacobian (a W-method): still first
//! order, the equilibrium and the constraint residual it drives to zero
//! are the exact ones, only the linearisation of the forces is older. (G
//! is not lagged: it is also the direction of the pressure's force Gᵀμ,
//! and a lagged one put a first-order error into the residual that acted
//! as negative damping under a sustained pressure; found by review). For
//! the tissue's stiff modes the step stays stable while the lagged
//! stiffness is within a factor of two of the current one. Assembling the
//! right-hand side needs no element stiffness and the reused steps
//! factorise nothing; the inverse controller keeps its adjoint solves with
//! the factors (their sensitivities have the factors' G, so with volume
//! constraints its prediction of the target velocities is off by a few
//! per cent in the reused steps, which the chase law corrects: measured in
//! [`crate::inverse::InverseParams::refine_sensitivities`]). The attachment's
//! coupling blocks come from the same system, so the reactions close
//! Newton's law for the whole tissue to the refinement's residual
//! ([`LAGGED_REFINEMENT_STEPS`]). (q_w, a_w), the step length h they were
//! assembled for and the number of steps taken with them are part of the
//! [`State`] ([`crate::state::Linearisation`]): a restored state
//! reassembles the matrix there, and steps bit-identically; a step of
//! another length (the halves of a refused step; the first internal step
//! of a communication step of another length, which is split into equal
//! steps no longer than the configured h) assembles a fresh one, but for
//! the rounding of the master's times, which
//! [`Simulation::advance`](crate::sim::Simulation::advance) gives the
//! matrix's h.
//!
//! **Divergence.** A step whose new state is not finite, or that moves a
//! free node farther than the body is large (its rest bounding box's
//! diagonal) plus the farthest any attached node moves, is refused with
//! [`StepError::Diverged`] and changes nothing; a step with a reused
//! matrix is then taken again with a fresh one
//! ([`crate::sim::Simulation::step`]). A step that would compress a
//! quadrature point below 0.7 of its volume in one step (models with a law whose
//! tangent can be indefinite, [`crate::compression`]) is refused with
//! [`StepError::Crushing`] and changes nothing; a step with a reused
//! matrix is then taken again with a fresh one, and
//! [`crate::sim::Simulation::advance`] takes one still refused again as
//! two half steps.
//!
//! A step is a list of stages: [`Integrator::prepare`] (prescribe the
//! attached nodes' motion, assemble, factorise),
//! a solve for u_{k+1} ([`Integrator::solve_velocities`], or the inverse
//! controller's sensitivities), [`Integrator::commit`] (positions,
//! post-stabilisation, frame wrenches, time).

#![forbid(unsafe_code)]

use crate::assembly::{Assembly, StepParams};
use crate::compression::{self, Compression};
use crate::element;
use crate::frame::{Pose, Wrench};
use crate::kkt::KktError;
use crate::model::{Incompressibility, Model};
use crate::projection::VolumeProjection;
use crate::state::{finite_vectors, Linearisation, State};
use faer::Mat;
use nalgebra::Vector3;
use std::time::Instant;

/// Refinement steps a step with a reused matrix takes at most: 5. Its
/// factors solve with the constraint gradients G of the step the matrix
/// was made at, while the system has those of its own q_k (see
/// [`crate::kkt`]); each step contracts the error by about the relative
/// change of G since then (0.1–0.3 a step on the tongue's /r/, from
/// 1e-7–1e-5 at the start). Measured there with `matrix_reuse` = 4 and
/// [`LAGGED_TARGET`]: 1–5 steps, 1.3–1.4 ms a step more than a lagged G
/// took (`cargo bench --bench step`); the momentum balance under a moving
/// bone then closes to 1e-6 of the reactions (`tests/coupling.rs`).
pub const LAGGED_REFINEMENT_STEPS: usize = 5;
/// The relative residual below which a fresh step's solve is not refined
/// (at most one refinement step otherwise): 1e-13, a hundred times the
/// round-off of the measure (1e-16–1e-15). The decision is the
/// residual's: a solve with condensed volume constraints starts at their
/// compliance's 1e-9 (measured in every step of the tentacle and tongue
/// scenarios, so they refine as before, with the same bits: to
/// 2e-14–7e-14 on the hard tentacle, 4e-12–2e-10 on the tongue; a step
/// whose pressures are tiny against its velocities would start lower and
/// could be returned unrefined, as accurate as its residual); one without them
/// (the soft tentacle) starts at 2e-16–8e-14, which a refinement step
/// would only move to 1e-16–1e-15, for a back-substitution and a second
/// product with K (the 16-exciter inverse step's solve stage 0.047 →
/// 0.012 ms, of about 0.5 ms).
pub const FRESH_TARGET: f64 = 1e-13;
/// The relative residual at which a step with a reused matrix stops
/// refining: 1e-10, what one refinement step gives a fresh step of the
/// tongue (4e-12–2e-10; the hard tentacle's 2e-14–7e-14).
pub const LAGGED_TARGET: f64 = 1e-10;
/// The relative residual above which a step with a reused matrix is
/// refused (and taken again with a fresh one): 1e-6, where the matrix no
/// longer fits the step.
pub const LAGGED_RESIDUAL: f64 = 1e-6;

/// The diagonal of the rest positions' bounding box, m: a free node that
/// moves farther than this in one step, beyond the farthest its frames'
/// nodes move, has blown up. Measured: the tongue's is 0.143 m, 14 m/s at
/// h = 10 ms, against 0.14 m/s, the fastest node of the inverse /r/; the
/// tentacle's 0.115 m, 11 m/s, against 0.053 m/s in the elongation + bend.
fn body_size(model: &Model) -> f64 {
    let (lo, hi) = model.rest.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    (hi - lo).norm()
}

/// Largest change of any activation since the reused matrix was assembled
/// for it to be reused: 0.1. Activations change the stiffness most (the
/// fibre tangent, and the tongue's activation stiffening 1 + 9a moves its
/// moduli by up to 90% over such a change), and the lagged step is only
/// stable while the lagged stiffness is within a factor 2 of the current
/// one (measured on the tongue's /r/ without this bound: a matrix kept for
/// 32 steps diverged at step 22, after activations had changed by 0.3–1;
/// with reuse 4 they change by at most 0.05).
pub const MAX_ACTIVATION_DRIFT: f64 = 0.1;

/// A failed factorisation of the step matrix at positions `q` with the
/// tissue's most compressed point. A pivot that stays zero (or factors
/// that overflow) means a step matrix far from positive definite, as a
/// material tangent becomes where the tissue is crushed or inverted (the
/// Mooney-Rivlin law's volumetric term changes sign at det F = 1/2):
/// measured on the tongue in forward mode, SL excited from rest to 0.4 at
/// h = 10 ms, the first step left a quadrature point at det F = 0.35 and
/// the second could not be factorised, while at h = 5 ms every step could
/// (such steps are now refused, [`compression`]; a state restored or set
/// there still meets this). Not every such failure is the step's: GH or
/// STY excited from rest to full activation fail with h = 10, 5 or
/// 2.5 ms and with the excitation ramped over 0.1 or 0.3 s (session 24:
/// GH in elements 359 or 729 at det F = 0.59–0.63, after 0.07–0.36 s; STY
/// in element 9 at 0.29–0.37, after 0.03–0.21 s), so the message says
/// when only lower excitations help.
fn explained(e: StepError, model: &Model, q: &[Vector3<f64>]) -> StepError {
    let StepError::Factorisation(k @ (KktError::ZeroPivot { .. } | KktError::NonFiniteFactor), _) =
        e
    else {
        return e;
    };
    let mut worst = (f64::INFINITY, 0);
    for (i, el) in model.elements.iter().enumerate() {
        let x: Vec<_> = el.nodes.iter().map(|&n| q[n]).collect();
        let j = element::min_det_f(&el.quadrature, &x);
        if j.is_nan() {
            worst = (j, i);
            break;
        }
        if j < worst.0 {
            worst = (j, i);
        }
    }
    let (j, i) = worst;
    let cause = format!(
        ": the step matrix is far from positive definite; the tissue's most compressed quadrature point, in element {i}, is at det F = {j:.3} (1 at rest, below 0 inverted): the tissue has deformed farther than one linearisation per step follows; after a jump of the excitations, shorter internal steps (a smaller h) or excitations ramped over several steps avoid it, but where the excitations themselves crush the tissue (on the tongue GH or STY at full activation, whatever the h or ramp) only lower ones do"
    );
    StepError::Factorisation(k, cause)
}

fn activation_drift(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Why a step failed. The state is left as it was before the step.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    /// The step matrix could not be factorised, with what explains it
    /// (empty if nothing does; see [`Integrator::prepare`]).
    Factorisation(KktError, String),
    /// The step diverged: its new state would not be finite, would move a
    /// free node farther than the body is large, or (a reused step
    /// matrix) its solve did not converge.
    Diverged(String),
    /// The step would compress a quadrature point below
    /// [`compression::MIN_JACOBIAN_RATIO`] of its volume at the step's
    /// start: more than one linearisation per step follows. With the
    /// smallest ratio J_{k+1}/J_k.
    Crushing(String, f64),
    /// An input was unusable (NaN activation, wrong length…).
    BadInput(String),
    /// The requested interval needs more internal steps than allowed; nothing
    /// was done (retry with a shorter communication step).
    TooLong(String),
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::Factorisation(e, cause) => write!(f, "step failed: {e}{cause}"),
            StepError::Diverged(m) => write!(f, "step diverged: {m}"),
            StepError::Crushing(m, _) => write!(f, "step too large: {m}"),
            StepError::BadInput(m) => write!(f, "bad input: {m}"),
            StepError::TooLong(m) => write!(f, "step too long: {m}"),
        }
    }
}

impl std::error::Error for StepError {}

impl From<KktError> for StepError {
    fn from(e: KktError) -> Self {
        StepError::Factorisation(e, String::new())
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
    /// Where the factorised matrix was assembled, when it may be reused
    /// (`matrix_reuse` > 1); `None`: not known to be reusable.
    matrix_at: Option<MatrixKey>,
    /// whether the step being taken assembled a fresh matrix at q_k
    fresh: bool,
    /// The next step assembles a fresh matrix whatever the linearisation
    /// (after a failed step with a reused one, and for the halves of a
    /// refused step); for that one step only ([`Integrator::prepare`]
    /// clears it, and [`crate::sim::Simulation::step`] after every step).
    pub force_fresh: bool,
    /// m, [`body_size`] of the model
    body_size: f64,
    /// the check that refuses steps that crush the tissue (models whose
    /// law's tangent can be indefinite, [`compression`])
    compression: Option<Compression>,
    /// Whether steps are checked with it (default true; cleared for one
    /// step that halving cannot help, [`crate::sim::Simulation::advance`]).
    pub check_compression: bool,
}

/// What a step matrix is a function of.
#[derive(Clone, Debug, PartialEq)]
struct MatrixKey {
    q: Vec<Vector3<f64>>,
    activation: Vec<f64>,
    params: StepParams,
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
            matrix_at: None,
            fresh: true,
            force_fresh: false,
            body_size: body_size(model),
            compression: Compression::new(model),
            check_compression: true,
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
    /// (q_k, u_k) and factorise; or, with a reusable matrix (module doc),
    /// assemble the right-hand side only.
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
        let lagged = self.reusable(state);
        self.force_fresh = false;
        self.fresh = lagged.is_none();
        let Some(l) = lagged else {
            self.matrix_at = None;
            self.assembly.assemble(model, state, &self.params, true);
            self.factorise()
                .map_err(|e| explained(e, model, &state.q))?;
            self.timings.assembly = t0.elapsed().as_secs_f64() - self.timings.factorisation;
            self.matrix_at = (self.params.matrix_reuse > 1).then(|| MatrixKey {
                q: state.q.clone(),
                activation: state.activation.clone(),
                params: self.params.clone(),
            });
            return Ok(());
        };
        let key = MatrixKey {
            q: l.q.clone(),
            activation: l.activation.clone(),
            params: self.params.clone(),
        };
        if self.matrix_at.as_ref() != Some(&key) {
            // a restored state, or changed parameters: the matrix at (q_w, a_w)
            self.matrix_at = None;
            let at = State {
                q: key.q.clone(),
                activation: key.activation.clone(),
                ..state.clone()
            };
            self.assembly.assemble(model, &at, &self.params, true);
            self.factorise().map_err(|e| explained(e, model, &at.q))?;
            self.matrix_at = Some(key);
        }
        self.assembly.assemble(model, state, &self.params, false);
        self.timings.assembly = t0.elapsed().as_secs_f64() - self.timings.factorisation;
        Ok(())
    }

    /// The state's linearisation if the coming step may reuse its matrix:
    /// fewer than `matrix_reuse` steps old, assembled for this step length,
    /// activations within [`MAX_ACTIVATION_DRIFT`], no fresh matrix forced.
    /// (Review, session 22: a linearisation of another h had its matrix
    /// assembled and factorised again at its stale point, where a fresh
    /// one costs the same: after the halves of a refused tongue step, the
    /// next step's solve then missed its tolerance and was taken again.)
    fn reusable<'a>(&self, state: &'a State) -> Option<&'a Linearisation> {
        state.linearisation.as_ref().filter(|l| {
            !self.force_fresh
                && l.age < self.params.matrix_reuse
                && l.h == self.params.h
                && l.q.len() == state.q.len()
                && l.activation.len() == state.activation.len()
                && activation_drift(&state.activation, &l.activation) <= MAX_ACTIVATION_DRIFT
        })
    }

    fn factorise(&mut self) -> Result<(), StepError> {
        let t0 = Instant::now();
        self.assembly.kkt.factorise()?;
        self.timings.factorisation += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// The model's [`body_size`], m.
    pub fn body_size(&self) -> f64 {
        self.body_size
    }

    /// Whether the step being taken reuses an older step matrix.
    pub fn reuses_matrix(&self) -> bool {
        !self.fresh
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
    /// relative residual. A step with a reused matrix whose refinement
    /// does not reach [`LAGGED_RESIDUAL`] in [`LAGGED_REFINEMENT_STEPS`]
    /// steps is refused as diverged (the simulation then takes it again
    /// with a fresh matrix).
    pub fn solve_velocities(&mut self, a: &[f64]) -> Result<(Vec<f64>, f64), StepError> {
        self.velocities_from(a, None)
    }

    /// Stage 2 from an approximate solution for activations a (such as a
    /// combination of unrefined sensitivity columns): refined against the
    /// right-hand side, which saves the first back-substitution of
    /// [`Integrator::solve_velocities`]; the same accuracy.
    pub fn refine_velocities(
        &mut self,
        a: &[f64],
        x0: Mat<f64>,
    ) -> Result<(Vec<f64>, f64), StepError> {
        self.velocities_from(a, Some(x0))
    }

    fn velocities_from(
        &mut self,
        a: &[f64],
        x0: Option<Mat<f64>>,
    ) -> Result<(Vec<f64>, f64), StepError> {
        let t0 = Instant::now();
        let b = self.rhs(a);
        let kkt = &mut self.assembly.kkt;
        let mut x = match x0 {
            Some(x) => {
                assert_eq!(x.shape(), b.shape(), "one value per KKT row");
                x
            }
            None => {
                let mut x = b.clone();
                kkt.back_substitute(x.as_mut());
                x
            }
        };
        // a fresh step refines at most once; a reused matrix's factors
        // solve with the G of q_w while K has q_k's
        let (steps, target) = if self.fresh {
            (1, FRESH_TARGET)
        } else {
            (LAGGED_REFINEMENT_STEPS, LAGGED_TARGET)
        };
        let residual = kkt.refine_until(x.as_mut(), b.as_ref(), steps, target);
        self.timings.solve += t0.elapsed().as_secs_f64();
        if !self.fresh && (residual.is_nan() || residual > LAGGED_RESIDUAL) {
            return Err(StepError::Diverged(format!(
                "the reused step matrix no longer fits the step: relative residual {residual:.1e} after {steps} refinement steps"
            )));
        }
        Ok((x.col(0).iter().copied().collect(), residual))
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
        let mut basis = state.projection.clone();
        if let Some(projection) = self
            .projection
            .as_mut()
            .filter(|_| self.params.post_stabilisation)
        {
            projection.project(model, &mut q, &mut basis);
        }
        if !finite_vectors(&q) || !finite_vectors(&u) {
            return Err(StepError::Diverged(format!(
                "non-finite positions or velocities at t = {:.6} s",
                state.time + h
            )));
        }
        // a free node that moves farther in one step than the body is
        // large, beyond what the frames carry it: the step has blown up,
        // finite or not
        let step_of = |n: usize| (q[n] - state.q[n]).norm();
        let carried = (0..q.len())
            .filter(|&n| model.dof_base[n].is_none())
            .map(step_of)
            .fold(0.0, f64::max);
        let limit = self.body_size + carried;
        if let Some((n, d)) = (0..q.len())
            .filter(|&n| model.dof_base[n].is_some())
            .map(|n| (n, step_of(n)))
            .find(|&(_, d)| d.is_nan() || d > limit)
        {
            return Err(StepError::Diverged(format!(
                "node {n} would move {d:.3e} m in one step at t = {:.6} s, farther than the body is large ({:.3e} m) plus the {carried:.3e} m its frames move",
                state.time + h,
                self.body_size
            )));
        }
        // (the last check: a step it passes is committed, and it keeps
        // the new positions' J for the next step)
        if let Some((e, ratio)) = (self.compression.as_mut())
            .filter(|_| self.check_compression)
            .and_then(|c| c.crushed(model, &state.q, &q))
        {
            return Err(StepError::Crushing(
                format!(
                    "the step of {h} s from t = {:.6} s would compress a quadrature point of element {e} to {ratio:.3} of its volume (at least {} is followed by one linearisation)",
                    state.time,
                    compression::MIN_JACOBIAN_RATIO
                ),
                ratio,
            ));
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
        state.linearisation = if !self.fresh {
            state.linearisation.take().map(|l| Linearisation {
                age: l.age + 1,
                ..l
            })
        } else {
            self.matrix_at.as_ref().map(|k| Linearisation {
                q: k.q.clone(),
                activation: k.activation.clone(),
                h: k.params.h,
                age: 1,
            })
        };
        state.q = q;
        state.u = u;
        state.projection = basis;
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
        let (x, kkt_residual) = self.solve_velocities(a)?;
        self.commit(model, state, &x, a)?;
        Ok(StepReport {
            kkt_residual,
            timings: self.timings,
        })
    }
}

#[cfg(test)]
mod tests;
