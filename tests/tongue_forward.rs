//! A forward sanity run of the converted tongue: the superior longitudinal
//! (SL) alone at 0.2 for 10 steps lifts the tip and pulls it back (the /r/
//! direction), symmetrically, with volumes conserved.

use hydrostat_fmu::assembly::StepParams;
use hydrostat_fmu::integrator::Integrator;
use hydrostat_fmu::model::tongue::{self, Variant};
use hydrostat_fmu::model::{ExciterMode, Model};
use hydrostat_fmu::state::State;
use nalgebra::Vector3;
use std::time::Instant;

#[test]
fn superior_longitudinal_lifts_and_retracts_the_tip() {
    let m = Model::build(&tongue::tongue(Variant::TONGUE).unwrap(), ExciterMode::File).unwrap();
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
/// at h = 10 ms leaves a quadrature point at det F = 0.35 after one step,
/// and the second step's matrix cannot be factorised. The error now says
/// why (the most compressed point) and what avoids it, the state is the
/// one before the failed step, and at h = 5 ms the same excitation runs.
#[test]
fn a_sudden_excitation_that_crushes_the_tissue_fails_with_its_cause_and_runs_at_half_the_step() {
    let m = Model::build(&tongue::tongue(Variant::TONGUE).unwrap(), ExciterMode::File).unwrap();
    let mut a = vec![0.0; m.n_exciters()];
    a[m.exciter_index("SL").unwrap()] = 0.4;
    let run = |h: f64, steps: usize| {
        let p = StepParams {
            h,
            ..StepParams::from_model(&m)
        };
        let mut integ = Integrator::new(&m, p).unwrap();
        let mut s = State::rest(&m);
        for k in 0..steps {
            let before = s.clone();
            if let Err(e) = integ.forward_step(&m, &mut s, &a) {
                assert_eq!(s, before, "a failed step changed the state");
                return Err((k, e.to_string()));
            }
        }
        Ok(s)
    };
    let (k, message) = run(0.01, 3).unwrap_err();
    assert_eq!(k, 1, "{message}");
    for part in ["positive definite", "det F = 0.35", "smaller h"] {
        assert!(message.contains(part), "{part:?} not in {message:?}");
    }
    let s = run(0.005, 20).unwrap();
    assert!(s.is_finite());
}
