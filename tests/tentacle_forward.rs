//! Forward dynamics of the tentacle: the facts the inverse controller
//! depends on, volume conservation, solver accuracy, energy, determinism.

use hydrostat_fmu::assembly::StepParams;
use hydrostat_fmu::integrator::Integrator;
use hydrostat_fmu::model::{tentacle, ExciterMode, Incompressibility, Model};
use hydrostat_fmu::projection;
use hydrostat_fmu::state::State;
use nalgebra::Vector3;

fn model() -> Model {
    Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap()
}

fn params(m: &Model, inc: Incompressibility) -> StepParams {
    StepParams {
        incompressibility: inc,
        ..StepParams::from_model(m)
    }
}

/// Activation vector with `value` on the exciters whose names start with any prefix.
fn activation(m: &Model, prefixes: &[&str], value: f64) -> Vec<f64> {
    m.exciters
        .iter()
        .map(|e| {
            if prefixes.iter().any(|p| e.name.starts_with(p)) {
                value
            } else {
                0.0
            }
        })
        .collect()
}

fn tip_centroid(m: &Model, s: &State) -> Vector3<f64> {
    let tip = &m.target_set("tip").unwrap().points;
    tip.iter().map(|p| s.q[p.nodes[0].0]).sum::<Vector3<f64>>() / tip.len() as f64
}

/// Runs `steps` forward steps; returns the final state, the largest KKT
/// residual and the largest element volume error seen.
fn run(m: &Model, inc: Incompressibility, a: &[f64], steps: usize) -> (State, f64, f64) {
    let mut integ = Integrator::new(m, params(m, inc)).unwrap();
    let mut s = State::rest(m);
    let (mut res, mut vol) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        let r = integ.forward_step(m, &mut s, a).unwrap();
        res = res.max(r.kkt_residual);
        vol = vol.max(s.max_volume_error(m));
    }
    (s, res, vol)
}

#[test]
fn transverse_activation_elongates_the_tentacle() {
    let m = model();
    let (s, _, _) = run(
        &m,
        Incompressibility::Soft,
        &activation(&m, &["vert", "horz"], 0.3),
        50,
    );
    let tip = tip_centroid(&m, &s);
    let rest = tip_centroid(&m, &State::rest(&m));
    println!("tip moved by {:?} m", tip - rest);
    assert!(
        tip.x - rest.x < -1e-3,
        "tip must move toward −x, moved {}",
        tip.x - rest.x
    );
    assert!(
        (tip.y - rest.y).abs() < 1e-9 && (tip.z - rest.z).abs() < 1e-9,
        "symmetric: no bend"
    );
}

#[test]
fn superior_longitudinal_activation_bends_toward_plus_z() {
    let m = model();
    let (s, _, _) = run(
        &m,
        Incompressibility::Soft,
        &activation(&m, &["long_s"], 0.3),
        50,
    );
    let d = tip_centroid(&m, &s) - tip_centroid(&m, &State::rest(&m));
    println!("tip moved by {d:?} m");
    assert!(d.z > 2e-3, "tip must move toward +z, moved {}", d.z);
    assert!(d.y.abs() < 1e-9);
}

#[test]
fn right_longitudinal_activation_bends_toward_plus_y() {
    let m = model();
    let (s, _, _) = run(
        &m,
        Incompressibility::Soft,
        &activation(&m, &["long_r"], 0.3),
        50,
    );
    let d = tip_centroid(&m, &s) - tip_centroid(&m, &State::rest(&m));
    println!("tip moved by {d:?} m");
    assert!(d.y > 2e-3, "tip must move toward +y, moved {}", d.y);
    assert!(d.z.abs() < 1e-9);
}

#[test]
fn hard_incompressibility_conserves_every_element_volume_for_one_second() {
    let m = model();
    let a = activation(&m, &["vert", "horz"], 0.3);
    let (s, residual, volume) = run(&m, Incompressibility::Hard, &a, 100);
    let (s_soft, _, volume_soft) = run(&m, Incompressibility::Soft, &a, 100);
    println!(
        "hard: max volume error {volume:.3e}, max KKT residual {residual:.3e}, tip x {:.5}; soft: volume drift {volume_soft:.3e}, tip x {:.5}",
        tip_centroid(&m, &s).x,
        tip_centroid(&m, &s_soft).x
    );
    assert!(volume <= 1e-4, "volume error {volume}");
    assert!(residual <= 1e-12, "KKT residual {residual}");
}

/// Post-stabilisation brings every element volume within the
/// projection's tolerance after each step; switched off (the FMU's
/// `post_stabilisation` parameter) the linearised constraint's
/// second-order error stays. Neither side was tested: a projection that
/// ran whatever the parameter, or stopped at 1e-4 instead of 1e-6, went
/// unnoticed (mutation audit).
#[test]
fn post_stabilisation_keeps_volumes_within_its_tolerance_and_only_when_on() {
    let m = model();
    let a = activation(&m, &["vert", "horz"], 0.3);
    let largest_error = |post_stabilisation: bool| {
        let p = StepParams {
            post_stabilisation,
            ..params(&m, Incompressibility::Hard)
        };
        let mut integ = Integrator::new(&m, p).unwrap();
        let mut s = State::rest(&m);
        let mut vol = 0.0f64;
        for _ in 0..30 {
            integ.forward_step(&m, &mut s, &a).unwrap();
            vol = vol.max(s.max_volume_error(&m));
        }
        vol
    };
    let (on, off) = (largest_error(true), largest_error(false));
    println!("largest relative volume error: {on:.3e} projected, {off:.3e} not");
    // (the documented tolerance, 1e-6: two orders below the 1e-4 target)
    assert!(on <= 1e-6, "projected: {on:e}");
    assert!(off > 10.0 * projection::TOLERANCE, "not projected: {off:e}");
}

#[test]
fn passive_motion_never_gains_energy() {
    let m = model();
    let mut integ = Integrator::new(&m, params(&m, Incompressibility::Soft)).unwrap();
    let mut s = State::rest(&m);
    // a bending velocity field growing from the base (x = 0.05) to the tip
    for (n, x) in m.rest.iter().enumerate() {
        if m.dof_base[n].is_some() {
            s.u[n] = Vector3::new(0.0, 0.1, 0.2) * ((0.05 - x.x) / 0.1);
        }
    }
    let zero = vec![0.0; m.n_exciters()];
    integ.prepare(&m, &s).unwrap();
    let mut energy = s.kinetic_energy(&m) + integ.assembly.elastic_energy;
    let e0 = energy;
    for step in 0..100 {
        integ.forward_step(&m, &mut s, &zero).unwrap();
        integ.prepare(&m, &s).unwrap();
        let e = s.kinetic_energy(&m) + integ.assembly.elastic_energy;
        assert!(
            e <= energy + 1e-12 * e0,
            "energy grew at step {step}: {energy} -> {e}"
        );
        energy = e;
    }
    println!("energy {e0:.3e} J -> {energy:.3e} J in 1 s");
    assert!(energy < e0);
}

#[test]
fn the_same_run_twice_is_bit_identical() {
    let m = model();
    let a = activation(&m, &["long_s", "vert"], 0.4);
    let (s1, _, _) = run(&m, Incompressibility::Hard, &a, 20);
    let (s2, _, _) = run(&m, Incompressibility::Hard, &a, 20);
    assert!(s1 == s2);
}

/// A free body (no frames, no gravity) has no external force: the elastic
/// forces, the fibres, the volume constraints and the post-stabilising
/// projection are internal, so the momentum stays zero and the centre of
/// mass stays put to round-off. A projection without the mass metric (M⁻¹
/// replaced by the identity) kept every volume but moved the centre of
/// mass by 1.3e-6 m in 50 steps, and no test noticed (mutation audit).
#[test]
fn a_free_body_keeps_its_momentum_and_centre_of_mass_under_hard_incompressibility() {
    let mut file = tentacle::tentacle();
    file.frames.clear();
    file.simulation.gravity = [0.0; 3];
    let m = Model::build(&file, ExciterMode::File).unwrap();
    let p = params(&m, Incompressibility::Hard);
    assert!(p.post_stabilisation, "the projection is what this checks");
    let mut integrator = Integrator::new(&m, p).unwrap();
    let mut s = State::rest(&m);
    // a bend and an elongation at once: every node moves
    let a = activation(&m, &["vert", "long_s"], 0.3);
    let total: f64 = m.mass.iter().sum();
    let centre = |s: &State| {
        s.q.iter()
            .zip(&m.mass)
            .map(|(q, &w)| q * w)
            .sum::<Vector3<f64>>()
            / total
    };
    let c0 = centre(&s);
    let (mut momentum, mut moved): (f64, f64) = (0.0, 0.0);
    for _ in 0..50 {
        integrator.forward_step(&m, &mut s, &a).unwrap();
        let p: Vector3<f64> = s.u.iter().zip(&m.mass).map(|(u, &w)| u * w).sum();
        momentum = momentum.max(p.norm() / total);
        moved = moved.max((s.q[0] - m.rest[0]).norm());
    }
    let drift = (centre(&s) - c0).norm();
    println!("centre of mass drift {drift:.2e} m, momentum / mass up to {momentum:.2e} m/s, a node moved {moved:.2e} m");
    assert!(moved > 1e-3, "the body hardly moved: {moved} m");
    assert!(drift < 1e-12, "the centre of mass moved {drift} m");
    assert!(momentum < 1e-12, "momentum / mass {momentum} m/s");
}
