//! Quadrature rules and the rest-state quadrature points of an element.
//!
//! Hex8: 2×2×2 Gauss–Legendre, points `ξ = ±1/√3` per axis, weights 1
//! (point `q` is the one nearest node `q`). It integrates polynomials of
//! degree ≤ 3 per axis exactly, so the volume `Σ w det F` of a trilinear hex
//! is exact. Tet4: the centroid `(1/4, 1/4, 1/4)` with weight 1/6 (the
//! reference volume).
//!
//! At each point the rest Jacobian `J0 = Σ_a X_a ⊗ ∂N_a/∂ξ` gives
//! `∂N_a/∂X = J0^(−T) ∂N_a/∂ξ` (1/m) and the weight `w = w_Gauss det J0`
//! (m^3). An element is rejected as [`GeometryError::Degenerate`] when
//! `|Σ w| <= DEGENERATE_RELATIVE_VOLUME · d³` with `d` the diagonal of its
//! bounding box (m), and as [`GeometryError::Inverted`] when any
//! `det J0 <= 0`.

use super::{ElementKind, GeometryError, QuadPoint, MAX_NODES};
use nalgebra::{Matrix3, Vector3};

/// Relative volume (dimensionless, × bounding-box diagonal³) below which an
/// element counts as degenerate.
pub const DEGENERATE_RELATIVE_VOLUME: f64 = 1e-9;

const G: f64 = 0.577_350_269_189_625_8; // 1/√3

/// 2×2×2 Gauss points of the hexahedron, in node order.
pub(super) const HEX8_GAUSS_2X2X2: [([f64; 3], f64); 8] = [
    ([-G, -G, -G], 1.0),
    ([G, -G, -G], 1.0),
    ([G, G, -G], 1.0),
    ([-G, G, -G], 1.0),
    ([-G, -G, G], 1.0),
    ([G, -G, G], 1.0),
    ([G, G, G], 1.0),
    ([-G, G, G], 1.0),
];

/// One-point centroid rule of the tetrahedron.
pub(super) const TET4_CENTROID: [([f64; 3], f64); 1] = [([0.25, 0.25, 0.25], 1.0 / 6.0)];

/// The rest Jacobian `J0 = ∂X/∂ξ = Σ_a X_a ⊗ ∂N_a/∂ξ`.
pub(super) fn rest_jacobian(rest: &[Vector3<f64>], dn: &[Vector3<f64>]) -> Matrix3<f64> {
    let mut j0 = Matrix3::zeros();
    for (xa, ga) in rest.iter().zip(dn) {
        j0 += xa * ga.transpose();
    }
    j0
}

/// The quadrature points of an element at rest (see the module docs).
pub fn rest_quadrature(
    kind: ElementKind,
    rest: &[Vector3<f64>],
) -> Result<Vec<QuadPoint>, GeometryError> {
    let n = kind.n_nodes();
    if rest.len() != n {
        return Err(GeometryError::WrongNodeCount {
            kind,
            expected: n,
            got: rest.len(),
        });
    }
    let rule = kind.quadrature_rule();
    let mut dn = [Vector3::zeros(); MAX_NODES];
    let mut qps = Vec::with_capacity(rule.len());
    let mut first_bad: Option<(usize, f64)> = None;
    let mut total = 0.0;
    for (q, &(xi, w)) in rule.iter().enumerate() {
        kind.shape_grad_natural_into(xi, &mut dn);
        let j0 = rest_jacobian(rest, &dn[..n]);
        let det = j0.determinant();
        total += w * det;
        let positive = det > 0.0; // false for NaN too
        if !positive && first_bad.is_none() {
            first_bad = Some((q, det));
        }
        let j0_inv_t = j0.try_inverse().unwrap_or(Matrix3::zeros()).transpose();
        qps.push(QuadPoint {
            weight: w * det,
            shape: kind.shape(xi),
            grad: dn[..n].iter().map(|g| j0_inv_t * g).collect(),
        });
    }
    let (mut lo, mut hi) = (rest[0], rest[0]);
    for x in rest {
        lo = lo.inf(x);
        hi = hi.sup(x);
    }
    let diag = (hi - lo).norm();
    let big_enough = total.abs() > DEGENERATE_RELATIVE_VOLUME * diag.powi(3); // false for NaN
    if !big_enough {
        return Err(GeometryError::Degenerate { volume: total });
    }
    if let Some((point, det)) = first_bad {
        return Err(GeometryError::Inverted { point, det });
    }
    Ok(qps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::testing::{distorted_hex, distorted_tet, unit_cube};
    use crate::material::testing::Rng;

    #[test]
    fn unit_cube_weights_sum_to_one() {
        let qps = rest_quadrature(ElementKind::Hex8, &unit_cube()).unwrap();
        assert_eq!(qps.len(), 8);
        for qp in &qps {
            assert!((qp.weight - 0.125).abs() < 1e-15);
        }
    }

    #[test]
    fn gradients_reproduce_linear_fields() {
        // Σ_a ∂N_a/∂X = 0 and Σ_a X_a ⊗ ∂N_a/∂X = I, Σ_a N_a = 1.
        let mut rng = Rng::new(31);
        for (kind, rest) in [
            (ElementKind::Hex8, distorted_hex(&mut rng, 0.2)),
            (ElementKind::Tet4, distorted_tet(&mut rng, 0.2)),
        ] {
            for qp in rest_quadrature(kind, &rest).unwrap() {
                let sum: Vector3<f64> = qp.grad.iter().sum();
                assert!(sum.norm() < 1e-13);
                let f = crate::element::deformation_gradient(&qp, &rest);
                assert!((f - Matrix3::identity()).norm() < 1e-13);
                assert!((qp.shape.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn inverted_hex_is_rejected() {
        // Mirrored node order: the whole element is inside out.
        let mut rest = unit_cube();
        rest.swap(1, 3);
        rest.swap(5, 7);
        match rest_quadrature(ElementKind::Hex8, &rest) {
            Err(GeometryError::Inverted { point: 0, det }) => assert!(det < 0.0),
            other => panic!("expected Inverted at point 0, got {other:?}"),
        }
        // One corner pushed through the opposite face: locally inverted.
        let mut rest = unit_cube();
        rest[6] = Vector3::new(-0.9, -0.9, -0.9);
        assert!(matches!(
            rest_quadrature(ElementKind::Hex8, &rest),
            Err(GeometryError::Inverted { .. })
        ));
    }

    #[test]
    fn flat_elements_are_degenerate() {
        let mut rest = unit_cube();
        for x in &mut rest[4..] {
            x.z = 0.0;
        }
        assert!(matches!(
            rest_quadrature(ElementKind::Hex8, &rest),
            Err(GeometryError::Degenerate { .. })
        ));
        let tet = [
            Vector3::zeros(),
            Vector3::x(),
            Vector3::y(),
            Vector3::new(0.3, 0.3, 0.0),
        ];
        assert!(matches!(
            rest_quadrature(ElementKind::Tet4, &tet),
            Err(GeometryError::Degenerate { .. })
        ));
        let all_same = [Vector3::new(1.0, 2.0, 3.0); 4];
        assert!(matches!(
            rest_quadrature(ElementKind::Tet4, &all_same),
            Err(GeometryError::Degenerate { .. })
        ));
    }

    #[test]
    fn tet_orientation_and_node_count() {
        let tet = [Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
        let qps = rest_quadrature(ElementKind::Tet4, &tet).unwrap();
        assert!((qps[0].weight - 1.0 / 6.0).abs() < 1e-15);
        let swapped = [tet[0], tet[2], tet[1], tet[3]];
        assert!(matches!(
            rest_quadrature(ElementKind::Tet4, &swapped),
            Err(GeometryError::Inverted { point: 0, .. })
        ));
        let err = rest_quadrature(ElementKind::Hex8, &tet).unwrap_err();
        assert_eq!(
            err,
            GeometryError::WrongNodeCount {
                kind: ElementKind::Hex8,
                expected: 8,
                got: 4
            }
        );
        assert!(err.to_string().contains("needs 8 nodes"));
    }

    #[test]
    fn degeneracy_is_judged_relative_to_the_element_size_at_every_scale() {
        // |Σ w| against DEGENERATE_RELATIVE_VOLUME · d³: a slab of the unit
        // cube of height t (relative volume ≈ t / 2^1.5) is judged the same
        // whatever the length unit, from 0.1 mm to 10 km
        let slab = |t: f64, s: f64| -> Vec<Vector3<f64>> {
            unit_cube()
                .into_iter()
                .map(|x| Vector3::new(x.x, x.y, x.z * t) * s)
                .collect()
        };
        for s in [1e-4, 1.0, 1e4] {
            assert!(
                rest_quadrature(ElementKind::Hex8, &slab(1e-6, s)).is_ok(),
                "thin slab at scale {s}"
            );
            assert!(
                matches!(
                    rest_quadrature(ElementKind::Hex8, &slab(1e-11, s)),
                    Err(GeometryError::Degenerate { .. })
                ),
                "flat slab at scale {s}"
            );
        }
    }
}
