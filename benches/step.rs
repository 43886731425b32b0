//! Per-step wall time of the forward and inverse steps of the tentacle and
//! the tongue, with the breakdown by stage. Run with
//! `cargo bench --bench step` (add `tentacle` or `tongue` to run one model).
//!
//! Each line: the median over a realistic run (tentacle: the
//! elongation-plus-bending scenario; tongue: the /r/ arc on tip14), 100
//! steps of 10 ms, of the step time and of each stage, in ms; the overhead
//! ratio = step / (factorisation + sensitivity solves + velocity solve), the
//! part of the step that is not the irreducible sparse work (the
//! sensitivities stage also holds the dense products that map its
//! solutions to H_v and v₀, J_m·H_u or Yᵀ·hΛ: measured 0.015 of 0.28 ms
//! for the tentacle's 276 fibres and 0.16 of 3.96 ms for the tongue's
//! 1574, so the ratio of the adjoint rows is understated by that
//! much); the peak
//! resident memory of the process so far (VmHWM); and the mean step time.
//! The "reuse 4" rows reuse each step matrix for 4 steps
//! (`StepParams::matrix_reuse`): their steps are unequal (one in four
//! factorises), so every figure of those rows is a mean, and so is the
//! ratio's denominator (a quarter of a factorisation per step). The
//! "2 threads" rows (tongue only: the tentacle's 63 elements stay on one
//! thread) run the element loop of assembly on two threads
//! (`StepParams::threads`); every other row runs on one core.
//!
//! Each step is one [`Simulation::advance`] of 10 ms, as an FMU's
//! `fmi2DoStep` takes it: an interval whose step would crush the tissue is
//! taken in halves ([`hydrostat_fmu::compression`]; the tongue's forward
//! co-contraction from rest halves its first interval). Such an interval
//! counts as one step, its total time with the breakdown of its last
//! internal step; the medians do not see it.
//!
//! `cargo bench --bench step memory` (not in the default run: about a
//! minute) steps the tentacle inverse (16 exciters, elongation-plus-bending
//! repeated) 10⁵ times and prints the resident memory (VmRSS) at 10³, 10⁴
//! and 10⁵ steps: a leak shows as growth between the lines.
//!
//! `cargo bench --bench step -- --steps=N` runs N steps a case instead of
//! 100: `scripts/test.sh` runs every case for 3 steps with the test
//! profile, so a case that cannot step fails the tests (the tongue's
//! forward case did, unnoticed, after the crushing bound rose to 0.7: it
//! stepped without halving).

use hydrostat_fmu::assembly::StepParams;
use hydrostat_fmu::inverse::qp::QpBackend;
use hydrostat_fmu::model::tongue::{models_dir, Tongue};
use hydrostat_fmu::model::{tentacle, ExciterMode, Incompressibility, Model};
use hydrostat_fmu::scenario::Trajectory;
use hydrostat_fmu::sim::{Mode, Simulation};
use nalgebra::Vector3;
use std::sync::Arc;
use std::time::Instant;

/// The step-matrix reuse of the "reused" rows, and their label.
const REUSE: u32 = 4;
const REUSED: &str = "dense-qp reuse 4 (means)";
/// The assembly threads of the "threads" rows, and their label.
const THREADS: u32 = 2;
const THREADED: &str = "dense-qp 2 threads";

type Targets = dyn Fn(f64) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>);

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn peak_memory_mb() -> f64 {
    memory_mb("VmHWM:")
}

/// A `/proc/self/status` memory line (kB) in MB.
fn memory_mb(key: &str) -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

struct Case<'a> {
    label: &'a str,
    model: Arc<Model>,
    set: &'a str,
    inverse: bool,
    backend: QpBackend,
    hard: Option<bool>,
    /// `StepParams::matrix_reuse` (None: the model's)
    reuse: Option<u32>,
    /// `StepParams::threads`
    threads: u32,
}

fn bench(c: Case, targets: &Targets, steps: usize) {
    let mut sim = Simulation::new(c.model.clone(), c.set).unwrap();
    if let Some(hard) = c.hard {
        let inc = if hard {
            Incompressibility::Hard
        } else {
            Incompressibility::Soft
        };
        sim.set_step_params(StepParams {
            incompressibility: inc,
            ..sim.integrator.params.clone()
        })
        .unwrap();
    }
    if let Some(reuse) = c.reuse {
        sim.integrator.params.matrix_reuse = reuse;
    }
    sim.integrator.params.threads = c.threads;
    sim.controller.params.backend = c.backend;
    sim.mode = if c.inverse {
        Mode::Inverse
    } else {
        Mode::Forward
    };
    // forward runs use the activations of a fixed gentle co-contraction
    sim.excitation = vec![0.1; c.model.n_exciters()];
    let mut rows: Vec<[f64; 7]> = Vec::new();
    let h = sim.integrator.params.h;
    for _ in 0..steps {
        let t = sim.state.time;
        let (x, v) = targets(t);
        sim.targets = x;
        sim.target_velocities = v;
        sim.target_time = t;
        let t0 = Instant::now();
        let s = sim
            .advance(h)
            .unwrap_or_else(|e| panic!("{}: the step from t = {t} s failed: {e:?}", c.label));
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
    let mean = |k: usize| rows.iter().map(|r| r[k] * 1e3).sum::<f64>() / rows.len() as f64;
    // a reused matrix makes steps unequal: its rows give the means
    let reused = c.reuse.is_some_and(|r| r > 1);
    let col = |k: usize| {
        if reused {
            mean(k)
        } else {
            median(rows.iter().map(|r| r[k] * 1e3).collect())
        }
    };
    let (total, asm, fac, sens, qp, solve, other) =
        (col(0), col(1), col(2), col(3), col(4), col(5), col(6));
    println!(
        "{:<44} step {total:8.3} ms | assembly {asm:7.3} factorisation {fac:7.3} sensitivities {sens:7.3} qp {qp:7.3} solve {solve:7.3} other {other:7.3} | overhead ratio {:5.2} | peak memory {:6.1} MB | mean {:8.3} ms",
        c.label,
        total / (fac + sens + solve),
        peak_memory_mb(),
        mean(0)
    );
}

fn tentacle_cases(steps: usize) {
    for (mode, tag) in [
        (ExciterMode::File, "16 exciters"),
        (ExciterMode::PerFibre, "276 fibres"),
    ] {
        let model = Arc::new(Model::build(&tentacle::tentacle(), mode).unwrap());
        let rest = Simulation::new(model.clone(), "tip").unwrap().markers();
        let traj = Trajectory::tentacle("elongation_bend", rest).unwrap();
        let targets = move |t: f64| (traj.position(t), traj.velocity(t));
        let case = |label, inverse, backend, hard| Case {
            label,
            model: model.clone(),
            set: "tip",
            inverse,
            backend,
            hard: Some(hard),
            reuse: None,
            threads: 1,
        };
        if mode == ExciterMode::File {
            bench(
                case("tentacle forward (soft)", false, QpBackend::Dense, false),
                &targets,
                steps,
            );
            bench(
                case("tentacle forward (hard)", false, QpBackend::Dense, true),
                &targets,
                steps,
            );
        }
        let l = |s: &str| -> &'static str {
            Box::leak(format!("tentacle inverse {tag} {s}").into_boxed_str())
        };
        bench(
            case(l("dense-qp"), true, QpBackend::Dense, false),
            &targets,
            steps,
        );
        bench(
            case(l("clarabel"), true, QpBackend::Clarabel, false),
            &targets,
            steps,
        );
        bench(
            case(l("hard dense-qp"), true, QpBackend::Dense, true),
            &targets,
            steps,
        );
        bench(
            Case {
                reuse: Some(REUSE),
                ..case(l(REUSED), true, QpBackend::Dense, false)
            },
            &targets,
            steps,
        );
    }
}

fn tongue_cases(steps: usize) {
    let traj = Tongue::load().unwrap().trajectory("tip14").unwrap();
    let targets = move |t: f64| traj.sample(t);
    for (file, mode, tag) in [
        ("tongue", ExciterMode::File, "21 muscles"),
        ("tongue_bilateral", ExciterMode::File, "11 groups"),
        ("tongue", ExciterMode::PerFibre, "1574 fibres"),
    ] {
        let text = std::fs::read_to_string(models_dir().join(format!("{file}.json"))).unwrap();
        let model = Arc::new(Model::from_json(&text, mode).unwrap());
        let case = |label, inverse, backend| Case {
            label,
            model: model.clone(),
            set: "tip14",
            inverse,
            backend,
            hard: None,
            reuse: None,
            threads: 1,
        };
        if tag == "21 muscles" {
            bench(
                case("tongue forward", false, QpBackend::Dense),
                &targets,
                steps,
            );
            bench(
                Case {
                    threads: THREADS,
                    ..case("tongue forward 2 threads", false, QpBackend::Dense)
                },
                &targets,
                steps,
            );
        }
        let label: &'static str =
            Box::leak(format!("tongue inverse {tag} dense-qp").into_boxed_str());
        bench(case(label, true, QpBackend::Dense), &targets, steps);
        let label: &'static str =
            Box::leak(format!("tongue inverse {tag} {REUSED}").into_boxed_str());
        bench(
            Case {
                reuse: Some(REUSE),
                ..case(label, true, QpBackend::Dense)
            },
            &targets,
            steps,
        );
        let label: &'static str =
            Box::leak(format!("tongue inverse {tag} {THREADED}").into_boxed_str());
        bench(
            Case {
                threads: THREADS,
                ..case(label, true, QpBackend::Dense)
            },
            &targets,
            steps,
        );
    }
}

/// 10⁵ tentacle inverse steps, the resident memory at decades.
fn memory_case() {
    let model = Arc::new(Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap());
    let mut sim = Simulation::new(model.clone(), "tip").unwrap();
    let traj = Trajectory::tentacle("elongation_bend", sim.markers()).unwrap();
    let t0 = Instant::now();
    for k in 1..=100_000u32 {
        // the 1 s scenario, repeated: the state keeps its time
        let t = sim.state.time % 1.0;
        sim.targets = traj.position(t);
        sim.target_velocities = traj.velocity(t);
        sim.target_time = sim.state.time;
        sim.step().unwrap();
        if [1_000, 10_000, 100_000].contains(&k) {
            println!(
                "{:<44} after {k:6} steps: resident memory {:6.1} MB, peak {:6.1} MB, {:.1} s",
                "tentacle inverse 16 exciters memory",
                memory_mb("VmRSS:"),
                peak_memory_mb(),
                t0.elapsed().as_secs_f64()
            );
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let only: Vec<&str> = args
        .iter()
        .map(String::as_str)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let usage = |why: String| -> ! {
        eprintln!("step: {why}\nusage: cargo bench --bench step [tentacle] [tongue] [memory] [-- --steps=N]");
        std::process::exit(2)
    };
    if let Some(name) = only
        .iter()
        .find(|a| !["tentacle", "tongue", "memory"].contains(a))
    {
        usage(format!("no case {name:?}"));
    }
    // (other options, such as the --bench cargo passes, are not ours)
    let steps = args
        .iter()
        .find_map(|a| a.strip_prefix("--steps="))
        .map_or(100, |n| match n.parse::<usize>() {
            Ok(n) if n > 0 => n,
            _ => usage(format!("--steps={n}: not a positive number of steps")),
        });
    let run = |name: &str| only.is_empty() || only.contains(&name);
    println!("hydrostat-fmu step benchmark (median over {steps} steps of 10 ms, one core unless a row says threads)");
    if run("tentacle") {
        tentacle_cases(steps);
    }
    if run("tongue") {
        tongue_cases(steps);
    }
    if only.contains(&"memory") {
        memory_case();
    }
}
