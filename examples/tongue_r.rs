//! The /r/ scenario on the tongue: the inverse controller drives the 14 (or
//! 40) tip targets along `upbend_final.txt` for 1 s and prints the mean
//! activation of every exciter, the tracking error, the volume error and the
//! step time; optionally writes a CSV.
//!
//! ```sh
//! cargo run --release --example tongue_r -- [tongue|tongue_bilateral] [tip14|tip40] [--fibres] [out.csv]
//! ```

use hydrostat_fmu::model::tongue::{models_dir, Tongue};
use hydrostat_fmu::model::{ExciterMode, Model};
use hydrostat_fmu::sim::{Mode, Simulation};
use std::sync::Arc;
use std::time::Instant;

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let variant = args.first().map_or("tongue", |s| s.as_str());
    let set = args.get(1).map_or("tip14", |s| s.as_str());
    let mode = if args.iter().any(|a| a == "--fibres") {
        ExciterMode::PerFibre
    } else {
        ExciterMode::File
    };
    let text = std::fs::read_to_string(models_dir().join(format!("{variant}.json")))
        .map_err(|e| e.to_string())?;
    let model = Arc::new(Model::from_json(&text, mode).map_err(|e| e.to_string())?);
    let traj = Tongue::load()?
        .trajectory(set)
        .ok_or("no such target set")?;
    let mut sim = Simulation::new(model.clone(), set)?;
    sim.mode = Mode::Inverse;
    let n = model.n_exciters();
    let (mut sum, mut sq_err, mut worst_vol, mut times) = (vec![0.0; n], 0.0, 0.0f64, Vec::new());
    let mut rows = Vec::new();
    for _ in 0..100 {
        let t = sim.state.time;
        let (x, v) = traj.sample(t);
        sim.targets = x;
        sim.target_velocities = v;
        sim.target_time = t;
        let t0 = Instant::now();
        let s = sim.step().map_err(|e| format!("t = {t:.2} s: {e}"))?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        let err = {
            let xt = traj.position(sim.state.time);
            let m = sim.markers();
            (m.iter()
                .zip(&xt)
                .map(|(a, b)| (a - b).norm_squared())
                .sum::<f64>()
                / m.len() as f64)
                .sqrt()
        };
        sq_err += err * err;
        worst_vol = worst_vol.max(sim.state.max_volume_error(&model));
        for (j, a) in sim.state.activation.iter().enumerate() {
            sum[j] += a / 100.0;
        }
        if std::env::var("VERBOSE").is_ok() {
            {
                let mut top: Vec<(f64, &str)> = sim
                    .state
                    .activation
                    .iter()
                    .cloned()
                    .zip(model.exciters.iter().map(|e| e.name.as_str()))
                    .collect();
                top.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
                println!(
                    "t {:.2} err {:.3} mm vol {:.2e} qp {} top {:?}",
                    sim.state.time,
                    err * 1e3,
                    sim.state.max_volume_error(&model),
                    s.qp_status,
                    &top[..4]
                );
            }
        }
        rows.push((
            sim.state.time,
            sim.state.activation.clone(),
            err,
            s.qp_status,
        ));
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!("{variant} {set} ({n} exciters): RMS tracking {:.3} mm, max volume error {worst_vol:.2e}, median step {:.2} ms",
        (sq_err / 100.0).sqrt() * 1e3, times[50]);
    let mut by: Vec<(String, f64)> = model
        .exciters
        .iter()
        .map(|e| e.name.clone())
        .zip(sum)
        .collect();
    if mode == ExciterMode::PerFibre {
        // aggregate per bundle
        let mut agg: std::collections::BTreeMap<String, (f64, usize)> = Default::default();
        for (name, a) in &by {
            let b = name.split('.').next().unwrap().to_string();
            let e = agg.entry(b).or_default();
            e.0 += a;
            e.1 += 1;
        }
        by = agg
            .into_iter()
            .map(|(k, (s, c))| (k, s / c as f64))
            .collect();
    }
    by.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap());
    println!(
        "{}",
        by.iter()
            .map(|(k, v)| format!("{k} {v:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(path) = args.iter().find(|a| a.ends_with(".csv")) {
        let mut out = String::from("time,");
        out += &model
            .exciters
            .iter()
            .map(|e| format!("activation.{}", e.name))
            .collect::<Vec<_>>()
            .join(",");
        out += ",tracking_error,qp_status\n";
        for (t, a, e, q) in rows {
            out += &format!(
                "{t},{},{e},{q}\n",
                a.iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            );
        }
        std::fs::write(path, out).map_err(|e| e.to_string())?;
    }
    Ok(())
}
