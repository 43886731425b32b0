//! Element energy, internal force and stiffness.
//!
//! ```text
//! W_e = Σ_q w_q W(F_q)                                         (J)
//! f_a = −∂W_e/∂x_a = −Σ_q w_q P_q ∇N_a                         (N)
//! K[(a,i),(b,k)] = ∂²W_e/∂x_ai∂x_bk
//!                = Σ_q w_q Σ_jl T_q[(i+3j),(k+3l)] ∇N_a,j ∇N_b,l   (N/m)
//! ```
//!
//! with `∇N_a = ∂N_a/∂X` and `T = ∂P/∂F`. Per point the contraction is done
//! in two stages (`H_b = T · ∇N_b` over `l`, then over `j`), on the stack;
//! only the upper blocks `b ≥ a` are computed and mirrored, so `K` is
//! exactly symmetric.

use super::{deformation_gradient, QuadPoint, MAX_NODES};
use crate::material::{vec_index, Material};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// Adds the internal forces `f_a = −∂W_e/∂x_a` (N) to `force` and, if given,
/// the stiffness `∂²W_e/∂x∂x` (N/m, `3n × 3n`, dof `3 * local_node +
/// component`) to `stiffness`; returns the element energy `W_e` (J).
///
/// Panics if `x`, `force`, the quadrature points and `stiffness` disagree
/// on the node count.
pub fn internal_force<M: Material + ?Sized>(
    qps: &[QuadPoint],
    x: &[Vector3<f64>],
    material: &M,
    force: &mut [Vector3<f64>],
    mut stiffness: Option<&mut DMatrix<f64>>,
) -> f64 {
    let n = x.len();
    assert!(n <= MAX_NODES, "internal_force: {n} nodes > {MAX_NODES}");
    assert_eq!(force.len(), n, "internal_force: force length");
    if let Some(k) = stiffness.as_deref() {
        assert_eq!(k.shape(), (3 * n, 3 * n), "internal_force: stiffness shape");
    }
    let mut energy = 0.0;
    for qp in qps {
        assert_eq!(
            qp.grad.len(),
            n,
            "internal_force: quadrature point node count"
        );
        let f = deformation_gradient(qp, x);
        let w = qp.weight;
        let Some(k) = stiffness.as_deref_mut() else {
            let (psi, p) = material.energy_and_stress(&f);
            energy += w * psi;
            add_force(force, &qp.grad, &p, w);
            continue;
        };
        let (psi, p, t) = material.energy_stress_tangent(&f);
        energy += w * psi;
        add_force(force, &qp.grad, &p, w);
        // h[b][p][k] = Σ_l T[(p, k + 3l)] ∇N_b,l
        let mut h = [[[0.0; 3]; 9]; MAX_NODES];
        for (hb, gb) in h.iter_mut().zip(&qp.grad) {
            for (pp, row) in hb.iter_mut().enumerate() {
                for (kk, v) in row.iter_mut().enumerate() {
                    *v = (0..3).map(|l| t[(pp, vec_index(kk, l))] * gb[l]).sum();
                }
            }
        }
        for a in 0..n {
            let ga = &qp.grad[a];
            for (b, hb) in h.iter().enumerate().take(n).skip(a) {
                let mut block = Matrix3::zeros();
                for i in 0..3 {
                    for kk in 0..3 {
                        block[(i, kk)] =
                            w * (0..3).map(|j| ga[j] * hb[vec_index(i, j)][kk]).sum::<f64>();
                    }
                }
                if a == b {
                    block = 0.5 * (block + block.transpose());
                }
                let mut kab = k.fixed_view_mut::<3, 3>(3 * a, 3 * b);
                kab += block;
                if a != b {
                    let mut kba = k.fixed_view_mut::<3, 3>(3 * b, 3 * a);
                    kba += block.transpose();
                }
            }
        }
    }
    energy
}

#[inline]
fn add_force(force: &mut [Vector3<f64>], grad: &[Vector3<f64>], p: &Matrix3<f64>, w: f64) {
    let wp = w * p;
    for (fa, ga) in force.iter_mut().zip(grad) {
        *fa -= wp * ga;
    }
}

#[cfg(test)]
mod tests;
