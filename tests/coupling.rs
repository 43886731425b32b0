//! Moving attachments and reactions (issue #7): attached nodes follow
//! their frames exactly, the frames' reactions balance the tissue's weight
//! at rest, a jaw rotation drags a passive tongue along, and the inverse
//! controller holds world-fixed tip targets while the jaw opens.

use hydrostat_fmu::assembly::StepParams;
use hydrostat_fmu::frame::{Pose, Wrench};
use hydrostat_fmu::model::tongue::{models_dir, JAW_ORIGIN};
use hydrostat_fmu::model::{ExciterMode, Incompressibility, Model};
use hydrostat_fmu::projection;
use hydrostat_fmu::sim::{Mode, Simulation};
use nalgebra::Vector3;
use std::sync::Arc;

fn tentacle() -> Arc<Model> {
    Arc::new(
        Model::build(
            &hydrostat_fmu::model::tentacle::tentacle(),
            ExciterMode::File,
        )
        .unwrap(),
    )
}

fn tongue() -> Arc<Model> {
    let text = std::fs::read_to_string(models_dir().join("tongue.json")).unwrap();
    Arc::new(Model::from_json(&text, ExciterMode::File).unwrap())
}

/// The jaw's hinge point and opening axis from `models/jaw/jaw.json`.
fn hinge() -> (Vector3<f64>, Vector3<f64>) {
    let path = models_dir().join("../jaw/jaw.json");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let vec = |x: &serde_json::Value| {
        Vector3::new(
            x[0].as_f64().unwrap(),
            x[1].as_f64().unwrap(),
            x[2].as_f64().unwrap(),
        )
    };
    (vec(&v["hinge"]["point"]), vec(&v["hinge"]["axis"]))
}

/// The jaw pose opened by `angle` rad about the hinge.
fn jaw_open(angle: f64) -> Pose {
    let (point, axis) = hinge();
    Pose {
        position: point,
        rotation: axis * angle,
    }
}

/// Steps `sim` once with frame `f` moving to `end` over the step.
fn step_to(sim: &mut Simulation, f: usize, end: Pose) {
    let t = sim.state.time;
    let h = sim.integrator.params.h;
    sim.rebase_inputs(t);
    let start = sim.state.frames[f];
    sim.frame_poses[f] = start;
    sim.frame_rates[f] = Pose {
        position: (end.position - start.position) / h,
        rotation: (end.rotation - start.rotation) / h,
    };
    sim.advance(h).unwrap();
}

fn attachment_error(sim: &Simulation) -> f64 {
    let m = &sim.model;
    let mut worst: f64 = 0.0;
    for (frame, pose) in m.frames.iter().zip(&sim.state.frames) {
        for &n in &frame.nodes {
            let x = pose.place(&frame.origin, &m.rest[n]);
            worst = worst.max((sim.state.q[n] - x).norm());
        }
    }
    worst
}

#[test]
fn jaw_frame_origin_is_the_hinge_of_the_jaw_model() {
    let (point, axis) = hinge();
    assert_eq!(Vector3::from(JAW_ORIGIN), point);
    assert!((axis.norm() - 1.0).abs() < 1e-12);
    assert_eq!(tongue().frames[0].origin, point);
}

#[test]
fn attached_nodes_follow_any_prescribed_pose_sequence() {
    let model = tongue();
    let mut sim = Simulation::new(model.clone(), "tip14").unwrap();
    sim.mode = Mode::Forward;
    let mut worst: f64 = 0.0;
    for k in 1..=20 {
        let s = k as f64 / 20.0;
        // jaw: opening with a wobble and a translation; hyoid: a lift
        let mut jaw = jaw_open(0.15 * s + 0.02 * (7.0 * s).sin());
        jaw.position += Vector3::new(0.002 * s, -0.001 * s, 0.001 * (5.0 * s).sin());
        step_to(&mut sim, 0, jaw);
        worst = worst.max(attachment_error(&sim));
        let hyoid = Pose {
            position: model.frames[1].origin + Vector3::new(0.0, 0.0, 0.003 * s),
            rotation: Vector3::new(0.05 * s, 0.0, 0.0),
        };
        step_to(&mut sim, 1, hyoid);
        worst = worst.max(attachment_error(&sim));
    }
    println!("attachment: max |x - (p + R(X - o))| = {worst:.2e} m over 40 steps");
    assert!(worst <= 1e-12, "{worst}");
    // the last projection converged (with room for the rounding between its
    // (V − V₀)/V₀ and the state's V/V₀ − 1)
    assert!(sim.state.max_volume_error(&model) <= projection::TOLERANCE * (1.0 + 1e-6));
}

/// Settles under gravity with the frames fixed; returns the simulation.
fn settled(model: Arc<Model>, set: &str, steps: usize) -> Simulation {
    let mut sim = Simulation::new(model, set).unwrap();
    sim.mode = Mode::Forward;
    let mut p = sim.integrator.params.clone();
    p.gravity = Vector3::new(0.0, 0.0, -9.81);
    sim.set_step_params(p).unwrap();
    for _ in 0..steps {
        sim.advance(sim.integrator.params.h).unwrap();
    }
    sim
}

/// Relative imbalance of the force and of the moment about `c` between the
/// frames' reactions and gravity.
fn imbalance(sim: &Simulation, c: &Vector3<f64>) -> (f64, f64, Vector3<f64>) {
    let m = &sim.model;
    let g = sim.integrator.params.gravity;
    let weight: Vector3<f64> = m.mass.iter().map(|&mi| g * mi).sum();
    let gravity_moment: Vector3<f64> = m
        .mass
        .iter()
        .zip(&sim.state.q)
        .map(|(&mi, x)| (x - c).cross(&(g * mi)))
        .sum();
    let mut total = Wrench::default();
    for (w, pose) in sim.wrenches.iter().zip(&sim.state.frames) {
        total.force += w.force;
        total.moment += w.moment_about(&pose.position, c);
    }
    (
        (total.force - weight).norm() / weight.norm(),
        (total.moment - gravity_moment).norm() / gravity_moment.norm(),
        total.force,
    )
}

#[test]
fn reactions_balance_the_weight_at_rest() {
    // the tentacle hangs from its base
    let tentacle = tentacle();
    let sim = settled(tentacle.clone(), "tip", 400);
    let mut worst = (0.0f64, 0.0f64);
    for c in [Vector3::zeros(), Vector3::new(0.1, -0.3, 0.2)] {
        let (f, m, total) = imbalance(&sim, &c);
        println!("tentacle after 4 s: force {total:?} N, force imbalance {f:.2e}, moment imbalance {m:.2e}");
        worst = (worst.0.max(f), worst.1.max(m));
    }
    assert!(worst.0 <= 1e-6 && worst.1 <= 1e-6, "{worst:?}");

    // the tongue rests on its jaw, hyoid and styloid attachments
    let sim = settled(tongue(), "tip14", 150);
    for c in [Vector3::from(JAW_ORIGIN), Vector3::new(0.0, 0.05, -0.1)] {
        let (f, m, total) = imbalance(&sim, &c);
        println!(
            "tongue after 1.5 s: total force {total:?} N (jaw {:?}, hyoid {:?}), imbalance force {f:.2e}, moment {m:.2e}",
            sim.wrenches[0].force, sim.wrenches[1].force
        );
        assert!(f <= 1e-6 && m <= 1e-6, "force {f:e}, moment {m:e}");
    }
}

/// Max over 30 steps of |Δp/h − (m g − α p + Σ reactions)| (N), and the
/// largest total reaction (N), with frame 0 moved along `pose(s)`, s ∈ (0, 1].
fn momentum_residual(mut sim: Simulation, pose: impl Fn(f64) -> Pose) -> (f64, f64) {
    let model = sim.model.clone();
    let mut p = sim.integrator.params.clone();
    p.gravity = Vector3::new(0.0, 0.0, -9.81);
    sim.set_step_params(p).unwrap();
    let (h, alpha, g) = (
        sim.integrator.params.h,
        sim.integrator.params.rayleigh_mass,
        sim.integrator.params.gravity,
    );
    let momentum = |s: &Simulation| -> Vector3<f64> {
        model.mass.iter().zip(&s.state.u).map(|(&m, u)| u * m).sum()
    };
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for k in 1..=30 {
        let before = momentum(&sim);
        step_to(&mut sim, 0, pose(k as f64 / 30.0));
        let after = momentum(&sim);
        let reaction: Vector3<f64> = sim.wrenches.iter().map(|w| -w.force).sum();
        let external = g * model.mass.iter().sum::<f64>() - after * alpha + reaction;
        worst = worst.max(((after - before) / h - external).norm());
        scale = scale.max(reaction.norm());
    }
    (worst, scale)
}

/// Newton's second law for the whole tissue over each step of a moving
/// bone: the momentum change equals the impulse of gravity, of the Rayleigh
/// mass damping (the only external damping) and of the frames' reactions
/// (−wrench: the wrench is the tissue's action on the bones). The tongue
/// under an opening jaw; the tentacle (hard incompressibility, so the
/// pressure terms take part) on a base that swings and translates. Each
/// with a fresh step matrix per step, where the balance closes to
/// round-off, and with one reused for 4 steps (the attached rows come from
/// the same system as the free ones), where it closes to the residual its
/// refinement ends at: a reused matrix's factors keep the constraint
/// gradients of their own step, the system has each step's, and at most
/// `LAGGED_REFINEMENT_STEPS` refinement steps leave relative residuals up
/// to ~1e-8 (measured: 1.0e-6 N against 1.18 N on the tongue, 8.9e-6 N
/// against 1.91 N on the tentacle).
#[test]
fn the_reactions_close_the_momentum_balance_while_the_bones_move() {
    for reuse in [1, 4] {
        momentum_balance_with(reuse);
    }
}

fn momentum_balance_with(reuse: u32) {
    let tolerance = if reuse == 1 { 1e-8 } else { 2e-5 };
    let mut sim = Simulation::new(tongue(), "tip14").unwrap();
    sim.integrator.params.matrix_reuse = reuse;
    let (worst, scale) = momentum_residual(sim, |s| jaw_open(0.1 * s * s));
    println!("momentum balance, tongue under an opening jaw, matrix reuse {reuse}: max residual {worst:.2e} N against reactions up to {scale:.3} N");
    assert!(worst <= tolerance * scale, "{worst:e} vs {scale:e}");

    let model = tentacle();
    let mut sim = Simulation::new(model.clone(), "tip").unwrap();
    let p = StepParams {
        incompressibility: Incompressibility::Hard,
        matrix_reuse: reuse,
        ..sim.integrator.params.clone()
    };
    sim.set_step_params(p).unwrap();
    let o = model.frames[0].origin;
    let (worst, scale) = momentum_residual(sim, |s| Pose {
        position: o + Vector3::new(0.01 * s * s, 0.0, -0.005 * s),
        rotation: Vector3::new(0.0, 0.3 * s * s, 0.1 * s),
    });
    println!("momentum balance, hard tentacle on a moving base, matrix reuse {reuse}: max residual {worst:.2e} N against reactions up to {scale:.3} N");
    assert!(worst <= tolerance * scale, "{worst:e} vs {scale:e}");
}

/// Opens the jaw by `angle` over `steps` steps (smoothly), then holds it
/// for `hold` steps.
fn open_jaw(sim: &mut Simulation, angle: f64, steps: usize, hold: usize) {
    for k in 1..=steps + hold {
        let s = (k.min(steps) as f64 / steps as f64).min(1.0);
        let smooth = s * s * (3.0 - 2.0 * s);
        step_to(sim, 0, jaw_open(angle * smooth));
    }
}

#[test]
fn an_opening_jaw_drags_the_passive_tongue_along() {
    let model = tongue();
    let mut sim = Simulation::new(model.clone(), "tip14").unwrap();
    sim.mode = Mode::Forward;
    let rest = sim.markers();
    let angle = 10f64.to_radians();
    open_jaw(&mut sim, angle, 50, 30);
    let jaw = jaw_open(angle);
    let o = model.frames[0].origin;
    let moved = sim.markers();
    // the tip follows a good part of the jaw's rigid motion, downward
    let rigid: Vec<_> = rest.iter().map(|x| jaw.place(&o, x)).collect();
    let mean = |v: &[Vector3<f64>]| v.iter().sum::<Vector3<f64>>() / v.len() as f64;
    let (d, r) = (mean(&moved) - mean(&rest), mean(&rigid) - mean(&rest));
    println!(
        "jaw open 10°: tip centroid moved {:.2} mm (rigid with the jaw: {:.2} mm), z {:.2} mm; jaw force {:?} N, volume error {:.1e}",
        d.norm() * 1e3,
        r.norm() * 1e3,
        d.z * 1e3,
        sim.wrenches[0].force,
        sim.state.max_volume_error(&model)
    );
    assert!(sim.state.activation.iter().all(|&a| a == 0.0));
    assert!(
        d.dot(&r) > 0.3 * r.norm_squared(),
        "the tip does not follow the jaw"
    );
    assert!(d.z < 0.0);
    // the last projection converged (with room for the rounding between its
    // (V − V₀)/V₀ and the state's V/V₀ − 1)
    assert!(sim.state.max_volume_error(&model) <= projection::TOLERANCE * (1.0 + 1e-6));
}

#[test]
fn inverse_control_holds_world_tip_targets_while_the_jaw_opens() {
    let model = tongue();
    let mut sim = Simulation::new(model.clone(), "tip14").unwrap();
    let rest = sim.markers();
    open_jaw(&mut sim, 10f64.to_radians(), 50, 20);
    let err = sim
        .markers()
        .iter()
        .zip(&rest)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    let active: Vec<String> = model
        .exciters
        .iter()
        .zip(&sim.state.activation)
        .filter(|(_, &a)| a > 0.05)
        .map(|(e, a)| format!("{} {a:.2}", e.name))
        .collect();
    println!(
        "jaw open 10° with world-fixed tip targets: final RMS {:.3} mm, max {:.3} mm; active: {}",
        sim.last.tracking_error * 1e3,
        err * 1e3,
        active.join(", ")
    );
    assert!(
        sim.last.tracking_error <= 1e-3,
        "RMS {}",
        sim.last.tracking_error
    );
    // and the same targets riding on the jaw (target_frame) move with it
    let mut riding = Simulation::new(model.clone(), "tip14").unwrap();
    riding.target_frame = Some(0);
    open_jaw(&mut riding, 10f64.to_radians(), 50, 20);
    let o = model.frames[0].origin;
    let pose = riding.state.frames[0];
    let dev = riding
        .markers()
        .iter()
        .zip(&rest)
        .map(|(a, b)| (a - pose.place(&o, b)).norm())
        .fold(0.0, f64::max);
    println!(
        "targets riding on the jaw: RMS {:.3} mm, max deviation from the rigid tip {:.3} mm",
        riding.last.tracking_error * 1e3,
        dev * 1e3
    );
    assert!(riding.last.tracking_error <= 1e-3);
    assert!(
        dev <= 1e-3,
        "riding targets: the tip deviates {dev} m from the jaw's rigid motion"
    );
}

/// Over a communication step of several internal steps, the mean moment is
/// about the frame's origin at the end of the step: the same as combining
/// the single steps' wrenches by hand (a base translating at 1 m/s).
#[test]
fn the_mean_wrench_of_a_long_step_is_about_the_final_origin() {
    let model = tentacle();
    let moving = |sim: &mut Simulation| {
        sim.mode = Mode::Forward;
        sim.excitation = vec![0.3; model.n_exciters()];
        sim.frame_rates[0].position = Vector3::new(1.0, 0.0, 0.5);
        sim.frame_rates[0].rotation = Vector3::new(0.0, 2.0, 0.0);
    };
    let (mut long, mut short) = (
        Simulation::new(model.clone(), "tip").unwrap(),
        Simulation::new(model.clone(), "tip").unwrap(),
    );
    moving(&mut long);
    moving(&mut short);
    long.advance(0.03).unwrap();
    let mut parts = Vec::new();
    for _ in 0..3 {
        short.advance(0.01).unwrap();
        parts.push((short.wrenches[0], short.state.frames[0].position));
    }
    let end = short.state.frames[0].position;
    let mut sum = Wrench::default();
    for (w, p) in &parts {
        sum += Wrench {
            force: w.force,
            moment: w.moment_about(p, &end),
        }
        .scaled(1.0 / 3.0);
    }
    let (a, b) = (long.wrenches[0], sum);
    println!(
        "mean wrench over 3 steps: force {:?} N, moment {:?} N·m",
        a.force, a.moment
    );
    assert!((a.force - b.force).norm() <= 1e-12 * b.force.norm());
    assert!((a.moment - b.moment).norm() <= 1e-12 * b.moment.norm().max(1e-12));
    assert_eq!(long.state.q, short.state.q);
}

/// Regression: a positive communication step too short for its reciprocal
/// (5e-324 s, 1e-310 s) gave NaN mean wrenches (an impulse of 0 times 1/span
/// = inf) while the step reported success. The mean is now the internal
/// steps' wrenches over their count: finite, and the next step is normal.
#[test]
fn a_subnormal_communication_step_keeps_the_mean_wrench_finite() {
    let model = tentacle();
    for duration in [5e-324, 1e-310, 1e-300] {
        let mut sim = Simulation::new(model.clone(), "tip").unwrap();
        sim.mode = Mode::Forward;
        sim.excitation = vec![0.3; model.n_exciters()];
        sim.advance(duration).unwrap();
        let w = sim.wrenches[0];
        assert!(
            w.force.iter().chain(w.moment.iter()).all(|c| c.is_finite()),
            "{duration:e} s: mean wrench {w:?}"
        );
        assert_eq!(sim.state.time, duration);
        sim.advance(0.01).unwrap();
        let w = sim.wrenches[0];
        assert!(w.force.iter().all(|c| c.is_finite()) && w.force.norm() > 0.0);
    }
}

fn wrench_bits(w: &[Wrench]) -> Vec<u64> {
    w.iter()
        .flat_map(|w| w.to_array())
        .map(f64::to_bits)
        .collect()
}

/// A 10 ms interval whose step is halved (SL from rest to 0.4: it would
/// crush the tissue, `src/compression.rs`) ends where two 5 ms intervals
/// do, bit for bit, with the jaw rotating: the state and the mean wrench
/// (weighted by step length, the moments about the jaw's origin at the
/// end). A snapshot taken before the halved interval replays it bit for
/// bit (review, session 19).
#[test]
fn a_halved_interval_is_two_half_intervals_and_replays() {
    let m = tongue();
    let start = |m: &Arc<Model>| {
        let mut sim = Simulation::new(m.clone(), "tip14").unwrap();
        sim.mode = Mode::Forward;
        sim.excitation[m.exciter_index("SL").unwrap()] = 0.4;
        sim.frame_rates[0] = Pose {
            position: Vector3::zeros(),
            rotation: hinge().1 * 3.0,
        };
        sim
    };
    let mut a = start(&m);
    let before = a.snapshot();
    a.advance(0.01).unwrap();
    assert_eq!(a.state.steps, 2, "the step was not halved");
    assert_eq!(a.state.time, 0.01);
    assert_eq!(a.integrator.params.h, 0.01);
    let mut b = start(&m);
    b.advance(0.005).unwrap();
    let (w1, o1) = (b.wrenches.clone(), b.state.frames[0].position);
    b.advance(0.005).unwrap();
    assert_eq!(a.state, b.state);
    let mut first = w1[0];
    first.moment = first.moment_about(&o1, &b.state.frames[0].position);
    let mut mean = first.scaled(0.5);
    mean += b.wrenches[0].scaled(0.5);
    assert_eq!(wrench_bits(&[mean]), wrench_bits(&a.wrenches[..1]));
    let (state, wrenches) = (a.state.clone(), a.wrenches.clone());
    a.restore(&before).unwrap();
    a.advance(0.01).unwrap();
    assert_eq!(a.state, state);
    assert_eq!(wrench_bits(&a.wrenches), wrench_bits(&wrenches));
}

/// A jump of the jaw's pose puts all its motion into the first step,
/// however short, so halving only compresses the tissue more (review,
/// session 19: 0.36, 0.31, 0.22, 0.07, then inverted, and the interval
/// failed): when a half step is refused with a smaller ratio than its
/// whole, the interval's step is taken as it is, as before the check.
#[test]
fn a_frame_jump_that_halving_cannot_help_is_taken_as_it_is() {
    let m = tongue();
    let mut sim = Simulation::new(m.clone(), "tip14").unwrap();
    sim.mode = Mode::Forward;
    sim.frame_poses[0] = jaw_open(0.1);
    for _ in 0..10 {
        sim.advance(0.01).unwrap();
    }
    assert_eq!(sim.state.steps, 10);
    assert!(sim.state.is_finite());
    assert!(attachment_error(&sim) < 1e-12);
}

/// After an interval's step taken as it is, unchecked (a jump of the
/// jaw's pose), steps are checked again: a later step that would crush
/// the tissue (SL from rest to 0.4 at h = 10 ms) is still halved.
#[test]
fn after_a_step_taken_unchecked_steps_are_checked_again() {
    let m = tongue();
    let mut sim = Simulation::new(m.clone(), "tip14").unwrap();
    sim.mode = Mode::Forward;
    let rest = sim.snapshot();
    sim.frame_poses[0] = jaw_open(0.1);
    sim.advance(0.01).unwrap();
    assert_eq!(sim.state.steps, 1, "the jump's step is taken as it is");
    assert!(sim.integrator.check_compression, "the check stays off");
    sim.restore(&rest).unwrap();
    sim.excitation[m.exciter_index("SL").unwrap()] = 0.4;
    sim.advance(0.01).unwrap();
    assert_eq!(sim.state.steps, 2, "the crushing step was not halved");
}
