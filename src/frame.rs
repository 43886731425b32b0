//! Rigid frames that carry attached nodes: their pose, its rate, and the
//! wrench the tissue exerts on them.
//!
//! A frame (a bone: the jaw, the hyoid, a tentacle's base) has an origin
//! `o` (m) fixed in the model file; its pose is the position `p` of that
//! origin (m) and a rotation vector `θ` (rad), `R = exp([θ]×)` (Rodrigues).
//! An attached node with rest position `X` sits at
//!
//! ```text
//!   x = p + R (X − o)                  (m)
//! ```
//!
//! so the rest pose is `p = o`, `θ = 0`. Within a communication step a pose
//! moves linearly in (p, θ) with its rate (m/s, rad/s).
//!
//! The wrench is the force `F` (N) the tissue exerts **on the frame** and its
//! moment `M` (N·m) about the frame's current origin `p`, world axes.

#![forbid(unsafe_code)]

use crate::model::Frame;
use nalgebra::{Matrix3, Vector3};

/// Pose of a frame (or, as a rate, its time derivative).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// m (rate: m/s), the position of the frame's origin
    pub position: Vector3<f64>,
    /// rad (rate: rad/s), rotation vector
    pub rotation: Vector3<f64>,
}

impl Pose {
    /// The rest pose of a frame: its origin, no rotation.
    pub fn rest(frame: &Frame) -> Pose {
        Pose {
            position: frame.origin,
            rotation: Vector3::zeros(),
        }
    }

    /// `R = exp([θ]×)`; the series near θ = 0 keeps it exact to round-off.
    pub fn matrix(&self) -> Matrix3<f64> {
        let t = self.rotation;
        let a2 = t.norm_squared();
        let (s, c) = if a2 < 1e-8 {
            // sin a / a and (1 − cos a)/a² to O(a⁶)
            (
                1.0 - a2 / 6.0 + a2 * a2 / 120.0,
                0.5 - a2 / 24.0 + a2 * a2 / 720.0,
            )
        } else {
            let a = a2.sqrt();
            (a.sin() / a, (1.0 - a.cos()) / a2)
        };
        let k = t.cross_matrix();
        Matrix3::identity() + k * s + k * k * c
    }

    /// The world position of a point with rest position `rest` of a frame
    /// whose origin at rest is `origin`.
    pub fn place(&self, origin: &Vector3<f64>, rest: &Vector3<f64>) -> Vector3<f64> {
        self.placer(*origin)(rest)
    }

    /// [`Pose::place`] for many points: the rotation is computed once.
    pub fn placer(&self, origin: Vector3<f64>) -> impl Fn(&Vector3<f64>) -> Vector3<f64> {
        let (p, r) = (self.position, self.matrix());
        move |rest| p + r * (rest - origin)
    }

    /// `self + rate · dt`.
    pub fn advanced(&self, rate: &Pose, dt: f64) -> Pose {
        Pose {
            position: self.position + rate.position * dt,
            rotation: self.rotation + rate.rotation * dt,
        }
    }

    /// The six numbers (p, θ).
    pub fn to_array(&self) -> [f64; 6] {
        let (p, r) = (self.position, self.rotation);
        [p.x, p.y, p.z, r.x, r.y, r.z]
    }

    pub fn from_array(v: [f64; 6]) -> Pose {
        Pose {
            position: Vector3::new(v[0], v[1], v[2]),
            rotation: Vector3::new(v[3], v[4], v[5]),
        }
    }

    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}

/// Force (N) and moment (N·m, about the frame origin, world axes) that the
/// tissue exerts on a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub force: Vector3<f64>,
    pub moment: Vector3<f64>,
}

impl Wrench {
    /// The moment about another point `c` of the same wrench, whose moment
    /// is about `p`.
    pub fn moment_about(&self, p: &Vector3<f64>, c: &Vector3<f64>) -> Vector3<f64> {
        self.moment + (p - c).cross(&self.force)
    }

    /// The six numbers (force, moment).
    pub fn to_array(&self) -> [f64; 6] {
        let (f, m) = (self.force, self.moment);
        [f.x, f.y, f.z, m.x, m.y, m.z]
    }

    pub fn from_array(v: [f64; 6]) -> Wrench {
        Wrench {
            force: Vector3::new(v[0], v[1], v[2]),
            moment: Vector3::new(v[3], v[4], v[5]),
        }
    }

    pub fn scaled(&self, s: f64) -> Wrench {
        Wrench {
            force: self.force * s,
            moment: self.moment * s,
        }
    }
}

impl std::ops::AddAssign for Wrench {
    fn add_assign(&mut self, o: Wrench) {
        self.force += o.force;
        self.moment += o.moment;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rodrigues_is_a_rotation_and_matches_the_axis_angle() {
        for theta in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1e-6, -2e-6, 3e-7),
            Vector3::new(0.0, 0.3, 0.0),
            Vector3::new(0.5, -1.0, 2.0),
        ] {
            let r = Pose {
                position: Vector3::zeros(),
                rotation: theta,
            }
            .matrix();
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-15);
            assert!((r.determinant() - 1.0).abs() < 1e-15);
            // the axis is fixed, a perpendicular vector turns by |θ|
            assert!((r * theta - theta).norm() < 1e-15);
            let a = theta.norm();
            if a > 0.0 {
                let perp = theta.cross(&Vector3::new(1.0, 0.3, -0.2)).normalize();
                assert!(((r * perp).dot(&perp) - a.cos()).abs() < 1e-14);
            }
        }
        // about y by 0.3 rad: x → (cos, 0, −sin)
        let r = Pose {
            position: Vector3::zeros(),
            rotation: Vector3::new(0.0, 0.3, 0.0),
        }
        .matrix();
        let x = r * Vector3::x();
        assert!((x - Vector3::new(0.3f64.cos(), 0.0, -(0.3f64.sin()))).norm() < 1e-15);
    }

    #[test]
    fn moment_transfer() {
        let w = Wrench {
            force: Vector3::new(0.0, 0.0, -1.0),
            moment: Vector3::zeros(),
        };
        // a downward force at p = (1, 0, 0), seen from the origin: −y moment
        let m = w.moment_about(&Vector3::x(), &Vector3::zeros());
        assert!((m - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-15);
    }

    /// The small-angle series serves only where it is exact to round-off:
    /// just above its threshold and well below it, R matches the closed
    /// form sin/cos evaluated directly.
    #[test]
    fn the_small_angle_series_is_exact_where_it_is_used() {
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        for a in [1e-6, 9e-5, 1.01e-4, 3e-3, 0.03, 0.09] {
            let theta = axis * a;
            let r = Pose {
                position: Vector3::zeros(),
                rotation: theta,
            }
            .matrix();
            let k = theta.cross_matrix();
            let closed =
                Matrix3::identity() + k * (a.sin() / a) + k * k * ((1.0 - a.cos()) / (a * a));
            // the closed form's (1 − cos a)/a² loses digits at small a;
            // its weight k² is of order a²
            assert!(
                (r - closed).norm() < 1e-15,
                "|θ| = {a}: {:e}",
                (r - closed).norm()
            );
        }
    }
}
