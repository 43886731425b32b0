//! The tissue instance's inputs. A target input set at the current time
//! is the target at that time; with an order-1 input derivative it moves
//! with that velocity within the next step (the controller also uses it as
//! the target velocity); an input set without a derivative is held over
//! the step.
//! Inputs not set again keep their last value and velocity (extrapolated).
//! The frames' pose inputs work the same way, except that a pose set
//! without a derivative moves with the difference of the last two poses
//! set (see [`crate::fmi::ports`]).

#![forbid(unsafe_code)]

use super::Instance;
use crate::fmi::session::{FmiError, FmiResult};
use crate::fmi::state_machine::MachineState;
use crate::fmi::types::Status;
use crate::fmi::variables::{
    Binding, Causality, Param, Settings, Value, VarType, Variability, Variable,
};

impl Instance {
    /// `fmi2SetReal/Integer/Boolean`: validates every value first (a
    /// refused call changes nothing), then sets the inputs and parameters.
    pub(super) fn set_inputs(&mut self, vrs: &[u32], values: Vec<Value>) -> FmiResult<Status> {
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
    /// First derivatives of the excitation inputs are taken and not needed
    /// (an excitation is held over the step); orders above 1 are ignored
    /// (fmi2Warning).
    pub(super) fn set_input_derivatives(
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
                // an excitation is held over the step, which its rate does
                // not change: taken without a word (fmpy's
                // set_input_derivatives gives every continuous input one,
                // and a warning a step filled the main job's log)
                (Binding::Excitation(_), 1) => {}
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
                "fmi2SetRealInputDerivatives: ignored (the FMU takes first derivatives of the target, frame pose and excitation inputs only, and an excitation is held over the step): {}",
                ignored.join(", ")
            );
            self.session.logger.status(Status::Warning, &msg);
            Ok(Status::Warning)
        }
    }

    /// The inputs' part of `fmi2DoStep` from `t` over `step`: refuses targets
    /// or poses that would not stay finite over the step, references the
    /// inputs to the master's clock, holds the targets set without a
    /// derivative, gives the poses set without one their rate, and clears
    /// the set-since-last-step flags.
    pub(super) fn take_step_inputs(&mut self, t: f64, step: f64) -> FmiResult<()> {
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
        Ok(())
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
}
