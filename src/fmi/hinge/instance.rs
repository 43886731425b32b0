//! One hinge FMU instance: its definition, the hinge simulation, the
//! parameters and inputs, and the [`Session`]; the model's part of the
//! FMI functions ([`Component`]). Semantics: see the [module doc](super).

#![forbid(unsafe_code)]

use super::definition::HingeDefinition;
use super::saved_state::HingeSavedState;
use super::variables::{HingeBinding, HingeSettings};
use crate::fmi::component::{Body, Component, ComponentState};
use crate::fmi::logger::{Category, Logger};
use crate::fmi::resources;
use crate::fmi::session::{self, FmiError, FmiResult, Session};
use crate::fmi::state_machine::Function;
use crate::fmi::types::Status;
use crate::fmi::variables::{Value, VarType};
use crate::hinge::HingeSim;
use nalgebra::Vector3;
use std::sync::Arc;

/// One hinge FMU instance.
pub struct HingeInstance {
    pub def: Arc<HingeDefinition>,
    session: Session,
    sim: HingeSim,
    settings: HingeSettings,
    defaults: HingeSettings,
    force: Vector3<f64>,
    moment: Vector3<f64>,
}

impl HingeInstance {
    /// `fmi2Instantiate` of a hinge FMU: loads the resources, checks the GUID.
    pub fn instantiate(
        name: &str,
        guid: &str,
        resource_location: &str,
        logger: Logger,
    ) -> Result<HingeInstance, (String, Logger)> {
        let loaded = resources::load_checked(resource_location, guid, HingeDefinition::load, |d| {
            (d.guid.clone(), format!("hinge {:?}", d.config.name))
        });
        match loaded {
            Ok((def, dir)) => {
                let inst = HingeInstance::new(name, Arc::new(def), logger);
                inst.session.event(&format!(
                    "instantiated hinge FMU {:?}: body {:?}, J = {:.6e} kg m^2, {} variables; resources in {}",
                    inst.def.config.name,
                    inst.def.hinge.name,
                    inst.sim.j,
                    inst.def.variables.variables.len(),
                    dir.display()
                ));
                Ok(inst)
            }
            Err(e) => Err((e, logger)),
        }
    }

    /// An instance of a loaded definition (no GUID check).
    pub fn new(name: &str, def: Arc<HingeDefinition>, logger: Logger) -> HingeInstance {
        let defaults = HingeSettings::defaults(&def.hinge);
        let sim = HingeSim::new((*def.hinge).clone());
        let mut inst = HingeInstance {
            def,
            session: Session::new(name, logger),
            sim,
            settings: defaults,
            defaults,
            force: Vector3::zeros(),
            moment: Vector3::zeros(),
        };
        inst.apply_settings();
        inst
    }

    pub fn simulation(&self) -> &HingeSim {
        &self.sim
    }

    fn apply_settings(&mut self) {
        self.sim.h = self.settings.h;
        self.sim.drive = self.settings.drive_on.then_some(self.settings.drive);
    }

    /// τ_ext of the current inputs: the moment is about `<f>.position`,
    /// which is the hinge point.
    fn load_torque(&self) -> f64 {
        let h = &self.def.hinge;
        h.axis_moment(self.force, self.moment, h.point)
    }

    fn value(&self, b: HingeBinding) -> Value {
        let h = &self.def.hinge;
        let s = self.sim.state;
        Value::Real(match b {
            HingeBinding::Param(p) => return self.settings.get(p),
            HingeBinding::Angle => s.q,
            HingeBinding::AngularVelocity => s.qd,
            HingeBinding::AngleRef => self.settings.drive.reference(s.t).0,
            HingeBinding::DriveTorque => h.drive_torque(self.sim.drive.as_ref(), s.t, s.q, s.qd),
            HingeBinding::GravityTorque => h.gravity_torque(s.q),
            HingeBinding::LoadTorque => self.load_torque(),
            HingeBinding::Position(c) => h.point[c],
            HingeBinding::Rotation(c) => s.q * h.axis[c],
            HingeBinding::RotationRate(c) => s.qd * h.axis[c],
            HingeBinding::Force(c) => self.force[c],
            HingeBinding::Moment(c) => self.moment[c],
        })
    }
}

/// The hinge's part of the FMI functions (the rest: the defaults of
/// [`Component`] through the session).
impl Component for HingeInstance {
    fn session(&self) -> &Session {
        &self.session
    }

    fn session_mut(&mut self) -> &mut Session {
        &mut self.session
    }

    fn call(&mut self, f: Function, body: Body<'_>) -> Status {
        session::call(self, |i| &mut i.session, f, |i| body(i))
    }

    fn time(&self) -> f64 {
        self.sim.state.t
    }

    fn internal_steps(&self) -> u64 {
        self.sim.steps
    }

    fn start_clock(&mut self, start: f64) {
        self.sim.state.t = start;
    }

    fn settings_summary(&self) -> String {
        format!(
            "drive {}, h = {} s",
            if self.settings.drive_on { "on" } else { "off" },
            self.settings.h
        )
    }

    fn reset_model(&mut self) -> FmiResult<()> {
        self.sim = HingeSim::new((*self.def.hinge).clone());
        self.settings = self.defaults;
        self.apply_settings();
        self.force = Vector3::zeros();
        self.moment = Vector3::zeros();
        Ok(())
    }

    /// The hinge's warning has never listed the known categories.
    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> FmiResult<Status> {
        self.session.set_debug_logging(on, categories, false)
    }

    fn get_values(&self, vrs: &[u32], ty: VarType) -> FmiResult<Vec<Value>> {
        vrs.iter()
            .map(|&vr| Ok(self.value(self.def.variables.typed(vr, ty)?.binding)))
            .collect()
    }

    fn set_values(&mut self, vrs: &[u32], values: Vec<Value>) -> FmiResult<Status> {
        // validate everything first: a refused call changes nothing
        let mut settings = self.settings;
        let mut force = self.force;
        let mut moment = self.moment;
        for (&vr, &val) in vrs.iter().zip(&values) {
            let v = self.def.variables.typed(vr, val.ty())?;
            if let Value::Real(x) = val {
                if !x.is_finite() {
                    return Err(FmiError::rejected(format!(
                        "{} = {x} is not finite: the value was not set",
                        v.name
                    )));
                }
            }
            match (v.binding, val) {
                (HingeBinding::Param(p), val) => {
                    settings.set(p, val, &v.name).map_err(FmiError::rejected)?
                }
                (HingeBinding::Force(c), Value::Real(x)) => force[c] = x,
                (HingeBinding::Moment(c), Value::Real(x)) => moment[c] = x,
                _ => {
                    return Err(FmiError::rejected(format!(
                        "{} is an output: outputs cannot be set",
                        v.name
                    )))
                }
            }
        }
        self.settings = settings;
        self.force = force;
        self.moment = moment;
        self.apply_settings();
        Ok(Status::Ok)
    }

    fn no_strings(&mut self, vrs: &[u32]) -> FmiResult<Status> {
        self.def.variables.no_strings(vrs)
    }

    fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        _o: &[i32],
        _v: &[f64],
    ) -> FmiResult<Status> {
        if vrs.is_empty() {
            return Ok(Status::Ok);
        }
        Err(FmiError::rejected(
            "this FMU does not interpolate inputs (canInterpolateInputs = false): the load is held over each step",
        ))
    }

    fn do_step(&mut self, t: f64, step: f64) -> FmiResult<Status> {
        self.session.check_step(t, step, self.sim.state.t)?;
        let before = self.sim.clone();
        self.sim.state.t = t;
        let tau = self.load_torque();
        match self.sim.advance(step, tau) {
            Ok(()) => {
                self.session.last_successful_time = self.sim.state.t;
                self.session.logger.log(
                    Status::Ok,
                    Category::Step,
                    &format!(
                        "t = {t} -> {} s: {} internal steps, q = {:.6e} rad, q' = {:.6e} rad/s, load torque {:.6e} N.m",
                        self.sim.state.t,
                        self.sim.steps - before.steps,
                        self.sim.state.q,
                        self.sim.state.qd,
                        tau
                    ),
                );
                Ok(Status::Ok)
            }
            Err(e) => {
                self.sim = before;
                Err(FmiError::step_failed(format!(
                    "the step from {t} s to {} s was not completed ({e}); the outputs show the state at t = {t} s (fmi2LastSuccessfulTime); restore a saved FMU state or call fmi2Reset",
                    t + step
                )))
            }
        }
    }

    fn save(&self) -> ComponentState {
        ComponentState::Hinge(HingeSavedState {
            model_hash: self.def.hinge.hash,
            clock: self.session.clock(),
            settings: self.settings,
            state: self.sim.state,
            steps: self.sim.steps,
            force: self.force.into(),
            moment: self.moment.into(),
        })
    }

    fn restore(&mut self, s: &ComponentState) -> FmiResult<Status> {
        let s = match s {
            ComponentState::Hinge(s) if s.model_hash == self.def.hinge.hash => s,
            _ => return Err(FmiError::rejected("the FMU state belongs to another model")),
        };
        self.settings = s.settings;
        self.apply_settings();
        self.sim.state = s.state;
        self.sim.steps = s.steps;
        self.force = s.force.into();
        self.moment = s.moment.into();
        self.session.restore(&s.clock, self.sim.state.t);
        Ok(Status::Ok)
    }

    fn deserialize(&self, bytes: &[u8]) -> FmiResult<ComponentState> {
        HingeSavedState::from_bytes(bytes, self.def.hinge.hash, &self.defaults)
            .map(ComponentState::Hinge)
            .map_err(FmiError::rejected)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi::config::HingeConfig;
    use crate::fmi::hinge::variables::{VR_ANGLE, VR_ANGLE_REF, VR_LOAD_TORQUE};
    use crate::fmi::state_machine::MachineState;
    use crate::fmi::variables::Causality;

    fn def() -> Arc<HingeDefinition> {
        let config = HingeConfig {
            kind: crate::fmi::config::Kind::Hinge,
            name: "jaw".into(),
            model: "model.json".into(),
        };
        Arc::new(
            HingeDefinition::from_json(config, include_str!("../../../models/jaw/jaw.json"))
                .unwrap(),
        )
    }

    fn ready() -> HingeInstance {
        let mut i = HingeInstance::new("j", def(), Logger::new(None, false));
        assert_eq!(
            i.call(Function::SetupExperiment, &mut |c| c
                .setup_experiment(0.0, None)),
            Status::Ok
        );
        assert_eq!(
            i.call(Function::EnterInitializationMode, &mut |c| c
                .enter_initialization_mode()),
            Status::Ok
        );
        assert_eq!(
            i.call(Function::ExitInitializationMode, &mut |c| c
                .exit_initialization_mode()),
            Status::Ok
        );
        i
    }

    #[test]
    fn names_and_references_follow_the_tongue_ports() {
        let d = def();
        let t = &d.variables;
        for (name, vr) in [
            ("jaw.position.x", 5_000_000),
            ("jaw.rotation.y", 5_000_004),
            ("jaw.force.z", 5_000_008),
            ("jaw.moment.x", 5_000_009),
        ] {
            assert_eq!(t.by_name(name).unwrap().value_reference, vr, "{name}");
        }
        assert_eq!(
            t.by_name("jaw.force.x").unwrap().causality,
            Causality::Input
        );
        assert_eq!(
            t.by_name("jaw.rotation.x").unwrap().causality,
            Causality::Output
        );
        assert_eq!(t.by_name("drive.kp").unwrap().start, Some(Value::Real(0.8)));
    }

    #[test]
    fn steps_outputs_and_saved_states() {
        let mut i = ready();
        let my = 5_000_010;
        // a closing tongue moment about the hinge: q lags q_ref
        assert_eq!(
            i.call(Function::SetReal, &mut |c| c.set_real(&[my], &[0.01])),
            Status::Ok
        );
        let mut t = 0.0;
        for _ in 0..30 {
            assert_eq!(
                i.call(Function::DoStep, &mut |c| c.do_step(t, 0.01)),
                Status::Ok
            );
            t += 0.01;
        }
        let saved = i.save();
        let t_saved = t;
        let bytes = saved.to_bytes();
        let mut out = [0.0; 4];
        i.call(Function::GetReal, &mut |c| {
            c.get_real(
                &[VR_ANGLE, VR_ANGLE_REF, 5_000_004, VR_LOAD_TORQUE],
                &mut out,
            )
        });
        // a = (0, -1, 0): the moment +0.01 about y is -0.01 about the axis
        assert!((out[3] + 0.01).abs() < 1e-15);
        assert!(out[0] < out[1], "lags the reference: {out:?}");
        assert_eq!(out[2], -out[0]);
        for _ in 0..5 {
            i.call(Function::DoStep, &mut |c| c.do_step(t, 0.01));
            t += 0.01;
        }
        let mut end = [0.0];
        i.call(Function::GetReal, &mut |c| {
            c.get_real(&[VR_ANGLE], &mut end)
        });
        // deserialise into a fresh instance and continue identically
        let mut j = ready();
        let s = j.deserialize(&bytes).unwrap();
        assert_eq!(s, saved);
        assert_eq!(
            j.call(Function::SetFmuState, &mut |c| c.restore(&s)),
            Status::Ok
        );
        let mut tj = t_saved;
        for _ in 0..5 {
            j.call(Function::DoStep, &mut |c| c.do_step(tj, 0.01));
            tj += 0.01;
        }
        let mut end_j = [0.0];
        j.call(Function::GetReal, &mut |c| {
            c.get_real(&[VR_ANGLE], &mut end_j)
        });
        assert_eq!(end, end_j);
        // corrupted, truncated and foreign bytes are refused
        let mut bad = bytes.clone();
        bad[crate::fmi::saved_state::HEADER + 20] ^= 1;
        assert!(j
            .deserialize(&bad)
            .unwrap_err()
            .message
            .contains("checksum"));
        assert!(j.deserialize(&bytes[..bytes.len() - 1]).is_err());
        assert!(j
            .deserialize(b"HSTATFMU and more bytes than the header has....")
            .is_err());
        // so is a state-machine state no saved state can have, even with
        // its checksum recomputed (restored, it left an instance that not
        // even fmi2Reset could bring back)
        let ComponentState::Hinge(mut edited) = saved else {
            panic!("a hinge instance saves a hinge state")
        };
        edited.clock.machine = MachineState::StepInProgress;
        let e = j.deserialize(&edited.to_bytes()).unwrap_err();
        assert!(
            e.message.contains("cannot have been saved"),
            "{}",
            e.message
        );
    }

    /// Regression (FMI review, session 20): h may be any positive number,
    /// and with h = 5e-324 s a step of 10 ms never returned (⌈0.01/h⌉ RK4
    /// steps). Such a step is discarded at once, computing nothing; from
    /// a state saved before it (with a longer h) the jaw goes on.
    #[test]
    fn a_step_of_too_many_internal_steps_is_discarded_at_once() {
        let mut i = ready();
        let saved = i.save();
        assert_eq!(
            i.call(Function::SetReal, &mut |c| c.set_real(&[1], &[5e-324])),
            Status::Ok
        );
        let wall = std::time::Instant::now();
        assert_eq!(
            i.call(Function::DoStep, &mut |c| c.do_step(0.0, 0.01)),
            Status::Discard
        );
        assert!(wall.elapsed().as_secs_f64() < 1.0, "{:?}", wall.elapsed());
        assert_eq!(i.machine_state(), MachineState::StepFailed);
        let mut angle = [1.0];
        i.call(Function::GetReal, &mut |c| {
            c.get_real(&[VR_ANGLE], &mut angle)
        });
        assert_eq!(angle, [0.0]);
        assert_eq!(
            i.call(Function::SetFmuState, &mut |c| c.restore(&saved)),
            Status::Ok
        );
        assert_eq!(
            i.call(Function::DoStep, &mut |c| c.do_step(0.0, 0.01)),
            Status::Ok
        );
    }

    #[test]
    fn refused_calls_change_nothing() {
        let mut i = ready();
        let before = i.save();
        // NaN input, output set, bad h, time mismatch, wrong type
        assert_eq!(
            i.call(Function::SetReal, &mut |c| c
                .set_real(&[5_000_006, 5_000_007], &[1.0, f64::NAN])),
            Status::Error
        );
        assert_eq!(
            i.call(Function::SetReal, &mut |c| c.set_real(&[VR_ANGLE], &[1.0])),
            Status::Error
        );
        assert_eq!(
            i.call(Function::SetReal, &mut |c| c.set_real(&[1], &[0.01])),
            Status::Error
        );
        assert_eq!(
            i.call(Function::SetReal, &mut |c| c.set_real(&[5], &[0.0])),
            Status::Error
        );
        assert_eq!(
            i.call(Function::SetReal, &mut |c| c.set_real(&[2], &[1.0])),
            Status::Error
        );
        assert_eq!(
            i.call(Function::DoStep, &mut |c| c.do_step(0.5, 0.01)),
            Status::Error
        );
        assert_eq!(i.save(), before);
        assert_eq!(i.machine_state(), MachineState::StepComplete);
        // the drive switched off: free swing opens the jaw faster than the drive
        assert_eq!(
            i.call(Function::SetBoolean, &mut |c| c.set_boolean(&[2], &[false])),
            Status::Ok
        );
        assert_eq!(
            i.call(Function::DoStep, &mut |c| c.do_step(0.0, 0.05)),
            Status::Ok
        );
        let mut q = [0.0];
        i.call(Function::GetReal, &mut |c| c.get_real(&[VR_ANGLE], &mut q));
        assert!(q[0] > 0.01, "{q:?}");
    }
}
