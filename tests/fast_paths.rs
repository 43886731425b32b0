//! The speed-ups of the step (issue #6) against the straightforward path:
//! the same scenario run both ways gives the same activations and
//! trajectories within stated tolerances.
//!
//! - Sensitivity solves without iterative refinement (the default) against
//!   refined ones. Tentacle: activations within 1e-6, markers within
//!   1e-9 m (measured 6e-14, 1.1e-16 m). Tongue /r/ (40 steps): within 5e-4
//!   and 1e-5 m (measured 7.2e-5 and 1.1e-6 m, against a tracking error of
//!   0.5 mm): its volume constraints are condensed with a compliance of
//!   1e-9 relative (see `hydrostat_fmu::kkt`), so the unrefined H_v is off
//!   by ~1e-9 relative, and the QP (weakly
//!   regularised, L2 0.01/Σw) amplifies that into the activations. Its
//!   1574 per-fibre exciters (20 steps, the adjoint path with the pruned
//!   forward substitution): within 2e-3 and 1e-5 m (measured 5.8e-4 and
//!   1.3e-7 m). The step itself is always a refined solve.

use hydrostat_fmu::model::tongue::{models_dir, Tongue};
use hydrostat_fmu::model::{tentacle, ExciterMode, Model};
use hydrostat_fmu::scenario::{run_inverse, Record, Targets, Trajectory};
use hydrostat_fmu::sim::Simulation;
use std::sync::Arc;

fn max_activation_difference(a: &Record, b: &Record) -> f64 {
    a.activation
        .iter()
        .zip(&b.activation)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

/// Runs `steps` inverse steps with refined and unrefined sensitivities.
fn compare(
    model: Arc<Model>,
    set: &str,
    traj: &dyn Targets,
    steps: usize,
    label: &str,
    tolerance: (f64, f64),
) {
    let run = |refine: bool| {
        let mut sim = Simulation::new(model.clone(), set).unwrap();
        sim.controller.params.refine_sensitivities = refine;
        run_inverse(&mut sim, traj, steps).unwrap()
    };
    let (fast, reference) = (run(false), run(true));
    let da = max_activation_difference(&fast, &reference);
    let dx = fast.max_marker_difference(&reference);
    println!("{label}: unrefined vs refined sensitivities: max activation difference {da:.2e}, max marker difference {dx:.2e} m");
    assert!(da <= tolerance.0, "activations differ by {da}");
    assert!(dx <= tolerance.1, "markers differ by {dx} m");
}

#[test]
fn unrefined_sensitivities_match_refined_ones_on_the_tentacle() {
    for (mode, label) in [
        (ExciterMode::File, "tentacle 16 exciters"),
        (ExciterMode::PerFibre, "tentacle 276 fibres"),
    ] {
        let model = Arc::new(Model::build(&tentacle::tentacle(), mode).unwrap());
        let rest = Simulation::new(model.clone(), "tip").unwrap().markers();
        let traj = Trajectory::tentacle("elongation_bend", rest).unwrap();
        compare(model, "tip", &traj, 100, label, (1e-6, 1e-9));
    }
}

/// The tongue's /r/ on tip14 with the exciters of `mode`.
fn compare_tongue(mode: ExciterMode, steps: usize, label: &str, tolerance: (f64, f64)) {
    let text = std::fs::read_to_string(models_dir().join("tongue.json")).unwrap();
    let model = Arc::new(Model::from_json(&text, mode).unwrap());
    let traj = Tongue::load().unwrap().trajectory("tip14").unwrap();
    compare(model, "tip14", &traj, steps, label, tolerance);
}

#[test]
fn unrefined_sensitivities_match_refined_ones_on_the_tongue() {
    compare_tongue(ExciterMode::File, 40, "tongue /r/ 21 muscles", (5e-4, 1e-5));
}

/// The 1574 per-fibre exciters take the adjoint path, whose unrefined
/// solves also prune the forward substitution to the targets' supernodes.
/// Measured: activations 5.8e-4, markers 1.3e-7 m, the same with the
/// unpruned substitution (so the pruning adds only round-off): single
/// fibres of a muscle are nearly interchangeable for the QP, which turns
/// the unrefined H_v's ~1e-9 into that spread of individual activations.
#[test]
fn unrefined_adjoint_sensitivities_match_refined_ones_on_the_tongue() {
    compare_tongue(
        ExciterMode::PerFibre,
        20,
        "tongue /r/ 1574 fibres",
        (2e-3, 1e-5),
    );
}
