//! A whole run through the C ABI: the exports, the life cycle from
//! instantiation to reset, variable communication steps, the stop time,
//! two instances on two threads, and the input derivatives.

use crate::master::*;
use hydrostat_fmu::fmi::state_machine::Function;
use hydrostat_fmu::fmi::variables::{
    VR_ACTIVATION_BASE, VR_EXCITATION_BASE, VR_MARKER_BASE, VR_QP_STATUS, VR_TARGET_BASE,
    VR_TRACKING_ERROR,
};
use std::ffi::{c_void, CStr};

#[test]
fn all_34_symbols_are_exported() {
    let api = api();
    for f in Function::ALL {
        let name = format!("{}\0", f.name());
        let sym: Result<libloading::Symbol<'_, *const c_void>, _> =
            unsafe { api.lib.get(name.as_bytes()) };
        assert!(sym.is_ok(), "{} is not exported", f.name());
    }
    assert_eq!(Function::ALL.len(), 34);
    let v = unsafe { CStr::from_ptr((api.get_version)()) };
    assert_eq!(v.to_str().unwrap(), "2.0");
    let p = unsafe { CStr::from_ptr((api.get_types_platform)()) };
    assert_eq!(p.to_str().unwrap(), "default");
}

#[test]
fn full_life_cycle() {
    let res = &tentacle();
    let f = Fmu::with_logging(res, true);
    assert!(
        f.messages()
            .iter()
            .any(|m| m.2 == "logEvents" && m.3.contains("instantiated")),
        "{:?}",
        f.messages()
    );
    f.ok(unsafe { (api().setup_experiment)(f.c, 0, 0.0, 0.0, 1, 1.0) });
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    // initial outputs: the rest state
    let markers0 = f.reals(
        &(0..3 * f.n_points as u32)
            .map(|k| VR_MARKER_BASE + k)
            .collect::<Vec<_>>(),
    );
    let rest: Vec<f64> = f.rest.iter().flatten().copied().collect();
    assert_eq!(markers0, rest);
    f.set_targets(0.0, false);
    f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
    let n = 30;
    let out = f.run(0.0, n, 0.01, true);
    let last = f.reals(&f.output_vrs());
    assert_eq!(
        out.last().unwrap(),
        &last.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let acts = &last[..f.n_exciters];
    assert!(acts.iter().all(|a| (0.0..=1.0).contains(a)), "{acts:?}");
    assert!(
        acts.iter().any(|&a| a > 0.0),
        "no muscle activated: {acts:?}"
    );
    // the tip moved in −x
    let tip_x = last[f.n_exciters];
    assert!(
        tip_x < f.rest[0][0],
        "tip x {tip_x} did not move below {}",
        f.rest[0][0]
    );
    let (s, qp) = f.get_int(&[VR_QP_STATUS]);
    f.ok(s);
    assert_eq!(qp[0], 0, "the last step's QP is not optimal");
    let mut t = 0.0;
    f.ok(unsafe { (api().get_real_status)(f.c, 2, &mut t) });
    assert!((t - 0.3).abs() < 1e-12, "{t}");
    let mut term = 1;
    f.ok(unsafe { (api().get_boolean_status)(f.c, 3, &mut term) });
    assert_eq!(term, 0);
    let msgs = f.messages();
    assert!(msgs.iter().any(|m| m.2 == "logStep"), "no logStep messages");
    f.ok(unsafe { (api().terminate)(f.c) });
    // outputs are still readable
    f.reals(&[VR_TRACKING_ERROR]);
    // reset: back to the start values
    f.ok(unsafe { (api().reset)(f.c) });
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    assert_eq!(
        f.reals(&[VR_MARKER_BASE, VR_TARGET_BASE]),
        vec![f.rest[0][0], f.rest[0][0]]
    );
}

#[test]
fn variable_communication_steps() {
    let f = Fmu::initialised(&tentacle());
    // steps as differences of times, as masters pass them
    let times = [0.0, 0.01, 0.035, 0.04, 0.0725, 0.1, 0.13];
    for w in times.windows(2) {
        f.set_targets(w[0], false);
        let s = f.do_step(w[0], w[1] - w[0]);
        assert!(s == OK || s == WARNING, "{s}: {:?}", f.messages());
    }
    let mut t = 0.0;
    f.ok(unsafe { (api().get_real_status)(f.c, 2, &mut t) });
    assert!((t - 0.13).abs() < 1e-12);
    // a communication point off by more than the tolerance is refused, within it accepted
    assert_eq!(f.do_step(0.2, 0.01), ERROR);
    assert!(
        f.last_message().contains("is not the FMU's time"),
        "{}",
        f.last_message()
    );
    let s = f.do_step(0.13 + 1e-13, 0.01);
    assert!(s == OK || s == WARNING);
    assert_eq!(f.do_step(0.14, 0.0), ERROR);
    assert_eq!(f.do_step(0.14, -0.01), ERROR);
    assert_eq!(f.do_step(0.14, f64::NAN), ERROR);
}

/// Regression: the tolerance on the communication point was relative to
/// t alone, so at t = 1e7 s a point 9 ms off passed (a step skipped in
/// silence), and at 1e17 s a step of 10 ms returned fmi2OK without the
/// clock moving.
#[test]
fn a_wrong_communication_point_is_refused_at_large_times_too() {
    let start = |t0: f64| {
        let f = Fmu::new(&tentacle());
        f.ok(unsafe { (api().setup_experiment)(f.c, 0, 0.0, t0, 0, 0.0) });
        f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
        f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
        f
    };
    let t0 = 1e7;
    let f = start(t0);
    assert_eq!(f.do_step(t0 + 0.009, 0.01), ERROR);
    assert!(
        f.last_message().contains("is not the FMU's time"),
        "{}",
        f.last_message()
    );
    // within round-off of the FMU's time: accepted
    assert!(f.do_step(t0 + 1e-8, 0.01) <= WARNING, "{:?}", f.messages());
    let mut t = 0.0;
    f.ok(unsafe { (api().get_real_status)(f.c, 2, &mut t) });
    assert!((t - (t0 + 0.01)).abs() <= 1e-7, "{t}");
    let f = start(1e17);
    assert_eq!(f.do_step(1e17, 0.01), ERROR);
    assert!(
        f.last_message()
            .contains("below the resolution of the time"),
        "{}",
        f.last_message()
    );
}

#[test]
fn stop_time_is_enforced() {
    let f = Fmu::new(&tentacle());
    f.ok(unsafe { (api().setup_experiment)(f.c, 0, 0.0, 0.0, 1, 0.02) });
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
    assert!(f.do_step(0.0, 0.02) <= WARNING);
    assert_eq!(f.do_step(0.02, 0.01), ERROR);
    assert!(f.last_message().contains("stopTime"));
}

/// Calls `func` with harmless valid arguments; returns its status (None for

#[test]
fn two_instances_in_two_threads_equal_serial_runs() {
    let res = &tentacle();
    let serial_a = Fmu::initialised(res).run(0.0, 40, 0.01, true);
    let serial_b = Fmu::initialised(res).run(0.0, 40, 0.02, false);
    let fa = Fmu::initialised(res);
    let fb = Fmu::initialised(res);
    let ta = std::thread::spawn(move || fa.run(0.0, 40, 0.01, true));
    let tb = std::thread::spawn(move || fb.run(0.0, 40, 0.02, false));
    assert_eq!(ta.join().unwrap(), serial_a);
    assert_eq!(tb.join().unwrap(), serial_b);
}

#[test]
fn input_derivatives_are_used_as_target_velocity() {
    let res = &tentacle();
    let rms = |derivatives: bool| {
        let f = Fmu::initialised(res);
        let n = 100;
        let mut sum = 0.0;
        for k in 0..n {
            let t = k as f64 * 0.01;
            f.set_targets(t, derivatives);
            assert!(f.do_step(t, 0.01) <= WARNING);
            let m = f.reals(
                &(0..3 * f.n_points as u32)
                    .map(|k| VR_MARKER_BASE + k)
                    .collect::<Vec<_>>(),
            );
            let (x, _) = targets(&f.rest, t + 0.01);
            sum += m.iter().zip(&x).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / f.n_points as f64;
        }
        (sum / n as f64).sqrt()
    };
    let with = rms(true);
    let without = rms(false);
    println!("tip RMS against the true trajectory: {with:.3e} m with input derivatives, {without:.3e} m without");
    assert!(
        with < without,
        "with derivatives {with} m, without {without} m"
    );
    // forward mode drives the excitations
    let f = Fmu::initialised(res);
    f.ok(f.set_int(&[1], &[1]));
    f.ok(f.set_real(&[VR_EXCITATION_BASE + 3], &[2.0]));
    assert!(f.do_step(0.0, 0.01) <= WARNING);
    let a = f.reals(
        &(0..f.n_exciters as u32)
            .map(|j| VR_ACTIVATION_BASE + j)
            .collect::<Vec<_>>(),
    );
    assert_eq!(a[3], 1.0, "excitation clamped to 1: {a:?}");
    assert!(a.iter().enumerate().all(|(j, &x)| j == 3 || x == 0.0));
    assert_eq!(f.get_int(&[VR_QP_STATUS]).1[0], -1);
}

/// "An input derivative stays in force until the input is set again": a
/// target set again without a derivative is held over the next step, its
/// earlier velocity dropped. Step 1 gives the tip targets a velocity of
/// −0.2 m/s along x; step 2 sets only their values (where that velocity
/// took them). The FMU must then step exactly as when the master gives
/// the derivative 0 explicitly, and unlike the run that keeps −0.2 m/s; a
/// third step with nothing set finds the targets where step 2 put them
/// (a stale rate would have moved them 2 mm).
#[test]
fn a_target_set_again_without_a_derivative_drops_the_earlier_one() {
    let res = &tentacle();
    let v = -0.2;
    let h = 0.01;
    // step 2's derivative: None = not given, Some(d) = d given
    let run = |second: Option<f64>| {
        let f = Fmu::initialised(res);
        let vrs = f.target_vrs();
        let rest: Vec<f64> = f.rest.iter().flatten().copied().collect();
        let set_derivatives = |d: f64| {
            let order = vec![1; vrs.len()];
            let values: Vec<f64> = (0..vrs.len())
                .map(|k| if k % 3 == 0 { d } else { 0.0 })
                .collect();
            f.ok(unsafe {
                (api().set_real_input_derivatives)(
                    f.c,
                    vrs.as_ptr(),
                    vrs.len(),
                    order.as_ptr(),
                    values.as_ptr(),
                )
            });
        };
        f.ok(f.set_real(&vrs, &rest));
        set_derivatives(v);
        assert!(f.do_step(0.0, h) <= WARNING, "{:?}", f.messages());
        let moved: Vec<f64> = rest
            .iter()
            .enumerate()
            .map(|(k, &x)| if k % 3 == 0 { x + v * h } else { x })
            .collect();
        f.ok(f.set_real(&vrs, &moved));
        if let Some(d) = second {
            set_derivatives(d);
        }
        assert!(f.do_step(h, h) <= WARNING, "{:?}", f.messages());
        let out = f.reals(&f.output_vrs());
        // a third step with nothing set: the targets keep their value and
        // velocity
        assert!(f.do_step(2.0 * h, h) <= WARNING, "{:?}", f.messages());
        let targets_after = f.reals(&vrs);
        (out, moved, targets_after)
    };
    let (held, moved, targets_held) = run(None);
    let (zero, _, _) = run(Some(0.0));
    let (moving, _, targets_moving) = run(Some(v));
    let worst = held
        .iter()
        .zip(&zero)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        held.iter().zip(&zero).all(|(a, b)| a.to_bits() == b.to_bits()),
        "a target set without a derivative must step as with derivative 0 (the earlier −0.2 m/s dropped): outputs differ by up to {worst:e}"
    );
    // the run that keeps the velocity differs clearly: the test can see it
    let n_ex = res.def.model.n_exciters();
    let da = held[..n_ex]
        .iter()
        .zip(&moving[..n_ex])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(da > 1e-3, "activations held vs moving differ by only {da}");
    for k in 0..moved.len() {
        assert!(
            (targets_held[k] - moved[k]).abs() < 1e-15,
            "target component {k}: {} after a step with nothing set, {} set (held)",
            targets_held[k],
            moved[k]
        );
    }
    assert!(
        (targets_moving[0] - (moved[0] + v * h)).abs() < 1e-12,
        "with the derivative given again the target moves on: {} vs {}",
        targets_moving[0],
        moved[0] + v * h
    );
}
