//! Post-stabilisation of the volume constraints: after a step, the
//! positions are projected back onto g(q) = V(q) − V₀ = 0.
//!
//! The linearised constraint of the step leaves a second-order volume error.
//! Each projection iteration is a Gauss–Newton step with the lumped mass as
//! metric:
//!
//! ```text
//!   S λ = −g(q),   S = G₀ M⁻¹ G₀ᵀ   (m⁶/kg, one row per element)
//!   q ← q + M⁻¹ G₀ᵀ λ               (only free nodes move)
//! ```
//!
//! with g at the current positions and G₀ = ∂g/∂q at the positions the
//! projection starts from (a chord iteration: G changes by the size of the
//! correction, ~1e-4 relative, so each iteration still gains about four
//! orders). S is sparse (elements that share a free node), symmetric
//! positive definite, with a pattern fixed per model: its symbolic
//! Cholesky analysis (the supernodal LLᵀ of [`crate::kkt`], S stored in the
//! AMD order so a factorisation never permutes it: measured on the tongue,
//! projection 1.28 → 1.17 ms per step) is done once, its numeric one once
//! per projection, and
//! later iterations evaluate the volumes only (measured on the tongue: a
//! second factorisation would cost 0.76 ms per step; the gradients of the
//! later iterations cost about 0.1 ms). It stops when every element's
//! relative volume error is below the tolerance or after the iteration
//! limit. Velocities are not changed.

#![forbid(unsafe_code)]

use crate::element;
use crate::kkt::factor::{stored_position, Factor};
use crate::model::Model;
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::MatMut;
use nalgebra::Vector3;

/// Relative element volume error below which no projection is done: 1e-8,
/// four orders below the 1e-4 conservation target.
pub const TOLERANCE: f64 = 1e-8;
/// Largest number of projection iterations per step; with quadratic
/// convergence two suffice at h = 10 ms, the rest is a safeguard.
pub const MAX_ITERATIONS: usize = 4;

/// One coupling term of S: element pair (e, f) through local nodes (a, b)
/// of a shared free node with inverse mass w.
struct Coupling {
    position: usize,
    e: u32,
    a: u8,
    f: u32,
    b: u8,
    inv_mass: f64,
}

/// The fixed pattern of S and its factorisation (the supernodal LLᵀ of
/// [`crate::kkt`], S stored as its lower triangle in the AMD order).
pub struct VolumeProjection {
    pattern: SymbolicSparseColMat<usize>,
    factor: Factor,
    /// the AMD order: new index → element
    perm: Vec<usize>,
    couplings: Vec<Coupling>,
    values: Vec<f64>,
    /// per element, ∂V/∂x of its nodes at the projection's start
    grads: Vec<[Vector3<f64>; element::MAX_NODES]>,
}

impl VolumeProjection {
    pub fn new(model: &Model) -> Result<VolumeProjection, String> {
        let n_e = model.elements.len();
        let mut incident: Vec<Vec<(u32, u8)>> = vec![Vec::new(); model.rest.len()];
        for (e, el) in model.elements.iter().enumerate() {
            for (a, &n) in el.nodes.iter().enumerate() {
                if model.dof_base[n].is_some() {
                    incident[n].push((e as u32, a as u8));
                }
            }
        }
        let mut pairs: Vec<Pair<usize, usize>> =
            (0..n_e).map(|e| Pair { row: e, col: e }).collect();
        for inc in &incident {
            for &(e, _) in inc {
                for &(f, _) in inc {
                    if e <= f {
                        pairs.push(Pair {
                            row: e as usize,
                            col: f as usize,
                        });
                    }
                }
            }
        }
        let analysis =
            Factor::analyse(n_e, &pairs).map_err(|e| format!("projection analysis: {e}"))?;
        let position = |e: usize, f: usize| {
            stored_position(&analysis.pattern, &analysis.perm_inv, e, f).expect("entry in pattern")
        };
        let mut couplings = Vec::new();
        for (n, inc) in incident.iter().enumerate() {
            for &(e, a) in inc {
                for &(f, b) in inc {
                    if e <= f {
                        let p = position(e as usize, f as usize);
                        couplings.push(Coupling {
                            position: p,
                            e,
                            a,
                            f,
                            b,
                            inv_mass: 1.0 / model.mass[n],
                        });
                    }
                }
            }
        }
        Ok(VolumeProjection {
            values: vec![0.0; analysis.pattern.row_idx().len()],
            grads: vec![[Vector3::zeros(); element::MAX_NODES]; n_e],
            pattern: analysis.pattern,
            factor: analysis.factor,
            perm: analysis.perm,
            couplings,
        })
    }

    /// Projects q onto the volume constraints; returns the largest relative
    /// element volume error left.
    pub fn project(&mut self, model: &Model, q: &mut [Vector3<f64>]) -> f64 {
        let mut grads = std::mem::take(&mut self.grads);
        let worst = self.iterate(model, q, &mut grads);
        self.grads = grads;
        worst
    }

    fn iterate(
        &mut self,
        model: &Model,
        q: &mut [Vector3<f64>],
        grads: &mut [[Vector3<f64>; element::MAX_NODES]],
    ) -> f64 {
        let n_e = model.elements.len();
        let mut g = vec![0.0; n_e];
        for iteration in 0..=MAX_ITERATIONS {
            let mut worst: f64 = 0.0;
            for (e, el) in model.elements.iter().enumerate() {
                let nn = el.nodes.len();
                let mut x = [Vector3::zeros(); element::MAX_NODES];
                for (xa, &n) in x.iter_mut().zip(&el.nodes) {
                    *xa = q[n];
                }
                let x = &x[..nn];
                let v = if iteration == 0 {
                    element::exact_volume_and_gradient(
                        el.kind,
                        &el.quadrature,
                        x,
                        &mut grads[e][..nn],
                    )
                } else {
                    element::exact_volume(el.kind, &el.quadrature, x)
                };
                g[e] = v - el.rest_volume;
                worst = worst.max((g[e] / el.rest_volume).abs());
            }
            if worst <= TOLERANCE || iteration == MAX_ITERATIONS || !worst.is_finite() {
                return worst;
            }
            if iteration == 0 {
                self.values.iter_mut().for_each(|v| *v = 0.0);
                for c in &self.couplings {
                    self.values[c.position] += c.inv_mass
                        * grads[c.e as usize][c.a as usize].dot(&grads[c.f as usize][c.b as usize]);
                }
                if self.factorise().is_err() {
                    return worst;
                }
            }
            let mut lambda: Vec<f64> = g.iter().map(|v| -v).collect();
            if self.solve(&mut lambda).is_err() {
                return worst;
            }
            for (e, el) in model.elements.iter().enumerate() {
                for (a, &n) in el.nodes.iter().enumerate() {
                    if model.dof_base[n].is_some() {
                        q[n] += grads[e][a] * (lambda[e] / model.mass[n]);
                    }
                }
            }
        }
        unreachable!("the loop returns on its last iteration")
    }

    fn factorise(&mut self) -> Result<(), ()> {
        let scale = self
            .values
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE);
        let matrix = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        self.factor
            .factorise(matrix, 1e-12 * scale, 1e-14 * scale)
            .map_err(|_| ())
    }

    /// Solves with the factor of the last [`Self::factorise`] (one value
    /// per element).
    fn solve(&mut self, rhs: &mut [f64]) -> Result<(), ()> {
        let mut x: Vec<f64> = self.perm.iter().map(|&e| rhs[e]).collect();
        let n = x.len();
        self.factor
            .solve(MatMut::from_column_major_slice_mut(&mut x, n, 1), None);
        for (&e, v) in self.perm.iter().zip(&x) {
            rhs[e] = *v;
        }
        if rhs.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{tentacle, ExciterMode};

    /// From a 0.2% stretch of the free nodes (a volume error of that size,
    /// far beyond one step's drift), the chord iterations reach the
    /// tolerance; attached nodes do not move.
    #[test]
    fn projection_restores_the_volumes_moving_free_nodes_only() {
        let model = Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap();
        let mut projection = VolumeProjection::new(&model).unwrap();
        let mut q = model.rest.clone();
        for (n, x) in q.iter_mut().enumerate() {
            if model.dof_base[n].is_some() {
                x.x *= 1.002;
                x.z += 1e-4 * (60.0 * x.x).sin();
            }
        }
        let before = crate::state::State {
            q: q.clone(),
            ..crate::state::State::rest(&model)
        }
        .max_volume_error(&model);
        let worst = projection.project(&model, &mut q);
        println!("projection: volume error {before:.2e} -> {worst:.2e}");
        assert!(
            before > 1e-3 && worst <= TOLERANCE,
            "{before:e} -> {worst:e}"
        );
        for (n, x) in q.iter().enumerate() {
            if model.dof_base[n].is_none() {
                assert_eq!(*x, model.rest[n]);
            }
        }
    }
}
