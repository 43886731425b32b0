//! Test geometries shared by the element tests.

use super::hex8;
use crate::material::testing::Rng;
use nalgebra::{Matrix3, Vector3};

/// The unit cube `[0, 1]³` in Hex8 node order.
pub fn unit_cube() -> Vec<Vector3<f64>> {
    hex8::NODES
        .iter()
        .map(|n| Vector3::new(0.5 * (n[0] + 1.0), 0.5 * (n[1] + 1.0), 0.5 * (n[2] + 1.0)))
        .collect()
}

/// A unit cube with every node moved by up to `amp` (m) per component.
pub fn distorted_hex(rng: &mut Rng, amp: f64) -> Vec<Vector3<f64>> {
    unit_cube()
        .into_iter()
        .map(|x| x + rng.vector(amp))
        .collect()
}

/// The unit right tetrahedron with every node moved by up to `amp` (m).
pub fn distorted_tet(rng: &mut Rng, amp: f64) -> Vec<Vector3<f64>> {
    [Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()]
        .into_iter()
        .map(|x| x + rng.vector(amp))
        .collect()
}

/// `x = A X + c` for every node.
pub fn affine(rest: &[Vector3<f64>], a: &Matrix3<f64>, c: &Vector3<f64>) -> Vec<Vector3<f64>> {
    rest.iter().map(|x| a * x + c).collect()
}

/// A large deformation: random stretch with a large rotation, a
/// translation and a non-affine nodal perturbation of up to `amp` (m).
pub fn deformed(rng: &mut Rng, rest: &[Vector3<f64>], amp: f64) -> Vec<Vector3<f64>> {
    let a = rng.deformation(0.7, 1.4);
    let c = rng.vector(2.0);
    affine(rest, &a, &c)
        .into_iter()
        .map(|x| x + rng.vector(amp))
        .collect()
}
