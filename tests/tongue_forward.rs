//! A forward sanity run of the converted tongue: the superior longitudinal
//! (SL) alone at 0.2 for 10 steps lifts the tip and pulls it back (the /r/
//! direction), symmetrically, with volumes conserved.

use hydrostat_fmu::assembly::StepParams;
use hydrostat_fmu::integrator::{Integrator, StepError};
use hydrostat_fmu::model::tongue::{self, Variant};
use hydrostat_fmu::model::{ExciterMode, Model};
use hydrostat_fmu::sim::{Mode, Simulation};
use hydrostat_fmu::state::State;
use nalgebra::Vector3;
use std::sync::Arc;
use std::time::Instant;

fn tongue_model() -> Model {
    Model::build(&tongue::tongue(Variant::TONGUE).unwrap(), ExciterMode::File).unwrap()
}

#[test]
fn superior_longitudinal_lifts_and_retracts_the_tip() {
    let m = tongue_model();
    let mut integ = Integrator::new(&m, StepParams::from_model(&m)).unwrap();
    let mut s = State::rest(&m);
    let mut a = vec![0.0; m.n_exciters()];
    a[m.exciter_index("SL").unwrap()] = 0.2;
    let tip = &m.target_set("tip14").unwrap().points;
    let centroid =
        |s: &State| tip.iter().map(|p| s.q[p.nodes[0].0]).sum::<Vector3<f64>>() / tip.len() as f64;
    let c0 = centroid(&s);
    let (mut first_volume_error, mut later_volume_error, mut seconds) = (0.0, 0.0f64, 0.0);
    for k in 0..10 {
        let t = Instant::now();
        let r = integ.forward_step(&m, &mut s, &a).unwrap();
        seconds += t.elapsed().as_secs_f64();
        let e = s.max_volume_error(&m);
        if k == 0 {
            first_volume_error = e;
        } else {
            later_volume_error = later_volume_error.max(e);
        }
        assert!(
            r.kkt_residual < 1e-8,
            "step {k}: residual {}",
            r.kkt_residual
        );
    }
    let d = centroid(&s) - c0;
    println!(
        "10 steps: {:.1} ms/step; tip centroid moved ({:.2}, {:.2}, {:.2}) mm; max element volume error {first_volume_error:.1e} \
         (step 1), {later_volume_error:.1e} (steps 2–10)",
        seconds * 100.0,
        d.x * 1e3,
        d.y * 1e3,
        d.z * 1e3
    );
    assert!(s.is_finite());
    assert!(d.z > 5e-3, "up (+z): {d:?}");
    assert!(d.x > 5e-3, "backward (+x): {d:?}");
    assert!(d.y.abs() < 1e-6, "the mesh and SL are symmetric: {d:?}");
    // Every step, the first one from rest with a step in activation too,
    // keeps every element within 1e-4 of its rest volume (regression: the
    // projection with the step's start-of-step gradients left 8.8e-4 on
    // step 1; the Gauss–Newton projection leaves 1.8e-10).
    assert!(
        first_volume_error < 1e-4,
        "step 1 volume error {first_volume_error}"
    );
    assert!(
        later_volume_error < 1e-4,
        "steps 2–10 volume error {later_volume_error}"
    );
}

/// Regression (physics review, session 16): SL excited from rest to 0.4
/// at h = 10 ms left a quadrature point at det F = 0.35 after one step,
/// and the second step's matrix could not be factorised. The step is now
/// refused as crushing the tissue (the integrator's state unchanged), and
/// a communication interval takes it again as two of 5 ms: ten intervals
/// of 10 ms run in 11 internal steps and end within 1.5 mm of a run with
/// h = 5 ms throughout (measured 1.0 mm; their largest displacement 34 mm).
#[test]
fn a_step_that_would_crush_the_tissue_is_halved() {
    let m = Arc::new(tongue_model());
    let sl = m.exciter_index("SL").unwrap();
    let mut a = vec![0.0; m.n_exciters()];
    a[sl] = 0.4;
    let mut integ = Integrator::new(&m, StepParams::from_model(&m)).unwrap();
    let mut s = State::rest(&m);
    let e = integ.forward_step(&m, &mut s, &a).unwrap_err();
    assert!(matches!(e, StepError::Crushing(..)), "{e}");
    assert_eq!(s, State::rest(&m), "a refused step changed the state");

    let run = |h: f64, interval: f64| {
        let mut sim = Simulation::new(m.clone(), "tip14").unwrap();
        sim.set_step_params(StepParams {
            h,
            ..StepParams::from_model(&m)
        })
        .unwrap();
        sim.mode = Mode::Forward;
        sim.excitation = a.clone();
        for _ in 0..(0.1 / interval).round() as usize {
            sim.advance(interval).unwrap();
        }
        sim.state
    };
    let halved = run(0.01, 0.01);
    assert_eq!(halved.steps, 11);
    let fine = run(0.005, 0.01);
    let d = (halved.q.iter().zip(&fine.q))
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    assert!(d < 1.5e-3, "{d} m from the run at h = 5 ms");
}

/// The tongue in forward mode with `matrix_reuse` = 4.
fn forward_with_reuse_4() -> (Arc<Model>, Simulation) {
    let m = Arc::new(tongue_model());
    let mut sim = Simulation::new(m.clone(), "tip14").unwrap();
    sim.set_step_params(StepParams {
        matrix_reuse: 4,
        ..StepParams::from_model(&m)
    })
    .unwrap();
    sim.mode = Mode::Forward;
    (m, sim)
}

/// Regression (review, session 22): with `matrix_reuse` = 4 the step after
/// a refused step's halves took their linearisation (of h = 5 ms) as
/// reusable, assembled and factorised its matrix again at the last half's
/// start for h = 10 ms, missed the solve's tolerance with it and was taken
/// again with a fresh matrix: two factorisations where one is needed.
#[test]
fn the_step_after_halves_assembles_a_fresh_matrix() {
    let (m, mut sim) = forward_with_reuse_4();
    sim.excitation[m.exciter_index("SL").unwrap()] = 0.4;
    sim.advance(0.01).unwrap();
    assert_eq!(sim.state.steps, 2, "the first interval is halved");
    let l = sim.state.linearisation.as_ref().unwrap();
    assert_eq!(l.h, 0.005);
    sim.integrator.prepare(&m, &sim.state).unwrap();
    assert!(!sim.integrator.reuses_matrix());
}

/// A step matrix that cannot be factorised names the tissue's most
/// compressed point and what avoids it: a state with one node pushed
/// deep into its element (as no step now leaves it).
#[test]
fn a_matrix_that_cannot_be_factorised_names_the_most_compressed_point() {
    let m = tongue_model();
    let mut s = State::rest(&m);
    let el = &m.elements[100];
    let (n, opposite) = (el.nodes[0], el.nodes[6]);
    s.q[n] += 0.9 * (m.rest[opposite] - m.rest[n]);
    let mut integ = Integrator::new(&m, StepParams::from_model(&m)).unwrap();
    let e = integ
        .forward_step(&m, &mut s, &vec![0.0; m.n_exciters()])
        .unwrap_err();
    let message = e.to_string();
    assert!(matches!(e, StepError::Factorisation(..)), "{message}");
    for part in ["positive definite", "det F = ", "smaller h"] {
        assert!(message.contains(part), "{part:?} not in {message:?}");
    }
}

/// Regression (session 23): the mylohyoid excited from rest to full
/// activation in forward mode failed its first communication step of
/// 10 ms: the first quarter of the halved step compressed a point to
/// 0.519 of its volume, which the bound of 1/2 let pass, and no step from
/// there, down to h/16, had a matrix that could be factorised. With the
/// bound at 0.7 the run goes on (`src/compression.rs`).
#[test]
fn full_mylohyoid_activation_from_rest_runs() {
    let m = Arc::new(tongue_model());
    let mut sim = Simulation::new(m.clone(), "tip14").unwrap();
    sim.mode = Mode::Forward;
    for name in ["MH_L", "MH_R"] {
        sim.excitation[m.exciter_index(name).unwrap()] = 1.0;
    }
    for k in 0..10 {
        let r = sim.advance(0.01);
        assert!(r.is_ok(), "interval {k}: {}", r.unwrap_err());
    }
    assert!(
        sim.state.steps > 10,
        "{} steps: none halved",
        sim.state.steps
    );
    assert!(sim.state.is_finite());
}

/// With `matrix_reuse` = 4, SL jumping from 0.2 to 0.6 after six steps
/// at 0.2: the reused matrix's step (one step old) would crush the
/// tissue (measured J ratio 0.698), a fresh one's does not. The step is
/// taken again with a fresh matrix before any halving: one internal step
/// in the interval, its linearisation fresh at the step's start.
#[test]
fn a_reused_step_that_would_crush_is_retaken_fresh_before_halving() {
    let (m, mut sim) = forward_with_reuse_4();
    let sl = m.exciter_index("SL").unwrap();
    sim.excitation[sl] = 0.2;
    for k in 0..6 {
        sim.step().unwrap_or_else(|e| panic!("step {k}: {e}"));
    }
    let before = sim.state.clone();
    assert_eq!(before.linearisation.as_ref().map(|l| l.age), Some(1));
    let mut a = sim.excitation.clone();
    a[sl] = 0.6;
    // the premise: with the reused matrix the step crushes the tissue
    let mut s = before.clone();
    let e = sim.integrator.forward_step(&m, &mut s, &a).unwrap_err();
    assert!(sim.integrator.reuses_matrix());
    assert!(matches!(e, StepError::Crushing(..)), "{e}");
    sim.excitation = a;
    sim.advance(sim.integrator.params.h).unwrap();
    assert_eq!(sim.state.steps, before.steps + 1, "the step was halved");
    let l = sim.state.linearisation.as_ref().unwrap();
    assert_eq!(l.age, 1, "not a fresh matrix");
    assert!(
        l.q == before.q,
        "the fresh matrix is not at the step's start"
    );
}
