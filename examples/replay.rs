//! Replays recorded activations forward on a model (the tentacle unless
//! `--model FILE` names a model file) and writes the deformed geometry for
//! pictures: node positions, hexahedra, fibres with their activations, at
//! the requested times (default: the last row).
//!
//! ```sh
//! cargo run --release --example replay -- <results.csv> <out.json> [--model FILE] [--fibres] [t1 t2 …]
//! ```
//! The CSV needs a `time` column and one `activation.<exciter>` column per
//! exciter (as written by fmpy from the FMU outputs, or by the `scenario`
//! and `tongue_r` examples); each row holds the activations of the step
//! that ended at its time, from the model at rest at t = 0 (a row at t = 0,
//! as fmpy writes one, is that start; a first row at a later time is
//! stepped to). The forward replay with the same activations is exact (the
//! inverse step *is* a forward step). A requested time must be a row's.
//! When the CSV also has `<frame>.position.x|y|z` and
//! `<frame>.rotation.x|y|z` columns for a frame of the model (a coupled
//! run's bone poses), that frame moves linearly from row to row, reaching
//! each row's pose at its time.

use hydrostat_fmu::frame::Pose;
use hydrostat_fmu::model::{tentacle, ExciterMode, Model};
use hydrostat_fmu::muscle::fibre_activations;
use hydrostat_fmu::sim::{Mode, Simulation};
use std::sync::Arc;

const USAGE: &str = "usage: replay <results.csv> <out.json> [--model FILE] [--fibres] [t1 t2 …]";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = |why: String| -> ! {
        eprintln!("replay: {why}\n{USAGE}");
        std::process::exit(2)
    };
    let (mut files, mut times, mut model_file, mut fibres) = (Vec::new(), Vec::new(), None, false);
    let mut rest = args.iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--fibres" => fibres = true,
            "--model" => match rest.next() {
                Some(f) => model_file = Some(f.as_str()),
                None => usage("--model needs a file".into()),
            },
            _ if a.starts_with("--") => usage(format!("unknown option {a}")),
            _ if files.len() < 2 => files.push(a.as_str()),
            _ => match a.parse::<f64>() {
                Ok(t) if t.is_finite() => times.push(t),
                _ => usage(format!("{a:?} is not a time in seconds")),
            },
        }
    }
    let [csv, out] = files[..] else {
        usage("a results CSV and an output file are needed".into())
    };
    let mode = if fibres {
        ExciterMode::PerFibre
    } else {
        ExciterMode::File
    };
    if let Err(e) = run(csv, out, model_file, mode, &times) {
        eprintln!("replay: {e}");
        std::process::exit(1);
    }
}

fn run(
    csv: &str,
    out_file: &str,
    model_file: Option<&str>,
    mode: ExciterMode,
    times: &[f64],
) -> Result<(), String> {
    let model = match model_file {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
            Model::from_json(&text, mode).map_err(|e| format!("{path}: {e}"))?
        }
        None => Model::build(&tentacle::tentacle(), mode).map_err(|e| e.to_string())?,
    };
    let model = Arc::new(model);
    let text = std::fs::read_to_string(csv).map_err(|e| format!("{csv}: {e}"))?;
    let mut lines = text.lines().enumerate();
    let header: Vec<&str> = lines
        .next()
        .ok_or(format!("{csv}: empty CSV"))?
        .1
        .split(',')
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or(format!("{csv}: no column {name:?}"))
    };
    let time_col = col("time")?;
    let act_cols: Vec<usize> = model
        .exciters
        .iter()
        .map(|e| col(&format!("activation.{}", e.name)))
        .collect::<Result<_, _>>()?;
    // per model frame with all six pose columns: their indices
    let pose_cols: Vec<Option<[usize; 6]>> = model
        .frames
        .iter()
        .map(|f| {
            let mut c = [0; 6];
            for (k, q) in ["position", "rotation"].iter().enumerate() {
                for (i, axis) in ["x", "y", "z"].iter().enumerate() {
                    c[3 * k + i] = col(&format!("{}.{q}.{axis}", f.name)).ok()?;
                }
            }
            Some(c)
        })
        .collect();
    // (blank lines, as a trailing one, are skipped)
    let rows: Vec<Vec<f64>> = lines
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let row = l
                .split(',')
                .map(|v| v.trim().parse::<f64>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| format!("{csv}, line {}: {e}", i + 1))?;
            if row.len() == header.len() {
                Ok(row)
            } else {
                Err(format!(
                    "{csv}, line {}: {} values for {} columns",
                    i + 1,
                    row.len(),
                    header.len()
                ))
            }
        })
        .collect::<Result<_, _>>()?;
    if let Some(t) = times
        .iter()
        .find(|&&t| !rows.iter().any(|r| (r[time_col] - t).abs() < 1e-9))
    {
        return Err(format!("{csv} has no row at t = {t} s"));
    }

    let set = model
        .target_sets
        .first()
        .ok_or("the model has no target set")?
        .name
        .clone();
    let mut sim = Simulation::new(model.clone(), &set)?;
    sim.mode = Mode::Forward;
    let mut frames = Vec::new();
    let snapshot = |sim: &Simulation| {
        let alpha = fibre_activations(&model, &sim.state.activation);
        serde_json::json!({
            "time": sim.state.time,
            "nodes": sim.state.q.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
            "fibre_activation": alpha,
        })
    };
    // the model starts at rest at t = 0; a first row at a later time (as
    // `Record::write_csv`'s, which has no t = 0 row) is stepped to as well
    for (k, row) in rows.iter().enumerate() {
        let previous = if k == 0 { 0.0 } else { rows[k - 1][time_col] };
        let dt = row[time_col] - previous;
        if dt < 0.0 || (k > 0 && dt == 0.0) {
            return Err(format!(
                "{csv}: the times must increase from 0 ({} s follows {previous} s)",
                row[time_col]
            ));
        }
        if dt > 0.0 {
            sim.excitation = act_cols.iter().map(|&c| row[c]).collect();
            sim.rebase_inputs(sim.state.time);
            for (f, cols) in pose_cols.iter().enumerate() {
                if let Some(c) = cols {
                    let pose = |r: &[f64]| Pose::from_array(c.map(|i| r[i]));
                    let (start, end) = (sim.state.frames[f], pose(row));
                    sim.frame_poses[f] = start;
                    sim.frame_rates[f] = Pose::from_array(std::array::from_fn(|i| {
                        (end.to_array()[i] - start.to_array()[i]) / dt
                    }));
                }
            }
            sim.advance(dt).map_err(|e| e.to_string())?;
        }
        if times.iter().any(|t| (t - row[time_col]).abs() < 1e-9)
            || (times.is_empty() && k + 1 == rows.len())
        {
            frames.push(snapshot(&sim));
        }
    }
    let out = serde_json::json!({
        "model": model.name,
        "rest": model.rest.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
        "elements": model.elements.iter().map(|e| e.nodes.clone()).collect::<Vec<_>>(),
        "fibres": model.fibres.iter().map(|f| f.nodes).collect::<Vec<_>>(),
        "frames": frames,
    });
    std::fs::write(
        out_file,
        serde_json::to_string(&out).map_err(|e| e.to_string())?,
    )
    .map_err(|e| format!("{out_file}: {e}"))?;
    println!(
        "replay: {} steps, {} frames written to {out_file}",
        sim.state.steps,
        out["frames"].as_array().map_or(0, |f| f.len()),
    );
    Ok(())
}
