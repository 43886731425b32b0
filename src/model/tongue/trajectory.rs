//! Target trajectories given at knots (`upbend_final.txt`), with cubic
//! interpolation.
//!
//! File format (an ArtiSynth numeric probe file):
//!
//! ```text
//! start stop scale            e.g. `0 1.0 1.0` (s, s, dimensionless)
//! Cubic N explicit            interpolation, values per knot (3 × points), explicit knot times
//! t  x1 y1 z1 … xP yP zP      one line per knot: time (s, from `start`), positions (m, × scale)
//! ```
//!
//! **Interpolation** — a piecewise cubic Hermite curve through the knots
//! (t_k, p_k). On [t_k, t_{k+1}] with h = t_{k+1} − t_k, s = (t − t_k)/h:
//!
//! ```text
//! p(t) = (2s³ − 3s² + 1) p_k + (s³ − 2s² + s) h m_k + (−2s³ + 3s²) p_{k+1} + (s³ − s²) h m_{k+1}
//! v(t) = [(6s² − 6s)(p_k − p_{k+1})]/h + (3s² − 4s + 1) m_k + (3s² − 2s) m_{k+1}
//! ```
//!
//! with the knot tangents m_k (m/s) of [`Cubic`]: at an interior knot
//! m_k = (p_{k+1} − p_{k−1})/(t_{k+1} − t_{k−1}) (Catmull-Rom); at the end
//! knots either the one-sided difference (the default,
//! [`Cubic::CatmullRom`], what the published toolkit's `Cubic` probes do —
//! ArtiSynth `NumericList`) or zero ([`Cubic::RestToRest`]). Up to the
//! first knot the curve holds p_0, from the last p_N, with zero velocity:
//! [`KnotTrajectory::sample`] at t_0 itself gives the hold's zero
//! velocity, not the start tangent, so a controller step from t_0 chases
//! p_0 and the tangent enters from the next step on.
//!
//! For `upbend_final.txt` (knots 0, 0.5, 1 s; p_2 = p_0) the middle tangent
//! is zero, so the arc peaks at 0.5 s with zero velocity; with the default
//! the tip starts and ends with velocity ±(p_1 − p_0)/0.5 s, with
//! [`Cubic::RestToRest`] it starts and ends at rest.

#![forbid(unsafe_code)]

use nalgebra::Vector3;

/// The end tangents of the cubic (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Cubic {
    /// One-sided differences at the end knots (the published toolkit).
    #[default]
    CatmullRom,
    /// Zero velocity at the first and the last knot.
    RestToRest,
}

/// Positions of a set of points at knots, interpolated by a cubic.
#[derive(Clone, Debug, PartialEq)]
pub struct KnotTrajectory {
    /// Knot times, s, strictly increasing.
    pub times: Vec<f64>,
    /// `knots[k][i]`: position of point i at knot k, m.
    pub knots: Vec<Vec<Vector3<f64>>>,
    pub cubic: Cubic,
}

impl KnotTrajectory {
    /// Parses a probe file (see the module docs).
    pub fn parse(text: &str) -> Result<KnotTrajectory, String> {
        let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
        let nums = |line: &str| -> Result<Vec<f64>, String> {
            line.split_whitespace()
                .map(|t| {
                    t.parse::<f64>()
                        .map_err(|_| format!("trajectory: cannot parse {t:?}"))
                })
                .collect()
        };
        let head = nums(lines.next().ok_or("trajectory: empty file")?)?;
        let [start, _stop, scale] = head[..] else {
            return Err("trajectory: the first line must be `start stop scale`".into());
        };
        let kind: Vec<&str> = lines
            .next()
            .ok_or("trajectory: no interpolation line")?
            .split_whitespace()
            .collect();
        if kind.len() != 3 || kind[0] != "Cubic" || kind[2] != "explicit" {
            return Err(format!(
                "trajectory: expected `Cubic N explicit`, got {:?}",
                kind.join(" ")
            ));
        }
        let n: usize = kind[1]
            .parse()
            .map_err(|_| format!("trajectory: bad vector size {:?}", kind[1]))?;
        if n == 0 || !n.is_multiple_of(3) {
            return Err(format!("trajectory: vector size {n} is not 3 × points"));
        }
        let (mut times, mut knots) = (Vec::new(), Vec::new());
        for line in lines {
            let v = nums(line)?;
            if v.len() != n + 1 {
                return Err(format!(
                    "trajectory: a knot line has {} values, expected {}",
                    v.len(),
                    n + 1
                ));
            }
            let t = start + v[0];
            if times.last().is_some_and(|&last| t <= last) || !t.is_finite() {
                return Err(format!("trajectory: knot times must increase (got {t} s)"));
            }
            times.push(t);
            knots.push(
                v[1..]
                    .chunks(3)
                    .map(|c| Vector3::new(c[0], c[1], c[2]) * scale)
                    .collect(),
            );
        }
        if times.len() < 2 {
            return Err("trajectory: at least two knots are needed".into());
        }
        Ok(KnotTrajectory {
            times,
            knots,
            cubic: Cubic::default(),
        })
    }

    /// The same knots with other end tangents.
    pub fn with_cubic(mut self, cubic: Cubic) -> KnotTrajectory {
        self.cubic = cubic;
        self
    }

    /// Number of points.
    pub fn n_points(&self) -> usize {
        self.knots[0].len()
    }

    /// Last knot time minus first, s.
    pub fn duration(&self) -> f64 {
        self.times[self.times.len() - 1] - self.times[0]
    }

    /// The knot tangents m_k of point i, m/s.
    fn tangent(&self, k: usize, i: usize) -> Vector3<f64> {
        let (t, p) = (&self.times, &self.knots);
        let last = t.len() - 1;
        if k > 0 && k < last {
            return (p[k + 1][i] - p[k - 1][i]) / (t[k + 1] - t[k - 1]);
        }
        match self.cubic {
            Cubic::RestToRest => Vector3::zeros(),
            Cubic::CatmullRom if k == 0 => (p[1][i] - p[0][i]) / (t[1] - t[0]),
            Cubic::CatmullRom => (p[last][i] - p[last - 1][i]) / (t[last] - t[last - 1]),
        }
    }

    /// (positions m, velocities m/s) of all points at time t (s).
    pub fn sample(&self, t: f64) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let n = self.n_points();
        let last = self.times.len() - 1;
        if t <= self.times[0] || t >= self.times[last] || !t.is_finite() {
            let k = if t >= self.times[last] { last } else { 0 };
            return (self.knots[k].clone(), vec![Vector3::zeros(); n]);
        }
        let k = self.times.partition_point(|&tk| tk <= t) - 1;
        let h = self.times[k + 1] - self.times[k];
        let s = (t - self.times[k]) / h;
        let (s2, s3) = (s * s, s * s * s);
        let (h00, h10, h01, h11) = (
            2.0 * s3 - 3.0 * s2 + 1.0,
            s3 - 2.0 * s2 + s,
            -2.0 * s3 + 3.0 * s2,
            s3 - s2,
        );
        let (d00, d10, d11) = (
            6.0 * s2 - 6.0 * s,
            3.0 * s2 - 4.0 * s + 1.0,
            3.0 * s2 - 2.0 * s,
        );
        (0..n)
            .map(|i| {
                let (p0, p1) = (self.knots[k][i], self.knots[k + 1][i]);
                let (m0, m1) = (self.tangent(k, i), self.tangent(k + 1, i));
                let p = p0 * h00 + m0 * (h10 * h) + p1 * h01 + m1 * (h11 * h);
                let v = (p0 - p1) * (d00 / h) + m0 * d10 + m1 * d11;
                (p, v)
            })
            .unzip()
    }

    /// Positions at time t, m.
    pub fn position(&self, t: f64) -> Vec<Vector3<f64>> {
        self.sample(t).0
    }

    /// Velocities at time t, m/s.
    pub fn velocity(&self, t: f64) -> Vec<Vector3<f64>> {
        self.sample(t).1
    }

    /// The mean displacement of the points from the first knot, at each knot, m.
    pub fn mean_displacement(&self) -> Vec<Vector3<f64>> {
        let n = self.n_points() as f64;
        self.knots
            .iter()
            .map(|pk| {
                pk.iter()
                    .zip(&self.knots[0])
                    .map(|(p, p0)| p - p0)
                    .sum::<Vector3<f64>>()
                    / n
            })
            .collect()
    }

    /// A trajectory of other points (starting at `start`, m) that each move
    /// by this trajectory's mean displacement: the same knots and cubic, so
    /// every new point follows the mean of the interpolated arcs.
    pub fn translated_to(&self, start: &[Vector3<f64>]) -> KnotTrajectory {
        let knots = self
            .mean_displacement()
            .iter()
            .map(|d| start.iter().map(|x| x + d).collect())
            .collect();
        KnotTrajectory {
            times: self.times.clone(),
            knots,
            cubic: self.cubic,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn three_knots(cubic: Cubic) -> KnotTrajectory {
        KnotTrajectory::parse("0 1.0 1.0\nCubic 3 explicit\n0.0 0 0 0\n0.5 1 2 0\n1.0 0 0 0\n")
            .unwrap()
            .with_cubic(cubic)
    }

    #[test]
    fn passes_through_the_knots_and_velocity_is_the_derivative() {
        for cubic in [Cubic::CatmullRom, Cubic::RestToRest] {
            let tr = three_knots(cubic);
            for (k, &t) in tr.times.iter().enumerate() {
                assert!((tr.position(t)[0] - tr.knots[k][0]).norm() < 1e-15);
            }
            assert!(
                tr.velocity(0.5)[0].norm() < 1e-15,
                "the middle tangent is zero"
            );
            for &t in &[0.1, 0.3, 0.49, 0.51, 0.77, 0.95] {
                let eps = 1e-6;
                let fd = (tr.position(t + eps)[0] - tr.position(t - eps)[0]) / (2.0 * eps);
                assert!((fd - tr.velocity(t)[0]).norm() < 1e-6, "{cubic:?} t = {t}");
            }
            assert_eq!(tr.position(-1.0)[0], tr.knots[0][0]);
            assert_eq!(tr.velocity(2.0)[0], Vector3::zeros());
        }
    }

    #[test]
    fn end_tangents() {
        let v0 = three_knots(Cubic::CatmullRom).velocity(1e-9)[0];
        assert!(
            (v0 - Vector3::new(2.0, 4.0, 0.0)).norm() < 1e-6,
            "(p1 − p0)/0.5 s, got {v0:?}"
        );
        assert!(three_knots(Cubic::RestToRest).velocity(1e-9)[0].norm() < 1e-6);
    }
}
