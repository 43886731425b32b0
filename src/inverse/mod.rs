//! The inverse controller: at every step, the muscle activations that make
//! the target points follow their targets.
//!
//! With the step's KKT matrix 𝒦 factorised once (the forward step's own,
//! fibre tangent from the previous activations), the next velocities are
//! linear in the activations a (one per exciter):
//!
//! ```text
//!   u_{k+1} = u₀ + H_u a,   u₀ = 𝒦⁻¹[b₀; c],   H_u[:, j] = 𝒦⁻¹[hΛ_j; 0]
//!   v = J_m u_{k+1} = v₀ + H_v a,   H_v = J_m H_u,   v₀ = J_m u₀
//! ```
//!
//! J_m maps node velocities to target-point velocities (shape-function
//! weights of embedded points). When there are fewer target coordinates m
//! than exciters n, the **adjoint path** is cheaper: 𝒦 is symmetric, so
//! Y = 𝒦⁻¹[J_mᵀ; 0] gives H_v = Yᵀ[hΛ; 0] and v₀ = Yᵀ[b₀; c] in m solves; the
//! step's velocities then come from one more solve with the chosen a.
//! Y depends on the factors only: while the integrator reuses its step
//! matrix ([`crate::integrator`]) the m solves are done once per matrix,
//! and each step forms H_v and v₀ from the kept Yᵀ.
//!
//! **Desired velocity** (the "chase" law). The targets given for a step are
//! taken at the *start* of the step, x_t(t_k), with their velocity v_t
//! (zero when unknown):
//!
//! ```text
//!   v* = v_t + (x_t(t_k) − x_k)/T          (T = chase time, default 0.01 s)
//!   PD option: v* = v_t + h·Kp·(x_t − x_k) + h·Kd·(v_t − v_k)
//! ```
//!
//! Taking x_t at the end of the step *and* adding v_t would count the target
//! velocity twice (a lead of h·v_t). With T = h the chase law asks the
//! points to reach x_t(t_k) + h·v_t = x_t(t_{k+1}) at the end of the step.
//!
//! **The QP**, with W = diag(exciter weights w_j), W_t = diag(target weights),
//! s = 1/‖H_v‖_F when `normalise` is on (else 1), Σw = Σ_j w_j:
//!
//! ```text
//!   min_a  w_m s² ‖W_t^½ (H_v a − (v* − v₀))‖² + (w_a/Σw) aᵀWa + (w_d/Σw) ‖a − a_prev‖²
//!   s.t.   lb ≤ a ≤ ub                        (default 0 ≤ a ≤ 1)
//! ```
//!
//! with lb and ub the exciters' bounds narrowed around a_prev by
//! first-order activation dynamics over the step (rise time constant
//! τ_act = 15 ms, no bound on the fall by default: [`activation_bounds`]),
//! so a target that jumps asks the muscles for what they can do within a
//! step, not for a jump from rest to full activation (measured on the
//! tongue, targets held a step away from rest: 5.9 mm failed at the first
//! step and 30 mm at the second; now 30 mm runs (tip14; tip40: 14.7 mm),
//! and steps of up to 6 mm track as before, to the bit of the printed
//! figures).
//!
//! This is the published controller's normalisation (the motion rows scaled
//! by 1/‖H_v‖_F, the L2 and damping weights divided by the sum of the
//! exciter weights); it is solved by a [`qp::QpSolver`] backend.

#![forbid(unsafe_code)]

pub mod qp;

use crate::integrator::{Integrator, StepError};
use crate::model::Model;
use crate::state::State;
use faer::Mat;
use nalgebra::Vector3;
use qp::{LsqBoxProblem, QpBackend, QpReport, QpSolver, QpStatus};
use std::time::Instant;

/// How far a target may be from its point, in body sizes
/// ([`Integrator::body_size`]), and how fast it may move, in body sizes
/// per step h: 1e6. Beyond that the input is refused as an error: it is
/// not a motion to track (for the tongue, 1.4e5 m away or 1.4e7 m/s at h
/// = 10 ms), and a target 1e300 m away, finite, overflowed the QP's
/// squared residual and the tracking error to infinity while the step
/// only warned. A target that is unreachable within the limit is tracked
/// as well as the muscles allow.
pub const TARGET_REACH: f64 = 1e6;

/// Refuses targets `xt` (m) or target velocities `vt` (m/s) beyond
/// [`TARGET_REACH`] of their points at `x` (m).
pub(crate) fn check_reach(
    xt: &[Vector3<f64>],
    vt: &[Vector3<f64>],
    x: &[Vector3<f64>],
    body_size: f64,
    h: f64,
) -> Result<(), StepError> {
    let far = TARGET_REACH * body_size;
    let fast = far / h;
    for (i, ((t, v), p)) in xt.iter().zip(vt).zip(x).enumerate() {
        let (d, s) = ((t - p).amax(), v.amax());
        if d > far || s > fast {
            return Err(StepError::BadInput(format!(
                "target {} is {d:.3e} m from its point and moves at {s:.3e} m/s (largest components): the limits are {TARGET_REACH:e} body sizes away ({far:.3e} m) and {TARGET_REACH:e} body sizes per step of {h} s ({fast:.3e} m/s)",
                i + 1,
            )));
        }
    }
    Ok(())
}

/// The step's bounds on the activations: the exciters' `lower` and
/// `upper`, narrowed around the previous activations `a_prev` by how far
/// first-order activation dynamics move in `h` s (the time constants of
/// `p`; a time constant of 0 leaves its side as it is):
///
/// ```text
///   a ≤ a_prev + (u − a_prev)(1 − e^(−h/τ_act)),   a ≥ l + (a_prev − l) e^(−h/τ_deact)
/// ```
///
/// with `a_prev` first clamped into [l, u], so the bounds stay ordered and
/// contain it (the QP's warm start) even after the exciters' bounds
/// changed.
fn activation_bounds(
    lower: &[f64],
    upper: &[f64],
    a_prev: &[f64],
    h: f64,
    p: &InverseParams,
) -> (Vec<f64>, Vec<f64>) {
    let rise = 1.0 - (-h / p.activation_time).exp();
    let keep = (-h / p.deactivation_time).exp();
    lower
        .iter()
        .zip(upper)
        .zip(a_prev)
        .map(|((&l, &u), &a)| {
            // (not `clamp`, which panics on bounds out of order: those are
            // the QP's to refuse)
            let a = a.max(l).min(u);
            (l + (a - l) * keep, a + (u - a) * rise)
        })
        .unzip()
}

/// How the desired velocity v* is formed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrackingLaw {
    /// v* = v_t + (x_t − x)/T, T in s.
    Chase { time: f64 },
    /// v* = v_t + h·kp·(x_t − x) + h·kd·(v_t − v), kp in 1/s², kd in 1/s.
    Pd { kp: f64, kd: f64 },
}

/// Which sensitivity computation to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensitivity {
    /// The cheaper of the two: direct when n·N ≤ m (n exciters, m target
    /// coordinates, N = `StepParams::matrix_reuse`, the steps one set of
    /// adjoint solves serves), else adjoint.
    Auto,
    Direct,
    Adjoint,
}

/// Controller parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct InverseParams {
    /// Weight of the motion term w_m (dimensionless after normalisation). 1.
    pub w_motion: f64,
    /// L2 weight w_a. 0.01: the published controller's default.
    pub w_l2: f64,
    /// Damping weight w_d on ‖a − a_prev‖². 0.01: enough to stop
    /// step-to-step chattering between transverse exciters under hard
    /// incompressibility, small against the motion term.
    pub w_damping: f64,
    pub law: TrackingLaw,
    /// Scale the motion term by 1/‖H_v‖_F (the published normalisation).
    pub normalise: bool,
    pub sensitivity: Sensitivity,
    pub backend: QpBackend,
    /// Per-exciter bounds; empty = 0 and 1 for every exciter.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// Per-target-point weights; empty = 1 for every point.
    pub target_weights: Vec<f64>,
    /// Activation time constant τ_act, s: in one step of h an activation
    /// rises at most to a + (u − a)(1 − e^(−h/τ_act)) (u its upper bound),
    /// as first-order activation dynamics driven by full excitation would.
    /// 0.015 s: OpenSim's `Thelen2003Muscle` default. Without it a target
    /// a few mm off asked for a jump from rest to full activation in one
    /// step, which crushed the tongue (review, session 20). 0: no bound.
    pub activation_time: f64,
    /// Deactivation time constant τ_deact, s: an activation falls at most
    /// to l + (a − l) e^(−h/τ_deact) (l its lower bound) in one step; 0 (the
    /// default): no bound. Measured on the tongue with targets held a step
    /// away, OpenSim's 0.05 s made tracking worse (1.5 mm away: 0.20 mm
    /// off after three steps against 0.06) and the step no more robust (a
    /// 30 mm step failed with it and runs without): the muscles that must
    /// let go to stop a motion cannot.
    pub deactivation_time: f64,
    /// Refine the sensitivity solves like the velocity solve. false: they
    /// are single back-substitutions (half the cost), whose relative
    /// residual (≈ 1e-9, from the condensed constraints' compliance, see
    /// [`crate::kkt`]) only enters the QP's H_v and v₀, never the step: the
    /// step is always a refined forward solve with the chosen activations.
    /// In the target velocities that residual is larger (measured in
    /// review, session 22, asking for the velocities of a known step):
    /// their prediction is off by up to 1.8e-4 of them on the tongue (21
    /// muscles) and 1.5e-6–6.8e-6 on the hard-incompressible tentacle,
    /// 1e-13 refined, which moves the activations by 7.6e-5 (tongue /r/)
    /// and 4.6e-6 (hard tentacle) under the default weights. With a reused
    /// step matrix and volume constraints the sensitivities keep the
    /// factors' constraint gradients ([`crate::integrator`]) and the
    /// prediction is off by 6–7 % on the hard tentacle (0.8 % refined),
    /// which the chase law corrects over the next steps: on its elongation
    /// plus bend with `matrix_reuse` = 4 the activations differ by up to
    /// 0.14 from refined ones, the RMS tracking error 0.938 against 0.934
    /// mm (the tongue /r/: activations within 1.1e-2).
    pub refine_sensitivities: bool,
}

impl InverseParams {
    /// The bounds of `n` exciters: [`InverseParams::lower`] and
    /// [`InverseParams::upper`] where they have one value per exciter,
    /// else 0 and 1.
    pub fn exciter_bounds(&self, n: usize) -> (Vec<f64>, Vec<f64>) {
        let or = |v: &Vec<f64>, default: f64| {
            if v.len() == n {
                v.clone()
            } else {
                vec![default; n]
            }
        };
        (or(&self.lower, 0.0), or(&self.upper, 1.0))
    }
}

impl Default for InverseParams {
    fn default() -> Self {
        InverseParams {
            w_motion: 1.0,
            w_l2: 0.01,
            w_damping: 0.01,
            law: TrackingLaw::Chase { time: 0.01 },
            normalise: true,
            sensitivity: Sensitivity::Auto,
            backend: QpBackend::Dense,
            lower: Vec::new(),
            upper: Vec::new(),
            target_weights: Vec::new(),
            activation_time: 0.015,
            deactivation_time: 0.0,
            refine_sensitivities: false,
        }
    }
}

/// What one inverse step reports.
#[derive(Clone, Debug)]
pub struct InverseReport {
    pub qp: QpReport,
    /// m/s, RMS over target points of the predicted velocity error |v − v*|.
    pub velocity_residual: f64,
    pub used_adjoint: bool,
    pub kkt_residual: f64,
}

/// The controller: parameters, the QP backend and its warm start.
pub struct Controller {
    pub params: InverseParams,
    solver: Box<dyn QpSolver>,
    backend: QpBackend,
    adjoint: Option<Adjoint>,
    /// the QP's matrix, the row-scaled H_v, kept between steps so that
    /// it is written in one pass, not cloned and then scaled
    qp_matrix: Mat<f64>,
}

/// The adjoint solutions Yᵀ (m × dim) of one factorisation.
struct Adjoint {
    /// [`crate::kkt::KktSolver::factorisation_id`] of the factors
    factorisation: u64,
    set: usize,
    refined: bool,
    yt: Mat<f64>,
}

impl Controller {
    pub fn new(params: InverseParams) -> Controller {
        let backend = params.backend;
        Controller {
            solver: backend.solver(),
            backend,
            params,
            adjoint: None,
            qp_matrix: Mat::new(),
        }
    }

    /// Replaces the QP solver (tests: a backend that ends as a real one
    /// rarely does, e.g. at its iteration limit, which no FMU parameter
    /// reaches).
    #[cfg(test)]
    pub(crate) fn set_solver(&mut self, solver: Box<dyn QpSolver>) {
        self.solver = solver;
    }

    /// The target-point positions x = J_m q (m).
    pub fn points(model: &Model, set: usize, q: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        model.target_sets[set]
            .points
            .iter()
            .map(|p| p.nodes.iter().map(|&(n, w)| q[n] * w).sum())
            .collect()
    }

    /// v* of the tracking law (module doc) from the target points'
    /// positions `x` (m) and velocities `v` (m/s) at step k.
    fn desired_velocity(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        xt: &[Vector3<f64>],
        vt: &[Vector3<f64>],
        h: f64,
    ) -> Vec<Vector3<f64>> {
        (0..x.len())
            .map(|i| match self.params.law {
                TrackingLaw::Chase { time } => vt[i] + (xt[i] - x[i]) / time,
                TrackingLaw::Pd { kp, kd } => {
                    vt[i] + (xt[i] - x[i]) * (h * kp) + (vt[i] - v[i]) * (h * kd)
                }
            })
            .collect()
    }

    /// One inverse step: targets x_t (start of step) and their velocities
    /// v_t; computes the activations, takes the step, and returns them.
    pub fn step(
        &mut self,
        model: &Model,
        set: usize,
        integrator: &mut Integrator,
        state: &mut State,
        xt: &[Vector3<f64>],
        vt: &[Vector3<f64>],
    ) -> Result<(Vec<f64>, InverseReport), StepError> {
        let points = &model.target_sets[set].points;
        if xt.len() != points.len() || vt.len() != points.len() {
            return Err(StepError::BadInput(format!(
                "{} targets for {} target points",
                xt.len(),
                points.len()
            )));
        }
        if let Some(i) = xt
            .iter()
            .chain(vt)
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(StepError::BadInput(format!(
                "target {} is not finite",
                i % points.len() + 1
            )));
        }
        // the target points' positions and velocities at step k (the reach
        // check's and the desired velocity's)
        let x = Controller::points(model, set, &state.q);
        let v = Controller::points(model, set, &state.u);
        check_reach(xt, vt, &x, integrator.body_size(), integrator.params.h)?;
        if self.backend != self.params.backend {
            self.backend = self.params.backend;
            self.solver = self.backend.solver();
        }
        let h = integrator.params.h;
        let n_ex = model.n_exciters();
        let m = 3 * points.len();
        integrator.prepare(model, state)?;

        // sensitivities
        let t0 = Instant::now();
        let adjoint = match self.params.sensitivity {
            Sensitivity::Auto => n_ex * integrator.params.matrix_reuse.max(1) as usize > m,
            Sensitivity::Direct => false,
            Sensitivity::Adjoint => true,
        };
        let (hv, v0, direct) = sensitivities(
            model,
            set,
            integrator,
            adjoint.then_some(&mut self.adjoint),
            self.params.refine_sensitivities,
        );
        integrator.timings.sensitivities = t0.elapsed().as_secs_f64();

        // QP
        let t1 = Instant::now();
        let vstar = self.desired_velocity(&x, &v, xt, vt, h);
        let a = self.solve_qp(model, &hv, &v0, &vstar, &state.activation, h);
        let (a, qp_report) = a;
        integrator.timings.qp = t1.elapsed().as_secs_f64();

        // the step with the chosen activations: a refined forward solve,
        // started from the direct sensitivities' combination when there is one
        let (x, kkt_residual) = match direct {
            Some(xs) => {
                let weights = Mat::from_fn(n_ex + 1, 1, |j, _| if j == 0 { 1.0 } else { a[j - 1] });
                integrator.refine_velocities(&a, &xs * &weights)?
            }
            None => integrator.solve_velocities(&a)?,
        };
        // the predicted v = v₀ + H_v a (a matrix product: vectorised)
        let hv_a = &hv * Mat::from_fn(n_ex, 1, |j, _| a[j]);
        let mut velocity_residual = 0.0;
        for i in 0..m {
            let v = v0[i] + hv_a[(i, 0)];
            velocity_residual += (v - vstar[i / 3][i % 3]).powi(2);
        }
        let velocity_residual = (velocity_residual / points.len() as f64).sqrt();
        integrator.commit(model, state, &x, &a)?;
        Ok((
            a,
            InverseReport {
                qp: qp_report,
                velocity_residual,
                used_adjoint: adjoint,
                kkt_residual,
            },
        ))
    }

    fn solve_qp(
        &mut self,
        model: &Model,
        hv: &Mat<f64>,
        v0: &[f64],
        vstar: &[Vector3<f64>],
        a_prev: &[f64],
        h: f64,
    ) -> (Vec<f64>, QpReport) {
        let p = &self.params;
        let n = model.n_exciters();
        let m = v0.len();
        let frob = if p.normalise { frobenius_norm(hv) } else { 0.0 };
        let s = if frob > 0.0 { 1.0 / frob } else { 1.0 };
        let tw = |i: usize| p.target_weights.get(i / 3).copied().unwrap_or(1.0);
        let row_scale: Vec<f64> = (0..m).map(|i| (p.w_motion * tw(i)).sqrt() * s).collect();
        // row-scaled copy, column by column (a closure per entry, with its
        // bounds checks, was 2 % of the 276-fibre step)
        let a_mat = &mut self.qp_matrix;
        if a_mat.shape() != (m, n) {
            *a_mat = Mat::zeros(m, n);
        }
        for j in 0..n {
            let col = a_mat.col_as_slice_mut(j).iter_mut();
            for ((v, &h), &r) in col.zip(hv.col_as_slice(j)).zip(&row_scale) {
                *v = h * r;
            }
        }
        let b: Vec<f64> = (0..m)
            .map(|i| row_scale[i] * (vstar[i / 3][i % 3] - v0[i]))
            .collect();
        let wsum: f64 = model.exciters.iter().map(|e| e.weight).sum();
        let diag: Vec<f64> = model
            .exciters
            .iter()
            .map(|e| (p.w_l2 * e.weight + p.w_damping) / wsum)
            .collect();
        let linear: Vec<f64> = a_prev
            .iter()
            .map(|ap| -2.0 * p.w_damping / wsum * ap)
            .collect();
        let (lower, upper) = p.exciter_bounds(n);
        let (lower, upper) = activation_bounds(&lower, &upper, a_prev, h, p);
        let problem = LsqBoxProblem {
            a: a_mat.as_ref(),
            b: &b,
            diag: &diag,
            linear: &linear,
            lower: &lower,
            upper: &upper,
        };
        let mut x: Vec<f64> = a_prev.to_vec();
        let report = self.solver.solve(&problem, &mut x);
        if report.status == QpStatus::NumericalFailure && !x.iter().all(|v| v.is_finite()) {
            x = lower.clone();
        }
        (x, report)
    }
}

/// ‖H‖_F as the square root of the plain sum of squares, unless that sum
/// over- or underflows (entries beyond about 10^±150), where faer's scaled
/// `norm_l2` takes over. The scaled norm costs 141 µs for the 48 × 276
/// H_v of the tentacle's fibres and 741 µs for the tongue's 42 × 1574,
/// against 3.4 and 21 µs for the plain sum (measured); the two agree to
/// round-off, and within the fast path's range the lost subnormal parts
/// weigh at most ~10⁻¹¹ of the result.
fn frobenius_norm(h: &Mat<f64>) -> f64 {
    let squares = h.squared_norm_l2();
    if squares.is_finite() && squares >= f64::MIN_POSITIVE / f64::EPSILON {
        squares.sqrt()
    } else {
        h.norm_l2()
    }
}

/// H_v (m × n) and v₀ (m), by m adjoint solves (`adjoint`: where their
/// solutions are kept, reused while the factors are the same, unless they
/// are refined against a K with volume constraints) or n + 1
/// direct ones; the direct ones also return their solutions,
/// [K⁻¹ b₀, K⁻¹ hΛ] (dim × (n + 1)).
fn sensitivities(
    model: &Model,
    set: usize,
    integrator: &mut Integrator,
    adjoint: Option<&mut Option<Adjoint>>,
    refine: bool,
) -> (Mat<f64>, Vec<f64>, Option<Mat<f64>>) {
    let n_ex = model.n_exciters();
    let h = integrator.params.h;
    let dim = integrator.dim();
    let points = &model.target_sets[set].points;
    let m = 3 * points.len();
    // J_m as (row, dof, weight); attached nodes move at their prescribed
    // velocity whatever the activations
    let mut jm = Vec::new();
    let mut v_attached = vec![0.0; m];
    for (p, pt) in points.iter().enumerate() {
        for &(node, w) in &pt.nodes {
            for c in 0..3 {
                match model.dof_base[node] {
                    Some(b) => jm.push((3 * p + c, b + c, w)),
                    None => {
                        v_attached[3 * p + c] +=
                            w * integrator.assembly.attachment.velocity[node][c]
                    }
                }
            }
        }
    }
    if let Some(kept) = adjoint {
        let factorisation = integrator.assembly.kkt.factorisation_id();
        // refined solutions are against K, whose G changes at every step
        // of reused factors (see `crate::kkt`): kept only without volume
        // constraints, so that a restored state replays them bit for bit
        let constrained = integrator.assembly.n_c > 0;
        let valid = |a: &&mut Adjoint| {
            a.factorisation == factorisation
                && a.set == set
                && a.refined == refine
                && !(refine && constrained)
        };
        if kept.as_mut().filter(valid).is_none() {
            let mut y = Mat::zeros(dim, m);
            for &(r, d, w) in &jm {
                y[(d, r)] += w;
            }
            if refine {
                integrator.solve_in_place_with(y.as_mut(), true);
            } else {
                let support: Vec<usize> = jm.iter().map(|&(_, d, _)| d).collect();
                integrator
                    .assembly
                    .kkt
                    .back_substitute_supported(y.as_mut(), &support);
            }
            *kept = Some(Adjoint {
                factorisation,
                set,
                refined: refine,
                yt: y.transpose().to_owned(),
            });
        }
        let yt = &kept.as_ref().expect("kept above").yt;
        let rhs0 = &integrator.assembly.rhs0;
        let mut hv = Mat::<f64>::zeros(m, n_ex);
        pulp::Arch::new().dispatch(AdjointColumns {
            yt,
            columns: &integrator.assembly.exciter_columns,
            h,
            hv: &mut hv,
        });
        // v₀ = Yᵀ b₀ as a matrix product (a running sum per column is a
        // chain of dependent additions; 1574 fibres: 3.72 → 3.58 ms)
        let y_b0 = yt * Mat::from_fn(dim, 1, |d, _| rhs0[d]);
        let v0 = (0..m).map(|i| v_attached[i] + y_b0[(i, 0)]).collect();
        (hv, v0, None)
    } else {
        let mut x = Mat::zeros(dim, n_ex + 1);
        for (d, &b) in integrator.assembly.rhs0.iter().enumerate() {
            x[(d, 0)] = b;
        }
        for (j, col) in integrator.assembly.exciter_columns.iter().enumerate() {
            for &(d, f) in col {
                x[(d, j + 1)] += h * f;
            }
        }
        integrator.solve_in_place_with(x.as_mut(), refine);
        let mut hv = Mat::zeros(m, n_ex);
        let mut v0 = v_attached;
        for &(r, d, w) in &jm {
            v0[r] += w * x[(d, 0)];
            for j in 0..n_ex {
                hv[(r, j)] += w * x[(d, j + 1)];
            }
        }
        (hv, v0, Some(x))
    }
}

/// H_v[:, j] = h Σ_d Λ_dj Y[d, :], the adjoint path's exciter columns:
/// with Yᵀ stored, each entry of Λ scales a contiguous row of Y (measured
/// on the tongue's 1574 fibres: sensitivities 3.86 → 3.72 ms against
/// strided gathers). Compiled for the widest instruction set the processor
/// has (`pulp` dispatch: four lanes with AVX2 instead of SSE2's two; the
/// same arithmetic, so the same bits). Measured with `matrix_reuse` = 4,
/// where each step forms H_v from the kept Yᵀ (two interleaved runs;
/// `benches/README.md` gives three more): the tentacle's
/// sensitivities 0.083–0.089 → 0.074–0.077 ms per step (16 exciters) and
/// 0.084–0.085 → 0.077–0.078 ms (276 fibres).
struct AdjointColumns<'a> {
    yt: &'a Mat<f64>,
    columns: &'a [Vec<(usize, f64)>],
    /// s
    h: f64,
    /// m × n, zero on entry
    hv: &'a mut Mat<f64>,
}

impl pulp::WithSimd for AdjointColumns<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        for (j, col) in self.columns.iter().enumerate() {
            let out = self.hv.col_as_slice_mut(j);
            for &(d, f) in col {
                for (o, yv) in out.iter_mut().zip(self.yt.col_as_slice(d)) {
                    *o += self.h * f * yv;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
