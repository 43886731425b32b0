//! What the FMU refuses, with a message, and that a refused call changes
//! nothing: calls in the wrong state (one allowed-state mask per
//! function, checked against the FMI 2.0 standard's table), unknown or
//! mistyped value references, non-finite inputs,
//! null pointers, bad instantiation arguments; the logging categories;
//! the functions it does not support.

use crate::master::*;
use hydrostat_fmu::fmi::state_machine::{Function, MachineState};
use hydrostat_fmu::fmi::variables::{
    VR_ACTIVATION_BASE, VR_EXCITATION_BASE, VR_QP_STATUS, VR_TARGET_BASE, VR_TRACKING_ERROR,
};
use hydrostat_fmu::fmi::Exciters;
use std::ffi::c_char;
use std::ptr::{null, null_mut};

fn call(f: &Fmu, func: Function) -> Option<i32> {
    let a = api();
    let c = f.c;
    let vr = [VR_TRACKING_ERROR];
    let ivr = [VR_QP_STATUS];
    let mut r = [0.0];
    let mut i = [0];
    let mut st: State = null_mut();
    let target = [VR_TARGET_BASE];
    let x = [f.rest[0][0]];
    let order = [1];
    unsafe {
        Some(match func {
            Function::GetTypesPlatform
            | Function::GetVersion
            | Function::Instantiate
            | Function::FreeInstance => return None,
            Function::SetDebugLogging => (a.set_debug_logging)(c, 0, 0, null()),
            Function::SetupExperiment => (a.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0),
            Function::EnterInitializationMode => (a.enter_initialization_mode)(c),
            Function::ExitInitializationMode => (a.exit_initialization_mode)(c),
            Function::Terminate => (a.terminate)(c),
            Function::Reset => (a.reset)(c),
            Function::GetReal => (a.get_real)(c, vr.as_ptr(), 1, r.as_mut_ptr()),
            Function::GetInteger => (a.get_integer)(c, ivr.as_ptr(), 1, i.as_mut_ptr()),
            Function::GetBoolean => (a.get_boolean)(c, null(), 0, null_mut()),
            Function::GetString => (a.get_string)(c, null(), 0, null_mut()),
            Function::SetReal => (a.set_real)(c, target.as_ptr(), 1, x.as_ptr()),
            Function::SetInteger => (a.set_integer)(c, null(), 0, null()),
            Function::SetBoolean => (a.set_boolean)(c, null(), 0, null()),
            Function::SetString => (a.set_string)(c, null(), 0, null()),
            Function::GetFmuState => {
                let s = (a.get_fmu_state)(c, &mut st);
                if !st.is_null() {
                    (a.free_fmu_state)(c, &mut st);
                }
                s
            }
            Function::SetFmuState => (a.set_fmu_state)(c, null_mut()),
            Function::FreeFmuState => (a.free_fmu_state)(c, &mut st),
            Function::SerializedFmuStateSize => {
                (a.serialized_fmu_state_size)(c, null_mut(), null_mut())
            }
            Function::SerializeFmuState => (a.serialize_fmu_state)(c, null_mut(), null_mut(), 0),
            Function::DeSerializeFmuState => (a.de_serialize_fmu_state)(c, null(), 0, &mut st),
            Function::GetDirectionalDerivative => {
                (a.get_directional_derivative)(c, null(), 0, null(), 0, null(), null_mut())
            }
            Function::SetRealInputDerivatives => {
                (a.set_real_input_derivatives)(c, target.as_ptr(), 1, order.as_ptr(), r.as_ptr())
            }
            Function::GetRealOutputDerivatives => {
                (a.get_real_output_derivatives)(c, null(), 0, null(), null_mut())
            }
            Function::DoStep => (a.do_step)(c, 0.0, 0.01, 1),
            Function::CancelStep => (a.cancel_step)(c),
            Function::GetStatus => (a.get_status)(c, 0, i.as_mut_ptr()),
            Function::GetRealStatus => (a.get_real_status)(c, 2, r.as_mut_ptr()),
            Function::GetIntegerStatus => (a.get_integer_status)(c, 0, i.as_mut_ptr()),
            Function::GetBooleanStatus => (a.get_boolean_status)(c, 3, i.as_mut_ptr()),
            Function::GetStringStatus => {
                let mut p: *const c_char = null();
                (a.get_string_status)(c, 1, &mut p)
            }
        })
    }
}

/// An instance in each reachable state.
fn in_state(s: MachineState) -> Fmu {
    let res = &tentacle();
    match s {
        MachineState::Instantiated => Fmu::new(res),
        MachineState::InitializationMode => {
            let f = Fmu::new(res);
            f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
            f
        }
        MachineState::StepComplete => Fmu::initialised(res),
        MachineState::StepFailed => {
            let f = Fmu::initialised(res);
            f.discarded_step(0.0);
            f
        }
        MachineState::Terminated => {
            let f = Fmu::initialised(res);
            f.ok(unsafe { (api().terminate)(f.c) });
            f
        }
        other => panic!("state {other:?} is not reachable from outside"),
    }
}

/// The states a master can reach an instance in (`in_state`).
const REACHABLE: [MachineState; 5] = [
    MachineState::Instantiated,
    MachineState::InitializationMode,
    MachineState::StepComplete,
    MachineState::StepFailed,
    MachineState::Terminated,
];

#[test]
fn every_wrong_state_call_is_refused_and_changes_nothing() {
    let mut refused = 0;
    for s in REACHABLE {
        let f = in_state(s);
        for func in Function::ALL {
            if func.allowed().contains(s) {
                continue;
            }
            f.clear_log();
            let Some(status) = call(&f, func) else {
                continue;
            };
            assert_eq!(
                status,
                ERROR,
                "{} in {} returned {status}",
                func.name(),
                s.name()
            );
            let m = f.last_message();
            assert!(
                m.contains(func.name())
                    && m.contains(&format!("not allowed in state {}", s.name())),
                "{} in {}: message {m:?}",
                func.name(),
                s.name()
            );
            refused += 1;
        }
        // still in state s: every function allowed there and harmless is accepted
        for func in [
            Function::GetReal,
            Function::SetReal,
            Function::DoStep,
            Function::EnterInitializationMode,
        ] {
            if func.allowed().contains(s) {
                let st = call(&f, func).unwrap();
                assert!(
                    st == OK || st == WARNING,
                    "{} in {} after refused calls: {st} {:?}",
                    func.name(),
                    s.name(),
                    f.messages()
                );
                break;
            }
        }
    }
    let expected: usize = REACHABLE
        .iter()
        .map(|&s| {
            Function::ALL
                .iter()
                .filter(|f| {
                    !f.allowed().contains(s)
                        && !matches!(
                            f,
                            Function::GetTypesPlatform
                                | Function::GetVersion
                                | Function::Instantiate
                                | Function::FreeInstance
                        )
                })
                .count()
        })
        .sum();
    assert_eq!(refused, expected);
}

#[test]
fn unknown_and_mistyped_value_references() {
    let f = Fmu::initialised(&tentacle());
    let (s, _) = f.get_real(&[999_999]);
    assert_eq!(s, ERROR);
    assert!(
        f.last_message().contains("unknown value reference 999999"),
        "{}",
        f.last_message()
    );
    let (s, _) = f.get_real(&[VR_TRACKING_ERROR, VR_TARGET_BASE + 3 * 16]);
    assert_eq!(s, ERROR);
    let (s, _) = f.get_int(&[VR_TRACKING_ERROR]);
    assert_eq!(s, ERROR);
    assert!(
        f.last_message().contains("tracking_error") && f.last_message().contains("not a Integer"),
        "{}",
        f.last_message()
    );
    assert_eq!(f.set_real(&[VR_ACTIVATION_BASE], &[0.5]), ERROR);
    assert!(
        f.last_message().contains("is an output"),
        "{}",
        f.last_message()
    );
    assert_eq!(f.set_real(&[VR_EXCITATION_BASE + 16], &[0.5]), ERROR);
    // a fixed parameter after initialisation
    assert_eq!(f.set_bool(&[9], &[1]), ERROR);
    assert!(
        f.last_message().contains("fixed parameter"),
        "{}",
        f.last_message()
    );
    // a bad parameter value
    assert_eq!(f.set_int(&[1], &[7]), ERROR);
    assert!(
        f.last_message().contains("mode = 7"),
        "{}",
        f.last_message()
    );
    // strings: none
    let vr = [1u32];
    let mut p: *const c_char = null();
    assert_eq!(
        unsafe { (api().get_string)(f.c, vr.as_ptr(), 1, &mut p) },
        ERROR
    );
    // a tunable parameter mid-run is fine, and read back
    f.ok(f.set_real(&[4], &[0.02]));
    assert_eq!(f.reals(&[4]), vec![0.02]);
    // a refused call changed nothing: the instance steps on
    assert!(f.do_step(0.0, 0.01) <= WARNING);
}

#[test]
fn nan_and_inf_inputs_are_refused_and_the_instance_stays_usable() {
    let f = Fmu::initialised(&tentacle());
    let x0 = f.reals(&[VR_TARGET_BASE])[0];
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(
            f.set_real(&[VR_TARGET_BASE + 1, VR_TARGET_BASE], &[0.0, bad]),
            ERROR
        );
        assert!(
            f.last_message().contains("target[1].x") && f.last_message().contains("not finite"),
            "{}",
            f.last_message()
        );
        // nothing was set, not even the valid first value
        assert_eq!(
            f.reals(&[VR_TARGET_BASE, VR_TARGET_BASE + 1]),
            vec![x0, f.rest[0][1]]
        );
        assert_eq!(f.set_real(&[2], &[bad]), ERROR); // h
        assert_eq!(f.set_real(&[VR_EXCITATION_BASE], &[bad]), ERROR);
        assert_eq!(f.set_derivative(VR_TARGET_BASE, bad), ERROR);
    }
    // a derivative that makes the extrapolated target overflow is refused at the step
    f.ok(f.set_derivative(VR_TARGET_BASE, 1.7e308));
    assert_eq!(f.do_step(0.0, 10.0), ERROR);
    assert!(
        f.last_message().contains("not finite"),
        "{}",
        f.last_message()
    );
    // a valid new input: usable again
    f.set_targets(0.0, true);
    assert!(f.do_step(0.0, 0.01) <= WARNING, "{:?}", f.messages());
    // and after a reset
    f.ok(unsafe { (api().reset)(f.c) });
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
    assert!(f.do_step(0.0, 0.01) <= WARNING);
}

/// Regression: a finite target 1e300 m away was taken, and every step
/// returned fmi2Warning with an infinite tracking error (the QP's squared
/// residual overflowed).
#[test]
fn a_target_beyond_any_reach_is_refused_and_the_tracking_error_stays_finite() {
    let f = Fmu::initialised(&tentacle());
    for far in [1e300, -1e6] {
        f.set_targets(0.0, false);
        f.ok(f.set_real(&[VR_TARGET_BASE], &[far]));
        assert_eq!(f.do_step(0.0, 0.01), ERROR, "{far}");
        assert!(
            f.last_message().contains("target 1 is") && f.last_message().contains("body sizes"),
            "{}",
            f.last_message()
        );
    }
    // a target far out of reach but within the limit is tracked, best effort
    f.set_targets(0.0, false);
    f.ok(f.set_real(&[VR_TARGET_BASE], &[f.rest[0][0] + 10.0]));
    assert!(f.do_step(0.0, 0.01) <= WARNING, "{:?}", f.messages());
    // forward mode takes any finite target: the error is finite, not ∞
    f.ok(f.set_int(&[1], &[1]));
    f.ok(f.set_real(&[VR_TARGET_BASE], &[1e300]));
    assert!(f.do_step(0.01, 0.01) <= WARNING, "{:?}", f.messages());
    let e = f.reals(&[VR_TRACKING_ERROR])[0];
    assert!(e.is_finite() && e > 1e299, "{e}");
}

/// Regression (FMI review, session 20): a target within the reach limit at
/// the step's start but moving beyond it during the step (5e6 m/s over 0.1
/// s: 5e5 m, the tentacle's limit 1e6 body sizes is about 1.2e5 m) failed
/// at the fourth of ten internal steps with fmi2Error, in the error state,
/// after three steps had moved the tissue. It is refused before any.
#[test]
fn a_target_that_leaves_the_reach_during_the_step_is_refused_before_it() {
    let f = Fmu::initialised(&tentacle());
    f.run(0.0, 1, 0.01, false);
    let before = f.reals(&f.output_vrs());
    f.ok(f.set_derivative(VR_TARGET_BASE, 5e6));
    assert_eq!(f.do_step(0.01, 0.1), ERROR, "{:?}", f.messages());
    let m = f.last_message();
    assert!(
        m.contains("nothing changed")
            && m.contains("last internal step")
            && m.contains("body sizes"),
        "{m}"
    );
    assert_eq!(
        f.reals(&f.output_vrs()),
        before,
        "the refused step moved the tissue"
    );
    // still usable: the same target over a step it stays within reach in
    f.ok(f.set_derivative(VR_TARGET_BASE, 5e6));
    assert!(f.do_step(0.01, 0.01) <= WARNING, "{:?}", f.messages());
    // judged by the internal step the controller will take: a step of 1 ms
    // with h = 10 ms takes one of 1 ms, whose speed limit is 1.1e8 m/s (the
    // first version of the check held it to the 10 ms limit, 1.1e7 m/s)
    f.set_targets(0.02, false);
    f.ok(f.set_derivative(VR_TARGET_BASE, 5e7));
    assert!(f.do_step(0.02, 0.001) <= WARNING, "{:?}", f.messages());
}

/// A step needing more internal steps than allowed computes nothing: it
/// is discarded (the standard's answer to a step the master should take
/// shorter) with the last good state, the step's start; from a state
/// saved before it the master goes on with a shorter one.
#[test]
fn a_step_needing_too_many_internal_steps_is_discarded_without_computing() {
    let f = Fmu::initialised(&tentacle());
    f.run(0.0, 1, 0.01, false);
    let before = f.reals(&f.output_vrs());
    let saved = f.get_state();
    assert_eq!(f.do_step(0.01, 1e300), DISCARD, "{:?}", f.messages());
    let m = f.last_message();
    assert!(
        m.contains("internal steps") && m.contains("shorter communication step"),
        "{m}"
    );
    let mut t = 0.0;
    f.ok(unsafe { (api().get_real_status)(f.c, 2, &mut t) });
    assert_eq!(t, 0.01);
    assert_eq!(f.reals(&f.output_vrs()), before);
    f.ok(unsafe { (api().set_fmu_state)(f.c, saved) });
    assert!(f.do_step(0.01, 0.01) <= WARNING, "{:?}", f.messages());
    f.free_state(saved);
}

/// An unreachable target is tracked as well as the muscles allow, and
/// said so: the step in which an exciter reaches full activation returns
/// fmi2Warning with a message naming it; steps that add none return
/// fmi2OK. Before session 20 such a run returned fmi2OK throughout. The
/// elongation, which the muscles reach, warns of nothing.
#[test]
fn muscles_reaching_full_activation_for_an_unreachable_target_are_reported() {
    let f = Fmu::initialised(&tentacle());
    // every tip target 0.3 m toward −x: three beam lengths
    let x: Vec<f64> = f
        .rest
        .iter()
        .flat_map(|p| [p[0] - 0.3, p[1], p[2]])
        .collect();
    f.ok(f.set_real(&f.target_vrs(), &x));
    let statuses: Vec<i32> = (0..30).map(|k| f.do_step(0.01 * k as f64, 0.01)).collect();
    let full: Vec<String> = f
        .messages()
        .into_iter()
        .filter(|m| m.3.contains("full activation"))
        .map(|m| m.3)
        .collect();
    let warned = statuses.iter().filter(|&&s| s == WARNING).count();
    assert!(
        statuses.iter().all(|&s| s == OK || s == WARNING),
        "{statuses:?}"
    );
    assert!(
        !full.is_empty() && warned == full.len(),
        "{statuses:?} {full:?}"
    );
    assert!(
        full[0].contains("horz_") || full[0].contains("vert_"),
        "{full:?}"
    );
    assert!(statuses[25..].iter().all(|&s| s == OK), "{statuses:?}");
    let g = Fmu::initialised(&tentacle());
    for k in 0..20 {
        let t = 0.01 * k as f64;
        g.set_targets(t, true);
        assert_eq!(g.do_step(t, 0.01), OK, "{:?}", g.messages());
    }
}

#[test]
fn null_pointers_are_refused() {
    let a = api();
    let f = Fmu::initialised(&tentacle());
    let c = f.c;
    let vr = [VR_TRACKING_ERROR];
    let mut r = [0.0];
    unsafe {
        assert_eq!((a.get_real)(c, null(), 1, r.as_mut_ptr()), ERROR);
        assert!(
            f.last_message().contains("vr[] is NULL"),
            "{}",
            f.last_message()
        );
        assert_eq!((a.get_real)(c, vr.as_ptr(), 1, null_mut()), ERROR);
        assert!(f.last_message().contains("value[] is NULL"));
        assert_eq!((a.get_real)(c, null(), 0, null_mut()), OK);
        assert_eq!((a.set_real)(c, vr.as_ptr(), 1, null()), ERROR);
        assert_eq!((a.get_integer)(c, null(), 1, null_mut()), ERROR);
        assert_eq!((a.get_boolean)(c, null(), 1, null_mut()), ERROR);
        assert_eq!((a.set_integer)(c, null(), 1, null()), ERROR);
        assert_eq!((a.set_boolean)(c, null(), 1, null()), ERROR);
        assert_eq!((a.set_string)(c, null(), 1, null()), ERROR);
        assert_eq!((a.get_string)(c, null(), 1, null_mut()), ERROR);
        assert_eq!(
            (a.set_real_input_derivatives)(c, vr.as_ptr(), 1, null(), r.as_ptr()),
            ERROR
        );
        assert_eq!((a.set_debug_logging)(c, 1, 1, null()), ERROR);
        let cats = [null::<c_char>()];
        assert_eq!((a.set_debug_logging)(c, 1, 1, cats.as_ptr()), ERROR);
        assert_eq!((a.get_fmu_state)(c, null_mut()), ERROR);
        assert_eq!((a.set_fmu_state)(c, null_mut()), ERROR);
        assert_eq!((a.free_fmu_state)(c, null_mut()), ERROR);
        let mut st: State = null_mut();
        assert_eq!((a.free_fmu_state)(c, &mut st), OK); // freeing NULL is a no-op
        assert_eq!(
            (a.serialized_fmu_state_size)(c, null_mut(), null_mut()),
            ERROR
        );
        let s = f.get_state();
        assert_eq!((a.serialized_fmu_state_size)(c, s, null_mut()), ERROR);
        assert_eq!((a.serialize_fmu_state)(c, s, null_mut(), 100_000), ERROR);
        assert_eq!((a.de_serialize_fmu_state)(c, null(), 10, &mut st), ERROR);
        assert_eq!(
            (a.de_serialize_fmu_state)(c, [0u8; 4].as_ptr() as *const c_char, 4, null_mut()),
            ERROR
        );
        // a pointer that is not an FMU state of this library
        let mut fake = [0u64; 16];
        assert_eq!((a.set_fmu_state)(c, fake.as_mut_ptr() as State), ERROR);
        assert!(
            f.last_message().contains("not an FMU state"),
            "{}",
            f.last_message()
        );
        f.free_state(s);
        assert_eq!((a.get_real_status)(c, 2, null_mut()), ERROR);
        assert_eq!((a.get_boolean_status)(c, 3, null_mut()), ERROR);
        assert_eq!((a.get_status)(c, 0, null_mut()), ERROR);
        assert_eq!((a.get_real_status)(c, 17, r.as_mut_ptr()), ERROR);
        // every function with a NULL component: fmi2Error, no crash
        let n = null_mut();
        assert_eq!((a.set_debug_logging)(n, 0, 0, null()), ERROR);
        assert_eq!((a.setup_experiment)(n, 0, 0.0, 0.0, 0, 0.0), ERROR);
        for g in [
            a.enter_initialization_mode,
            a.exit_initialization_mode,
            a.terminate,
            a.reset,
            a.cancel_step,
        ] {
            assert_eq!(g(n), ERROR);
        }
        assert_eq!((a.get_real)(n, vr.as_ptr(), 1, r.as_mut_ptr()), ERROR);
        assert_eq!((a.do_step)(n, 0.0, 0.01, 1), ERROR);
        assert_eq!((a.get_fmu_state)(n, &mut st), ERROR);
        assert_eq!((a.get_real_status)(n, 2, r.as_mut_ptr()), ERROR);
        (a.free_instance)(n);
        // the instance is still fine
        assert!(f.do_step(0.0, 0.01) <= WARNING);
    }
}

#[test]
fn instantiate_refuses_bad_arguments_with_a_message() {
    let a = api();
    let res = &tentacle();
    let log = Log::default();
    let cb = callbacks(&log);
    let (name, guid, uri) = (cstr("x"), cstr(&res.guid), cstr(&res.uri()));
    let last = || {
        log.0
            .lock()
            .unwrap()
            .last()
            .map(|m| m.3.clone())
            .unwrap_or_default()
    };
    unsafe {
        assert!(
            (a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), uri.as_ptr(), null(), 0, 0).is_null()
        );
        assert!((a.instantiate)(null(), 1, guid.as_ptr(), uri.as_ptr(), &cb, 0, 0).is_null());
        assert!(last().contains("instanceName is NULL"));
        for blank in ["", " \t"] {
            let blank = cstr(blank);
            assert!(
                (a.instantiate)(blank.as_ptr(), 1, guid.as_ptr(), uri.as_ptr(), &cb, 0, 0)
                    .is_null()
            );
            assert!(last().contains("is empty"), "{}", last());
        }
        assert!(
            (a.instantiate)(name.as_ptr(), 0, guid.as_ptr(), uri.as_ptr(), &cb, 0, 0).is_null()
        );
        assert!(last().contains("co-simulation only"), "{}", last());
        assert!((a.instantiate)(name.as_ptr(), 1, null(), uri.as_ptr(), &cb, 0, 0).is_null());
        assert!((a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), null(), &cb, 0, 0).is_null());
        assert!(last().contains("fmuResourceLocation is NULL"));
        let wrong = cstr("{00000000-0000-0000-0000-000000000000}");
        assert!(
            (a.instantiate)(name.as_ptr(), 1, wrong.as_ptr(), uri.as_ptr(), &cb, 0, 0).is_null()
        );
        assert!(last().contains("GUID"), "{}", last());
        // a missing folder, named with % and # (escaped in the message)
        let missing = std::env::temp_dir().join("no such 100% #1 folder");
        let u = cstr(&file_uri(&missing));
        assert!((a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), u.as_ptr(), &cb, 0, 0).is_null());
        let m = last();
        assert!(
            m.contains("no such 100%% ##1 folder/fmu.json") && m.contains("No such file"),
            "{m}"
        );
        // a corrupt model file
        let broken = Resources::new(Exciters::File);
        std::fs::write(
            broken.dir.join("model.json"),
            "{\"format\": \"hydrostat-model\", ",
        )
        .unwrap();
        let u = cstr(&broken.uri());
        assert!((a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), u.as_ptr(), &cb, 0, 0).is_null());
        let m = last();
        assert!(m.contains("model.json") && m.contains("not valid"), "{m}");
        // an invalid model (an element with an out-of-range node)
        let mut file = hydrostat_fmu::model::tentacle::tentacle();
        file.elements[3].nodes[0] = 100_000;
        std::fs::write(broken.dir.join("model.json"), file.to_json()).unwrap();
        assert!((a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), u.as_ptr(), &cb, 0, 0).is_null());
        assert!(last().contains("element 3"), "{}", last());
        // plain file:/ and file://localhost/ forms work
        for form in [
            res.uri().replacen("file://", "file:", 1),
            res.uri().replacen("file://", "file://localhost", 1),
        ] {
            let u = cstr(&form);
            let c = (a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), u.as_ptr(), &cb, 0, 0);
            assert!(!c.is_null(), "{form}: {}", last());
            (a.free_instance)(c);
        }
    }
}

#[test]
fn debug_logging_categories_are_honoured() {
    let f = Fmu::initialised(&tentacle());
    // loggingOn = false: errors only
    f.clear_log();
    f.ok(unsafe { (api().reset)(f.c) });
    assert!(f.do_step(0.0, 0.01) == ERROR);
    let m = f.messages();
    assert_eq!(m.len(), 1, "{m:?}");
    assert_eq!(
        (m[0].0, m[0].2.as_str(), m[0].1.as_str()),
        (ERROR, "logStatusError", "inst")
    );
    // switch on logEvents only
    let cats = [cstr("logEvents")];
    let ptrs: Vec<*const c_char> = cats.iter().map(|c| c.as_ptr()).collect();
    f.ok(unsafe { (api().set_debug_logging)(f.c, 1, 1, ptrs.as_ptr()) });
    f.clear_log();
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
    assert!(f.do_step(0.0, 0.01) <= WARNING);
    let m = f.messages();
    assert!(
        m.iter().all(|x| x.2 == "logEvents") && m.len() == 2,
        "{m:?}"
    );
    // errors off too
    let cats = [cstr("logStatusError")];
    let ptrs: Vec<*const c_char> = cats.iter().map(|c| c.as_ptr()).collect();
    f.ok(unsafe { (api().set_debug_logging)(f.c, 0, 1, ptrs.as_ptr()) });
    f.clear_log();
    assert_eq!(f.do_step(5.0, 0.01), ERROR);
    assert!(f.messages().is_empty());
    // unknown categories: a warning
    let cats = [cstr("logNonsense")];
    let ptrs: Vec<*const c_char> = cats.iter().map(|c| c.as_ptr()).collect();
    assert_eq!(
        unsafe { (api().set_debug_logging)(f.c, 1, 1, ptrs.as_ptr()) },
        WARNING
    );
    // all on
    f.ok(unsafe { (api().set_debug_logging)(f.c, 1, 0, null()) });
    f.clear_log();
    assert!(f.do_step(0.01, 0.01) <= WARNING);
    assert!(f.messages().iter().any(|m| m.2 == "logStep"));
}

#[test]
fn unsupported_functions_say_so() {
    let f = Fmu::initialised(&tentacle());
    assert_eq!(call(&f, Function::GetDirectionalDerivative), Some(ERROR));
    assert!(f.last_message().contains("providesDirectionalDerivative"));
    assert_eq!(call(&f, Function::GetRealOutputDerivatives), Some(ERROR));
    assert!(f.last_message().contains("maxOutputDerivativeOrder"));
    assert_eq!(call(&f, Function::CancelStep), Some(ERROR));
    assert_eq!(call(&f, Function::GetStatus), Some(DISCARD));
    assert_eq!(call(&f, Function::GetIntegerStatus), Some(DISCARD));
    assert_eq!(call(&f, Function::GetStringStatus), Some(DISCARD));
    // input derivatives of order 2 are ignored with a warning; the first
    // derivative of an excitation (held over the step) is taken silently
    let vr = [VR_TARGET_BASE, VR_EXCITATION_BASE];
    let order = [2, 1];
    let v = [1.0, 1.0];
    assert_eq!(
        unsafe {
            (api().set_real_input_derivatives)(f.c, vr.as_ptr(), 2, order.as_ptr(), v.as_ptr())
        },
        WARNING
    );
    assert!(
        f.last_message()
            .ends_with("over the step): target[1].x (order 2)"),
        "{}",
        f.last_message()
    );
    assert_eq!(f.set_derivative(VR_EXCITATION_BASE, 1.0), OK);
    // of an output: refused
    let vr = [VR_TRACKING_ERROR];
    assert_eq!(
        unsafe {
            (api().set_real_input_derivatives)(f.c, vr.as_ptr(), 1, order.as_ptr(), v.as_ptr())
        },
        ERROR
    );
}

/// The states each function may be called in, transcribed from the FMI 2.0
/// standard's table for co-simulation (§4.2.4, "State Machine of Calling
/// Sequence from Master to Slave"), as the Modelica Association's
/// reference implementation encodes it: the `MASK_fmi2…` macros of
/// modelica/Reference-FMUs `src/fmi2Functions.c` (commit 93110f26d2e1,
/// the "common" and "Co-simulation" masks; the model-exchange states
/// eventMode and continuousTimeMode dropped). `fmi2Terminate` in
/// stepFailed is the standard's since fmi-standard ticket #236 (a slave
/// that wants to terminate after a discarded step). The masks have no
/// fatal state; the standard says of fmi2Fatal that no other function may
/// be called for any instance, so only the two functions that take no
/// instance, fmi2GetTypesPlatform and fmi2GetVersion, are allowed there.
/// Columns: startAndEnd, instantiated, initializationMode, stepComplete,
/// stepInProgress, stepFailed, stepCanceled, terminated, error, fatal.
#[rustfmt::skip]
const STANDARD_TABLE: [(&str, [u8; 10]); 34] = [
    //                                 sE In IM SC SP SF SX Te Er Fa
    ("fmi2GetTypesPlatform",         [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]),
    ("fmi2GetVersion",               [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]),
    ("fmi2SetDebugLogging",          [0, 1, 1, 1, 1, 1, 1, 1, 1, 0]),
    ("fmi2Instantiate",              [1, 0, 0, 0, 0, 0, 0, 0, 0, 0]),
    ("fmi2FreeInstance",             [0, 1, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2SetupExperiment",          [0, 1, 0, 0, 0, 0, 0, 0, 0, 0]),
    ("fmi2EnterInitializationMode",  [0, 1, 0, 0, 0, 0, 0, 0, 0, 0]),
    ("fmi2ExitInitializationMode",   [0, 0, 1, 0, 0, 0, 0, 0, 0, 0]),
    ("fmi2Terminate",                [0, 0, 0, 1, 0, 1, 0, 0, 0, 0]),
    ("fmi2Reset",                    [0, 1, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2GetReal",                  [0, 0, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2GetInteger",               [0, 0, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2GetBoolean",               [0, 0, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2GetString",                [0, 0, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2SetReal",                  [0, 1, 1, 1, 0, 0, 0, 0, 0, 0]),
    ("fmi2SetInteger",               [0, 1, 1, 1, 0, 0, 0, 0, 0, 0]),
    ("fmi2SetBoolean",               [0, 1, 1, 1, 0, 0, 0, 0, 0, 0]),
    ("fmi2SetString",                [0, 1, 1, 1, 0, 0, 0, 0, 0, 0]),
    ("fmi2GetFMUstate",              [0, 1, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2SetFMUstate",              [0, 1, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2FreeFMUstate",             [0, 1, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2SerializedFMUstateSize",   [0, 1, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2SerializeFMUstate",        [0, 1, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2DeSerializeFMUstate",      [0, 1, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2GetDirectionalDerivative", [0, 0, 1, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2SetRealInputDerivatives",  [0, 1, 1, 1, 0, 0, 0, 0, 0, 0]),
    ("fmi2GetRealOutputDerivatives", [0, 0, 0, 1, 0, 1, 1, 1, 1, 0]),
    ("fmi2DoStep",                   [0, 0, 0, 1, 0, 0, 0, 0, 0, 0]),
    ("fmi2CancelStep",               [0, 0, 0, 0, 1, 0, 0, 0, 0, 0]),
    ("fmi2GetStatus",                [0, 0, 0, 1, 1, 1, 0, 1, 0, 0]),
    ("fmi2GetRealStatus",            [0, 0, 0, 1, 1, 1, 0, 1, 0, 0]),
    ("fmi2GetIntegerStatus",         [0, 0, 0, 1, 1, 1, 0, 1, 0, 0]),
    ("fmi2GetBooleanStatus",         [0, 0, 0, 1, 1, 1, 0, 1, 0, 0]),
    ("fmi2GetStringStatus",          [0, 0, 0, 1, 1, 1, 0, 1, 0, 0]),
];

fn standard_allows(func: Function, s: MachineState) -> bool {
    let (_, row) = STANDARD_TABLE
        .iter()
        .find(|(name, _)| *name == func.name())
        .unwrap_or_else(|| panic!("{} is not in the standard's table", func.name()));
    let col = MachineState::ALL.iter().position(|&x| x == s).unwrap();
    row[col] == 1
}

#[test]
fn the_allowed_state_masks_are_the_fmi2_standards_table() {
    assert_eq!(
        MachineState::ALL.map(MachineState::name),
        [
            "startAndEnd",
            "instantiated",
            "initializationMode",
            "stepComplete",
            "stepInProgress",
            "stepFailed",
            "stepCanceled",
            "terminated",
            "error",
            "fatal"
        ],
        "the table's columns"
    );
    let mut differences = Vec::new();
    for func in Function::ALL {
        for s in MachineState::ALL {
            let (project, standard) = (func.allowed().contains(s), standard_allows(func, s));
            if project != standard {
                differences.push(format!(
                    "{} in {}: the FMU {}, the standard {}",
                    func.name(),
                    s.name(),
                    if project { "allows" } else { "refuses" },
                    if standard { "allows" } else { "refuses" }
                ));
            }
        }
    }
    assert!(differences.is_empty(), "{}", differences.join("\n"));
}

/// Through the C ABI, in every state a master can reach: each call the
/// standard allows there is not refused for its state (it may still fail
/// for its arguments, which these calls make null or empty).
#[test]
fn every_call_the_standard_allows_in_a_state_is_not_refused_for_it() {
    let mut checked = 0;
    for s in REACHABLE {
        for func in Function::ALL {
            if !standard_allows(func, s) {
                continue;
            }
            // a fresh instance each: an allowed call may change the state
            let f = in_state(s);
            f.clear_log();
            let Some(status) = call(&f, func) else {
                continue;
            };
            let refused = f
                .messages()
                .iter()
                .find(|m| m.3.contains("is not allowed in state"))
                .map(|m| m.3.clone());
            assert!(
                refused.is_none(),
                "{} in {} (allowed by the standard) returned {status}: {refused:?}",
                func.name(),
                s.name()
            );
            checked += 1;
        }
    }
    assert!(checked > 80, "{checked} calls checked");
}
