//! The speed-ups of the step (issue #6) against the straightforward path:
//! the same scenario run both ways gives the same activations and
//! trajectories within stated tolerances.
//!
//! - Sensitivity solves without iterative refinement (the default) against
//!   refined ones. Tentacle: activations within 1e-11, markers within
//!   1e-13 m (measured 6.3e-14 and 1.6e-16 m: round-off, since its soft
//!   incompressibility has no condensed constraints, so an unrefined solve
//!   is as accurate as a refined one up to round-off; the tolerances are
//!   about 160× and 650× that). Tongue /r/ (40 steps): within 5e-4
//!   and 1e-5 m (measured 7.2e-5 and 1.1e-6 m, against a tracking error of
//!   0.5 mm): its volume constraints are condensed with a compliance of
//!   1e-9 relative (see `hydrostat_fmu::kkt`), whose residual the
//!   condensation amplifies in the target velocities (the unrefined H_v
//!   and v₀ predict them to about 1.8e-4 of them, measured in review,
//!   session 22), and the QP (weakly regularised, L2 0.01/Σw) amplifies
//!   that into the activations. Its
//!   1574 per-fibre exciters (20 steps, the adjoint path with the pruned
//!   forward substitution): within 2e-3 and 1e-5 m (measured 5.8e-4 and
//!   1.3e-7 m). The step itself is always a refined solve.
//! - Each step matrix reused for 4 steps (`matrix_reuse`) against a fresh
//!   one every step: activations within 0.05, target points within 0.1 mm
//!   (tentacle) and 0.2 mm (tongue), RMS tracking error at most 2% larger.
//!   Measured: tentacle 9.6e-3 / 1.9e-5 m (16 exciters), 1.4e-2 / 3.4e-6 m
//!   (276 fibres), the tracking the same to 0.2%; tongue /r/ (40 steps)
//!   2.0e-2 / 1.05e-4 m, tracking 0.427 against 0.432 mm, volume error
//!   8.3e-7 (with a lagged G, before session 16: 2.6e-2 / 7.1e-5 m and
//!   0.434 mm).
//! - The element loop of assembly on two threads against one (the sums in
//!   another order): tongue /r/ (40 steps) activations within 1e-6,
//!   markers within 1e-9 m (measured 2.8e-12–5.3e-12 and 4.5e-14–5.1e-14 m).

use hydrostat_fmu::assembly::StepParams;
use hydrostat_fmu::inverse::Sensitivity;
use hydrostat_fmu::model::tongue::{models_dir, Tongue};
use hydrostat_fmu::model::{tentacle, ExciterMode, Model};
use hydrostat_fmu::projection;
use hydrostat_fmu::scenario::{run_inverse, Record, Targets, Trajectory};
use hydrostat_fmu::sim::{Mode, Simulation, Snapshot};
use std::sync::Arc;

fn max_activation_difference(a: &Record, b: &Record) -> f64 {
    a.activation
        .iter()
        .zip(&b.activation)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

/// A speed-up against its straightforward path: `configure(sim, fast)`
/// sets one or the other up.
type Configure = dyn Fn(&mut Simulation, bool);

/// The default unrefined sensitivity solves (fast) against refined ones.
fn refinement(sim: &mut Simulation, fast: bool) {
    sim.controller.params.refine_sensitivities = !fast;
}

/// Runs `steps` inverse steps both ways; checks the largest activation and
/// marker differences against `tolerance`, and that there are some (a fast
/// path that did not run gives the same bits); returns the records (fast,
/// straightforward).
fn compare(
    model: Arc<Model>,
    set: &str,
    traj: &dyn Targets,
    steps: usize,
    label: &str,
    configure: &Configure,
    tolerance: (f64, f64),
) -> (Record, Record) {
    let run = |fast: bool| {
        let mut sim = Simulation::new(model.clone(), set).unwrap();
        configure(&mut sim, fast);
        run_inverse(&mut sim, traj, steps).unwrap()
    };
    let (fast, reference) = (run(true), run(false));
    let da = max_activation_difference(&fast, &reference);
    let dx = fast.max_marker_difference(&reference);
    println!(
        "{label}: max activation difference {da:.2e}, max marker difference {dx:.2e} m; RMS tracking error {:.3e} m against {:.3e} m, volume error {:.1e} against {:.1e}",
        fast.rms_tracking_error(),
        reference.rms_tracking_error(),
        fast.max_volume_error(),
        reference.max_volume_error()
    );
    assert!(da <= tolerance.0, "activations differ by {da}");
    assert!(dx <= tolerance.1, "markers differ by {dx} m");
    // each speed-up changes the arithmetic: the very same bits both ways
    // would mean the fast path did not run
    assert!(da > 0.0 || dx > 0.0, "{label}: the same bits both ways");
    (fast, reference)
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
        compare(model, "tip", &traj, 100, label, &refinement, (1e-11, 1e-13));
    }
}

/// The tongue's /r/ on tip14 with the exciters of `mode`.
fn compare_tongue(
    mode: ExciterMode,
    steps: usize,
    label: &str,
    configure: &Configure,
    tolerance: (f64, f64),
) -> (Record, Record) {
    let text = std::fs::read_to_string(models_dir().join("tongue.json")).unwrap();
    let model = Arc::new(Model::from_json(&text, mode).unwrap());
    let traj = Tongue::load().unwrap().trajectory("tip14").unwrap();
    compare(model, "tip14", &traj, steps, label, configure, tolerance)
}

#[test]
fn unrefined_sensitivities_match_refined_ones_on_the_tongue() {
    compare_tongue(
        ExciterMode::File,
        40,
        "tongue /r/ 21 muscles, unrefined vs refined sensitivities",
        &refinement,
        (5e-4, 1e-5),
    );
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
        "tongue /r/ 1574 fibres, unrefined vs refined sensitivities",
        &refinement,
        (2e-3, 1e-5),
    );
}

/// Each step matrix reused for 4 steps against a fresh one every step.
fn reuse(sim: &mut Simulation, fast: bool) {
    sim.integrator.params.matrix_reuse = if fast { 4 } else { 1 };
}

/// The reused matrix's step tracks as well as the fresh one (its
/// controller predicts the step it takes, with the matrix it takes it
/// with), and the tissue follows nearly the same path.
fn assert_tracks_as_well(fast: &Record, reference: &Record, slack: f64) {
    let (e, e0) = (fast.rms_tracking_error(), reference.rms_tracking_error());
    assert!(
        e <= e0 * (1.0 + slack),
        "RMS tracking error {e} against {e0}"
    );
}

#[test]
fn reused_step_matrices_track_like_fresh_ones_on_the_tentacle() {
    for (mode, label) in [
        (
            ExciterMode::File,
            "tentacle 16 exciters, matrix reuse 4 vs 1",
        ),
        (
            ExciterMode::PerFibre,
            "tentacle 276 fibres, matrix reuse 4 vs 1",
        ),
    ] {
        let model = Arc::new(Model::build(&tentacle::tentacle(), mode).unwrap());
        let rest = Simulation::new(model.clone(), "tip").unwrap().markers();
        let traj = Trajectory::tentacle("elongation_bend", rest).unwrap();
        let (fast, reference) = compare(model, "tip", &traj, 100, label, &reuse, (0.05, 1e-4));
        assert_tracks_as_well(&fast, &reference, 0.02);
    }
}

#[test]
fn reused_step_matrices_track_like_fresh_ones_on_the_tongue() {
    let (fast, reference) = compare_tongue(
        ExciterMode::File,
        40,
        "tongue /r/ 21 muscles, matrix reuse 4 vs 1",
        &reuse,
        (0.05, 2e-4),
    );
    assert_tracks_as_well(&fast, &reference, 0.02);
    // every step's projection converged (with room for the rounding between
    // its (V − V₀)/V₀ and the state's V/V₀ − 1)
    assert!(fast.max_volume_error() <= projection::TOLERANCE * (1.0 + 1e-6));
}

/// Regression (session 22): under a master whose communication steps are
/// differences of its running times (fmpy's `t₀ + (k+1)Δ − (t₀ + kΔ)`) the
/// internal step changed in its last bits from one interval to the next,
/// and each change assembled a fresh step matrix (a matrix serves only
/// steps of its own h), so `matrix_reuse` = 4 saved little under fmpy. The
/// matrices now serve as under equal steps.
#[test]
fn step_matrices_are_reused_under_communication_steps_rounded_by_the_master() {
    let ages = |interval: &dyn Fn(usize) -> f64| -> Vec<u32> {
        let mut sim = reusing_tentacle();
        (0..24)
            .map(|k| {
                sim.advance(interval(k)).unwrap();
                sim.state.linearisation.as_ref().map_or(0, |l| l.age)
            })
            .collect()
    };
    let dt = StepParams::from_model(&reusing_tentacle().model).h;
    let rounded = |k: usize| (k + 1) as f64 * dt - k as f64 * dt;
    let changes = (1..24).filter(|&k| rounded(k) != rounded(k - 1)).count();
    assert!(changes >= 5, "{changes} changes of the master's step");
    let equal = ages(&|_| dt);
    assert_eq!(equal.iter().max(), Some(&4), "{equal:?}");
    assert_eq!(ages(&rounded), equal);
}

/// A tentacle in forward mode with `matrix_reuse` = 4 (the reuse tests).
fn reusing_tentacle() -> Simulation {
    let model = Arc::new(Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap());
    let mut sim = Simulation::new(model.clone(), "tip").unwrap();
    sim.integrator.params.matrix_reuse = 4;
    sim.mode = Mode::Forward;
    sim.excitation = vec![0.2; model.n_exciters()];
    sim
}

/// Regression (review, session 23): the rounding an internal step may
/// differ from its matrix's h by was 4ε|t| whatever the step, so at
/// t = 1e5 s (8.9e-11 s) a step of 5e-11 s after steps of 1e-10 s reused
/// their matrix and integrated 1e-10 s. It is capped at 1e-8 of the step.
#[test]
fn a_tiny_step_at_a_large_time_is_not_taken_as_the_reused_matrix_h() {
    let mut sim = reusing_tentacle();
    sim.state.time = 1e5;
    sim.target_time = 1e5;
    let age = |sim: &Simulation| sim.state.linearisation.as_ref().unwrap().age;
    // (the first step's activations are not the excitations': the second
    // step assembles afresh too)
    for _ in 0..3 {
        sim.advance(1e-10).unwrap();
    }
    assert_eq!(
        age(&sim),
        2,
        "steps of 1e-10 s at t = 1e5 s reuse their matrix"
    );
    sim.advance(5e-11).unwrap();
    assert_eq!(age(&sim), 1, "the shorter step takes a fresh matrix");
    assert_eq!(sim.state.linearisation.as_ref().unwrap().h, 5e-11);
}

/// Hardening (review, session 22), tested in session 23's review: the
/// retry flag that makes the next step assemble a fresh matrix is cleared
/// by every step, also one refused before it assembled anything, so it
/// never reaches a later step (which a replay from a snapshot, where it is
/// not saved, would take with the reused matrix).
#[test]
fn a_refused_step_does_not_leave_the_next_one_a_fresh_matrix() {
    let mut sim = reusing_tentacle();
    sim.advance(0.01).unwrap();
    sim.advance(0.01).unwrap();
    assert_eq!(sim.state.linearisation.as_ref().unwrap().age, 1);
    sim.integrator.force_fresh = true;
    let e = sim.excitation[0];
    sim.excitation[0] = f64::NAN;
    assert!(sim.step().is_err());
    sim.excitation[0] = e;
    sim.advance(0.01).unwrap();
    assert_eq!(sim.state.linearisation.as_ref().unwrap().age, 2);
}

/// The element loop on two threads against one.
fn threads(sim: &mut Simulation, fast: bool) {
    sim.integrator.params.threads = if fast { 2 } else { 1 };
}

#[test]
fn two_assembly_threads_track_like_one_on_the_tongue() {
    compare_tongue(
        ExciterMode::File,
        40,
        "tongue /r/ 21 muscles, 2 threads vs 1",
        &threads,
        (1e-6, 1e-9),
    );
}

/// A snapshot saved on the tongue's /r/ once `ready` holds (after 10
/// steps, at most 40), restored in the same simulation and, from its
/// bytes, in a new one, steps 3 steps as the original did, bit for bit.
fn replays_bit_identically_on_the_tongue(
    configure: &dyn Fn(&mut Simulation),
    ready: &dyn Fn(&Simulation) -> bool,
) {
    let text = std::fs::read_to_string(models_dir().join("tongue.json")).unwrap();
    let model = Arc::new(Model::from_json(&text, ExciterMode::File).unwrap());
    let traj = Tongue::load().unwrap().trajectory("tip14").unwrap();
    let new_sim = || {
        let mut sim = Simulation::new(model.clone(), "tip14").unwrap();
        configure(&mut sim);
        sim
    };
    let run = |sim: &mut Simulation, steps: usize| {
        for _ in 0..steps {
            let t = sim.state.time;
            let (x, v) = traj.sample(t);
            sim.targets = x;
            sim.target_velocities = v;
            sim.target_time = t;
            sim.step().unwrap();
        }
        (sim.state.q.clone(), sim.state.activation.clone())
    };
    let mut sim = new_sim();
    run(&mut sim, 10);
    while !ready(&sim) && sim.state.steps < 40 {
        run(&mut sim, 1);
    }
    assert!(ready(&sim), "not ready to save in 40 steps");
    let saved = sim.snapshot();
    let first = run(&mut sim, 3);
    sim.restore(&saved).unwrap();
    assert_eq!(
        run(&mut sim, 3),
        first,
        "replay in the same simulation differs"
    );
    let mut other = new_sim();
    let bytes = Snapshot::from_bytes(&saved.to_bytes()).unwrap();
    other.restore(&bytes).unwrap();
    assert_eq!(
        run(&mut other, 3),
        first,
        "replay in a new simulation differs"
    );
}

/// With two threads and the projection's reused S a restored snapshot
/// steps as the original did (the shares and their order of addition are
/// fixed; the state says where S was assembled): saved with S serving its
/// second projection or later.
#[test]
fn two_assembly_threads_replay_bit_identically_on_the_tongue() {
    replays_bit_identically_on_the_tongue(&|sim| threads(sim, true), &|sim| {
        sim.state.projection.as_ref().map_or(0, |b| b.age) > 1
    });
}

/// Regression (review, session 16): refined adjoint sensitivities were
/// kept while the factors stayed, but they are refined against K, whose G
/// a reused matrix's step changes: a restored state recomputed them at
/// another step's G and replayed 1.5e-4 m off. They are now kept only
/// without volume constraints. Saved where the coming step reuses a
/// matrix.
#[test]
fn refined_adjoint_sensitivities_of_a_reused_matrix_replay_bit_identically() {
    replays_bit_identically_on_the_tongue(
        &|sim| {
            reuse(sim, true);
            sim.controller.params.sensitivity = Sensitivity::Adjoint;
            sim.controller.params.refine_sensitivities = true;
        },
        &|sim| sim.state.linearisation.as_ref().is_some_and(|l| l.age >= 2),
    );
}
