//! The inverse controller on the tentacle: the seed's recruitment patterns,
//! tracking, forward replay, recovery, unreachable targets, chattering.

use hydrostat_fmu::assembly::StepParams;
use hydrostat_fmu::integrator::Integrator;
use hydrostat_fmu::inverse::qp::QpBackend;
use hydrostat_fmu::inverse::{Controller, InverseParams, Sensitivity};
use hydrostat_fmu::model::{tentacle, ExciterMode, Incompressibility, Model};
use hydrostat_fmu::scenario::{run_forward, run_inverse, Record, Trajectory};
use hydrostat_fmu::sim::Simulation;
use hydrostat_fmu::state::State;
use nalgebra::Vector3;
use std::sync::Arc;

const STEPS: usize = 100; // 1 s at h = 10 ms

fn sim(mode: ExciterMode, hard: bool) -> Simulation {
    let model = Arc::new(Model::build(&tentacle::tentacle(), mode).unwrap());
    let mut s = Simulation::new(model, "tip").unwrap();
    if hard {
        let p = StepParams {
            incompressibility: Incompressibility::Hard,
            ..s.integrator.params.clone()
        };
        s.set_step_params(p).unwrap();
    }
    s
}

fn scenario(s: &mut Simulation, name: &str) -> (Record, Trajectory) {
    let traj = Trajectory::tentacle(name, s.markers()).unwrap();
    (run_inverse(s, &traj, STEPS).unwrap(), traj)
}

fn names(s: &Simulation) -> Vec<String> {
    s.model.exciters.iter().map(|e| e.name.clone()).collect()
}

/// Exciter names are `long_sa`, `vert_p`… or, per fibre, `<bundle>.<k>`
/// (`long_sa.3`): the side letter follows `long_`.
fn is_transverse(n: &str) -> bool {
    n.starts_with("vert") || n.starts_with("horz")
}

/// Mean activation of the longitudinal exciters on `side`.
fn side_mean(r: &Record, names: &[String], side: char) -> f64 {
    r.mean_of(names, |n| {
        n.strip_prefix("long_")
            .is_some_and(|rest| rest.starts_with(side))
    })
}

fn report(label: &str, r: &Record, names: &[String]) {
    println!(
        "{label}: RMS tracking {:.3} mm, max {:.3} mm; transverse {:.4}, long {:.4}, long_s {:.4}, long_i {:.4}, long_r {:.4}, long_l {:.4}; max volume error {:.2e}",
        r.rms_tracking_error() * 1e3,
        r.tracking_error.iter().cloned().fold(0.0, f64::max) * 1e3,
        r.mean_of(names, is_transverse),
        r.mean_of(names, |n| n.starts_with("long")),
        side_mean(r, names, 's'),
        side_mean(r, names, 'i'),
        side_mean(r, names, 'r'),
        side_mean(r, names, 'l'),
        r.max_volume_error(),
    );
}

#[test]
fn elongation_recruits_transverse_exciters() {
    let mut s = sim(ExciterMode::File, false);
    let (r, _) = scenario(&mut s, "elongation");
    let n = names(&s);
    report("elongation", &r, &n);
    let transverse = r.mean_of(&n, is_transverse);
    let longitudinal = r.mean_of(&n, |n| n.starts_with("long"));
    assert!(
        transverse >= 5.0 * longitudinal,
        "transverse {transverse} vs longitudinal {longitudinal}"
    );
    assert!(
        r.rms_tracking_error() <= 0.05 * 0.02,
        "RMS {}",
        r.rms_tracking_error()
    );
    assert!(r.qp_status.iter().all(|&q| q == 0));
}

#[test]
fn elongation_plus_bending_recruits_the_superior_side() {
    let mut s = sim(ExciterMode::File, false);
    let (r, _) = scenario(&mut s, "elongation_bend");
    let n = names(&s);
    report("elongation+bend", &r, &n);
    let (sup, inf) = (side_mean(&r, &n, 's'), side_mean(&r, &n, 'i'));
    assert!(sup >= 3.0 * inf, "long_s {sup} vs long_i {inf}");
    assert!(r.mean_of(&n, is_transverse) > 0.01);
    assert!(r.rms_tracking_error() <= 0.05 * 0.028);
}

#[test]
fn lateral_bending_recruits_the_right_side() {
    let mut s = sim(ExciterMode::File, false);
    let (r, _) = scenario(&mut s, "lateral_bend");
    let n = names(&s);
    report("lateral bend", &r, &n);
    let (right, left) = (side_mean(&r, &n, 'r'), side_mean(&r, &n, 'l'));
    assert!(right >= 3.0 * left, "long_r {right} vs long_l {left}");
}

/// At fibre level (276 exciters) elongation still recruits the transverse
/// fibres and the lateral bend the right-side longitudinals. (In the
/// elongation-plus-bend scenario the per-fibre solution does not separate
/// superior from inferior longitudinals — see the closing note of issue 3 —
/// so that case is reported by the bundle-level test only.)
#[test]
fn per_fibre_mode_shows_the_same_patterns() {
    let mut s = sim(ExciterMode::PerFibre, false);
    let (r, _) = scenario(&mut s, "elongation");
    let n = names(&s);
    report("per-fibre elongation", &r, &n);
    assert!(r.mean_of(&n, is_transverse) >= 5.0 * r.mean_of(&n, |n| n.starts_with("long")));
    let mut s = sim(ExciterMode::PerFibre, false);
    let (r, _) = scenario(&mut s, "lateral_bend");
    report("per-fibre lateral bend", &r, &n);
    assert!(side_mean(&r, &n, 'r') >= 3.0 * side_mean(&r, &n, 'l'));
    let mut s = sim(ExciterMode::PerFibre, false);
    let (r, _) = scenario(&mut s, "elongation_bend");
    report("per-fibre elongation+bend", &r, &n);
    assert!(r.rms_tracking_error() <= 0.05 * 0.028);
}

#[test]
fn forward_replay_reproduces_the_inverse_trajectory() {
    let mut s = sim(ExciterMode::File, false);
    let (r, _) = scenario(&mut s, "elongation_bend");
    let mut replay = sim(ExciterMode::File, false);
    let f = run_forward(&mut replay, &r.activation, None).unwrap();
    let worst = r.max_marker_difference(&f);
    println!("forward replay: max marker difference {worst:.3e} m");
    assert!(worst <= 1e-6, "replay differs by {worst} m");
}

#[test]
fn step_through_sensitivities_equals_a_fresh_forward_solve() {
    // u = u0 + Hu a against a fresh solve with the same a, and Hv of the
    // direct and adjoint paths, on a deformed mid-run state
    let mut s = sim(ExciterMode::File, true);
    let (_, traj) = scenario(&mut s, "elongation_bend");
    let _ = traj;
    let model = s.model.clone();
    let xt: Vec<Vector3<f64>> = s
        .markers()
        .iter()
        .map(|p| p + Vector3::new(-1e-3, 0.0, 5e-4))
        .collect();
    let vt = vec![Vector3::zeros(); xt.len()];
    let mut results = Vec::new();
    for sens in [Sensitivity::Direct, Sensitivity::Adjoint] {
        let mut st = s.state.clone();
        let mut integ = Integrator::new(&model, s.integrator.params.clone()).unwrap();
        let mut c = Controller::new(InverseParams {
            sensitivity: sens,
            ..InverseParams::default()
        });
        let (a, rep) = c.step(&model, 0, &mut integ, &mut st, &xt, &vt).unwrap();
        assert_eq!(rep.used_adjoint, sens == Sensitivity::Adjoint);
        let mut fresh = s.state.clone();
        Integrator::new(&model, s.integrator.params.clone())
            .unwrap()
            .forward_step(&model, &mut fresh, &a)
            .unwrap();
        let diff =
            st.u.iter()
                .zip(&fresh.u)
                .map(|(p, q)| (p - q).norm())
                .fold(0.0, f64::max);
        let scale = fresh.u.iter().map(|p| p.norm()).fold(0.0, f64::max);
        println!("{sens:?}: |u - u_forward| = {diff:.3e} (|u| {scale:.3e})");
        assert!(diff <= 1e-12 * scale.max(1e-3));
        results.push((a, st));
    }
    let da = results[0]
        .0
        .iter()
        .zip(&results[1].0)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    println!("direct vs adjoint activations differ by {da:.3e}");
    assert!(da <= 1e-8);
}

#[test]
fn activations_of_a_forward_run_are_recovered() {
    let model = Arc::new(Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap());
    let truth: Vec<f64> = model
        .exciters
        .iter()
        .map(|e| match e.name.as_str() {
            "vert_a" | "horz_a" => 0.2,
            "vert_p" => 0.1,
            "long_sp" => 0.15,
            _ => 0.0,
        })
        .collect();
    // forward run with ramped activations gives the targets
    let mut fwd = Simulation::new(model.clone(), "tip").unwrap();
    let ramp: Vec<Vec<f64>> = (0..STEPS)
        .map(|k| {
            truth
                .iter()
                .map(|a| a * ((k + 1) as f64 / 50.0).min(1.0))
                .collect()
        })
        .collect();
    let rec = run_forward(&mut fwd, &ramp, None).unwrap();
    let mut inv = Simulation::new(model.clone(), "tip").unwrap();
    // a lighter regularisation (1e-4 instead of 0.01): the L2 term biases
    // the solution toward small activations, by 0.035 at the default weight
    inv.controller.params.w_l2 = 1e-4;
    inv.controller.params.w_damping = 1e-4;
    inv.mode = hydrostat_fmu::sim::Mode::Inverse;
    let mut worst: f64 = 0.0;
    let mut prev = State::rest(&model).q.clone();
    let points = |q: &[Vector3<f64>]| Controller::points(&model, 0, q);
    for k in 0..STEPS {
        // start-of-step target and its velocity over the step
        let x0 = if k == 0 {
            points(&prev)
        } else {
            rec.marker[k - 1].clone()
        };
        let x1 = rec.marker[k].clone();
        inv.targets = x0.clone();
        inv.target_velocities = x0.iter().zip(&x1).map(|(a, b)| (b - a) / 0.01).collect();
        inv.target_time = inv.state.time;
        inv.step().unwrap();
        if k >= 60 {
            let d = inv
                .state
                .activation
                .iter()
                .zip(&truth)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            worst = worst.max(d);
        }
        prev = inv.state.q.clone();
    }
    println!("recovery: max |a - a_true| over the held phase {worst:.4}");
    assert!(worst <= 0.02, "recovered activations differ by {worst}");
}

#[test]
fn unreachable_target_finishes_with_bounded_activations() {
    let mut s = sim(ExciterMode::File, false);
    let traj = Trajectory::uniform(s.markers(), Vector3::new(-0.3, 0.0, 0.0), 1.0);
    let r = run_inverse(&mut s, &traj, STEPS).unwrap();
    let n = names(&s);
    report("unreachable", &r, &n);
    assert!(r
        .activation
        .iter()
        .flatten()
        .all(|a| a.is_finite() && (0.0..=1.0).contains(a)));
    assert!(s.state.is_finite());
    assert!(
        r.tracking_error.last().unwrap() > &0.1,
        "the target is 3 lengths away and cannot be reached"
    );
    // the transverse exciters (which elongate it) at their upper bound
    // most of the second half
    let transverse: Vec<usize> = (0..n.len()).filter(|&j| is_transverse(&n[j])).collect();
    let half = &r.activation[r.activation.len() / 2..];
    let at_bound = half
        .iter()
        .flat_map(|a| transverse.iter().map(move |&j| a[j]))
        .filter(|&a| a >= 0.99)
        .count();
    let share = at_bound as f64 / (half.len() * transverse.len()) as f64;
    assert!(
        share > 0.5,
        "transverse at their bound {share:.2} of the second half"
    );
}

/// With hard incompressibility, no bang-bang switching between exciters
/// from step to step; both QP backends give the same run.
#[test]
fn hard_incompressibility_runs_without_chattering() {
    let mut runs = Vec::new();
    for backend in [QpBackend::Dense, QpBackend::Clarabel] {
        let mut s = sim(ExciterMode::File, true);
        s.controller.params.backend = backend;
        let (r, _) = scenario(&mut s, "elongation_bend");
        let n = names(&s);
        report(&format!("hard elongation+bend {backend:?}"), &r, &n);
        let max_change = r
            .activation
            .windows(2)
            .map(|w| {
                w[0].iter()
                    .zip(&w[1])
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        let max_volume = r.max_volume_error();
        println!("{backend:?}: max step-to-step activation change {max_change:.4}, max volume error {max_volume:.2e}");
        assert!(
            max_change <= 0.1,
            "activations chatter: change {max_change}"
        );
        assert!(max_volume <= 1e-4);
        assert!(r.rms_tracking_error() <= 0.05 * 0.028);
        assert!(r.qp_status.iter().all(|&q| q == 0));
        runs.push(r);
    }
    let diff = runs[0]
        .activation
        .iter()
        .zip(&runs[1].activation)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    println!("dense vs clarabel: max activation difference over the run {diff:.2e}");
    assert!(diff <= 1e-4, "backends differ by {diff}");
}

/// Regression (review, session 22): the exciters that reach full
/// activation are collected over the internal steps of a communication
/// step; the FMU's warning compared the activations at its two ends only,
/// so one that reached full activation and fell back within the step went
/// unreported. Here the tip targets start 0.3 m away and move back to the
/// rest positions over one communication step of ten internal steps.
#[test]
fn full_activation_reached_within_a_communication_step_is_reported() {
    let mut s = sim(ExciterMode::File, false);
    let rest = s.markers();
    let (far, span) = (Vector3::new(-0.3, 0.0, 0.0), 0.1);
    s.targets = rest.iter().map(|p| p + far).collect();
    s.target_velocities = vec![-far / span; rest.len()];
    s.target_time = 0.0;
    assert!(s.at_full_activation().is_empty());
    s.advance(span).unwrap();
    assert_eq!(s.state.steps, 10);
    let reached = s.reached_full_activation.clone();
    let at_end = s.at_full_activation();
    println!("reached {reached:?}, at the end {at_end:?}");
    assert!(!reached.is_empty());
    assert!(
        reached.iter().any(|j| !at_end.contains(j)),
        "none fell back"
    );
    // a step that adds none reports none
    s.targets = s.markers();
    s.target_velocities = vec![Vector3::zeros(); rest.len()];
    s.target_time = s.state.time;
    s.advance(0.01).unwrap();
    assert!(
        s.reached_full_activation.is_empty(),
        "{:?}",
        s.reached_full_activation
    );
}

/// The tracking error output is the RMS over target points of each
/// point's distance to its target, sqrt(Σ|d_i|² / n), m (divided by 3n,
/// per component, it read 42 % low and no test noticed: mutation audit);
/// a target moving with its velocity counts where it is now.
#[test]
fn the_tracking_error_is_the_rms_distance_over_target_points() {
    let mut s = sim(ExciterMode::File, false);
    let x = s.markers();
    let d = |i: usize| Vector3::new(1e-3 * (i + 1) as f64, -2e-4, 5e-4 * (i % 3) as f64);
    s.targets = (0..x.len()).map(|i| x[i] + d(i)).collect();
    s.target_velocities = vec![Vector3::zeros(); x.len()];
    s.target_time = s.state.time;
    let expected = ((0..x.len()).map(|i| d(i).norm_squared()).sum::<f64>() / x.len() as f64).sqrt();
    let e = s.tracking_error();
    assert!(
        (e - expected).abs() <= 1e-15 * expected.max(1.0),
        "{e} against {expected}"
    );
    // targets set 0.1 s ago 0.1 mm back along y, moving at 1 mm/s along
    // y, are at the same offsets now
    s.target_time = s.state.time - 0.1;
    s.target_velocities = vec![Vector3::new(0.0, 1e-3, 0.0); x.len()];
    for (t, v) in s.targets.iter_mut().zip(&s.target_velocities) {
        *t -= v * 0.1;
    }
    assert!(
        (s.tracking_error() - expected).abs() <= 1e-12,
        "{}",
        s.tracking_error()
    );
}
