//! Target trajectories and scenario runners shared by the tests, the
//! `scenario` example and the benchmark.
//!
//! A [`Trajectory`] moves every target point from its start position by its
//! own displacement d_i along the smooth cubic s(τ) = 3τ² − 2τ³, τ = t/T:
//! x_i(t) = x_i(0) + d_i·s(t/T), v_i(t) = d_i·s'(t/T)/T (zero velocity at
//! both ends), held after T.

#![forbid(unsafe_code)]

use crate::integrator::StepError;
use crate::sim::{Mode, Simulation};
use nalgebra::Vector3;
use std::io::Write;

/// A cubic point-to-point trajectory of a set of target points.
#[derive(Clone, Debug)]
pub struct Trajectory {
    pub start: Vec<Vector3<f64>>,
    pub displacement: Vec<Vector3<f64>>,
    /// s
    pub duration: f64,
}

impl Trajectory {
    /// Every point moves by the same displacement (m) over `duration` (s).
    pub fn uniform(start: Vec<Vector3<f64>>, d: Vector3<f64>, duration: f64) -> Trajectory {
        let displacement = vec![d; start.len()];
        Trajectory {
            start,
            displacement,
            duration,
        }
    }

    fn s(&self, t: f64) -> (f64, f64) {
        let tau = (t / self.duration).clamp(0.0, 1.0);
        let ds = if t < 0.0 || t > self.duration {
            0.0
        } else {
            6.0 * tau * (1.0 - tau) / self.duration
        };
        (tau * tau * (3.0 - 2.0 * tau), ds)
    }

    /// Positions at time t, m.
    pub fn position(&self, t: f64) -> Vec<Vector3<f64>> {
        let (s, _) = self.s(t);
        self.start
            .iter()
            .zip(&self.displacement)
            .map(|(x, d)| x + d * s)
            .collect()
    }

    /// Velocities at time t, m/s.
    pub fn velocity(&self, t: f64) -> Vec<Vector3<f64>> {
        let (_, ds) = self.s(t);
        self.displacement.iter().map(|d| d * ds).collect()
    }
}

/// The tentacle scenarios of the seed, as the final pose of the 16 tip
/// nodes given their rest positions (m):
///
/// - `elongation`: the tip face moves −x by 20% of the 0.1 m length;
/// - `elongation_bend`: the centre line stretched by 20% and bent toward +z
///   into a constant-curvature arc of angle 0.4 rad;
/// - `lateral_bend`: the unstretched centre line bent toward +y by 0.4 rad.
///
/// A bent tentacle's tip face turns with the arc, so the bend targets
/// rotate the face with it: a pure translation of the whole face would
/// forbid the rotation and can only be met by an S-bend (same-side
/// posterior plus opposite-side anterior longitudinals).
pub fn tentacle_pose(name: &str, rest_tip: &[Vector3<f64>]) -> Option<Vec<Vector3<f64>>> {
    const LENGTH: f64 = 0.1; // m, base at x = +0.05, tip at x = −0.05
    const BEND: f64 = 0.4; // rad
    let base_x = LENGTH / 2.0;
    // (stretch, bend axis: 1 toward +z, 2 toward +y, 0 none)
    let (stretch, axis) = match name {
        "elongation" => (1.2, 0),
        "elongation_bend" => (1.2, 1),
        "lateral_bend" => (1.0, 2),
        _ => return None,
    };
    let length = LENGTH * stretch;
    let centroid: Vector3<f64> = rest_tip.iter().sum::<Vector3<f64>>() / rest_tip.len() as f64;
    let pose = rest_tip
        .iter()
        .map(|p| {
            let (dy, dz) = (p.y - centroid.y, p.z - centroid.z);
            if axis == 0 {
                return Vector3::new(base_x - length, p.y, p.z);
            }
            let r = length / BEND;
            let (sin, cos) = BEND.sin_cos();
            let along = base_x - r * sin; // tip centre x
            let lift = r * (1.0 - cos); // tip centre offset toward the bend
            if axis == 1 {
                Vector3::new(
                    along + dz * sin,
                    centroid.y + dy,
                    centroid.z + lift + dz * cos,
                )
            } else {
                Vector3::new(
                    along + dy * sin,
                    centroid.y + lift + dy * cos,
                    centroid.z + dz,
                )
            }
        })
        .collect();
    Some(pose)
}

impl Trajectory {
    /// Each point moves straight to its own end position over `duration` (s).
    pub fn to_pose(start: Vec<Vector3<f64>>, end: &[Vector3<f64>], duration: f64) -> Trajectory {
        let displacement = start.iter().zip(end).map(|(a, b)| b - a).collect();
        Trajectory {
            start,
            displacement,
            duration,
        }
    }

    /// A named tentacle scenario from the given rest tip positions.
    pub fn tentacle(name: &str, rest_tip: Vec<Vector3<f64>>) -> Option<Trajectory> {
        let end = tentacle_pose(name, &rest_tip)?;
        Some(Trajectory::to_pose(rest_tip, &end, 1.0))
    }
}

/// One row per step.
#[derive(Clone, Debug, Default)]
pub struct Record {
    pub time: Vec<f64>,
    pub activation: Vec<Vec<f64>>,
    pub target: Vec<Vec<Vector3<f64>>>,
    pub marker: Vec<Vec<Vector3<f64>>>,
    /// m
    pub tracking_error: Vec<f64>,
    pub qp_status: Vec<i32>,
    /// max relative element volume error
    pub volume_error: Vec<f64>,
}

impl Record {
    fn push(&mut self, sim: &Simulation, target: Vec<Vector3<f64>>) {
        let marker = sim.markers();
        let e: f64 = marker
            .iter()
            .zip(&target)
            .map(|(a, b)| (a - b).norm_squared())
            .sum();
        self.time.push(sim.state.time);
        self.activation.push(sim.state.activation.clone());
        self.tracking_error.push((e / marker.len() as f64).sqrt());
        self.target.push(target);
        self.marker.push(marker);
        self.qp_status.push(sim.last.qp_status);
        self.volume_error
            .push(sim.state.max_volume_error(&sim.model));
    }

    /// RMS of the tracking error over all steps, m.
    pub fn rms_tracking_error(&self) -> f64 {
        (self.tracking_error.iter().map(|e| e * e).sum::<f64>() / self.tracking_error.len() as f64)
            .sqrt()
    }

    /// Time-mean activation of exciter j.
    pub fn mean_activation(&self, j: usize) -> f64 {
        self.activation.iter().map(|a| a[j]).sum::<f64>() / self.activation.len() as f64
    }

    /// Mean over the exciters whose names satisfy `pick` of their time means.
    pub fn mean_of(&self, names: &[String], pick: impl Fn(&str) -> bool) -> f64 {
        let js: Vec<usize> = (0..names.len()).filter(|&j| pick(&names[j])).collect();
        js.iter().map(|&j| self.mean_activation(j)).sum::<f64>() / js.len() as f64
    }

    /// Largest distance between the markers of two records of the same run
    /// length (e.g. an inverse run and its forward replay), m.
    pub fn max_marker_difference(&self, other: &Record) -> f64 {
        self.marker
            .iter()
            .zip(&other.marker)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(p, q)| (p - q).norm()))
            .fold(0.0, f64::max)
    }

    /// Largest relative element volume error over the run.
    pub fn max_volume_error(&self) -> f64 {
        self.volume_error.iter().copied().fold(0.0, f64::max)
    }

    /// Writes a CSV: time, activations, target and marker positions, error,
    /// status; creates its folder if it is missing (the README's example
    /// run into `output/` had panicked on a fresh clone after its whole run).
    pub fn write_csv(&self, path: &std::path::Path, exciters: &[String]) -> std::io::Result<()> {
        if let Some(folder) = path.parent().filter(|f| !f.as_os_str().is_empty()) {
            std::fs::create_dir_all(folder)?;
        }
        let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
        let n_points = self.marker.first().map_or(0, |m| m.len());
        let mut header = vec!["time".to_string()];
        header.extend(exciters.iter().map(|e| format!("activation.{e}")));
        for kind in ["target", "marker"] {
            for i in 1..=n_points {
                header.extend(["x", "y", "z"].iter().map(|c| format!("{kind}[{i}].{c}")));
            }
        }
        header.extend([
            "tracking_error".into(),
            "qp_status".into(),
            "volume_error".into(),
        ]);
        writeln!(w, "{}", header.join(","))?;
        for k in 0..self.time.len() {
            let mut row = vec![format!("{}", self.time[k])];
            row.extend(self.activation[k].iter().map(|a| format!("{a}")));
            for pts in [&self.target[k], &self.marker[k]] {
                row.extend(
                    pts.iter()
                        .flat_map(|p| p.iter().map(|c| format!("{c}")).collect::<Vec<_>>()),
                );
            }
            row.push(format!("{}", self.tracking_error[k]));
            row.push(format!("{}", self.qp_status[k]));
            row.push(format!("{}", self.volume_error[k]));
            writeln!(w, "{}", row.join(","))?;
        }
        Ok(())
    }
}

/// Runs the inverse controller along a trajectory for `steps` steps of the
/// simulation's h, giving the targets at the start of each step with their
/// velocities. The error of each row is against the target at the row's time.
pub fn run_inverse(
    sim: &mut Simulation,
    traj: &dyn Targets,
    steps: usize,
) -> Result<Record, StepError> {
    sim.mode = Mode::Inverse;
    let mut rec = Record::default();
    for _ in 0..steps {
        let t = sim.state.time;
        (sim.targets, sim.target_velocities) = traj.sample(t);
        sim.target_time = t;
        sim.advance(sim.integrator.params.h)?;
        rec.push(sim, traj.sample(sim.state.time).0);
    }
    Ok(rec)
}

/// Anything that gives target positions (m) and velocities (m/s) at a time (s).
pub trait Targets {
    fn sample(&self, t: f64) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>);
}

impl Targets for Trajectory {
    fn sample(&self, t: f64) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        (self.position(t), self.velocity(t))
    }
}

impl Targets for crate::model::tongue::KnotTrajectory {
    fn sample(&self, t: f64) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        crate::model::tongue::KnotTrajectory::sample(self, t)
    }
}

/// Runs forward with one activation vector per step (e.g. a recorded run).
pub fn run_forward(
    sim: &mut Simulation,
    activations: &[Vec<f64>],
    traj: Option<&Trajectory>,
) -> Result<Record, StepError> {
    sim.mode = Mode::Forward;
    let mut rec = Record::default();
    for a in activations {
        sim.excitation.clone_from(a);
        sim.advance(sim.integrator.params.h)?;
        let target = traj.map_or_else(|| sim.markers(), |t| t.position(sim.state.time));
        rec.push(sim, target);
    }
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectory_velocity_is_the_time_derivative_of_its_position() {
        // documented: v_i(t) = d_i s'(t/T) / T, zero velocity at both ends,
        // held after T; checked for durations other than 1 s
        let start = vec![Vector3::new(0.1, -0.2, 0.3), Vector3::zeros()];
        let end = [Vector3::new(0.4, 0.2, 0.3), Vector3::new(-0.05, 0.0, 0.02)];
        for duration in [0.25, 3.0] {
            let traj = Trajectory::to_pose(start.clone(), &end, duration);
            let h = 1e-6 * duration;
            for k in 1..10 {
                let t = duration * k as f64 / 10.0;
                let (xp, xm) = (traj.position(t + h), traj.position(t - h));
                for ((v, p), m) in traj.velocity(t).iter().zip(&xp).zip(&xm) {
                    let fd = (p - m) / (2.0 * h);
                    assert!(
                        (v - fd).norm() <= 1e-7 * fd.norm().max(1e-3),
                        "T = {duration}, t = {t}: {v} vs {fd}"
                    );
                }
            }
            for t in [-1.0, 0.0, duration, 2.0 * duration] {
                assert!(traj.velocity(t).iter().all(|v| v.norm() == 0.0), "t = {t}");
            }
            let held = traj.position(2.0 * duration);
            for (x, e) in held.iter().zip(&end) {
                assert!((x - e).norm() < 1e-15);
            }
        }
    }

    #[test]
    fn max_marker_difference_is_the_largest_distance_over_steps_and_points() {
        let p = |x: f64| Vector3::new(x, 0.0, 0.0);
        let a = Record {
            marker: vec![vec![p(0.0), p(1.0)], vec![p(2.0), p(3.0)]],
            ..Record::default()
        };
        let b = Record {
            marker: vec![vec![p(0.0), p(1.5)], vec![p(2.25), p(3.0)]],
            ..Record::default()
        };
        assert_eq!(a.max_marker_difference(&b), 0.5);
        assert_eq!(b.max_marker_difference(&a), 0.5);
        assert_eq!(a.max_marker_difference(&a), 0.0);
    }
}
