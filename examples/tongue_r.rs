//! The /r/ scenario on the tongue: the inverse controller drives the 14 (or
//! 40) tip targets along `upbend_final.txt` for 1 s; prints the tracking
//! error, the volume error, the mean step time and the mean activation of
//! every exciter (per bundle with `--fibres`), and optionally writes a CSV.
//!
//! ```sh
//! cargo run --release --example tongue_r -- [tongue|tongue_bilateral] [tip14|tip40] [--fibres] [out.csv]
//! ```

use hydrostat_fmu::model::tongue::{models_dir, Tongue};
use hydrostat_fmu::model::{ExciterMode, Model};
use hydrostat_fmu::scenario::run_inverse;
use hydrostat_fmu::sim::Simulation;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

const USAGE: &str = "usage: tongue_r [tongue|tongue_bilateral] [tip14|tip40] [--fibres] [out.csv]";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = |why: String| -> ! {
        eprintln!("tongue_r: {why}\n{USAGE}");
        std::process::exit(2)
    };
    if let Some(f) = args
        .iter()
        .find(|a| a.starts_with("--") && *a != "--fibres")
    {
        usage(format!("unknown option {f}"));
    }
    let (csv, positional): (Vec<&str>, Vec<&str>) = args
        .iter()
        .filter(|a| !a.starts_with("--"))
        .map(String::as_str)
        .partition(|a| a.ends_with(".csv"));
    if positional.len() > 2 {
        usage(format!(
            "unexpected arguments {:?} (an output file must end in .csv)",
            &positional[2..]
        ));
    }
    if csv.len() > 1 {
        usage(format!("one output file, not {csv:?}"));
    }
    let mode = if args.iter().any(|a| a == "--fibres") {
        ExciterMode::PerFibre
    } else {
        ExciterMode::File
    };
    let variant = positional.first().copied().unwrap_or("tongue");
    let set = positional.get(1).copied().unwrap_or("tip14");
    if let Err(e) = run(variant, set, mode, csv.first().copied()) {
        eprintln!("tongue_r: {e}");
        std::process::exit(1);
    }
}

fn run(variant: &str, set: &str, mode: ExciterMode, csv: Option<&str>) -> Result<(), String> {
    let file = models_dir().join(format!("{variant}.json"));
    let text = std::fs::read_to_string(&file).map_err(|e| {
        format!(
            "cannot read {} (variants: tongue, tongue_bilateral): {e}",
            file.display()
        )
    })?;
    let model = Arc::new(Model::from_json(&text, mode).map_err(|e| e.to_string())?);
    let traj = Tongue::load()?
        .trajectory(set)
        .ok_or(format!("no target set {set:?}"))?;
    let mut sim = Simulation::new(model.clone(), set)?;
    let t0 = Instant::now();
    let record = run_inverse(&mut sim, &traj, 100)
        .map_err(|e| format!("t = {:.2} s: {e}", sim.state.time))?;
    println!(
        "{variant} {set} ({} exciters): RMS tracking {:.3} mm, max volume error {:.2e}, mean step {:.2} ms",
        model.n_exciters(),
        record.rms_tracking_error() * 1e3,
        record.max_volume_error(),
        t0.elapsed().as_secs_f64() * 10.0
    );
    // mean activation per exciter, or per bundle (`<bundle>.<k>`) in fibre mode
    let mut by: BTreeMap<&str, (f64, usize)> = BTreeMap::new();
    for (j, e) in model.exciters.iter().enumerate() {
        let entry = by
            .entry(e.name.split('.').next().unwrap_or(&e.name))
            .or_default();
        entry.0 += record.mean_activation(j);
        entry.1 += 1;
    }
    let mut means: Vec<(&str, f64)> = by
        .into_iter()
        .map(|(k, (s, n))| (k, s / n as f64))
        .collect();
    means.sort_by(|a, b| b.1.total_cmp(&a.1));
    println!(
        "{}",
        means
            .iter()
            .map(|(k, v)| format!("{k} {v:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(path) = csv {
        let names: Vec<String> = model.exciters.iter().map(|e| e.name.clone()).collect();
        record
            .write_csv(std::path::Path::new(path), &names)
            .map_err(|e| format!("cannot write {path}: {e}"))?;
    }
    Ok(())
}
