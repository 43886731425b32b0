//! Current element volume and its gradient.
//!
//! `V(x) = Σ_q w_q det F_q` (m^3). Since `w det F = w_Gauss det(∂x/∂ξ)`, and
//! `det(∂x/∂ξ)` of a trilinear hex has degree ≤ 2 per natural axis, the
//! 2×2×2 rule makes this the exact volume of the (generally non-planar
//! faced) trilinear hex; for the tet it is exact too.
//!
//! `∂V/∂x_a = Σ_q w_q cof(F_q) ∂N_a/∂X` (m^2), from `∂ det F/∂F = cof F`.
//!
//! **Closed form for the hex** ([`exact_volume`]): writing the trilinear
//! map as `x(ξ) = c + ξ₁e₁ + ξ₂e₂ + ξ₃e₃ + ξ₂ξ₃h₁ + ξ₁ξ₃h₂ + ξ₁ξ₂h₃ +
//! ξ₁ξ₂ξ₃h₄` (each vector `(1/8) Σ_a ±x_a`, the signs of the node's natural
//! coordinates), `∫ det(∂x/∂ξ) dξ` over `[−1, 1]³` keeps only the products
//! whose monomials are even in every `ξ_i`:
//!
//! ```text
//!   V = 8 [e₁, e₂, e₃] + (8/3) ( [e₂, h₁, h₃] − [e₁, h₂, h₃] − [e₃, h₁, h₂] )
//! ```
//!
//! ([a, b, c] = a·(b × c)): four triple products instead of eight 3×3
//! determinants of deformation gradients, the same value to round-off (the
//! projection evaluates volumes several times per step).

use super::{deformation_gradient, hex8, ElementKind, QuadPoint};
use crate::material::cofactor;
use nalgebra::Vector3;

/// Current volume `Σ_q w_q det F_q`, m^3.
pub fn volume(qps: &[QuadPoint], x: &[Vector3<f64>]) -> f64 {
    qps.iter()
        .map(|qp| qp.weight * deformation_gradient(qp, x).determinant())
        .sum()
}

/// The smallest `det F` over the quadrature points (1 at rest, ≤ 0 where
/// the element is inverted; NaN if any is).
pub fn min_det_f(qps: &[QuadPoint], x: &[Vector3<f64>]) -> f64 {
    qps.iter()
        .map(|qp| deformation_gradient(qp, x).determinant())
        .fold(
            f64::INFINITY,
            |m, j| if m.is_nan() || j >= m { m } else { j },
        )
}

/// The element's current volume, m³: the closed form for the hex (module
/// doc), else [`volume`].
pub fn exact_volume(kind: ElementKind, qps: &[QuadPoint], x: &[Vector3<f64>]) -> f64 {
    match kind {
        ElementKind::Hex8 => hex_volume(&hex_vectors(x)),
        _ => volume(qps, x),
    }
}

/// [`exact_volume`] and `∂V/∂x_a` (m², into `grad`, overwritten), the
/// hex's from the derivatives of its closed form, else
/// [`volume_and_gradient`].
pub fn exact_volume_and_gradient(
    kind: ElementKind,
    qps: &[QuadPoint],
    x: &[Vector3<f64>],
    grad: &mut [Vector3<f64>],
) -> f64 {
    if kind != ElementKind::Hex8 {
        return volume_and_gradient(qps, x, grad);
    }
    assert_eq!(grad.len(), 8, "exact_volume_and_gradient: grad length");
    let v = hex_vectors(x);
    let [e1, e2, e3, h1, h2, h3] = v;
    let t = 8.0 / 3.0;
    // ∂V/∂(e₁, e₂, e₃, h₁, h₂, h₃)
    let d = [
        e2.cross(&e3) * 8.0 - h2.cross(&h3) * t,
        e3.cross(&e1) * 8.0 + h1.cross(&h3) * t,
        e1.cross(&e2) * 8.0 - h1.cross(&h2) * t,
        (h3.cross(&e2) - h2.cross(&e3)) * t,
        (e1.cross(&h3) - e3.cross(&h1)) * t,
        (e2.cross(&h1) - e1.cross(&h2)) * t,
    ];
    for (g, n) in grad.iter_mut().zip(&hex8::NODES) {
        let sign = hex_signs(n);
        *g = d.iter().zip(sign).map(|(dk, s)| dk * (0.125 * s)).sum();
    }
    hex_volume(&v)
}

/// The closed form of the module doc from (e₁, e₂, e₃, h₁, h₂, h₃), m³.
fn hex_volume([e1, e2, e3, h1, h2, h3]: &[Vector3<f64>; 6]) -> f64 {
    8.0 * e1.dot(&e2.cross(e3))
        + (8.0 / 3.0) * (e2.dot(&h1.cross(h3)) - e1.dot(&h2.cross(h3)) - e3.dot(&h1.cross(h2)))
}

/// The signs of (e₁, e₂, e₃, h₁, h₂, h₃) for a node at natural
/// coordinates `n` (module doc).
fn hex_signs(n: &[f64; 3]) -> [f64; 6] {
    [n[0], n[1], n[2], n[1] * n[2], n[0] * n[2], n[0] * n[1]]
}

/// (e₁, e₂, e₃, h₁, h₂, h₃) of a hex's current nodes (module doc), m.
fn hex_vectors(x: &[Vector3<f64>]) -> [Vector3<f64>; 6] {
    assert_eq!(x.len(), 8, "a hex has 8 nodes");
    let mut v = [Vector3::zeros(); 6];
    for (xa, n) in x.iter().zip(&hex8::NODES) {
        for (vk, s) in v.iter_mut().zip(hex_signs(n)) {
            *vk += xa * (0.125 * s);
        }
    }
    v
}

/// `∂V/∂x_a` (m^2) written into `grad` (overwritten, length = node count).
/// [`volume`] and [`volume_gradient`] (written into `grad`) from one pass
/// over the points: V (m³).
pub fn volume_and_gradient(
    qps: &[QuadPoint],
    x: &[Vector3<f64>],
    grad: &mut [Vector3<f64>],
) -> f64 {
    assert_eq!(grad.len(), x.len(), "volume_and_gradient: grad length");
    grad.fill(Vector3::zeros());
    let mut v = 0.0;
    for qp in qps {
        let f = deformation_gradient(qp, x);
        v += qp.weight * f.determinant();
        let c = qp.weight * cofactor(&f);
        for (g, ga) in grad.iter_mut().zip(&qp.grad) {
            *g += c * ga;
        }
    }
    v
}

pub fn volume_gradient(qps: &[QuadPoint], x: &[Vector3<f64>], grad: &mut [Vector3<f64>]) {
    assert_eq!(grad.len(), x.len(), "volume_gradient: grad length");
    grad.fill(Vector3::zeros());
    for qp in qps {
        let c = qp.weight * cofactor(&deformation_gradient(qp, x));
        for (g, ga) in grad.iter_mut().zip(&qp.grad) {
            *g += c * ga;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::testing::{affine, deformed, distorted_hex, distorted_tet, unit_cube};
    use crate::element::{rest_quadrature, ElementKind};
    use crate::material::testing::Rng;
    use nalgebra::Matrix3;

    #[test]
    fn unit_cube_volume_is_one() {
        let rest = unit_cube();
        let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
        assert!((volume(&qps, &rest) - 1.0).abs() < 1e-15);
        let tet = [Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
        let qps = rest_quadrature(ElementKind::Tet4, &tet).unwrap();
        assert!((volume(&qps, &tet) - 1.0 / 6.0).abs() < 1e-15);
    }

    #[test]
    fn affine_map_scales_volume_by_det() {
        let mut rng = Rng::new(41);
        let rest = distorted_hex(&mut rng, 0.2);
        let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
        let v0 = volume(&qps, &rest);
        let a = rng.deformation(0.5, 1.5);
        let x = affine(&rest, &a, &rng.vector(3.0));
        assert!((volume(&qps, &x) - a.determinant() * v0).abs() < 1e-13 * v0);
    }

    /// 1 at rest, det A under an affine map, the folded corner's value
    /// when one node is pushed through the opposite face, NaN kept.
    #[test]
    fn min_det_f_finds_the_most_compressed_point() {
        let rest = unit_cube();
        let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
        assert!((min_det_f(&qps, &rest) - 1.0).abs() < 1e-15);
        let a = Matrix3::new(1.2, 0.1, 0.0, 0.0, 0.5, 0.0, 0.0, 0.2, 1.1);
        let x = affine(&rest, &a, &Vector3::zeros());
        assert!((min_det_f(&qps, &x) - a.determinant()).abs() < 1e-14);
        let mut folded = rest.clone();
        folded[6].z = -1.0; // the (1, 1, 1) corner through the bottom face
        let point = |q: &QuadPoint| deformation_gradient(q, &folded).determinant();
        let lowest = qps.iter().map(point).fold(f64::INFINITY, f64::min);
        assert!(lowest < 0.0);
        assert_eq!(min_det_f(&qps, &folded), lowest);
        folded[0].x = f64::NAN;
        assert!(min_det_f(&qps, &folded).is_nan());
    }

    #[test]
    fn hex_volume_is_exact_against_three_point_gauss() {
        // Independent integration of det(∂x/∂ξ) with the 3×3×3 rule.
        let mut rng = Rng::new(42);
        let rest = distorted_hex(&mut rng, 0.2);
        let x = deformed(&mut rng, &rest, 0.15);
        let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
        let (pts, wts) = (
            [-(0.6f64.sqrt()), 0.0, 0.6f64.sqrt()],
            [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0],
        );
        let mut v3 = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                for k in 0..3 {
                    let dn = ElementKind::Hex8.shape_grad_natural([pts[i], pts[j], pts[k]]);
                    let mut jac = Matrix3::zeros();
                    for (xa, ga) in x.iter().zip(&dn) {
                        jac += xa * ga.transpose();
                    }
                    v3 += wts[i] * wts[j] * wts[k] * jac.determinant();
                }
            }
        }
        let v2 = volume(&qps, &x);
        assert!((v2 - v3).abs() < 1e-13 * v3.abs(), "{v2} vs {v3}");
    }

    #[test]
    fn closed_form_hex_volume_and_gradient_match_the_quadrature() {
        let mut rng = Rng::new(44);
        for _ in 0..20 {
            let rest = distorted_hex(&mut rng, 0.2);
            let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
            let x = deformed(&mut rng, &rest, 0.2);
            let v = volume(&qps, &x);
            assert!((exact_volume(ElementKind::Hex8, &qps, &x) - v).abs() <= 1e-14 * v);
            let mut g = vec![Vector3::zeros(); 8];
            let mut g_exact = vec![Vector3::zeros(); 8];
            volume_gradient(&qps, &x, &mut g);
            let ve = exact_volume_and_gradient(ElementKind::Hex8, &qps, &x, &mut g_exact);
            assert!((ve - v).abs() <= 1e-14 * v);
            let scale = g.iter().map(|ga| ga.amax()).fold(0.0, f64::max);
            for (a, b) in g.iter().zip(&g_exact) {
                assert!((a - b).amax() <= 1e-14 * scale, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn volume_gradient_matches_finite_differences() {
        let mut rng = Rng::new(43);
        for (kind, rest) in [
            (ElementKind::Hex8, distorted_hex(&mut rng, 0.2)),
            (ElementKind::Tet4, distorted_tet(&mut rng, 0.2)),
        ] {
            let qps = rest_quadrature(kind, &rest).unwrap();
            let x = deformed(&mut rng, &rest, 0.1);
            let mut grad = vec![Vector3::zeros(); x.len()];
            volume_gradient(&qps, &x, &mut grad);
            let h = 1e-6;
            let mut err: f64 = 0.0;
            let mut norm: f64 = 0.0;
            for a in 0..x.len() {
                for i in 0..3 {
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[a][i] += h;
                    xm[a][i] -= h;
                    let fd = (volume(&qps, &xp) - volume(&qps, &xm)) / (2.0 * h);
                    err = err.max((fd - grad[a][i]).abs());
                    norm = norm.max(grad[a][i].abs());
                }
            }
            assert!(err <= 1e-7 * norm, "{kind:?}: {err:e} vs {norm:e}");
            // translation invariance
            assert!(grad.iter().sum::<Vector3<f64>>().norm() < 1e-12 * norm);
            // the one-pass form agrees bit for bit
            let mut fused = vec![Vector3::zeros(); x.len()];
            let v = volume_and_gradient(&qps, &x, &mut fused);
            assert_eq!(fused, grad);
            assert!((v - volume(&qps, &x)).abs() <= 1e-15 * v.abs());
        }
    }

    #[test]
    fn min_det_f_is_nan_when_any_point_is_nan_wherever_it_comes() {
        // documented: NaN if any point's det F is; a NaN point followed by
        // finite ones must not be replaced by them
        let rest = unit_cube();
        let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
        for q in 0..qps.len() {
            let mut poisoned = qps.clone();
            poisoned[q].grad[0].x = f64::NAN;
            assert!(min_det_f(&poisoned, &rest).is_nan(), "NaN at point {q}");
        }
    }
}
