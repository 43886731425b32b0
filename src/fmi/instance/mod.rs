//! One FMU instance: the simulation it drives, its parameters, the state
//! machine and the logger. Safe Rust: `ffi` turns the C arguments into
//! slices and strings and calls these methods through [`Instance::call`],
//! which checks the state machine first.
//!
//! Errors: see [`super::session`] (rejected, discarded, failed). The
//! inputs' semantics are in `inputs.rs`, the FMU state in `saved.rs`.

#![forbid(unsafe_code)]

mod inputs;
mod saved;

use super::component::{Body, Component, ComponentState};
use super::config::Exciters;
use super::definition::FmuDefinition;
use super::logger::{Category, Logger};
use super::resources;
use super::session::{self, FmiError, FmiResult, Session};
use super::state_machine::{Function, MachineState};
use super::types::Status;
use super::variables::{Binding, Settings, Value, VarType, Variable};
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
        self.set_inputs(vrs, values)
    }

    fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> FmiResult<Status> {
        self.set_input_derivatives(vrs, orders, values)
    }

    fn do_step(&mut self, t: f64, step: f64) -> FmiResult<Status> {
        self.session.check_step(t, step, self.now())?;
        // what a step refused before its first internal step puts back:
        // taking the inputs moves their reference time, zeroes the held
        // targets' velocities, records the poses and clears the set flags
        let before = self.save();
        self.take_step_inputs(t, step)?;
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
                if self.sim.mode != Mode::Inverse {
                    return Ok(Status::Ok);
                }
                let mut status = Status::Ok;
                if summary.qp_status > 0 {
                    status = Status::Warning;
                    self.session.logger.status(
                        status,
                        &format!(
                            "fmi2DoStep: the QP of the last internal step before t = {} s ended with status {} ({}); the activations are the best effort",
                            self.sim.state.time,
                            summary.qp_status,
                            if summary.qp_status == 1 { "iteration limit" } else { "numerical failure" }
                        ),
                    );
                }
                // muscles that reached full activation in an internal step
                // of this one: the targets ask more of them than they give
                // (said when it happens, and again if one falls below and
                // comes back)
                let reached = &self.sim.reached_full_activation;
                if !reached.is_empty() {
                    status = Status::Warning;
                    let names: Vec<&str> = reached
                        .iter()
                        .map(|&j| self.sim.model.exciters[j].name.as_str())
                        .collect();
                    self.session.logger.status(
                        status,
                        &format!(
                            "fmi2DoStep: in the step to t = {} s {} reached full activation ({} of the range or more): the targets ask more of these muscles than they give and are followed as well as they allow (a target out of reach keeps them there); tracking error {:.3e} m",
                            self.sim.state.time,
                            names.join(", "),
                            crate::sim::FULL_ACTIVATION,
                            summary.tracking_error
                        ),
                    );
                }
                Ok(status)
            }
            // refused before any internal step: the inputs as they were
            Err(e @ StepError::BadInput(_)) if self.sim.state.steps == steps0 => {
                self.restore(&before)?;
                Err(FmiError::rejected(format!(
                    "fmi2DoStep from {t} s refused, nothing changed: {e}"
                )))
            }
            // after the internal steps that were taken, if any; a step of
            // too many internal steps computes none and is discarded, the
            // standard's answer to a step the master should take shorter
            Err(e) => {
                let retry = match e {
                    StepError::TooLong(_) => "with a shorter communication step or a longer h",
                    _ => "with a smaller h",
                };
                Err(FmiError::step_failed(format!(
                    "the step from {t} s to {} s was not completed ({e}); the outputs show the last good state at t = {} s (fmi2LastSuccessfulTime); restore a saved FMU state (e.g. to retry {retry}) or call fmi2Reset",
                    t + step,
                    self.sim.state.time
                )))
            }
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
