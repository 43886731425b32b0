//! A simulation: the model, its state, the integrator and the inverse
//! controller, with the inputs of the current communication interval. This
//! is the object an FMU instance drives.
//!
//! Inputs are the targets x_t (m) of the chosen target set at the start of
//! an interval, optionally their velocities v_t (m/s), and, in forward mode,
//! the exciter excitations. Within an interval of several internal steps the
//! targets are extrapolated linearly, x_t(t) = x_t(t₀) + v_t·(t − t₀); with
//! no velocity given they are held.
//!
//! The attachment frames' poses are inputs the same way: a pose at t₀ and
//! its rate; every internal step ends with the frames at the extrapolated
//! pose ([`crate::frame`]). Targets are world coordinates, or, with
//! [`Simulation::target_frame`], coordinates in a frame's rest coordinates
//! (a target point that rides on the jaw): the world target is then
//! `p + R (x_t − o)` with that frame's pose. Markers are world
//! coordinates. [`Simulation::wrenches`] is the mean, over the last
//! [`Simulation::advance`], of the wrench the tissue exerted on each frame.

#![forbid(unsafe_code)]

mod advance;

use crate::assembly::StepParams;
use crate::frame::{Pose, Wrench};
use crate::integrator::{Integrator, StepError, StepTimings};
use crate::inverse::{self, qp::QpStatus, Controller, InverseParams};
use crate::model::Model;
use crate::state::{finite_vectors, Linearisation, ProjectionBasis, State};
use nalgebra::Vector3;
use std::sync::Arc;

/// The share of an exciter's range above which [`Simulation::at_full_activation`]
/// counts it as fully active: 0.99. First-order activation dynamics
/// (τ_act = 15 ms, h = 10 ms) bring a muscle driven from rest to 0.99 in
/// seven steps, and with τ_act > 0 never to 1.
pub const FULL_ACTIVATION: f64 = 0.99;

/// What the simulation computes the activations from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Activations from the inverse controller tracking the targets.
    Inverse,
    /// Activations = the excitation inputs (clamped to [0, 1]).
    Forward,
}

/// Figures of the last internal step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSummary {
    /// QP status code (0 optimal, 1 iteration limit, 2 numerical failure;
    /// -1 in forward mode)
    pub qp_status: i32,
    /// m, RMS over target points of |x − x_t| at the end of the step
    pub tracking_error: f64,
    pub kkt_residual: f64,
    pub timings: StepTimings,
}

pub struct Simulation {
    pub model: Arc<Model>,
    pub state: State,
    pub integrator: Integrator,
    pub controller: Controller,
    pub mode: Mode,
    /// index of the tracked target set
    pub target_set: usize,
    /// m, the targets at `target_time`
    pub targets: Vec<Vector3<f64>>,
    /// m/s
    pub target_velocities: Vec<Vector3<f64>>,
    /// s, the time the targets refer to
    pub target_time: f64,
    /// forward-mode excitations, one per exciter
    pub excitation: Vec<f64>,
    /// the frames' poses at `target_time` (inputs), one per model frame
    pub frame_poses: Vec<Pose>,
    /// their rates (m/s, rad/s)
    pub frame_rates: Vec<Pose>,
    /// `None`: targets in world coordinates; `Some(f)`: in frame f's rest
    /// coordinates
    pub target_frame: Option<usize>,
    /// the mean wrench on each frame over the last `advance` (N, N·m)
    pub wrenches: Vec<Wrench>,
    /// the exciters that reached full activation ([`FULL_ACTIVATION`]) from
    /// below in an internal step of the last `advance`, in the order they
    /// did: the FMU's warning (not part of a snapshot; an exciter that
    /// reached it and fell back within one communication step had gone
    /// unreported, review, session 22)
    pub reached_full_activation: Vec<usize>,
    pub last: StepSummary,
}

impl Snapshot {
    /// The first field that is not finite (or, for the linearisation's
    /// step length, not positive), by name (no run writes one: a snapshot
    /// with one was edited, e.g. serialised bytes whose checksum was
    /// recomputed).
    pub fn invalid_field(&self) -> Option<&'static str> {
        let vectors = finite_vectors;
        let numbers = crate::lanes::all_finite;
        let poses = |v: &[Pose]| v.iter().all(|p| numbers(&p.to_array()));
        let st = &self.state;
        let linearisation = st.linearisation.as_ref().is_none_or(|l| {
            // (a positive step length too: no run writes another, and
            // a reused matrix's h is the step a tiny one may take)
            vectors(&l.q) && numbers(&l.activation) && l.h.is_finite() && l.h > 0.0
        });
        let fields = [
            ("time", st.time.is_finite()),
            ("positions", vectors(&st.q)),
            ("velocities", vectors(&st.u)),
            ("activations", numbers(&st.activation)),
            ("frame poses", poses(&st.frames)),
            ("step matrix linearisation", linearisation),
            (
                "projection basis",
                st.projection.as_ref().is_none_or(|p| vectors(&p.q)),
            ),
            ("targets", vectors(&self.targets)),
            ("target velocities", vectors(&self.target_velocities)),
            ("target time", self.target_time.is_finite()),
            ("excitations", numbers(&self.excitation)),
            ("frame pose inputs", poses(&self.frame_poses)),
            ("frame pose rates", poses(&self.frame_rates)),
            (
                "frame wrenches",
                self.wrenches.iter().all(|w| numbers(&w.to_array())),
            ),
        ];
        fields.iter().find(|(_, ok)| !ok).map(|(name, _)| *name)
    }
}

impl Simulation {
    /// A simulation at rest with the targets at the rest positions.
    pub fn new(model: Arc<Model>, target_set: &str) -> Result<Simulation, String> {
        let set = model
            .target_sets
            .iter()
            .position(|t| t.name == target_set)
            .ok_or_else(|| format!("model {:?} has no target set {target_set:?}", model.name))?;
        let params = StepParams::from_model(&model);
        let integrator = Integrator::new(&model, params).map_err(|e| e.to_string())?;
        let state = State::rest(&model);
        let targets = Controller::points(&model, set, &state.q);
        Ok(Simulation {
            integrator,
            controller: Controller::new(InverseParams::default()),
            mode: Mode::Inverse,
            target_set: set,
            target_velocities: vec![Vector3::zeros(); targets.len()],
            targets,
            target_time: 0.0,
            excitation: vec![0.0; model.n_exciters()],
            frame_poses: state.frames.clone(),
            frame_rates: vec![Pose::default(); model.frames.len()],
            target_frame: None,
            wrenches: vec![Wrench::default(); model.frames.len()],
            reached_full_activation: Vec::new(),
            last: StepSummary {
                qp_status: -1,
                tracking_error: 0.0,
                kkt_residual: 0.0,
                timings: StepTimings::default(),
            },
            state,
            model,
        })
    }

    /// Changes the step parameters; a change of incompressibility rebuilds
    /// the sparsity pattern.
    pub fn set_step_params(&mut self, params: StepParams) -> Result<(), String> {
        if params.incompressibility != self.integrator.params.incompressibility {
            self.integrator = Integrator::new(&self.model, params).map_err(|e| e.to_string())?;
        } else {
            self.integrator.params = params;
        }
        Ok(())
    }

    /// The exciters whose activation is at least [`FULL_ACTIVATION`] of
    /// the way from their lower to their upper bound: muscles giving all
    /// they have (with first-order activation dynamics an activation
    /// approaches its bound without reaching it).
    pub fn at_full_activation(&self) -> Vec<usize> {
        let a = &self.state.activation;
        let (lower, upper) = self.controller.params.exciter_bounds(a.len());
        (0..a.len())
            .filter(|&j| a[j] >= lower[j] + FULL_ACTIVATION * (upper[j] - lower[j]))
            .collect()
    }

    /// Target-point positions now, m.
    pub fn markers(&self) -> Vec<Vector3<f64>> {
        Controller::points(&self.model, self.target_set, &self.state.q)
    }

    /// The targets extrapolated to time t.
    pub fn targets_at(&self, t: f64) -> Vec<Vector3<f64>> {
        let dt = t - self.target_time;
        self.targets
            .iter()
            .zip(&self.target_velocities)
            .map(|(x, v)| x + v * dt)
            .collect()
    }

    /// The frames' input poses extrapolated to time t.
    pub fn frame_poses_at(&self, t: f64) -> Vec<Pose> {
        let dt = t - self.target_time;
        self.frame_poses
            .iter()
            .zip(&self.frame_rates)
            .map(|(p, r)| p.advanced(r, dt))
            .collect()
    }

    /// Moves the targets and frame poses to their extrapolated values at
    /// `t` and makes `t` the time they refer to.
    pub fn rebase_inputs(&mut self, t: f64) {
        if self.target_time != t {
            self.targets = self.targets_at(t);
            self.frame_poses = self.frame_poses_at(t);
            self.target_time = t;
        }
    }

    /// Targets `local` in world coordinates with the target frame at `pose`
    /// (`poses`: one per frame).
    fn to_world(&self, local: Vec<Vector3<f64>>, poses: &[Pose]) -> Vec<Vector3<f64>> {
        match self.target_frame {
            None => local,
            Some(f) => {
                let place = poses[f].placer(self.model.frames[f].origin);
                local.iter().map(place).collect()
            }
        }
    }

    /// The targets at time t in world coordinates, with the frames where
    /// the state has them.
    pub fn world_targets_at(&self, t: f64) -> Vec<Vector3<f64>> {
        self.to_world(self.targets_at(t), &self.state.frames)
    }

    /// The targets in world coordinates at the start t of an interval of
    /// `duration` s (the frames where the state has them) and their mean
    /// velocity over it, to its end with the frames at `end_poses`.
    fn world_targets_over(
        &self,
        duration: f64,
        end_poses: &[Pose],
    ) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let t = self.state.time;
        let start = self.world_targets_at(t);
        let end = self.to_world(self.targets_at(t + duration), end_poses);
        let v = start
            .iter()
            .zip(&end)
            .map(|(a, b)| (b - a) / duration)
            .collect();
        (start, v)
    }

    /// In inverse mode, refuses (before anything changes) targets that are
    /// not finite in world coordinates at the start of an interval of
    /// `duration` s or in their mean velocity over it (what the first
    /// internal step hands the controller): finite inputs can leave the
    /// range of f64 through the target frame's pose (a base position of
    /// 1e308 is finite, its rate over 10 ms is not); and targets that would
    /// be beyond [`inverse::TARGET_REACH`] of their points (as they are now)
    /// at the start of the last of the interval's `n` internal steps, or
    /// move faster than the limit for that step's length, which the
    /// controller would otherwise refuse at a later internal step, after
    /// the steps before it had changed the state (FMI review, session 20: a
    /// target moving at 5e6 m/s failed at the fourth of ten internal
    /// steps). With a rotating frame the later
    /// internal steps' velocities (chords of an arc) differ a little from
    /// the mean; such a step is still refused by the controller, after the
    /// steps before it.
    fn check_world_targets(&self, duration: f64, n: usize) -> Result<(), StepError> {
        if self.mode != Mode::Inverse {
            return Ok(());
        }
        let t_end = self.state.time + duration;
        let (start, v) = self.world_targets_over(duration, &self.frame_poses_at(t_end));
        let finite = |p: &Vector3<f64>| p.iter().all(|c| c.is_finite());
        let show = |p: &Vector3<f64>| format!("({:e}, {:e}, {:e})", p.x, p.y, p.z);
        if let Some(i) = start
            .iter()
            .zip(&v)
            .position(|(a, v)| !(finite(a) && finite(v)))
        {
            return Err(StepError::BadInput(format!(
                "target {} is not finite in world coordinates over t = {} .. {t_end} s (at {} m, moving at {} m/s, through the target frame's pose)",
                i + 1,
                self.state.time,
                show(&start[i]),
                show(&v[i])
            )));
        }
        // where the targets will be at the start of the last of the n
        // internal steps (the farthest the controller sees them, unless
        // that step is halved), against
        // where their points are now, with the internal steps' length
        let h = duration / n as f64;
        let last = t_end - h;
        let seen: Vec<_> = start
            .iter()
            .zip(&v)
            .map(|(a, v)| a + v * (duration - h))
            .collect();
        let body = self.integrator.body_size();
        inverse::check_reach(&seen, &v, &self.markers(), body, h).map_err(|e| match e {
            StepError::BadInput(m) => StepError::BadInput(format!(
                "at the start of the interval's last internal step, t = {last} s: {m}"
            )),
            other => other,
        })
    }

    /// RMS over target points of |x − x_t(now)| (world), m; scaled by the
    /// largest component, so that it stays finite for any finite targets
    /// (forward mode takes targets of any size).
    pub fn tracking_error(&self) -> f64 {
        let x = self.markers();
        let t = self.world_targets_at(self.state.time);
        let d: Vec<f64> = x
            .iter()
            .zip(&t)
            .flat_map(|(a, b)| (a - b).data.0[0])
            .collect();
        // (NaN if any component is)
        let scale = crate::lanes::max_abs(&d);
        if !(scale > 0.0 && scale.is_finite()) {
            return scale;
        }
        let s: f64 = d.iter().map(|c| (c / scale).powi(2)).sum();
        scale * (s / x.len() as f64).sqrt()
    }

    /// One internal step of size `integrator.params.h`. On error the state
    /// is unchanged. A step with a reused step matrix that diverges or
    /// would crush the tissue is taken again with a fresh one (the state's
    /// linearisation restarts); one that still would crush it is refused
    /// ([`StepError::Crushing`]: [`Simulation::advance`] halves it).
    pub fn step(&mut self) -> Result<StepSummary, StepError> {
        let result = match self.step_once() {
            Err(StepError::Diverged(_) | StepError::Crushing(..))
                if self.integrator.reuses_matrix() =>
            {
                self.integrator.force_fresh = true;
                self.step_once()
            }
            result => result,
        };
        // a fresh matrix asked for this step is not carried into the next
        // one by a step refused before it assembled (the flag is not part
        // of the state, and a restored state must step the same: review,
        // session 22)
        self.integrator.force_fresh = false;
        result
    }

    fn step_once(&mut self) -> Result<StepSummary, StepError> {
        let model = Arc::clone(&self.model);
        let h = self.integrator.params.h;
        let t = self.state.time;
        self.integrator.frames_end = self.frame_poses_at(t + h);
        let qp_status = match self.mode {
            Mode::Forward => {
                if let Some(j) = self.excitation.iter().position(|e| !e.is_finite()) {
                    return Err(StepError::BadInput(format!(
                        "excitation.{} is not finite",
                        model.exciters[j].name
                    )));
                }
                let a: Vec<f64> = self.excitation.iter().map(|e| e.clamp(0.0, 1.0)).collect();
                let r = self.integrator.forward_step(&model, &mut self.state, &a)?;
                self.last.kkt_residual = r.kkt_residual;
                -1
            }
            Mode::Inverse => {
                let (xt, vt) = match self.target_frame {
                    None => (self.targets_at(t), self.target_velocities.clone()),
                    // world targets at both ends of the step, the frame's
                    // motion included
                    Some(_) => self.world_targets_over(h, &self.integrator.frames_end),
                };
                let (_, report) = self.controller.step(
                    &model,
                    self.target_set,
                    &mut self.integrator,
                    &mut self.state,
                    &xt,
                    &vt,
                )?;
                self.last.kkt_residual = report.kkt_residual;
                match report.qp.status {
                    QpStatus::Optimal => 0,
                    QpStatus::IterationLimit => 1,
                    QpStatus::NumericalFailure => 2,
                }
            }
        };
        self.last.qp_status = qp_status;
        self.last.tracking_error = self.tracking_error();
        self.last.timings = self.integrator.timings;
        Ok(self.last)
    }
}

/// Everything that changes during a run, for FMU get/set state and
/// serialisation. Restoring a snapshot and re-running is bit-identical.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub state: State,
    pub targets: Vec<Vector3<f64>>,
    pub target_velocities: Vec<Vector3<f64>>,
    pub target_time: f64,
    pub excitation: Vec<f64>,
    pub frame_poses: Vec<Pose>,
    pub frame_rates: Vec<Pose>,
    pub wrenches: Vec<Wrench>,
    pub last: StepSummary,
}

impl Simulation {
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            state: self.state.clone(),
            targets: self.targets.clone(),
            target_velocities: self.target_velocities.clone(),
            target_time: self.target_time,
            excitation: self.excitation.clone(),
            frame_poses: self.frame_poses.clone(),
            frame_rates: self.frame_rates.clone(),
            wrenches: self.wrenches.clone(),
            last: self.last,
        }
    }

    /// Restores a snapshot of this model (sizes are checked).
    pub fn restore(&mut self, s: &Snapshot) -> Result<(), String> {
        let ok = s.state.q.len() == self.state.q.len()
            && s.state.u.len() == self.state.u.len()
            && s.state.activation.len() == self.state.activation.len()
            && s.targets.len() == self.targets.len()
            && s.target_velocities.len() == self.targets.len()
            && s.excitation.len() == self.excitation.len()
            && s.state.frames.len() == self.frame_poses.len()
            && s.frame_poses.len() == self.frame_poses.len()
            && s.frame_rates.len() == self.frame_poses.len()
            && s.wrenches.len() == self.frame_poses.len();
        if !ok {
            return Err("the saved state does not fit this model (sizes differ)".into());
        }
        self.state = s.state.clone();
        self.targets = s.targets.clone();
        self.target_velocities = s.target_velocities.clone();
        self.target_time = s.target_time;
        self.excitation = s.excitation.clone();
        self.frame_poses = s.frame_poses.clone();
        self.frame_rates = s.frame_rates.clone();
        self.wrenches = s.wrenches.clone();
        self.last = s.last;
        Ok(())
    }
}

/// A reused matrix's point in a snapshot's bytes: its age, the positions
/// and (for the step matrix) its h and the activations.
type Aged<Q, A> = (u32, Q, A);
type ReadPoint = Aged<Vec<Vector3<f64>>, Vec<f64>>;

impl Snapshot {
    /// Little-endian payload: counts, then every float of the snapshot in a
    /// fixed order (no framing: the FMI layer adds magic, version, model hash
    /// and checksum).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let put = |out: &mut Vec<u8>, v: f64| out.extend_from_slice(&v.to_le_bytes());
        let put_u = |out: &mut Vec<u8>, v: u64| out.extend_from_slice(&v.to_le_bytes());
        let s = &self.state;
        for len in [
            s.q.len(),
            s.activation.len(),
            self.targets.len(),
            self.excitation.len(),
            self.frame_poses.len(),
        ] {
            put_u(&mut out, len as u64);
        }
        put(&mut out, s.time);
        put_u(&mut out, s.steps);
        for v in
            s.q.iter()
                .chain(&s.u)
                .chain(&self.targets)
                .chain(&self.target_velocities)
        {
            v.iter().for_each(|&c| put(&mut out, c));
        }
        s.activation
            .iter()
            .chain(&self.excitation)
            .for_each(|&a| put(&mut out, a));
        for p in s
            .frames
            .iter()
            .chain(&self.frame_poses)
            .chain(&self.frame_rates)
        {
            p.to_array().iter().for_each(|&c| put(&mut out, c));
        }
        for w in &self.wrenches {
            w.to_array().iter().for_each(|&c| put(&mut out, c));
        }
        put(&mut out, self.target_time);
        put_u(&mut out, self.last.qp_status as i64 as u64);
        put(&mut out, self.last.tracking_error);
        put(&mut out, self.last.kkt_residual);
        // what the reused matrices were assembled at: an age (0 = none),
        // the positions, for the step matrix its h and activations
        let aged = |out: &mut Vec<u8>, at: Option<Aged<&[Vector3<f64>], &[f64]>>| match at {
            None => put_u(out, 0),
            Some((age, q, extra)) => {
                put_u(out, u64::from(age.max(1)));
                q.iter()
                    .flat_map(|v| v.iter())
                    .chain(extra)
                    .for_each(|&c| put(out, c));
            }
        };
        // the step matrix's: its h, then its activations
        let l = s.linearisation.as_ref();
        let extra = l.map_or_else(Vec::new, |l| [&[l.h][..], &l.activation].concat());
        aged(&mut out, l.map(|l| (l.age, &l.q[..], &extra[..])));
        let b = s.projection.as_ref();
        aged(&mut out, b.map(|b| (b.age, &b.q[..], &[][..])));
        out
    }

    /// Inverse of [`Snapshot::to_bytes`]; errors on a wrong length.
    pub fn from_bytes(bytes: &[u8]) -> Result<Snapshot, String> {
        let mut pos = 0usize;
        let mut take = || -> Result<[u8; 8], String> {
            let b = bytes.get(pos..pos + 8).ok_or("saved state is truncated")?;
            pos += 8;
            Ok(b.try_into().expect("8 bytes"))
        };
        let mut counts = [0usize; 5];
        for c in &mut counts {
            *c = usize::try_from(u64::from_le_bytes(take()?)).map_err(|_| "bad count")?;
            if *c > bytes.len() {
                return Err("saved state has an impossible count".into());
            }
        }
        let [nq, na, nt, ne, nf] = counts;
        let time = f64::from_le_bytes(take()?);
        let steps = u64::from_le_bytes(take()?);
        let mut vecs = |n: usize| -> Result<Vec<Vector3<f64>>, String> {
            (0..n)
                .map(|_| {
                    Ok(Vector3::new(
                        f64::from_le_bytes(take()?),
                        f64::from_le_bytes(take()?),
                        f64::from_le_bytes(take()?),
                    ))
                })
                .collect()
        };
        let q = vecs(nq)?;
        let u = vecs(nq)?;
        let targets = vecs(nt)?;
        let target_velocities = vecs(nt)?;
        let mut floats = |n: usize| -> Result<Vec<f64>, String> {
            (0..n).map(|_| Ok(f64::from_le_bytes(take()?))).collect()
        };
        let activation = floats(na)?;
        let excitation = floats(ne)?;
        let mut sixes = |n: usize| -> Result<Vec<[f64; 6]>, String> {
            (0..n)
                .map(|_| Ok(floats(6)?.try_into().expect("six")))
                .collect()
        };
        let frames: Vec<Pose> = sixes(nf)?.into_iter().map(Pose::from_array).collect();
        let frame_poses = sixes(nf)?.into_iter().map(Pose::from_array).collect();
        let frame_rates = sixes(nf)?.into_iter().map(Pose::from_array).collect();
        let wrenches = sixes(nf)?.into_iter().map(Wrench::from_array).collect();
        let rest = floats(4)?;
        // an age (0: none), then the positions and `extra` more floats
        let mut aged = |extra: usize| -> Result<Option<ReadPoint>, String> {
            let age = u32::try_from(floats(1)?[0].to_bits()).map_err(|_| "bad age")?;
            if age == 0 {
                return Ok(None);
            }
            let q = floats(3 * nq)?;
            let q = q.chunks(3).map(Vector3::from_column_slice).collect();
            Ok(Some((age, q, floats(extra)?)))
        };
        let linearisation = aged(1 + na)?.map(|(age, q, mut activation)| {
            let h = activation.remove(0);
            Linearisation {
                q,
                activation,
                h,
                age,
            }
        });
        let projection = aged(0)?.map(|(age, q, _)| ProjectionBasis { q, age });
        if pos != bytes.len() {
            return Err("saved state has trailing bytes".into());
        }
        Ok(Snapshot {
            state: State {
                time,
                steps,
                q,
                u,
                activation,
                frames,
                linearisation,
                projection,
            },
            targets,
            target_velocities,
            target_time: rest[0],
            excitation,
            frame_poses,
            frame_rates,
            wrenches,
            last: StepSummary {
                qp_status: rest[1].to_bits() as i64 as i32,
                tracking_error: rest[2],
                kkt_residual: rest[3],
                timings: StepTimings::default(),
            },
        })
    }
}
