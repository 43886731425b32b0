use super::*;
use crate::model::{tentacle, ExciterMode};

fn tentacle_model() -> Model {
    Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap()
}

/// Without the motion term the QP separates per exciter:
/// min (w_a w_j a² + w_d (a − a_prev)²) / Σw gives
/// a_j = w_d a_prev,j / (w_a w_j + w_d). Unequal exciter weights and a
/// damping pull of its documented strength: a QP that dropped W, or
/// halved the damping's linear term, moved the activations by up to
/// 0.06 with no test noticing (mutation audit).
#[test]
fn the_regularisation_alone_has_the_closed_form_of_weights_and_damping() {
    let mut model = tentacle_model();
    for (j, e) in model.exciters.iter_mut().enumerate() {
        e.weight = 1.0 + j as f64;
    }
    let n = model.n_exciters();
    let params = InverseParams {
        w_motion: 0.0,
        w_l2: 0.3,
        w_damping: 0.7,
        activation_time: 0.0,
        deactivation_time: 0.0,
        ..InverseParams::default()
    };
    let (w_a, w_d) = (params.w_l2, params.w_damping);
    let mut controller = Controller::new(params);
    let m = 3 * model.target_sets[0].points.len();
    let hv = Mat::from_fn(m, n, |i, j| ((3 * i + 5 * j) % 7) as f64 - 3.0);
    let vstar = vec![Vector3::new(0.1, -0.2, 0.3); m / 3];
    let a_prev: Vec<f64> = (0..n).map(|j| (j as f64 + 0.5) / n as f64).collect();
    let (a, report) = controller.solve_qp(&model, &hv, &vec![0.0; m], &vstar, &a_prev, 0.01);
    assert_eq!(report.status, QpStatus::Optimal);
    for (j, e) in model.exciters.iter().enumerate() {
        let expected = w_d * a_prev[j] / (w_a * e.weight + w_d);
        assert!(
            (a[j] - expected).abs() <= 1e-12,
            "exciter {j}: {} against {expected}",
            a[j]
        );
    }
}

/// The step's activation bounds against first-order activation
/// dynamics: full excitation for h from a_prev reaches
/// u − (u − a_prev) e^(−h/τ_act), none reaches l + (a_prev − l)
/// e^(−h/τ_deact); a time constant of 0 leaves the bound; an a_prev
/// outside the exciter's bounds is clamped first.
#[test]
fn activation_bounds_follow_first_order_activation_dynamics() {
    let h = 0.01;
    let p = InverseParams {
        activation_time: 0.015,
        deactivation_time: 0.05,
        ..InverseParams::default()
    };
    let (lower, upper) = ([0.0, 0.0, 0.2, 0.0], [1.0, 1.0, 0.6, 0.5]);
    let a_prev = [0.0, 1.0, 0.4, 0.9];
    let (lo, hi) = activation_bounds(&lower, &upper, &a_prev, h, &p);
    let (rise, keep) = (1.0 - (-h / 0.015f64).exp(), (-h / 0.05f64).exp());
    let expected_hi = [rise, 1.0, 0.4 + 0.2 * rise, 0.5];
    let expected_lo = [0.0, keep, 0.2 + 0.2 * keep, 0.5 * keep];
    for j in 0..4 {
        assert!((hi[j] - expected_hi[j]).abs() < 1e-15, "{j}: {hi:?}");
        assert!((lo[j] - expected_lo[j]).abs() < 1e-15, "{j}: {lo:?}");
        assert!(lo[j] <= a_prev[j].clamp(lower[j], upper[j]));
    }
    let free = InverseParams {
        activation_time: 0.0,
        deactivation_time: 0.0,
        ..p.clone()
    };
    let (lo, hi) = activation_bounds(&lower, &upper, &a_prev, h, &free);
    assert_eq!((lo.as_slice(), hi.as_slice()), (&lower[..], &upper[..]));
    // the defaults bound the rise only
    let (lo, hi) = activation_bounds(&lower, &upper, &a_prev, h, &InverseParams::default());
    assert_eq!(lo.as_slice(), &lower[..]);
    assert!((hi[0] - rise).abs() < 1e-15);
    // bounds out of order (the QP refuses them) do not panic here
    let (lo, hi) = activation_bounds(&[0.6], &[0.2], &[0.4], h, &p);
    assert!(lo[0].is_finite() && hi[0].is_finite());
}

/// The desired velocity of both laws, against their documented
/// formulas, with target velocities and point velocities nonzero.
#[test]
fn desired_velocities_follow_the_chase_and_pd_laws() {
    let model = tentacle_model();
    let set = 0;
    let mut state = State::rest(&model);
    let u = Vector3::new(0.1, -0.05, 0.02);
    state.u.iter_mut().for_each(|v| *v = u);
    let x = Controller::points(&model, set, &state.q);
    let xt: Vec<_> = x
        .iter()
        .map(|p| p + Vector3::new(0.01, 0.02, -0.03))
        .collect();
    let vt = vec![Vector3::new(0.3, 0.0, -0.1); x.len()];
    let h = 0.01;
    for law in [
        TrackingLaw::Chase { time: 0.05 },
        TrackingLaw::Pd { kp: 50.0, kd: 3.0 },
    ] {
        let controller = Controller::new(InverseParams {
            law,
            ..InverseParams::default()
        });
        let v = Controller::points(&model, set, &state.u);
        let vstar = controller.desired_velocity(&x, &v, &xt, &vt, h);
        for i in 0..x.len() {
            let expected = match law {
                TrackingLaw::Chase { time } => vt[i] + (xt[i] - x[i]) / time,
                TrackingLaw::Pd { kp, kd } => {
                    vt[i] + (xt[i] - x[i]) * (h * kp) + (vt[i] - u) * (h * kd)
                }
            };
            assert!(
                (vstar[i] - expected).amax() <= 1e-15,
                "{law:?}, point {i}: {:?} against {expected:?}",
                vstar[i]
            );
        }
    }
}

/// A target point on an attached node moves with its frame whatever
/// the activations: v₀ is the frame's velocity there and H_v's rows
/// are zero, on both paths (no shipped target touches a frame node, so
/// dropping the attached velocity from v₀ went unnoticed: mutation
/// audit). A free point beside it keeps activation-dependent rows.
#[test]
fn a_target_on_an_attached_node_moves_at_its_frames_velocity() {
    use crate::frame::Pose;
    use crate::model::{TargetPoint, TargetSet};
    let mut model = tentacle_model();
    let attached = (0..model.rest.len()).find(|&n| model.dof_base[n].is_none());
    let free = (0..model.rest.len())
        .rev()
        .find(|&n| model.dof_base[n].is_some());
    let (attached, free) = (attached.unwrap(), free.unwrap());
    model.target_sets.push(TargetSet {
        name: "attached".into(),
        points: [attached, free]
            .map(|n| TargetPoint {
                nodes: vec![(n, 1.0)],
            })
            .to_vec(),
    });
    let set = model.target_sets.len() - 1;
    let state = State::rest(&model);
    let params = crate::assembly::StepParams::from_model(&model);
    let mut integrator = Integrator::new(&model, params).unwrap();
    let h = integrator.params.h;
    let shift = Vector3::new(1e-4, -2e-4, 3e-4);
    integrator.frames_end = vec![Pose {
        position: state.frames[0].position + shift,
        rotation: Vector3::zeros(),
    }];
    integrator.prepare(&model, &state).unwrap();
    for adjoint in [false, true] {
        let mut kept = None;
        let (hv, v0, _) = sensitivities(
            &model,
            set,
            &mut integrator,
            adjoint.then_some(&mut kept),
            true,
        );
        for c in 0..3 {
            let v = shift[c] / h;
            assert!(
                (v0[c] - v).abs() <= 1e-12 * v.abs(),
                "adjoint {adjoint}: {v0:?}"
            );
            assert!((0..hv.ncols()).all(|j| hv[(c, j)] == 0.0));
        }
        assert!(
            (0..hv.ncols()).any(|j| hv[(3, j)] != 0.0),
            "the free point's rows"
        );
    }
}

/// Each step's QP starts from the previous step's activations:
/// measured over these 40 steps of the 276-fibre tentacle's elongation
/// plus bending, 1.79 active-set iterations per step, and 8.33 when
/// started from zero, with the same activations, so only the count
/// shows it (mutation audit). The bound lies between the two.
#[test]
fn each_qp_is_warm_started_from_the_previous_activations() {
    use crate::scenario::Trajectory;
    let model = Model::build(&tentacle::tentacle(), ExciterMode::PerFibre).unwrap();
    let set = (model.target_sets.iter())
        .position(|t| t.name == "tip")
        .unwrap();
    let mut state = State::rest(&model);
    let rest = Controller::points(&model, set, &state.q);
    let traj = Trajectory::tentacle("elongation_bend", rest).unwrap();
    let params = crate::assembly::StepParams::from_model(&model);
    let mut integrator = Integrator::new(&model, params).unwrap();
    let mut controller = Controller::new(InverseParams::default());
    let steps = 40;
    let mut iterations = 0;
    for k in 0..steps {
        let t = k as f64 * integrator.params.h;
        let (xt, vt) = (traj.position(t), traj.velocity(t));
        let step = controller.step(&model, set, &mut integrator, &mut state, &xt, &vt);
        let (_, report) = step.unwrap();
        assert_eq!(report.qp.status, QpStatus::Optimal, "step {k}");
        // (the first starts from rest, with every activation zero)
        if k > 0 {
            iterations += report.qp.iterations;
        }
    }
    let mean = iterations as f64 / (steps - 1) as f64;
    assert!(mean <= 4.0, "{mean} active-set iterations per step");
}

#[test]
fn frobenius_norm_matches_the_scaled_norm_also_beyond_the_range_of_squares() {
    for scale in [1.0, 1e-3, 1e200, 1e-200, 1e-310] {
        let h = Mat::from_fn(48, 276, |i, j| {
            scale * (((7 * i + 13 * j) % 17) as f64 - 8.0)
        });
        let (fast, robust) = (frobenius_norm(&h), h.norm_l2());
        assert!(fast.is_finite() && fast > 0.0, "scale {scale}: {fast}");
        assert!(
            (fast - robust).abs() <= 1e-13 * robust,
            "scale {scale}: {fast} against {robust}"
        );
    }
    assert_eq!(frobenius_norm(&Mat::zeros(3, 4)), 0.0);
    assert!(frobenius_norm(&Mat::from_fn(2, 2, |_, _| f64::NAN)).is_nan());
}

/// A target point of weight 0 does not count: its desired velocity may
/// change at will and the activations stay. With the weights ignored
/// they moved (mutation audit).
#[test]
fn a_target_point_of_weight_zero_does_not_move_the_activations() {
    let model = tentacle_model();
    let n = model.n_exciters();
    let points = model.target_sets[0].points.len();
    let m = 3 * points;
    let mut weights = vec![1.0; points];
    weights[0] = 0.0;
    let mut controller = Controller::new(InverseParams {
        target_weights: weights,
        activation_time: 0.0,
        ..InverseParams::default()
    });
    let hv = Mat::from_fn(m, n, |i, j| ((3 * i + 5 * j) % 7) as f64 - 3.0);
    let mut vstar = vec![Vector3::new(0.01, -0.02, 0.03); points];
    let a_prev = vec![0.2; n];
    let solve = |c: &mut Controller, vstar: &[Vector3<f64>]| {
        c.solve_qp(&model, &hv, &vec![0.0; m], vstar, &a_prev, 0.01)
            .0
    };
    let a = solve(&mut controller, &vstar);
    vstar[0] = Vector3::new(-5.0, 4.0, 3.0);
    let b = solve(&mut controller, &vstar);
    let moved = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(moved <= 1e-12, "activations moved by {moved:e}");
    // (and the point does count with weight 1)
    let mut even = Controller::new(InverseParams {
        activation_time: 0.0,
        ..InverseParams::default()
    });
    assert_ne!(solve(&mut even, &vstar), a);
}

/// A QP backend that fails with non-finite activations leaves the step
/// the lower bounds, never NaN (the trait asks backends for finite
/// results; this is the controller's own guard, which no test
/// reached: mutation audit).
#[test]
fn a_failed_qp_with_non_finite_activations_gives_the_lower_bounds() {
    struct Broken;
    impl QpSolver for Broken {
        fn name(&self) -> &'static str {
            "broken"
        }
        fn solve(&mut self, _: &LsqBoxProblem<'_>, x: &mut [f64]) -> QpReport {
            x.fill(f64::NAN);
            QpReport {
                status: QpStatus::NumericalFailure,
                iterations: 0,
                objective: f64::INFINITY,
                kkt_error: f64::INFINITY,
            }
        }
    }
    let model = tentacle_model();
    let n = model.n_exciters();
    let m = 3 * model.target_sets[0].points.len();
    let params = InverseParams {
        activation_time: 0.0,
        deactivation_time: 0.05,
        ..InverseParams::default()
    };
    let mut controller = Controller::new(params.clone());
    controller.set_solver(Box::new(Broken));
    let hv = Mat::from_fn(m, n, |i, j| ((i + j) % 3) as f64);
    let a_prev = vec![0.5; n];
    let (a, report) = controller.solve_qp(
        &model,
        &hv,
        &vec![0.0; m],
        &vec![Vector3::zeros(); m / 3],
        &a_prev,
        0.01,
    );
    assert_eq!(report.status, QpStatus::NumericalFailure);
    let (lower, upper) = params.exciter_bounds(n);
    let (lower, _) = activation_bounds(&lower, &upper, &a_prev, 0.01, &params);
    assert_eq!(a, lower);
    assert!(
        a.iter().all(|&v| v > 0.0),
        "the deactivation bound is the lower one: {a:?}"
    );
}

/// The reach limits: a target farther than TARGET_REACH body sizes, or
/// moving faster than that per step, is refused; one just inside each
/// limit is not (the speed limit dropped went unnoticed: mutation
/// audit).
#[test]
fn targets_beyond_the_reach_or_speed_limit_are_refused() {
    let (body, h) = (0.1, 0.01);
    let (far, fast) = (TARGET_REACH * body, TARGET_REACH * body / h);
    let x = [Vector3::zeros(), Vector3::zeros()];
    let check = |t: Vector3<f64>, v: Vector3<f64>| {
        check_reach(&[Vector3::zeros(), t], &[Vector3::zeros(), v], &x, body, h)
    };
    assert!(check(Vector3::x() * (0.99 * far), Vector3::y() * (0.99 * fast)).is_ok());
    for (t, v) in [
        (Vector3::x() * (1.01 * far), Vector3::zeros()),
        (Vector3::zeros(), Vector3::z() * (-1.01 * fast)),
    ] {
        match check(t, v) {
            Err(StepError::BadInput(m)) => assert!(m.starts_with("target 2 "), "{m}"),
            other => panic!("{t:?}, {v:?}: {other:?}"),
        }
    }
}
