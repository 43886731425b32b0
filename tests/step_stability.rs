//! Regression tests of an independent physics review (session 16): a
//! reused step matrix under hard incompressibility and a sustained load
//! grew from round-off to 1e52 m, and steps that blew up (finite) were
//! reported as successful.

use hydrostat_fmu::frame::Pose;
use hydrostat_fmu::integrator::StepError;
use hydrostat_fmu::model::{tentacle, ExciterMode, Incompressibility, Model};
use hydrostat_fmu::sim::{Mode, Simulation};
use nalgebra::Vector3;
use std::sync::Arc;

/// The tentacle in forward mode with every longitudinal exciter at 1.0,
/// stepped `steps` times; the largest speed of the last step (m/s) and
/// the final positions.
fn sustained_contraction(
    incompressibility: Incompressibility,
    reuse: u32,
    steps: usize,
) -> (f64, Vec<Vector3<f64>>) {
    let model = Arc::new(Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap());
    let mut sim = Simulation::new(model.clone(), "tip").unwrap();
    let mut p = sim.integrator.params.clone();
    p.matrix_reuse = reuse;
    p.incompressibility = incompressibility;
    sim.set_step_params(p).unwrap();
    sim.mode = Mode::Forward;
    sim.excitation = model
        .exciters
        .iter()
        .map(|e| if e.name.starts_with("long") { 1.0 } else { 0.0 })
        .collect();
    for k in 0..steps {
        sim.step().unwrap_or_else(|e| panic!("step {k}: {e}"));
    }
    let speed = sim.state.u.iter().map(|u| u.norm()).fold(0.0, f64::max);
    (speed, sim.state.q.clone())
}

/// The reused matrix's factors solved with the constraint gradients of the
/// step they were made at, so the pressure pushed along stale directions:
/// a first-order force error that acted as negative damping (max |q|
/// 8.9e52 m at step 128 of this load with `matrix_reuse` = 4, 2e-4 m/s
/// from round-off in 100 steps with it started at the equilibrium). The
/// reused steps now solve with the gradients of their own q_k and settle
/// where the fresh ones do.
#[test]
fn regression_a_reused_matrix_settles_under_hard_incompressibility_and_a_sustained_load() {
    let (fresh_speed, fresh) = sustained_contraction(Incompressibility::Hard, 1, 200);
    let (speed, q) = sustained_contraction(Incompressibility::Hard, 4, 200);
    let apart = q
        .iter()
        .zip(&fresh)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    println!("after 2 s: max speed {speed:.1e} m/s (fresh matrix {fresh_speed:.1e}), {apart:.1e} m from the fresh equilibrium");
    assert!(fresh_speed < 1e-12 && speed < 1e-12, "{speed:e}");
    assert!(apart < 1e-9, "{apart:e} m");
}

/// Divergence was only detected as non-finite values: a blown-up step
/// that stayed finite returned Ok. A step that moves a free node farther
/// than the body is large is now refused; a reused matrix's step is then
/// taken again with a fresh matrix (the soft tentacle under this load
/// blew up with `matrix_reuse` = 4 near step 116 and now runs on).
#[test]
fn regression_a_finite_blow_up_is_refused_and_a_reused_step_retried_fresh() {
    let (speed, q) = sustained_contraction(Incompressibility::Soft, 4, 200);
    let reach = q.iter().map(|x| x.norm()).fold(0.0, f64::max);
    println!("soft, reuse 4, after 2 s: max speed {speed:.2} m/s, max |q| {reach:.3} m");
    assert!(reach < 0.2, "{reach} m");

    // two sliver elements (1 cm × 1 cm × 10 nm) at rest blow up with a
    // fresh matrix (max |q − rest| 2e-3, 3e6, 2e15 m … over the first
    // steps, each reported Ok before): the step is refused, the state kept
    let model = Arc::new(Model::from_json(SLIVER_BAR, ExciterMode::File).unwrap());
    let mut sim = Simulation::new(model, "tip").unwrap();
    sim.mode = Mode::Forward;
    let mut refused = None;
    for k in 0..10 {
        let before = sim.state.q.clone();
        match sim.step() {
            Ok(_) => {}
            Err(StepError::Diverged(m)) => {
                assert_eq!(sim.state.q, before, "a refused step changes nothing");
                refused = Some((k, m));
                break;
            }
            Err(e) => panic!("step {k}: {e}"),
        }
    }
    let (k, m) = refused.expect("the sliver model's step is refused");
    println!("sliver: step {k} refused: {m}");
    assert!(m.contains("farther than the body is large"), "{m}");
}

/// Review of the divergence check: it first compared a free node's step
/// with the body's size alone, so a tentacle whose base a master moved at
/// 13 m/s (0.13 m a step, more than its 0.115 m) was refused; the limit
/// now adds what the frames' nodes move.
#[test]
fn regression_a_body_carried_fast_by_its_frame_is_not_refused() {
    let model = Arc::new(Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap());
    let mut sim = Simulation::new(model.clone(), "tip").unwrap();
    sim.mode = Mode::Forward;
    let h = sim.integrator.params.h;
    for k in 1..=60 {
        // 30 m/s along x, reached over 50 steps
        let speed = 30.0 * (k as f64 / 50.0).min(1.0);
        let t = sim.state.time;
        sim.rebase_inputs(t);
        sim.frame_poses[0] = sim.state.frames[0];
        sim.frame_rates[0] = Pose {
            position: Vector3::new(speed, 0.0, 0.0),
            rotation: Vector3::zeros(),
        };
        sim.advance(h)
            .unwrap_or_else(|e| panic!("step {k} at {speed} m/s: {e}"));
    }
    let x = sim.state.frames[0].position.x - model.frames[0].origin.x;
    println!("base carried {x:.2} m in 0.6 s");
    assert!(x > 10.0, "{x}");
}

/// Two hex elements 1 cm × 1 cm × 10 nm, attached at one end (from the
/// adversarial review's reproduction).
const SLIVER_BAR: &str = r#"{"format": "hydrostat-model", "version": 1, "name": "bar",
  "nodes": [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.02, 0.0, 0.0], [0.0, 0.01, 0.0],
            [0.01, 0.01, 0.0], [0.02, 0.01, 0.0], [0.0, 0.0, 1e-08], [0.01, 0.0, 1e-08],
            [0.02, 0.0, 1e-08], [0.0, 0.01, 1e-08], [0.01, 0.01, 1e-08], [0.02, 0.01, 1e-08]],
  "materials": [{"name": "t", "density": 1000.0, "type": "corotated_linear", "young": 6912.0, "poisson": 0.49}],
  "elements": [{"kind": "hex8", "nodes": [0, 1, 4, 3, 6, 7, 10, 9], "material": "t"},
               {"kind": "hex8", "nodes": [1, 2, 5, 4, 7, 8, 11, 10], "material": "t"}],
  "bundles": [{"name": "b", "elements": [0, 1]}],
  "fibres": [{"nodes": [6, 8], "max_force": 1.0, "bundle": "b"}, {"nodes": [3, 5], "max_force": 1.0, "bundle": "b"}],
  "exciters": [{"name": "e", "bundles": ["b"]}],
  "frames": [{"name": "base", "nodes": [0, 3, 6, 9]}],
  "target_sets": [{"name": "tip", "points": [{"node": 11}]}]}"#;
