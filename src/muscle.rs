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
    use crate::model::{tentacle, ExciterMode};

    /// The columns of Λ ([`exciter_column`], at unit activation) are the
    /// forces −∂E_j/∂x of E_j = Σ_f F_max,f l_f over exciter j's fibres
    /// (a fibre of constant tension T stores T·l), by central differences
    /// on a deformed tentacle; and the fibre tangent block
    /// ([`stiffness_block`]) is −∂f/∂x of one fibre's force T n.
    #[test]
    fn fibre_force_and_stiffness_match_finite_differences() {
        let model = Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap();
        // a smooth non-rigid deformation (up to a few mm)
        let q: Vec<Vector3<f64>> = model
            .rest
            .iter()
            .map(|x| x + Vector3::new(x.y * x.z, 0.05 * x.x, -0.8 * x.x * x.y))
            .collect();
        let directions: Vec<_> = model
            .fibres
            .iter()
            .map(|f| direction(&q, f.nodes))
            .collect();
        let energy = |q: &[Vector3<f64>], j: usize| -> f64 {
            model.exciters[j]
                .fibres
                .iter()
                .map(|&f| model.fibres[f].max_force * direction(q, model.fibres[f].nodes).1)
                .sum()
        };
        let eps = 1e-7;
        for j in 0..model.n_exciters() {
            let mut column = vec![Vector3::zeros(); q.len()];
            for (node, f) in exciter_column(&model, &directions, j) {
                column[node] += f;
            }
            let scale = column.iter().map(|f| f.amax()).fold(0.0, f64::max);
            assert!(scale > 0.0, "exciter {j} has no force");
            let mut nodes: Vec<usize> = model.exciters[j]
                .fibres
                .iter()
                .flat_map(|&f| model.fibres[f].nodes)
                .collect();
            nodes.sort_unstable();
            nodes.dedup();
            for &node in &nodes {
                for c in 0..3 {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[node][c] += eps;
                    qm[node][c] -= eps;
                    let fd = -(energy(&qp, j) - energy(&qm, j)) / (2.0 * eps);
                    assert!(
                        (fd - column[node][c]).abs() <= 1e-6 * scale,
                        "exciter {j}, node {node}, component {c}: {} against {fd}",
                        column[node][c]
                    );
                }
            }
        }
        // the tangent block of one fibre of tension t
        let q = vec![Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.5, 0.4, -0.1)];
        let t = 0.7;
        let (n, l) = direction(&q, [0, 1]);
        let b = stiffness_block(&n, l, t);
        for node in 0..2 {
            for c in 0..3 {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[node][c] += 1e-6;
                qm[node][c] -= 1e-6;
                // −∂f_0/∂x column, f_0 = T n at the perturbed positions
                let (np, _) = direction(&qp, [0, 1]);
                let (nm, _) = direction(&qm, [0, 1]);
                let dk0 = -(np * t - nm * t) / 2e-6;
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

    /// A fibre that two exciters drive (custom FMUs may overlap their
    /// exciters) has the sum of their activations, the activation its
    /// force Σ_j a_j Λ_j has; the shipped models drive each fibre once,
    /// so a maximum instead went unnoticed (mutation audit).
    #[test]
    fn a_fibre_of_two_exciters_has_the_sum_of_their_activations() {
        let mut file = tentacle::tentacle();
        let shared = file.exciters[0].clone();
        file.exciters.push(crate::model::file::ExciterSpec {
            name: "again".into(),
            ..shared
        });
        let model = Model::build(&file, ExciterMode::File).unwrap();
        let j = model.n_exciters() - 1;
        let mut a = vec![0.0; model.n_exciters()];
        (a[0], a[j]) = (0.25, 0.5);
        let alpha = fibre_activations(&model, &a);
        for &f in &model.exciters[0].fibres {
            assert_eq!(alpha[f], 0.75, "fibre {f}");
        }
    }
}
