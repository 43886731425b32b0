//! One FMU instance: the simulation it drives, its parameters, the state
//! machine and the logger. Safe Rust: `ffi` turns the C arguments into
//! slices and strings and calls these methods through [`Instance::call`],
//! which checks the state machine first.
//!
//! Errors: see [`super::session`] (rejected, discarded, failed).
//!
//! Inputs: a target input set at the current time is the target at that
//! time; with an order-1 input derivative it moves with that velocity
//! within the next step (the controller also uses it as the target
//! velocity); an input set without a derivative is held over the step.
//! Inputs not set again keep their last value and velocity (extrapolated).
//! The frames' pose inputs work the same way, except that a pose set
//! without a derivative moves with the difference of the last two poses
//! set (see [`super::ports`]).

#![forbid(unsafe_code)]

use super::component::{Body, Component, ComponentState};
use super::config::Exciters;
use super::definition::FmuDefinition;
use super::logger::{Category, Logger};
use super::resources;
use super::saved_state::SavedState;
use super::session::{self, FmiError, FmiResult, Session};
use super::state_machine::{Function, MachineState};
use super::types::Status;
use super::variables::{
    Binding, Causality, Param, Settings, Value, VarType, Variability, Variable,
};
use crate::integrator::StepError;
use crate::sim::{Mode, Simulation};
use nalgebra::Vector3;
use std::sync::Arc;

pub struct Instance {
    pub def: Arc<FmuDefinition>,
    session: Session,
    sim: Simulation,
    settings: Settings,
    defaults: Settings,
    /// per target coordinate, then per frame pose component, since the
    /// last step
    value_set: Vec<bool>,
    derivative_set: Vec<bool>,
    /// per frame pose component: (time, value) of the last value set
    pose_history: Vec<Option<(f64, f64)>>,
    resource_dir: String,
}

impl Instance {
    /// `fmi2Instantiate` after the pointer checks: loads the resources,
    /// checks the GUID, builds the simulation.
    pub fn instantiate(
        name: &str,
        guid: &str,
        resource_location: &str,
        logger: Logger,
    ) -> Result<Instance, (String, Logger)> {
        let loaded = resources::load_checked(resource_location, guid, resources::load, |d| {
            (d.guid.clone(), format!("model {:?}", d.config.name))
        });
        let (def, dir) = match loaded {
            Ok(x) => x,
            Err(e) => return Err((e, logger)),
        };
        match Instance::new(name, Arc::new(def), logger, dir.display().to_string()) {
            Ok(i) => Ok(i),
            Err((e, l)) => Err((format!("fmi2Instantiate: {e}"), l)),
        }
    }

    /// An instance of an already loaded definition (no GUID check).
    pub fn new(
        name: &str,
        def: Arc<FmuDefinition>,
        logger: Logger,
        resource_dir: String,
    ) -> Result<Instance, (String, Logger)> {
        let defaults = Settings::defaults(&def.model);
        let sim = match Instance::fresh_simulation(&def, &defaults) {
            Ok(s) => s,
            Err(e) => return Err((e, logger)),
        };
        let n_pose = 6 * def.model.frames.len();
        let n = 3 * def.variables.n_points + n_pose;
        let inst = Instance {
            session: Session::new(name, logger),
            sim,
            settings: defaults.clone(),
            defaults,
            value_set: vec![false; n],
            derivative_set: vec![false; n],
            pose_history: vec![None; n_pose],
            resource_dir,
            def,
        };
        inst.session.event(&format!(
            "instantiated {:?}: model {:?}, {} exciters ({}), {} target points of set {:?}, {} variables; resources in {}",
            inst.def.config.name,
            inst.def.model.name,
            inst.def.model.n_exciters(),
            match inst.def.config.exciters {
                Exciters::File => "from the model file",
                Exciters::PerFibre => "one per fibre",
            },
            inst.def.variables.n_points,
            inst.def.config.target_set,
            inst.def.variables.variables.len(),
            inst.resource_dir
        ));
        Ok(inst)
    }

    fn fresh_simulation(def: &FmuDefinition, settings: &Settings) -> Result<Simulation, String> {
        let mut sim = Simulation::new(Arc::clone(&def.model), &def.config.target_set)?;
        settings.apply(&mut sim)?;
        Ok(sim)
    }

    pub fn state(&self) -> MachineState {
        self.session.machine
    }

    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    pub fn logger(&self) -> &Logger {
        &self.session.logger
    }

    /// Runs `body` if `f` is allowed in the current state; logs and applies
    /// the outcome of an error.
    pub fn call(
        &mut self,
        f: Function,
        body: impl FnOnce(&mut Instance) -> FmiResult<Status>,
    ) -> Status {
        session::call(self, |i| &mut i.session, f, body)
    }

    // ----- variables ----------------------------------------------------

    fn now(&self) -> f64 {
        self.sim.state.time
    }

    fn value(&self, v: &Variable, markers: &mut Option<Vec<Vector3<f64>>>) -> Value {
        match v.binding {
            Binding::Param(p) => self.settings.get(p),
            Binding::Target { point, axis } => Value::Real(self.sim.targets[point][axis]),
            Binding::Excitation(j) => Value::Real(self.sim.excitation[j]),
            Binding::Activation(j) => Value::Real(self.sim.state.activation[j]),
            Binding::Marker { point, axis } => {
                let m = markers.get_or_insert_with(|| self.sim.markers());
                Value::Real(m[point][axis])
            }
            Binding::TrackingError => Value::Real(if self.sim.state.steps == 0 {
                self.sim.tracking_error()
            } else {
                self.sim.last.tracking_error
            }),
            Binding::QpStatus => Value::Integer(self.sim.last.qp_status),
            Binding::FramePose { frame, k } => {
                Value::Real(self.sim.frame_poses[frame].to_array()[k])
            }
            Binding::FrameWrench { frame, k } => {
                Value::Real(self.sim.wrenches[frame].to_array()[k])
            }
        }
    }

    /// Index of a frame pose component in `value_set` / `derivative_set`.
    fn pose_flag(&self, frame: usize, k: usize) -> usize {
        3 * self.def.variables.n_points + 6 * frame + k
    }

    fn set_pose_component(&mut self, frame: usize, k: usize, x: f64, rate: bool) {
        let pose = if rate {
            &mut self.sim.frame_rates[frame]
        } else {
            &mut self.sim.frame_poses[frame]
        };
        let mut a = pose.to_array();
        a[k] = x;
        *pose = crate::frame::Pose::from_array(a);
    }

    /// May this variable be set now?
    fn settable(&self, v: &Variable) -> FmiResult<()> {
        match v.causality {
            Causality::Output => Err(FmiError::rejected(format!("{} is an output: outputs cannot be set", v.name))),
            Causality::Parameter
                if v.variability == Variability::Fixed
                    && !matches!(self.session.machine, MachineState::Instantiated | MachineState::InitializationMode) =>
            {
                Err(FmiError::rejected(format!(
                    "{} is a fixed parameter: it can only be set before fmi2ExitInitializationMode (state is {})",
                    v.name,
                    self.session.machine.name()
                )))
            }
            _ => Ok(()),
        }
    }

    /// The pose rates a step from `t` uses for the components set without a
    /// derivative: the difference of the last two poses set (0 for the
    /// first); `None` keeps the rate. Refuses a pose that would not stay
    /// finite over the step.
    fn pose_rates(&self, t: f64) -> FmiResult<Vec<[Option<f64>; 6]>> {
        let mut rates = Vec::new();
        let poses = self.sim.frame_poses_at(t);
        for (f, frame) in self.def.model.frames.iter().enumerate() {
            let pose = poses[f].to_array();
            let mut r = [None; 6];
            for (k, rk) in r.iter_mut().enumerate() {
                let i = self.pose_flag(f, k);
                if self.value_set[i] && !self.derivative_set[i] {
                    *rk = Some(match self.pose_history[6 * f + k] {
                        Some((t0, x0)) if t - t0 > 0.0 => (pose[k] - x0) / (t - t0),
                        _ => 0.0,
                    });
                }
                if !rk
                    .unwrap_or(self.sim.frame_rates[f].to_array()[k])
                    .is_finite()
                {
                    return Err(FmiError::rejected(format!(
                        "the rate of the pose of frame {:?} (component {k}) is not finite",
                        frame.name
                    )));
                }
            }
            rates.push(r);
        }
        Ok(rates)
    }

    // ----- FMU state (the tissue's own type) ------------------------------

    pub fn save(&self) -> SavedState {
        SavedState {
            model_hash: self.def.model.hash,
            clock: self.session.clock(),
            settings: self.settings.clone(),
            value_set: self.value_set.clone(),
            derivative_set: self.derivative_set.clone(),
            pose_history: self.pose_history.clone(),
            snapshot: self.sim.snapshot(),
        }
    }

    pub fn restore(&mut self, s: &SavedState) -> FmiResult<Status> {
        if s.model_hash != self.def.model.hash {
            return Err(FmiError::rejected("the FMU state belongs to another model"));
        }
        if s.value_set.len() != self.value_set.len()
            || s.derivative_set.len() != self.derivative_set.len()
            || s.pose_history.len() != self.pose_history.len()
        {
            return Err(FmiError::rejected(
                "the FMU state does not fit this model (target counts differ)",
            ));
        }
        self.sim.restore(&s.snapshot).map_err(FmiError::rejected)?;
        s.settings
            .apply(&mut self.sim)
            .map_err(|e| FmiError::failed(format!("restoring the parameters failed: {e}")))?;
        self.settings = s.settings.clone();
        self.value_set.clone_from(&s.value_set);
        self.derivative_set.clone_from(&s.derivative_set);
        self.pose_history.clone_from(&s.pose_history);
        self.session.restore(&s.clock, self.sim.state.time);
        Ok(Status::Ok)
    }

    pub fn deserialize(&self, bytes: &[u8]) -> FmiResult<SavedState> {
        let s = SavedState::from_bytes(bytes, self.def.model.hash, &self.defaults)
            .map_err(FmiError::rejected)?;
        let snap = &s.snapshot;
        let model = &self.def.model;
        let fits = snap.state.q.len() == model.rest.len()
            && snap.state.u.len() == model.rest.len()
            && snap.state.activation.len() == model.n_exciters()
            && snap.excitation.len() == model.n_exciters()
            && snap.targets.len() == self.def.variables.n_points
            && snap.target_velocities.len() == self.def.variables.n_points
            && s.value_set.len() == self.value_set.len()
            && s.pose_history.len() == self.pose_history.len()
            && snap.state.frames.len() == model.frames.len();
        if !fits {
            return Err(FmiError::rejected(
                "the saved state's sizes do not fit this model",
            ));
        }
        Ok(s)
    }
}

/// The tissue's part of the FMI functions (the rest: the defaults of
/// [`Component`] through the session).
impl Component for Instance {
    fn session(&self) -> &Session {
        &self.session
    }

    fn session_mut(&mut self) -> &mut Session {
        &mut self.session
    }

    fn call(&mut self, f: Function, body: Body<'_>) -> Status {
        Instance::call(self, f, |i| body(i))
    }

    fn time(&self) -> f64 {
        self.sim.state.time
    }

    fn internal_steps(&self) -> u64 {
        self.sim.state.steps
    }

    fn start_clock(&mut self, start: f64) {
        self.sim.state.time = start;
        self.sim.target_time = start;
    }

    fn settings_summary(&self) -> String {
        format!(
            "mode {}, h = {} s",
            match self.settings.mode {
                Mode::Inverse => "inverse",
                Mode::Forward => "forward",
            },
            self.settings.h
        )
    }

    fn reset_model(&mut self) -> FmiResult<()> {
        let sim =
            Instance::fresh_simulation(&self.def, &self.defaults).map_err(FmiError::failed)?;
        self.sim = sim;
        self.settings = self.defaults.clone();
        self.value_set.iter_mut().for_each(|b| *b = false);
        self.derivative_set.iter_mut().for_each(|b| *b = false);
        self.pose_history.iter_mut().for_each(|h| *h = None);
        Ok(())
    }

    fn get_values(&self, vrs: &[u32], ty: VarType) -> FmiResult<Vec<Value>> {
        let mut markers = None;
        vrs.iter()
            .map(|&vr| Ok(self.value(self.def.variables.typed(vr, ty)?, &mut markers)))
            .collect()
    }

    fn no_strings(&mut self, vrs: &[u32]) -> FmiResult<Status> {
        self.def.variables.no_strings(vrs)
    }

    fn set_values(&mut self, vrs: &[u32], values: Vec<Value>) -> FmiResult<Status> {
        let ty = values.first().map(|v| v.ty());
        // validate everything first: a refused call changes nothing
        let mut plan = Vec::with_capacity(vrs.len());
        for (&vr, &val) in vrs.iter().zip(&values) {
            let v = self.def.variables.typed(vr, ty.expect("non-empty"))?;
            self.settable(v)?;
            match (v.binding, val) {
                (_, Value::Real(x)) if !x.is_finite() => {
                    return Err(FmiError::rejected(format!(
                        "{} = {x} is not finite: the value was not set",
                        v.name
                    )));
                }
                (Binding::Param(Param::TargetFrame), Value::Integer(f))
                    if f as usize > self.def.model.frames.len() =>
                {
                    let names: Vec<_> = self
                        .def
                        .model
                        .frames
                        .iter()
                        .map(|f| f.name.as_str())
                        .collect();
                    return Err(FmiError::rejected(format!(
                        "target_frame = {f} is invalid: 0 (world) or 1..{} ({})",
                        names.len(),
                        names.join(", ")
                    )));
                }
                (Binding::Param(p), val) => Settings::check(p, val).map_err(FmiError::rejected)?,
                _ => {}
            }
            plan.push((v.binding, val));
        }
        let mut params_changed = false;
        let now = self.now();
        for (binding, val) in plan {
            match (binding, val) {
                (Binding::Param(p), val) => {
                    self.settings.set(p, val).map_err(FmiError::rejected)?;
                    params_changed = true;
                }
                (Binding::Target { point, axis }, Value::Real(x)) => {
                    self.sim.rebase_inputs(now);
                    self.sim.targets[point][axis] = x;
                    self.value_set[3 * point + axis] = true;
                }
                (Binding::Excitation(j), Value::Real(x)) => self.sim.excitation[j] = x,
                (Binding::FramePose { frame, k }, Value::Real(x)) => {
                    self.sim.rebase_inputs(now);
                    self.set_pose_component(frame, k, x, false);
                    let i = self.pose_flag(frame, k);
                    self.value_set[i] = true;
                }
                _ => unreachable!("only inputs and parameters pass settable()"),
            }
        }
        if params_changed {
            self.settings
                .apply(&mut self.sim)
                .map_err(|e| FmiError::failed(format!("applying the parameters failed: {e}")))?;
        }
        Ok(Status::Ok)
    }

    /// `fmi2SetRealInputDerivatives`: order 1 on a target input is its
    /// velocity (m/s), on a frame pose input its rate (m/s, rad/s).
    /// Derivatives of the excitation inputs and orders above 1 are ignored
    /// (fmi2Warning).
    fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> FmiResult<Status> {
        let mut plan = Vec::new();
        let mut ignored = Vec::new();
        for ((&vr, &order), &x) in vrs.iter().zip(orders).zip(values) {
            let v = self.def.variables.typed(vr, VarType::Real)?;
            if v.causality != Causality::Input {
                return Err(FmiError::rejected(format!(
                    "{} is not an input: only inputs have input derivatives",
                    v.name
                )));
            }
            if order < 1 {
                return Err(FmiError::rejected(format!(
                    "derivative order {order} of {} is not positive",
                    v.name
                )));
            }
            if !x.is_finite() {
                return Err(FmiError::rejected(format!(
                    "derivative of order {order} of {} = {x} is not finite",
                    v.name
                )));
            }
            match (v.binding, order) {
                (b @ (Binding::Target { .. } | Binding::FramePose { .. }), 1) => plan.push((b, x)),
                _ => ignored.push(format!("{} (order {order})", v.name)),
            }
        }
        let now = self.now();
        if !plan.is_empty() {
            self.sim.rebase_inputs(now);
        }
        for (binding, x) in plan {
            match binding {
                Binding::Target { point, axis } => {
                    self.sim.target_velocities[point][axis] = x;
                    self.derivative_set[3 * point + axis] = true;
                }
                Binding::FramePose { frame, k } => {
                    self.set_pose_component(frame, k, x, true);
                    let i = self.pose_flag(frame, k);
                    self.derivative_set[i] = true;
                }
                _ => unreachable!("planned above"),
            }
        }
        if ignored.is_empty() {
            Ok(Status::Ok)
        } else {
            let msg = format!(
                "fmi2SetRealInputDerivatives: ignored (only first derivatives of the target and frame pose inputs are used): {}",
                ignored.join(", ")
            );
            self.session.logger.status(Status::Warning, &msg);
            Ok(Status::Warning)
        }
    }

    fn do_step(&mut self, t: f64, step: f64) -> FmiResult<Status> {
        self.session.check_step(t, step, self.now())?;
        let now = self.now();
        // the targets over the step, extrapolated with the velocities the
        // step will use, must stay finite
        let t_end = t + step;
        for k in 0..3 * self.def.variables.n_points {
            let held = self.value_set[k] && !self.derivative_set[k];
            let (p, c) = (k / 3, k % 3);
            let v = if held {
                0.0
            } else {
                self.sim.target_velocities[p][c]
            };
            let x = self.sim.targets[p][c] + v * (t_end - self.sim.target_time);
            if !x.is_finite() {
                return Err(FmiError::rejected(format!(
                    "target[{}].{} extrapolated with its derivative {v} m/s to t = {t_end} s is not finite",
                    p + 1,
                    ["x", "y", "z"][c]
                )));
            }
        }
        let rates = self.pose_rates(t)?;
        // master's clock; inputs referenced to it
        self.sim.rebase_inputs(now);
        self.sim.state.time = t;
        self.sim.target_time = t;
        for k in 0..3 * self.def.variables.n_points {
            if self.value_set[k] && !self.derivative_set[k] {
                self.sim.target_velocities[k / 3][k % 3] = 0.0;
            }
        }
        for (f, rate) in rates.into_iter().enumerate() {
            for (k, r) in rate.into_iter().enumerate() {
                let i = self.pose_flag(f, k);
                if self.value_set[i] {
                    self.pose_history[6 * f + k] = Some((t, self.sim.frame_poses[f].to_array()[k]));
                }
                if let Some(r) = r {
                    self.set_pose_component(f, k, r, true);
                }
            }
        }
        self.value_set.iter_mut().for_each(|b| *b = false);
        self.derivative_set.iter_mut().for_each(|b| *b = false);
        let steps0 = self.sim.state.steps;
        let wall = std::time::Instant::now();
        let result = self.sim.advance(step);
        self.session.last_successful_time = self.sim.state.time;
        match result {
            Ok(summary) => {
                self.session.logger.log(
                    Status::Ok,
                    Category::Step,
                    &format!(
                        "t = {t} -> {} s: {} internal steps, qp_status {}, tracking error {:.3e} m, {:.2} ms",
                        self.sim.state.time,
                        self.sim.state.steps - steps0,
                        summary.qp_status,
                        summary.tracking_error,
                        wall.elapsed().as_secs_f64() * 1e3
                    ),
                );
                if self.sim.mode == Mode::Inverse && summary.qp_status > 0 {
                    self.session.logger.status(
                        Status::Warning,
                        &format!(
                            "fmi2DoStep: the QP of the last internal step before t = {} s ended with status {} ({}); the activations are the best effort",
                            self.sim.state.time,
                            summary.qp_status,
                            if summary.qp_status == 1 { "iteration limit" } else { "numerical failure" }
                        ),
                    );
                    return Ok(Status::Warning);
                }
                Ok(Status::Ok)
            }
            Err(e @ (StepError::Diverged(_) | StepError::Factorisation(_) | StepError::TooLong(_))) => Err(FmiError::step_failed(format!(
                    "the step from {t} s to {} s was not completed ({e}); the outputs show the last good state at t = {} s (fmi2LastSuccessfulTime); restore a saved FMU state (e.g. to retry with a smaller h) or call fmi2Reset",
                    t + step,
                    self.sim.state.time
            ))),
            Err(e) => Err(FmiError::failed(format!(
                "the step from {t} s failed at t = {} s: {e}",
                self.sim.state.time
            ))),
        }
    }

    fn save(&self) -> ComponentState {
        ComponentState::Tissue(Box::new(Instance::save(self)))
    }

    fn restore(&mut self, s: &ComponentState) -> FmiResult<Status> {
        match s {
            ComponentState::Tissue(s) => Instance::restore(self, s),
            ComponentState::Hinge(_) => Err(FmiError::rejected(
                "the FMU state belongs to another model (a hinge FMU's state given to a tissue FMU)",
            )),
        }
    }

    fn deserialize(&self, bytes: &[u8]) -> FmiResult<ComponentState> {
        Instance::deserialize(self, bytes).map(|s| ComponentState::Tissue(Box::new(s)))
    }
}

#[cfg(test)]
mod tests;
