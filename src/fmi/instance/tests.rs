//! Unit tests of the tissue instance (state machine, panics, saved states,
//! frame pose inputs).

use super::*;
use crate::fmi::config::FmuConfig;
use crate::fmi::logger::testing::Capture;
use crate::fmi::saved_state::SavedState;

fn instance() -> (Instance, Capture) {
    let config = FmuConfig {
        name: "tentacle".into(),
        model: "model.json".into(),
        exciters: Exciters::File,
        target_set: "tip".into(),
    };
    let def =
        FmuDefinition::from_json(config, &crate::model::tentacle::tentacle().to_json()).unwrap();
    let cap = Capture::default();
    let logger = Logger::new(Some(Box::new(cap.clone())), false);
    let inst = Instance::new("t", Arc::new(def), logger, "/nowhere".into())
        .map_err(|e| e.0)
        .unwrap();
    (inst, cap)
}

/// An initialised instance after one step of 10 ms, and its saved state.
fn saved_after_a_step() -> (Instance, SavedState) {
    let (mut inst, _) = instance();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.do_step(0.0, 0.01).unwrap();
    let good = inst.save();
    (inst, good)
}

#[test]
fn error_state_allows_reset_and_restore_only() {
    let (mut inst, cap) = instance();
    inst.call(Function::EnterInitializationMode, |i| {
        i.enter_initialization_mode()
    });
    inst.call(Function::ExitInitializationMode, |i| {
        i.exit_initialization_mode()
    });
    let saved = inst.save();
    inst.session.machine = MachineState::Error;
    assert_eq!(
        inst.call(Function::SetReal, |i| i
            .set_real(&[super::super::variables::VR_TARGET_BASE], &[0.0])),
        Status::Error
    );
    assert!(cap
        .messages()
        .last()
        .unwrap()
        .2
        .contains("not allowed in state error"));
    assert_eq!(
        inst.call(Function::DoStep, |i| i.do_step(0.0, 0.01)),
        Status::Error
    );
    let mut out = [0.0];
    assert_eq!(
        inst.call(Function::GetReal, |i| i
            .get_real(&[super::super::variables::VR_TRACKING_ERROR], &mut out)),
        Status::Ok
    );
    // restoring a state taken in stepComplete brings it back there
    assert_eq!(
        inst.call(Function::SetFmuState, |i| i.restore(&saved)),
        Status::Ok
    );
    assert_eq!(inst.state(), MachineState::StepComplete);
    inst.session.machine = MachineState::Error;
    assert_eq!(inst.call(Function::Reset, |i| i.reset()), Status::Ok);
    assert_eq!(inst.state(), MachineState::Instantiated);
}

/// The base frame's pose inputs: the rate from the last two poses set
/// (zero for the first), from the input derivative when given; the
/// attached nodes end each step exactly at the extrapolated pose; the
/// wrench outputs are finite; a saved state keeps the pose history.
#[test]
fn frame_pose_inputs_extrapolate_and_survive_a_saved_state() {
    use crate::fmi::ports::VR_FRAME_BASE;
    let (mut inst, _) = instance();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let o = inst.def.model.frames[0].origin;
    let (vr_x, vr_ry, vr_fz) = (VR_FRAME_BASE, VR_FRAME_BASE + 4, VR_FRAME_BASE + 8);
    let h = 0.01;
    let step = |inst: &mut Instance, k: usize, x: f64| {
        let t = k as f64 * h;
        inst.set_real(&[vr_x], &[x]).unwrap();
        inst.do_step(t, h).unwrap();
    };
    // a linear motion of 0.1 m/s set as values only
    step(&mut inst, 0, o.x);
    assert_eq!(
        inst.sim.state.frames[0].position.x, o.x,
        "first pose: no rate yet"
    );
    step(&mut inst, 1, o.x + 0.001);
    let end = inst.sim.state.frames[0];
    assert!(
        (end.position.x - (o.x + 0.002)).abs() < 1e-15,
        "{}",
        end.position.x
    );
    let saved = inst.save();
    step(&mut inst, 2, o.x + 0.002);
    let frame = &inst.def.model.frames[0];
    let pose = inst.sim.state.frames[0];
    assert!((pose.position.x - (o.x + 0.003)).abs() < 1e-15);
    for &n in &frame.nodes {
        let x = pose.place(&frame.origin, &inst.def.model.rest[n]);
        assert!((inst.sim.state.q[n] - x).norm() < 1e-15);
    }
    let mut f = [0.0; 3];
    inst.get_real(&[vr_fz - 2, vr_fz - 1, vr_fz], &mut f)
        .unwrap();
    assert!(f.iter().all(|v| v.is_finite()) && f[0] != 0.0, "{f:?}");
    let after = inst.sim.state.q.clone();
    // restored, the same inputs give the same state bit for bit
    inst.restore(&saved).unwrap();
    step(&mut inst, 2, o.x + 0.002);
    assert_eq!(inst.sim.state.q, after);
    // a rotation rate from the input derivative
    inst.set_real_input_derivatives(&[vr_ry], &[1], &[0.5])
        .unwrap();
    inst.do_step(3.0 * h, h).unwrap();
    let r = inst.sim.state.frames[0].rotation.y;
    assert!((r - 0.5 * h).abs() < 1e-15, "{r}");
    // a non-finite pose is refused, the instance stays usable
    assert!(inst.set_real(&[vr_x], &[f64::NAN]).is_err());
    assert!(inst.do_step(4.0 * h, h).is_ok());
}

#[test]
fn panic_moves_to_the_error_state() {
    let (mut inst, cap) = instance();
    inst.on_panic(Function::DoStep, "boom");
    assert_eq!(inst.state(), MachineState::Error);
    let m = cap.messages();
    assert!(m
        .last()
        .unwrap()
        .2
        .contains("fmi2DoStep: internal error (panic: boom)"));
}

#[test]
fn saved_state_bytes_round_trip() {
    let (mut inst, _) = instance();
    inst.call(Function::EnterInitializationMode, |i| {
        i.enter_initialization_mode()
    });
    inst.call(Function::ExitInitializationMode, |i| {
        i.exit_initialization_mode()
    });
    assert!(inst.call(Function::DoStep, |i| i.do_step(0.0, 0.01)) <= Status::Warning);
    let s = inst.save();
    let bytes = s.to_bytes();
    let back = inst.deserialize(&bytes).unwrap();
    // timings are not saved, and the NaN residual compares unequal: compare bytes
    assert_eq!(back.to_bytes(), bytes);
    assert_eq!(back.snapshot.state, s.snapshot.state);
}

/// Regression: serialised states whose checksum was recomputed after an
/// edit were accepted with fields no saved state can have: a state-machine
/// state fmi2GetFMUstate is not allowed in (restored, it left an instance
/// that not even fmi2Reset could bring back), or a target frame the model
/// does not have (restored, it failed halfway, after the snapshot was
/// applied). Both are refused at deserialisation now, and a restore
/// checks the target frame before it changes anything.
#[test]
fn serialised_states_with_impossible_fields_are_refused() {
    let (mut inst, good) = saved_after_a_step();
    let refused = |inst: &Instance, s: &SavedState| match inst.deserialize(&s.to_bytes()) {
        Err(e) => e.message,
        Ok(_) => panic!("accepted: {:?}, {:?}", s.clock, s.settings),
    };
    for m in [
        MachineState::StartAndEnd,
        MachineState::StepInProgress,
        MachineState::Fatal,
    ] {
        let mut s = good.clone();
        s.clock.machine = m;
        let e = refused(&inst, &s);
        assert!(e.contains("cannot have been saved"), "{e}");
    }
    let mut s = good.clone();
    s.settings.target_frame = 5;
    let e = refused(&inst, &s);
    assert!(e.contains("target_frame = 5"), "{e}");
    // an in-memory state with that frame: refused, nothing changed
    inst.do_step(0.01, 0.01).unwrap();
    let q = inst.sim.state.q.clone();
    let e = inst.restore(&s).unwrap_err();
    assert_eq!(e.next, None, "{}", e.message);
    assert_eq!(inst.sim.state.q, q);
    assert_eq!(inst.state(), MachineState::StepComplete);
    inst.restore(&good).unwrap();
    assert_eq!(inst.sim.state.q, good.snapshot.state.q);
}

/// Regression: edited bytes with a recomputed checksum could bring NaN
/// into the clock or the snapshot (a NaN time made every later step fail
/// with "not the FMU's time NaN s"). Each such field is refused by name,
/// and so is a linearisation's step length of 0.
#[test]
fn serialised_states_with_non_finite_fields_are_refused() {
    let (inst, good) = saved_after_a_step();
    type Edit = fn(&mut SavedState);
    let edits: [(&str, Edit); 8] = [
        ("clock", |s| s.clock.last_successful_time = f64::NAN),
        // (the jaw's took this one: FMI review, session 20)
        ("clock", |s| s.clock.stop_time = Some(f64::NAN)),
        ("time", |s| s.snapshot.state.time = f64::NAN),
        ("positions", |s| s.snapshot.state.q[7].y = f64::INFINITY),
        ("activations", |s| s.snapshot.state.activation[2] = f64::NAN),
        ("targets", |s| s.snapshot.targets[0].x = f64::NAN),
        ("target time", |s| {
            s.snapshot.target_time = f64::NEG_INFINITY
        }),
        // (finite, but no run writes it, and a tiny step could take it:
        // review, session 23)
        ("step matrix linearisation", |s| {
            let st = &mut s.snapshot.state;
            st.linearisation = Some(crate::state::Linearisation {
                q: st.q.clone(),
                activation: st.activation.clone(),
                h: 0.0,
                age: 1,
            })
        }),
    ];
    for (field, edit) in edits {
        let mut s = good.clone();
        edit(&mut s);
        match inst.deserialize(&s.to_bytes()) {
            Err(e) => assert!(e.message.contains(field), "{field}: {}", e.message),
            Ok(_) => panic!("a non-finite {field} was accepted"),
        }
    }
    assert!(inst.deserialize(&good.to_bytes()).is_ok());
}

/// Regression: finite inputs that leave the range of f64 only through the
/// target frame's pose (a base position of 1.7e308 with targets in the
/// base's coordinates) were accepted and then failed fmi2DoStep into the
/// error state. They are refused with fmi2Error before anything changes,
/// and the instance steps on once the pose is usable again.
#[test]
fn targets_out_of_range_through_the_target_frame_are_refused_without_change() {
    use crate::fmi::ports::VR_FRAME_BASE;
    let (mut inst, _) = instance();
    let frame = inst
        .def
        .variables
        .by_name("target_frame")
        .unwrap()
        .value_reference;
    inst.set_integer(&[frame], &[1]).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let h = 0.01;
    inst.do_step(0.0, h).unwrap();
    let position = [VR_FRAME_BASE, VR_FRAME_BASE + 1, VR_FRAME_BASE + 2];
    let o = inst.def.model.frames[0].origin;
    // a target moving at 1 m/s (value and derivative set) and the bad pose
    let target = super::super::variables::VR_TARGET_BASE;
    let x0 = inst.sim.targets[0].x;
    inst.set_real(&[target], &[x0]).unwrap();
    inst.set_real_input_derivatives(&[target], &[1], &[1.0])
        .unwrap();
    inst.set_real(&position, &[1.7e308; 3]).unwrap();
    let before = inst.save().to_bytes();
    let e = inst.do_step(h, h).unwrap_err();
    assert_eq!(e.status, Status::Error);
    assert_eq!(e.next, None, "refused, not failed: {}", e.message);
    assert!(
        e.message.contains("not finite in world coordinates"),
        "{}",
        e.message
    );
    // nothing changed: state, inputs, their flags and pose history, clock
    assert!(
        inst.save().to_bytes() == before,
        "a refused step changed the instance"
    );
    assert_eq!(inst.state(), MachineState::StepComplete);
    // the pose fixed, the target keeps its derivative
    inst.set_real(&position, &[o.x, o.y, o.z]).unwrap();
    inst.do_step(h, h).unwrap();
    assert_eq!(inst.sim.target_velocities[0].x, 1.0);
    // a step that would not move the clock (t + step = t) is refused:
    // the tissue would move on at a time that stays; nothing changes
    let before = inst.save().to_bytes();
    let e = inst.do_step(2.0 * h, 1e-19).unwrap_err();
    assert!(e.message.contains("would not advance"), "{}", e.message);
    assert!(inst.save().to_bytes() == before);
    // a subnormal step at t = 0 moves it, and steps to finite positions
    let (mut fresh, _) = instance();
    fresh.enter_initialization_mode().unwrap();
    fresh.exit_initialization_mode().unwrap();
    assert!(fresh.do_step(0.0, 1e-310).unwrap() <= Status::Warning);
    assert!(fresh
        .sim
        .state
        .q
        .iter()
        .all(|x| x.iter().all(|c| c.is_finite())));
}

/// The dense solver, reporting the status `status` whatever its own: a QP
/// that ends at its iteration limit (1) or in a numerical failure (2),
/// which the shipped models' QPs do not reach and no FMU parameter can
/// force (the iteration limits are the solver's options, not parameters).
struct EndsWith {
    inner: crate::inverse::qp::DenseSolver,
    status: crate::inverse::qp::QpStatus,
}

impl crate::inverse::qp::QpSolver for EndsWith {
    fn name(&self) -> &'static str {
        "dense"
    }

    fn solve(
        &mut self,
        p: &crate::inverse::qp::LsqBoxProblem<'_>,
        x: &mut [f64],
    ) -> crate::inverse::qp::QpReport {
        let mut r = self.inner.solve(p, x);
        r.status = self.status;
        r
    }
}

/// fmi2DoStep warns (fmi2Warning, with a message naming the QP's status)
/// when the last QP ended at its iteration limit, as it does for a
/// numerical failure: its activations are a best effort. Library level:
/// no FMU parameter or input makes the dense QP stop at its limit.
#[test]
fn a_qp_ending_at_its_iteration_limit_makes_the_step_warn() {
    use crate::inverse::qp::{DenseSolver, QpStatus};
    let step = |status: Option<QpStatus>| {
        let (mut inst, cap) = instance();
        inst.enter_initialization_mode().unwrap();
        inst.exit_initialization_mode().unwrap();
        if let Some(status) = status {
            inst.sim.controller.set_solver(Box::new(EndsWith {
                inner: DenseSolver::new(),
                status,
            }));
        }
        let r = inst.do_step(0.0, 0.01).unwrap();
        let mut qp = [0];
        inst.get_integer(&[super::super::variables::VR_QP_STATUS], &mut qp)
            .unwrap();
        (r, qp[0], cap.messages())
    };
    let (r, qp, _) = step(None);
    assert_eq!((r, qp), (Status::Ok, 0), "the real QP is optimal here");
    for (status, code, name) in [
        (QpStatus::IterationLimit, 1, "iteration limit"),
        (QpStatus::NumericalFailure, 2, "numerical failure"),
    ] {
        let (r, qp, messages) = step(Some(status));
        assert_eq!(qp, code);
        assert_eq!(r, Status::Warning, "QP status {code}: {messages:?}");
        assert!(
            messages.iter().any(|m| m.0 == Status::Warning
                && m.2.contains(&format!("ended with status {code} ({name})"))),
            "{messages:?}"
        );
    }
}
