//! Natural coordinates of a point in a rest element (inverse isoparametric
//! map), used to embed target points with shape-function weights.
//!
//! Newton on `r(ξ) = Σ_a N_a(ξ) X_a − p` (m) with `∂r/∂ξ = J0(ξ)`, started at
//! the element centre; it stops when the step is below [`NEWTON_STEP_TOL`]
//! (natural units). Exact in one step for the tet.

use super::quadrature::rest_jacobian;
use super::{ElementKind, MAX_NODES};
use nalgebra::Vector3;

/// Newton stops when `‖Δξ‖∞` is below this (natural units).
pub const NEWTON_STEP_TOL: f64 = 1e-13;
/// Newton iterations before giving up.
pub const NEWTON_MAX_ITER: usize = 50;
/// Iterates farther than this from the centre (natural units) diverge.
const DIVERGED: f64 = 1e3;

/// Natural coordinates `ξ` of `p` in the element with rest nodes `rest`,
/// or `None` if the node count is wrong, Newton does not converge, or `ξ`
/// lies outside the reference element by more than `tol` (natural units;
/// see [`ElementKind::contains_natural`]).
pub fn natural_coordinates(
    kind: ElementKind,
    rest: &[Vector3<f64>],
    p: &Vector3<f64>,
    tol: f64,
) -> Option<[f64; 3]> {
    let n = kind.n_nodes();
    if rest.len() != n {
        return None;
    }
    let mut xi = kind.natural_center();
    let mut shape = [0.0; MAX_NODES];
    let mut dn = [Vector3::zeros(); MAX_NODES];
    for _ in 0..NEWTON_MAX_ITER {
        kind.shape_into(xi, &mut shape);
        kind.shape_grad_natural_into(xi, &mut dn);
        let mut r = -p;
        for (xa, na) in rest.iter().zip(&shape[..n]) {
            r += xa * *na;
        }
        let step = rest_jacobian(rest, &dn[..n]).lu().solve(&r)?;
        for (c, d) in xi.iter_mut().zip(step.iter()) {
            *c -= d;
        }
        if !xi.iter().all(|c| c.abs() < DIVERGED) {
            return None;
        }
        if step.amax() < NEWTON_STEP_TOL {
            return kind.contains_natural(xi, tol).then_some(xi);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::testing::{distorted_hex, distorted_tet};
    use crate::material::testing::Rng;

    fn map(kind: ElementKind, rest: &[Vector3<f64>], xi: [f64; 3]) -> Vector3<f64> {
        let n = kind.shape(xi);
        rest.iter().zip(&n).map(|(x, w)| x * *w).sum()
    }

    #[test]
    fn round_trip_inside_distorted_elements() {
        let mut rng = Rng::new(51);
        for _ in 0..20 {
            let hex = distorted_hex(&mut rng, 0.2);
            let xi = [
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ];
            let got = natural_coordinates(
                ElementKind::Hex8,
                &hex,
                &map(ElementKind::Hex8, &hex, xi),
                1e-9,
            )
            .expect("inside point");
            for d in 0..3 {
                assert!((got[d] - xi[d]).abs() < 1e-10, "{got:?} vs {xi:?}");
            }
            let tet = distorted_tet(&mut rng, 0.2);
            let (a, b) = (rng.uniform(), rng.uniform());
            let xi = [a * 0.5, b * 0.5 * (1.0 - a), 0.25 * (1.0 - a) * (1.0 - b)];
            let got = natural_coordinates(
                ElementKind::Tet4,
                &tet,
                &map(ElementKind::Tet4, &tet, xi),
                1e-9,
            )
            .expect("inside point");
            for d in 0..3 {
                assert!((got[d] - xi[d]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn outside_points_are_rejected_unless_within_tolerance() {
        let mut rng = Rng::new(52);
        let hex = distorted_hex(&mut rng, 0.1);
        let p = map(ElementKind::Hex8, &hex, [1.05, 0.0, 0.3]);
        assert_eq!(natural_coordinates(ElementKind::Hex8, &hex, &p, 1e-3), None);
        let got = natural_coordinates(ElementKind::Hex8, &hex, &p, 0.1).unwrap();
        assert!((got[0] - 1.05).abs() < 1e-10);
        let tet = distorted_tet(&mut rng, 0.1);
        let p = map(ElementKind::Tet4, &tet, [0.5, 0.4, 0.2]);
        assert_eq!(natural_coordinates(ElementKind::Tet4, &tet, &p, 1e-6), None);
        assert!(natural_coordinates(ElementKind::Tet4, &tet, &p, 0.2).is_some());
        assert_eq!(natural_coordinates(ElementKind::Tet4, &hex, &p, 1.0), None);
    }
}
