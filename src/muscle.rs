//! Point-to-point muscle fibres.
//!
//! A fibre between nodes 0 and 1 with current length l = |x₁ − x₀| and unit
//! direction n = (x₁ − x₀)/l carries the tension T = α·Fmax (N), α the sum of
//! the activations of the exciters that drive it: the "constant" fibre of
//! the published models, linear in the activation and independent of length.
//! Its potential is W = T·l, so the nodal forces are
//!
//! ```text
//!   f₀ = +T n,   f₁ = −T n            (the fibre pulls its ends together)
//! ```
//!
//! and its tangent stiffness (K = ∂²W/∂x², the direction change only) is
//!
//! ```text
//!   K = [ B −B ; −B B ],   B = (T/l)(I − n nᵀ)   (N/m)
//! ```
//!
//! A passive dashpot of coefficient c (N·s/m) adds f₁ = −c (n·(v₁ − v₀)) n,
//! i.e. the damping block c n nᵀ in the same pattern.
//!
//! The activation-to-force map f_a = Λ(q)·a is linear: column j of Λ is the
//! nodal force of exciter j at unit activation ([`exciter_column`]).

#![forbid(unsafe_code)]

use crate::model::Model;
use nalgebra::{Matrix3, Vector3};

/// Unit direction from node 0 to node 1 and the current length (m).
pub fn direction(q: &[Vector3<f64>], nodes: [usize; 2]) -> (Vector3<f64>, f64) {
    let d = q[nodes[1]] - q[nodes[0]];
    let l = d.norm();
    (d / l, l)
}

/// The block B = (T/l)(I − n nᵀ) of a fibre of tension T (N).
pub fn stiffness_block(n: &Vector3<f64>, l: f64, tension: f64) -> Matrix3<f64> {
    (Matrix3::identity() - n * n.transpose()) * (tension / l)
}

/// Per-fibre activation α_f = Σ_{exciters j driving f} a_j.
pub fn fibre_activations(model: &Model, a: &[f64]) -> Vec<f64> {
    model
        .fibre_exciters
        .iter()
        .map(|ex| ex.iter().map(|&j| a[j]).sum())
        .collect()
}

/// Column j of Λ: the (node, force at unit activation) pairs of exciter
/// j's fibres (N), two per fibre, given every fibre's [`direction`].
pub fn exciter_column<'a>(
    model: &'a Model,
    directions: &'a [(Vector3<f64>, f64)],
    j: usize,
) -> impl Iterator<Item = (usize, Vector3<f64>)> + 'a {
    model.exciters[j].fibres.iter().flat_map(move |&f| {
        let fib = &model.fibres[f];
        let (n, _) = directions[f];
        [
            (fib.nodes[0], n * fib.max_force),
            (fib.nodes[1], -n * fib.max_force),
        ]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn energy(q: &[Vector3<f64>], t: f64) -> f64 {
        t * (q[1] - q[0]).norm()
    }

    #[test]
    fn fibre_force_and_stiffness_match_finite_differences() {
        let q = vec![Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.5, 0.4, -0.1)];
        let t = 0.7;
        let (n, l) = direction(&q, [0, 1]);
        let f = [n * t, -n * t];
        let b = stiffness_block(&n, l, t);
        let eps = 1e-6;
        for node in 0..2 {
            for c in 0..3 {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[node][c] += eps;
                qm[node][c] -= eps;
                let fd = -(energy(&qp, t) - energy(&qm, t)) / (2.0 * eps);
                assert!((fd - f[node][c]).abs() < 1e-8 * t, "force {node} {c}");
                // -∂f/∂x column: f at perturbed positions
                let (np, _) = direction(&qp, [0, 1]);
                let (nm, _) = direction(&qm, [0, 1]);
                let dk0 = -(np * t - nm * t) / (2.0 * eps);
                let sign = if node == 0 { 1.0 } else { -1.0 };
                for r in 0..3 {
                    let k = sign * b[(r, c)];
                    assert!(
                        (dk0[r] - k).abs() <= 1e-6 * b.norm(),
                        "stiffness {node} {c} {r}"
                    );
                }
            }
        }
    }
}
