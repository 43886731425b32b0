//! Runs a tentacle inverse scenario and writes a CSV of the results:
//! time, per-exciter activations, target and actual tip positions, tracking
//! error, QP status, volume error.
//!
//! ```sh
//! cargo run --release --example scenario -- <scenario> <out.csv> [--fibres] [--hard] [--clarabel]
//! ```
//! scenarios: elongation, elongation_bend, lateral_bend.

use hydrostat_fmu::assembly::StepParams;
use hydrostat_fmu::inverse::qp::QpBackend;
use hydrostat_fmu::model::{tentacle, ExciterMode, Incompressibility, Model};
use hydrostat_fmu::scenario::{run_inverse, Trajectory};
use hydrostat_fmu::sim::Simulation;
use std::sync::Arc;

fn main() {
    const USAGE: &str = "usage: scenario <elongation|elongation_bend|lateral_bend> <out.csv> [--fibres] [--hard] [--clarabel]";
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (flags, positional): (Vec<&String>, Vec<&String>) =
        args.iter().partition(|a| a.starts_with("--"));
    if let Some(f) = flags
        .iter()
        .find(|f| !["--fibres", "--hard", "--clarabel"].contains(&f.as_str()))
    {
        eprintln!("scenario: unknown option {f}\n{USAGE}");
        std::process::exit(2);
    }
    let [name, out] = positional[..] else {
        eprintln!("{USAGE}");
        std::process::exit(2);
    };
    let flag = |f: &str| flags.iter().any(|a| *a == f);
    let mode = if flag("--fibres") {
        ExciterMode::PerFibre
    } else {
        ExciterMode::File
    };
    let model =
        Arc::new(Model::build(&tentacle::tentacle(), mode).expect("the tentacle model builds"));
    let mut sim = Simulation::new(model.clone(), "tip").expect("the tentacle has a tip target set");
    if flag("--hard") {
        let p = StepParams {
            incompressibility: Incompressibility::Hard,
            ..sim.integrator.params.clone()
        };
        sim.set_step_params(p)
            .expect("hard incompressibility pattern");
    }
    if flag("--clarabel") {
        sim.controller.params.backend = QpBackend::Clarabel;
    }
    let Some(traj) = Trajectory::tentacle(name, sim.markers()) else {
        eprintln!("unknown scenario {name:?}");
        std::process::exit(2);
    };
    let record = match run_inverse(&mut sim, &traj, 100) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("scenario failed: {e}");
            std::process::exit(1);
        }
    };
    let names: Vec<String> = model.exciters.iter().map(|e| e.name.clone()).collect();
    if let Err(e) = record.write_csv(std::path::Path::new(out), &names) {
        eprintln!("cannot write {out}: {e}");
        std::process::exit(1);
    }
    println!(
        "{name}: RMS tracking error {:.3} mm over {} steps; wrote {out}",
        record.rms_tracking_error() * 1e3,
        record.time.len()
    );
}
