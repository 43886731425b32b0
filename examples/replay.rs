//! Replays recorded activations forward on a model (the tentacle unless
//! `--model FILE` names a model file) and writes the deformed geometry for
//! pictures: node positions, hexahedra, fibres with their activations, at
//! the requested times (default: the last row).
//!
//! ```sh
//! cargo run --release --example replay -- <results.csv> <out.json> [--model FILE] [--fibres] [t1 t2 …]
//! ```
//! The CSV needs a `time` column and one `activation.<exciter>` column per
//! exciter (as written by fmpy from the FMU outputs); row k > 0 holds the
//! activations of the step that ended at its time. The forward replay with
//! the same activations is exact (the inverse step *is* a forward step).
//! When the CSV also has `<frame>.position.x|y|z` and
//! `<frame>.rotation.x|y|z` columns for a frame of the model (a coupled
//! run's bone poses), that frame moves linearly from row to row, reaching
//! each row's pose at its time.

use hydrostat_fmu::frame::Pose;
use hydrostat_fmu::model::{tentacle, ExciterMode, Model};
use hydrostat_fmu::muscle::fibre_activations;
use hydrostat_fmu::sim::{Mode, Simulation};
use std::sync::Arc;

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        return Err("usage: replay <results.csv> <out.json> [--fibres] [times…]".into());
    }
    let mode = if args.iter().any(|a| a == "--fibres") {
        ExciterMode::PerFibre
    } else {
        ExciterMode::File
    };
    let times: Vec<f64> = args[2..].iter().filter_map(|a| a.parse().ok()).collect();
    let model = match args.iter().position(|a| a == "--model") {
        Some(i) => {
            let path = args.get(i + 1).ok_or("--model needs a file")?;
            let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
            Model::from_json(&text, mode).map_err(|e| e.to_string())?
        }
        None => Model::build(&tentacle::tentacle(), mode).map_err(|e| e.to_string())?,
    };
    let model = Arc::new(model);
    let text = std::fs::read_to_string(&args[0]).map_err(|e| format!("{}: {e}", args[0]))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty CSV")?.split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or(format!("CSV has no column {name:?}"))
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
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().map_err(|e| format!("{v:?}: {e}")))
                .collect()
        })
        .collect::<Result<_, _>>()?;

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
    for (k, row) in rows.iter().enumerate() {
        if k > 0 {
            let dt = row[time_col] - rows[k - 1][time_col];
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
        &args[1],
        serde_json::to_string(&out).map_err(|e| e.to_string())?,
    )
    .map_err(|e| format!("{}: {e}", args[1]))?;
    println!(
        "replay: {} steps, {} frames written to {}",
        rows.len().saturating_sub(1),
        out["frames"].as_array().map_or(0, |f| f.len()),
        args[1]
    );
    Ok(())
}
