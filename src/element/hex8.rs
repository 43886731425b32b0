//! Trilinear 8-node hexahedron.
//!
//! `N_a(ξ) = (1 + ξ₁ ξ₁ᵃ)(1 + ξ₂ ξ₂ᵃ)(1 + ξ₃ ξ₃ᵃ) / 8` on `ξ ∈ [−1, 1]³`, with
//! the node natural coordinates `ξᵃ` in the standard (ANSYS/VTK) order:
//! nodes 0-3 the bottom face `ξ₃ = −1` counter-clockwise seen from `+ξ₃`,
//! `(−1,−1,−1), (1,−1,−1), (1,1,−1), (−1,1,−1)`, then nodes 4-7 the same at
//! `ξ₃ = +1`. With this order a right-handed rest geometry has `det J0 > 0`.

use nalgebra::Vector3;

/// Natural coordinates of the 8 nodes.
pub const NODES: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// `N_a(ξ)` into `out[..8]`.
#[inline]
pub fn shape(xi: [f64; 3], out: &mut [f64]) {
    for (o, n) in out[..8].iter_mut().zip(&NODES) {
        *o = 0.125 * (1.0 + xi[0] * n[0]) * (1.0 + xi[1] * n[1]) * (1.0 + xi[2] * n[2]);
    }
}

/// `∂N_a/∂ξ` into `out[..8]`.
#[inline]
pub fn shape_grad(xi: [f64; 3], out: &mut [Vector3<f64>]) {
    for (o, n) in out[..8].iter_mut().zip(&NODES) {
        let (a, b, c) = (1.0 + xi[0] * n[0], 1.0 + xi[1] * n[1], 1.0 + xi[2] * n[2]);
        *o = 0.125 * Vector3::new(n[0] * b * c, a * n[1] * c, a * b * n[2]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::ElementKind;
    use crate::material::testing::Rng;

    #[test]
    fn kronecker_delta_at_nodes() {
        for (b, xb) in NODES.iter().enumerate() {
            let n = ElementKind::Hex8.shape(*xb);
            for (a, na) in n.iter().enumerate() {
                assert_eq!(*na, if a == b { 1.0 } else { 0.0 });
            }
        }
    }

    #[test]
    fn partition_of_unity_and_gradient_by_finite_differences() {
        let mut rng = Rng::new(21);
        let h = 1e-6;
        for _ in 0..20 {
            let xi = [
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ];
            let n = ElementKind::Hex8.shape(xi);
            assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            let g = ElementKind::Hex8.shape_grad_natural(xi);
            assert!(g.iter().sum::<Vector3<f64>>().norm() < 1e-14);
            for d in 0..3 {
                let (mut p, mut m) = (xi, xi);
                p[d] += h;
                m[d] -= h;
                let (np, nm) = (ElementKind::Hex8.shape(p), ElementKind::Hex8.shape(m));
                for a in 0..8 {
                    assert!(((np[a] - nm[a]) / (2.0 * h) - g[a][d]).abs() < 1e-9);
                }
            }
        }
    }
}
