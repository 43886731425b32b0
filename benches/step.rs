//! Per-step wall time of the tentacle forward and inverse steps, with the
//! breakdown by stage. Run with `cargo bench --bench step`.
//!
//! Each line: median over a realistic run (the elongation-plus-bending
//! scenario, 100 steps of 10 ms) of the step time and of each stage, in ms,
//! and the overhead ratio = step / (factorisation + solves).

use hydrostat_fmu::inverse::qp::QpBackend;
use hydrostat_fmu::model::{tentacle, ExciterMode, Incompressibility, Model};
use hydrostat_fmu::scenario::Trajectory;
use hydrostat_fmu::sim::{Mode, Simulation};
use std::sync::Arc;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn bench(label: &str, mode: ExciterMode, inverse: bool, backend: QpBackend, hard: bool) {
    let model = Arc::new(Model::build(&tentacle::tentacle(), mode).unwrap());
    let mut sim = Simulation::new(model.clone(), "tip").unwrap();
    let mut p = sim.integrator.params.clone();
    p.incompressibility = if hard {
        Incompressibility::Hard
    } else {
        Incompressibility::Soft
    };
    sim.set_step_params(p).unwrap();
    sim.controller.params.backend = backend;
    let traj = Trajectory::tentacle("elongation_bend", sim.markers()).unwrap();
    let forward_a: Vec<f64> = model
        .exciters
        .iter()
        .map(|e| if e.name.starts_with("vert") { 0.3 } else { 0.0 })
        .collect();
    sim.mode = if inverse {
        Mode::Inverse
    } else {
        Mode::Forward
    };
    sim.excitation = forward_a;
    let steps = 100;
    let mut rows: Vec<[f64; 7]> = Vec::new();
    for _ in 0..steps {
        let t = sim.state.time;
        sim.targets = traj.position(t);
        sim.target_velocities = traj.velocity(t);
        sim.target_time = t;
        let t0 = Instant::now();
        let s = sim.step().unwrap();
        let total = t0.elapsed().as_secs_f64();
        let tm = s.timings;
        rows.push([
            total,
            tm.assembly,
            tm.factorisation,
            tm.sensitivities,
            tm.qp,
            tm.solve,
            tm.other,
        ]);
    }
    let col = |k: usize| median(&mut rows.iter().map(|r| r[k] * 1e3).collect::<Vec<_>>());
    let (total, asm, fac, sens, qp, solve, other) =
        (col(0), col(1), col(2), col(3), col(4), col(5), col(6));
    println!(
        "{label:<44} step {total:7.3} ms | assembly {asm:6.3} factorisation {fac:6.3} sensitivities {sens:6.3} qp {qp:6.3} solve {solve:6.3} other {other:6.3} | overhead ratio {:.2}",
        total / (fac + sens + solve)
    );
}

fn main() {
    println!("hydrostat-fmu step benchmark (median over 100 steps, one core)");
    bench(
        "tentacle forward (soft)",
        ExciterMode::File,
        false,
        QpBackend::Dense,
        false,
    );
    bench(
        "tentacle forward (hard)",
        ExciterMode::File,
        false,
        QpBackend::Dense,
        true,
    );
    bench(
        "tentacle inverse 16 exciters dense-qp",
        ExciterMode::File,
        true,
        QpBackend::Dense,
        false,
    );
    bench(
        "tentacle inverse 16 exciters clarabel",
        ExciterMode::File,
        true,
        QpBackend::Clarabel,
        false,
    );
    bench(
        "tentacle inverse 16 exciters hard dense-qp",
        ExciterMode::File,
        true,
        QpBackend::Dense,
        true,
    );
    bench(
        "tentacle inverse 276 fibres dense-qp",
        ExciterMode::PerFibre,
        true,
        QpBackend::Dense,
        false,
    );
    bench(
        "tentacle inverse 276 fibres clarabel",
        ExciterMode::PerFibre,
        true,
        QpBackend::Clarabel,
        false,
    );
}
