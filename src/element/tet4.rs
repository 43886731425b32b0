//! Linear 4-node tetrahedron.
//!
//! `N_0 = 1 − ξ₁ − ξ₂ − ξ₃`, `N_1 = ξ₁`, `N_2 = ξ₂`, `N_3 = ξ₃` on the unit
//! simplex. Node `a ≥ 1` sits at the unit vector `e_a`, so the rest volume
//! `det(x1 − x0, x2 − x0, x3 − x0) / 6` is positive when those edges are
//! right-handed. The gradients are constant, and one point at the centroid
//! with weight 1/6 integrates `W(F)` exactly.

use nalgebra::Vector3;

/// Natural coordinates of the 4 nodes.
pub const NODES: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// `N_a(ξ)` into `out[..4]`.
#[inline]
pub fn shape(xi: [f64; 3], out: &mut [f64]) {
    out[0] = 1.0 - xi[0] - xi[1] - xi[2];
    out[1] = xi[0];
    out[2] = xi[1];
    out[3] = xi[2];
}

/// `∂N_a/∂ξ` (constant) into `out[..4]`.
#[inline]
pub fn shape_grad(out: &mut [Vector3<f64>]) {
    out[0] = Vector3::new(-1.0, -1.0, -1.0);
    out[1] = Vector3::x();
    out[2] = Vector3::y();
    out[3] = Vector3::z();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::ElementKind;

    #[test]
    fn kronecker_delta_partition_of_unity_and_gradient() {
        for (b, xb) in NODES.iter().enumerate() {
            let n = ElementKind::Tet4.shape(*xb);
            for (a, na) in n.iter().enumerate() {
                assert_eq!(*na, if a == b { 1.0 } else { 0.0 });
            }
        }
        let xi = [0.2, 0.3, 0.1];
        let n = ElementKind::Tet4.shape(xi);
        assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        let g = ElementKind::Tet4.shape_grad_natural(xi);
        for d in 0..3 {
            let mut p = xi;
            p[d] += 0.5;
            let np = ElementKind::Tet4.shape(p);
            for a in 0..4 {
                // linear: the difference quotient is exact
                assert!(((np[a] - n[a]) / 0.5 - g[a][d]).abs() < 1e-14);
            }
        }
    }
}
