use super::*;
use crate::model::{tentacle, ExciterMode};

/// The ages of the state's linearisation after each of `a.len()`
/// forward steps with the activations `a[k]` (0 = no linearisation).
fn ages(reuse: u32, a: &[f64]) -> Vec<u32> {
    ages_of_steps(reuse, a, &vec![1.0; a.len()])
}

/// [`ages`] with step `k` of `h_factor[k]` times the model's h.
fn ages_of_steps(reuse: u32, a: &[f64], h_factor: &[f64]) -> Vec<u32> {
    let model = Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap();
    let params = StepParams {
        matrix_reuse: reuse,
        ..StepParams::from_model(&model)
    };
    let h = params.h;
    let mut integrator = Integrator::new(&model, params).unwrap();
    let mut state = State::rest(&model);
    a.iter()
        .zip(h_factor)
        .map(|(&ak, &factor)| {
            let a = vec![ak; model.n_exciters()];
            integrator.params.h = factor * h;
            integrator.forward_step(&model, &mut state, &a).unwrap();
            state.linearisation.as_ref().map_or(0, |l| l.age)
        })
        .collect()
}

#[test]
fn a_step_matrix_serves_matrix_reuse_steps_unless_the_activations_drift() {
    // the matrix of step k has the activations of step k − 1: 0 for
    // the first, so the second (after activations 0.2) assembles anew
    let steady = [0.2; 7];
    assert_eq!(ages(1, &steady), [0; 7], "reuse 1 keeps no linearisation");
    assert_eq!(ages(3, &steady), [1, 1, 2, 3, 1, 2, 3]);
    // activations 0.1 away from the matrix's are within the bound,
    // 0.25 away are not
    let ramp = [0.2, 0.2, 0.2, 0.3, 0.3, 0.45, 0.45];
    assert_eq!(ages(10, &ramp), [1, 1, 2, 3, 4, 5, 1]);
}

/// Regression (review, session 22): a linearisation assembled for
/// another step length was reused, its matrix assembled and factorised
/// again at its stale point for the new h (after a refused tongue
/// step's halves the next step's solve then missed its tolerance and
/// was taken again with a fresh matrix).
#[test]
fn a_step_of_another_length_assembles_a_fresh_matrix() {
    let steady = [0.2; 7];
    let h_factor = [1.0, 1.0, 0.5, 0.5, 0.5, 1.0, 1.0];
    assert_eq!(ages_of_steps(4, &steady, &h_factor), [1, 1, 1, 2, 3, 1, 2]);
}

/// The tentacle with hard incompressibility and `matrix_reuse` = 4,
/// after three steps at activations 0.3, given a linearisation at
/// positions `far` (its own activations and h): the reused matrix is
/// then far from the step's.
fn with_stale_linearisation(
    far: impl Fn(&Vector3<f64>) -> Vector3<f64>,
) -> (Model, Integrator, State, Vec<f64>) {
    let model = Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap();
    let params = StepParams {
        matrix_reuse: 4,
        incompressibility: Incompressibility::Hard,
        ..StepParams::from_model(&model)
    };
    let mut integrator = Integrator::new(&model, params).unwrap();
    let mut state = State::rest(&model);
    let a = vec![0.3; model.n_exciters()];
    for _ in 0..3 {
        integrator.forward_step(&model, &mut state, &a).unwrap();
    }
    let q = (0..model.rest.len())
        .map(|n| {
            if model.dof_base[n].is_some() {
                far(&state.q[n])
            } else {
                state.q[n]
            }
        })
        .collect();
    state.linearisation = Some(Linearisation {
        q,
        activation: state.activation.clone(),
        h: integrator.params.h,
        age: 1,
    });
    (model, integrator, state, a)
}

/// A shear of 0.2 along y (and a bend along z) of the free nodes.
fn sheared(x: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(x.x, x.y + 0.2 * x.x, x.z + 2.0 * x.x * x.x)
}

/// A reused matrix whose refinement stops above [`LAGGED_RESIDUAL`]
/// (one assembled at sheared positions: 2e-3 after 5 steps) is refused
/// as diverged, by the solve itself, before anything is committed.
#[test]
fn a_reused_matrix_that_no_longer_fits_the_step_is_refused_as_diverged() {
    let (model, mut integrator, mut state, a) = with_stale_linearisation(sheared);
    integrator.prepare(&model, &state).unwrap();
    assert!(integrator.reuses_matrix());
    match integrator.solve_velocities(&a) {
        Err(StepError::Diverged(m)) => assert!(m.contains("reused step matrix"), "{m}"),
        other => panic!("a stale matrix's solve gave {other:?}"),
    }
    let before = state.clone();
    let e = integrator.forward_step(&model, &mut state, &a).unwrap_err();
    assert!(
        matches!(&e, StepError::Diverged(m) if m.contains("reused step matrix")),
        "{e}"
    );
    assert_eq!(state, before, "a refused step changed the state");
}

/// [`crate::sim::Simulation::step`] takes such a step again with a
/// fresh matrix: it succeeds, and the state's linearisation restarts
/// at the step's start (age 1).
#[test]
fn a_step_refused_with_a_stale_matrix_is_taken_with_a_fresh_one() {
    let (model, integrator, state, a) = with_stale_linearisation(sheared);
    let model = std::sync::Arc::new(model);
    let mut sim = crate::sim::Simulation::new(model.clone(), "tip").unwrap();
    sim.set_step_params(integrator.params.clone()).unwrap();
    sim.mode = crate::sim::Mode::Forward;
    sim.excitation = a.clone();
    sim.state = state.clone();
    sim.step().unwrap();
    assert_eq!(sim.state.steps, state.steps + 1);
    let l = sim.state.linearisation.as_ref().unwrap();
    assert_eq!(l.age, 1, "not a fresh matrix");
    assert!(
        l.q == state.q,
        "the fresh matrix is not at the step's start"
    );
    assert_eq!(l.activation, state.activation);
}

/// A frame end pose that is not finite is a bad input, refused before
/// anything is assembled; the state is unchanged.
#[test]
fn a_non_finite_frame_end_pose_is_a_bad_input() {
    let model = Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap();
    let mut integrator = Integrator::new(&model, StepParams::from_model(&model)).unwrap();
    let mut state = State::rest(&model);
    let a = vec![0.2; model.n_exciters()];
    integrator.forward_step(&model, &mut state, &a).unwrap();
    for bad in [f64::NAN, f64::INFINITY] {
        let mut pose = state.frames[0];
        pose.rotation.y = bad;
        integrator.frames_end = vec![pose];
        let before = state.clone();
        let e = integrator.forward_step(&model, &mut state, &a).unwrap_err();
        assert!(
            matches!(&e, StepError::BadInput(m) if m.contains("not finite")),
            "{bad}: {e}"
        );
        assert_eq!(state, before, "{bad}: a refused step changed the state");
    }
}

#[test]
fn a_fresh_solve_is_refined_unless_it_is_at_round_off_already() {
    let model = Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap();
    let a = vec![0.3; model.n_exciters()];
    for hard in [false, true] {
        let incompressibility = if hard {
            Incompressibility::Hard
        } else {
            Incompressibility::Soft
        };
        let params = StepParams {
            incompressibility,
            ..StepParams::from_model(&model)
        };
        let mut integrator = Integrator::new(&model, params).unwrap();
        let mut state = State::rest(&model);
        for _ in 0..3 {
            integrator.forward_step(&model, &mut state, &a).unwrap();
        }
        integrator.prepare(&model, &state).unwrap();
        let (x, residual) = integrator.solve_velocities(&a).unwrap();
        let mut once = integrator.rhs(&a);
        integrator.assembly.kkt.back_substitute(once.as_mut());
        let mut refined = integrator.rhs(&a);
        integrator.assembly.kkt.solve_in_place(refined.as_mut());
        let bits = |m: &Mat<f64>| m.col(0).iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let x_bits: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
        if hard {
            // the condensed constraints' 1e-9 error is refined away
            assert_eq!(x_bits, bits(&refined), "hard: one refinement step");
            assert!(residual < 1e-12, "hard: residual {residual:.1e}");
        } else {
            assert_eq!(x_bits, bits(&once), "soft: no refinement step");
            assert!(residual <= FRESH_TARGET, "soft: residual {residual:.1e}");
            let scale = refined.col(0).iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let gap = (0..x.len()).fold(0.0f64, |m, i| m.max((x[i] - refined[(i, 0)]).abs()));
            assert!(
                gap <= 1e-13 * scale,
                "soft: {gap:.1e} from the refined solve"
            );
        }
    }
}
