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
//!
//! **Reusing S.** One factorised S serves up to [`S_REUSE`] projections:
//! a later one takes G₀ at its own start but keeps S from where it was
//! assembled (the [`ProjectionBasis`] of the state, so that a restored
//! state reassembles the same S and replays bit-identically). S changes
//! by about twice G's relative change over those steps, so each
//! iteration gains fewer orders (measured on the tongue /r/, median
//! largest error per iteration: 6e-4 → 4e-8 with a fresh S, 6e-4 → 9e-6
//! → 2e-7 → 9e-9 with a reused one); with the earlier tolerance of 1e-8,
//! 1.98 iterations per projection with a fresh S every step, about 3
//! with S reused, and the projection 1.12–1.19 → 0.56–0.86 ms per step. A
//! projection that does not reach the tolerance with a reused S goes on
//! with a fresh one (on the /r/, in its fastest motion: S then serves one
//! to three projections instead of four).

#![forbid(unsafe_code)]

use crate::element;
use crate::kkt::factor::{stored_position, Factor};
use crate::model::Model;
use crate::state::ProjectionBasis;
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::MatMut;
use nalgebra::Vector3;

/// Relative element volume error below which no projection is done (and
/// at which it stops): 1e-6, two orders below the 1e-4 conservation
/// target. Every projection measures g against the rest volumes, so the
/// errors left do not add up over steps. Measured on the tongue /r/ (100
/// steps) against the earlier 1e-8: 218 instead of 348 volume passes with
/// the reused S, 180 instead of 312 with a fresh step matrix, the
/// projection about 0.3 ms per step cheaper (0.93–1.02 → 0.65–0.67 ms
/// with `matrix_reuse` = 4, on a slow spell).
pub const TOLERANCE: f64 = 1e-6;
/// Largest number of projection iterations per step (per S); at h = 10
/// ms a fresh S needs one or two, a reused one two or three, the rest is
/// a safeguard.
pub const MAX_ITERATIONS: usize = 4;
/// Projections one assembled and factorised S serves: 4 (measured on the
/// tongue, module doc; more makes the reused S's iterations too slow to
/// gain, fewer factorises more often).
pub const S_REUSE: u32 = 4;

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
    /// the positions the factorised S was assembled at
    factored_at: Option<Vec<Vector3<f64>>>,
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
            factored_at: None,
        })
    }

    /// Projects q onto the volume constraints with the S of `basis` while
    /// it may serve (else, or if that does not converge, a fresh S at q,
    /// which becomes the basis); returns the largest relative element
    /// volume error left.
    pub fn project(
        &mut self,
        model: &Model,
        q: &mut [Vector3<f64>],
        basis: &mut Option<ProjectionBasis>,
    ) -> f64 {
        let reusable = basis.as_ref().filter(|b| b.age < S_REUSE);
        let reused = reusable.is_some_and(|b| self.factorise_at(model, &b.q).is_ok());
        let mut grads = std::mem::take(&mut self.grads);
        let (mut worst, solved) = self.iterate(model, q, &mut grads, reused);
        let mut fresh = solved && !reused;
        if reused && worst > TOLERANCE && worst.is_finite() {
            (worst, fresh) = self.iterate(model, q, &mut grads, false);
        }
        if fresh {
            // (None if that factorisation failed)
            *basis = self
                .factored_at
                .clone()
                .map(|q| ProjectionBasis { q, age: 1 });
        } else if let Some(b) = basis.as_mut().filter(|_| reused && solved) {
            b.age += 1;
        }
        self.grads = grads;
        worst
    }

    /// Makes the factor S at `at` (nothing if it is already).
    fn factorise_at(&mut self, model: &Model, at: &[Vector3<f64>]) -> Result<(), ()> {
        if self.factored_at.as_deref() == Some(at) {
            return Ok(());
        }
        let mut grads = std::mem::take(&mut self.grads);
        for (e, el) in model.elements.iter().enumerate() {
            let nn = el.nodes.len();
            let x: Vec<Vector3<f64>> = el.nodes.iter().map(|&n| at[n]).collect();
            element::exact_volume_and_gradient(el.kind, &el.quadrature, &x, &mut grads[e][..nn]);
        }
        let result = self.assemble_and_factorise(&grads, at);
        self.grads = grads;
        result
    }

    /// S = G M⁻¹ Gᵀ from the gradients `grads` (taken at `at`), factorised.
    fn assemble_and_factorise(
        &mut self,
        grads: &[[Vector3<f64>; element::MAX_NODES]],
        at: &[Vector3<f64>],
    ) -> Result<(), ()> {
        self.factored_at = None;
        self.values.iter_mut().for_each(|v| *v = 0.0);
        for c in &self.couplings {
            self.values[c.position] += c.inv_mass
                * grads[c.e as usize][c.a as usize].dot(&grads[c.f as usize][c.b as usize]);
        }
        self.factorise()?;
        self.factored_at = Some(at.to_vec());
        Ok(())
    }

    /// Chord iterations from q, with G₀ at q and the factorised S
    /// (`reuse`) or a fresh one at q; returns the largest relative volume
    /// error left and whether S was needed (q was not within the tolerance).
    fn iterate(
        &mut self,
        model: &Model,
        q: &mut [Vector3<f64>],
        grads: &mut [[Vector3<f64>; element::MAX_NODES]],
        reuse: bool,
    ) -> (f64, bool) {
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
            let needed = iteration > 0;
            if worst <= TOLERANCE || iteration == MAX_ITERATIONS || !worst.is_finite() {
                return (worst, needed);
            }
            if iteration == 0 && !reuse && self.assemble_and_factorise(grads, q).is_err() {
                return (worst, true);
            }
            let mut lambda: Vec<f64> = g.iter().map(|v| -v).collect();
            if self.solve(&mut lambda).is_err() {
                return (worst, true);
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
        let mut basis = None;
        let worst = projection.project(&model, &mut q, &mut basis);
        println!("projection: volume error {before:.2e} -> {worst:.2e}");
        assert_eq!(basis.as_ref().map(|b| b.age), Some(1));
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

    /// A reused S assembled far from the positions projected (at the free
    /// nodes stretched by 10 % and sheared: its chord iterations alone end
    /// at 3e-4) does not bring them to the tolerance: the projection goes
    /// on with a fresh S (3e-8), which becomes the basis.
    #[test]
    fn a_reused_s_that_misses_the_tolerance_is_replaced_by_a_fresh_one() {
        let model = Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap();
        let (mut far, mut q) = (model.rest.clone(), model.rest.clone());
        for n in 0..q.len() {
            if model.dof_base[n].is_some() {
                let r = model.rest[n];
                q[n].x *= 1.002;
                q[n].z += 1e-4 * (60.0 * r.x).sin();
                far[n] = Vector3::new(1.1 * r.x, r.y + 0.1 * r.x, r.z + r.x * r.x);
            }
        }
        let mut projection = VolumeProjection::new(&model).unwrap();
        let mut basis = Some(crate::state::ProjectionBasis {
            q: far.clone(),
            age: 1,
        });
        let worst = projection.project(&model, &mut q, &mut basis);
        let state = crate::state::State {
            q: q.clone(),
            ..crate::state::State::rest(&model)
        };
        let largest = state.max_volume_error(&model);
        assert!(worst < TOLERANCE, "{worst:e}");
        assert!(
            largest < TOLERANCE,
            "largest relative volume error {largest:e}"
        );
        let basis = basis.expect("a basis");
        assert_eq!(basis.age, 1, "the basis was not renewed");
        assert!(basis.q != far, "the basis is still the far one");
    }

    /// A reused S (assembled at the rest positions, 1e-3 away) still
    /// brings a stretched tentacle to the tolerance, in more iterations,
    /// and counts one more projection served; a fresh object given the
    /// same basis reassembles the same S: the same bits.
    #[test]
    fn a_reused_s_converges_and_replays() {
        let model = Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap();
        let stretched = || {
            let mut q = model.rest.clone();
            for (n, x) in q.iter_mut().enumerate() {
                if model.dof_base[n].is_some() {
                    x.x *= 1.001;
                    x.z += 1e-4 * (60.0 * x.x).sin();
                }
            }
            q
        };
        let rest_basis = Some(crate::state::ProjectionBasis {
            q: model.rest.clone(),
            age: 1,
        });
        let mut results = Vec::new();
        for _ in 0..2 {
            let mut projection = VolumeProjection::new(&model).unwrap();
            let (mut q, mut basis) = (stretched(), rest_basis.clone());
            let worst = projection.project(&model, &mut q, &mut basis);
            assert!(worst <= TOLERANCE, "{worst:e}");
            assert_eq!(
                basis.as_ref().map(|b| (b.age, b.q == model.rest)),
                Some((2, true))
            );
            results.push(q);
        }
        assert!(results[0] == results[1]);
        // a basis that has served S_REUSE projections is replaced
        let mut projection = VolumeProjection::new(&model).unwrap();
        let mut basis = rest_basis.map(|b| crate::state::ProjectionBasis { age: S_REUSE, ..b });
        let mut q = stretched();
        projection.project(&model, &mut q, &mut basis);
        assert_eq!(
            basis.as_ref().map(|b| (b.age, b.q == stretched())),
            Some((1, true))
        );
    }
}
