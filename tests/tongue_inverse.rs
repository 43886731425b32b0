//! The /r/ scenario on the tongue (the seed's result): the 14 tip targets
//! follow `upbend_final.txt` for 1 s under the inverse controller.

use hydrostat_fmu::model::tongue::{models_dir, Tongue};
use hydrostat_fmu::model::{ExciterMode, Model};
use hydrostat_fmu::scenario::{run_forward, run_inverse, Record};
use hydrostat_fmu::sim::Simulation;
use std::sync::Arc;

fn tongue(variant: &str) -> Arc<Model> {
    let text = std::fs::read_to_string(models_dir().join(format!("{variant}.json"))).unwrap();
    Arc::new(Model::from_json(&text, ExciterMode::File).unwrap())
}

/// Runs the inverse along the tip14 arc for 1 s.
fn run_r(model: &Arc<Model>) -> Record {
    let traj = Tongue::load().unwrap().trajectory("tip14").unwrap();
    let mut sim = Simulation::new(model.clone(), "tip14").unwrap();
    run_inverse(&mut sim, &traj, 100).unwrap()
}

#[test]
fn tongue_tip_elevation_recruits_the_superior_longitudinal() {
    let model = tongue("tongue");
    let names: Vec<String> = model.exciters.iter().map(|e| e.name.clone()).collect();
    let r = run_r(&model);
    let mean = |prefix: &str| r.mean_of(&names, |n| n.starts_with(prefix));
    let (sl, trans, mh, gh) = (mean("SL"), mean("TRANS"), mean("MH"), mean("GH"));
    let max_volume = r.max_volume_error();
    println!(
        "/r/ tip14: RMS tracking {:.3} mm, max volume error {max_volume:.2e}; SL {sl:.4}, MH {mh:.4}, TRANS {trans:.4}, GH {gh:.5} ({:.1}% of SL)",
        r.rms_tracking_error() * 1e3,
        100.0 * gh / sl
    );
    // SL is the most active muscle over the motion
    for (j, n) in names.iter().enumerate() {
        if n != "SL" {
            assert!(
                r.mean_activation(j) < sl,
                "{n} ({}) is more active than SL ({sl})",
                r.mean_activation(j)
            );
        }
    }
    assert!(
        trans >= 0.1 * sl && mh >= 0.1 * sl,
        "TRANS {trans}, MH {mh} against SL {sl}"
    );
    assert!(
        r.rms_tracking_error() <= 1e-3,
        "RMS {}",
        r.rms_tracking_error()
    );
    assert!(max_volume <= 1e-4, "volume error {max_volume}");
    assert!(r.qp_status.iter().all(|&q| q == 0));

    // forward replay of the computed activations reproduces the tip motion
    let mut replay = Simulation::new(model.clone(), "tip14").unwrap();
    let f = run_forward(&mut replay, &r.activation, None).unwrap();
    let worst = r.max_marker_difference(&f);
    println!("/r/ forward replay: max marker difference {worst:.3e} m");
    assert!(worst <= 1e-6);
}

#[test]
fn bilateral_tongue_recruits_the_same_muscles() {
    let model = tongue("tongue_bilateral");
    let names: Vec<String> = model.exciters.iter().map(|e| e.name.clone()).collect();
    let r = run_r(&model);
    let mean = |n: &str| r.mean_activation(names.iter().position(|x| x == n).unwrap());
    println!(
        "/r/ bilateral: RMS {:.3} mm; SL {:.4}, MH {:.4}, TRANS {:.4}, GH {:.5}",
        r.rms_tracking_error() * 1e3,
        mean("SL"),
        mean("MH"),
        mean("TRANS"),
        mean("GH")
    );
    assert!(names
        .iter()
        .filter(|n| *n != "SL")
        .all(|n| mean(n) < mean("SL")));
    assert!(mean("TRANS") >= 0.1 * mean("SL") && mean("MH") >= 0.1 * mean("SL"));
    assert!(r.rms_tracking_error() <= 1e-3);
}

/// Regression (QP review, session 20): targets held a few mm from rest
/// asked the controller for a jump from rest to full activation in one
/// step, which crushed the tongue (the 40 tip nodes 5.9 mm away: the first
/// step failed, "zero pivot", det F = 0.54). The activations now rise as
/// first-order activation dynamics allow (τ_act = 15 ms: at most 0.49 of
/// the way to full in a step of 10 ms), and the tip closes on the target.
#[test]
fn a_target_held_a_step_away_is_approached_without_crushing_the_tongue() {
    let model = tongue("tongue");
    let peak = Tongue::load()
        .unwrap()
        .trajectory("tip14")
        .unwrap()
        .sample(0.5)
        .0;
    let mut sim = Simulation::new(model.clone(), "tip40").unwrap();
    let rest14 = hydrostat_fmu::inverse::Controller::points(&model, 0, &sim.state.q);
    let shift = peak
        .iter()
        .zip(&rest14)
        .map(|(p, r)| p - r)
        .sum::<nalgebra::Vector3<f64>>()
        * (0.2 / 14.0);
    let targets: Vec<_> = sim.markers().iter().map(|x| x + shift).collect();
    let mut errors = Vec::new();
    let mut rise: f64 = 0.0;
    for _ in 0..20 {
        sim.targets = targets.clone();
        sim.target_velocities = vec![nalgebra::Vector3::zeros(); targets.len()];
        sim.target_time = sim.state.time;
        let before = sim.state.activation.clone();
        let s = sim.advance(0.01).unwrap();
        rise = before
            .iter()
            .zip(&sim.state.activation)
            .map(|(a, b)| b - a)
            .fold(rise, f64::max);
        errors.push(s.tracking_error);
    }
    println!(
        "a step of {:.2} mm held: tracking error {:.2} mm after 1 step, {:.2} mm after 20; largest rise in a step {rise:.3}",
        shift.norm() * 1e3,
        errors[0] * 1e3,
        errors[19] * 1e3
    );
    assert!(shift.norm() > 5e-3);
    let bound = 1.0 - (-0.01f64 / 0.015).exp();
    assert!(
        rise <= bound + 1e-12,
        "an activation rose {rise} in one step"
    );
    assert!(errors[19] < 0.4 * shift.norm(), "{errors:?}");
}
