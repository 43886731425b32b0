//! Element energy, internal force and stiffness.
//!
//! ```text
//! W_e = Σ_q w_q W(F_q)                                         (J)
//! f_a = −∂W_e/∂x_a = −Σ_q w_q P_q ∇N_a                         (N)
//! K[(a,i),(b,k)] = ∂²W_e/∂x_ai∂x_bk
//!                = Σ_q w_q Σ_jl T_q[(i+3j),(k+3l)] ∇N_a,j ∇N_b,l   (N/m)
//! ```
//!
//! with `∇N_a = ∂N_a/∂X` and `T = ∂P/∂F`. Only the blocks `K_ab`, `b ≥ a`,
//! are evaluated; each is added to `K` with its mirror `K_ba = K_abᵀ`, the
//! diagonal ones symmetrised (generic path) or from their upper triangle
//! (separable path), so `K` is exactly symmetric. Two paths:
//!
//! - **separable** (the material returns a
//!   [`SeparableTangent`](crate::material::SeparableTangent),
//!   `T = σ 𝕀 + Σ_mn c_mn M_m ⊗ M_n + τ 𝒮(M_s)`, see [`crate::material`]):
//!   with the per-node vectors `u_m,a = M_m ∇N_a`,
//!
//!   ```text
//!   K_ab = Σ_q w_q [ σ (∇N_a · ∇N_b) I + Σ_mn c_mn u_m,a u_n,bᵀ + τ u_s,b u_s,aᵀ ]
//!   ```
//!
//!   The 9×9 tangent is never formed. The points are processed in batches
//!   of up to `BATCH` = 8 (one batch for the 2×2×2 Gauss rule), each term
//!   summed over a batch as outer products of stacked dof columns in SIMD
//!   tiles ([`separable`]; every point may have its own rank and swap
//!   matrix). Measured per hex element, what the stiffness adds to the
//!   force pass (instructions, callgrind, the tangent's evaluation
//!   included): 11k against 23k for the corotated law and 20k against 44k
//!   for Mooney-Rivlin with the earlier per-entry sums over the points.
//! - **generic** (a 9×9 `T`, e.g. the exact corotated tangent): per point,
//!   in two stages, `H_b = T · ∇N_b` over `l`, then over `j`.
//!
//! [`internal_force_and_volume`] also returns the current volume and its
//! gradient from the same deformation gradients (what the incompressibility
//! constraint needs), bit for bit equal to the separate passes of
//! [`super::volume`] and [`super::volume_gradient`].
//!
//! With or without the stiffness, the material evaluates the points of a
//! batch in one call ([`Material::energies_and_stresses`],
//! [`Material::energy_stress_separable_tangents`]): the corotated law
//! computes their rotations together (`material::horn`), with the results
//! of point-by-point calls.
//!
//! The whole pass (with the material's evaluation where its type is known
//! statically, as for [`MaterialSpec`](crate::material::MaterialSpec)) is
//! compiled for the widest instruction set the processor has (`pulp`
//! dispatch, AVX2 on x86-64), which lets the compiler vectorise the
//! deformation gradients, forces and volume gradients wider. Rust never
//! fuses a multiply and an add by itself, so these are the same bits on
//! every processor (measured, corotated hex element: 1.93 → 1.76 µs with
//! stiffness, 1.08 → 0.94 µs without). The laws' batch evaluations, their
//! dispatch through [`MaterialSpec`](crate::material::MaterialSpec) and
//! [`Definite`](crate::material::Definite), and the Mooney-Rivlin law's
//! point functions are `#[inline(always)]` for this: without, the
//! compiler kept the Mooney-Rivlin evaluation out of line, compiled for
//! baseline x86-64, with two copies of its 144-byte basis a point
//! (measured, the tongue's assembly repeated alone, best of 7 rounds in
//! four interleaved runs: 2.08–2.29 → 2.04–2.17 ms with stiffness,
//! 0.73–0.80 → 0.70–0.74 ms without, the same bits). The corotated law's
//! rotations keep their own dispatch ([`crate::material::horn`]); inlining
//! its batch loops too changed nothing measurable on the tentacle.
//!
//! Everything lives on the stack; nothing is allocated per element.

use super::{deformation_gradient, QuadPoint, MAX_NODES};
use crate::material::{cofactor, vec_index, Material, SeparableTangent, Tangent};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// A 3×3 block, row-major: `[i][k]`.
type Block = [[f64; 3]; 3];

/// The element stiffness being added to: `3n × 3n`, column-major.
struct Stiffness<'a> {
    k: &'a mut [f64],
    nd: usize,
    /// `k` is to be overwritten and nothing has been written yet: its
    /// content is stale and is not to be read ([`element_matrices`])
    blank: bool,
    /// where a single separable batch may put its contraction directly,
    /// instead of into `k` (taken when it does)
    scatter: Option<Scatter<'a>>,
}

/// An element stiffness's destination in assembly: its upper triangle
/// (local dofs `r ≤ c`) in [`upper_entries`] order, each entry times
/// `scale` added to `values[positions[t]]` (position [`NOT_STORED`]: an
/// entry that is not stored, e.g. an attached dof's).
/// [`element_matrices`] hands the separable contraction of a single batch
/// (a hex or tet element with a separable material) straight to it, so
/// the stiffness is never written out and read back (measured in two
/// interleaved runs: the tentacle's assembly 0.144–0.150 → 0.125–0.126
/// ms, the tongue's assembly / factorisation time 0.34–0.36 → 0.33–0.34);
/// otherwise it fills the matrix and adds that ([`Scatter::add_matrix`]).
/// Either way each stored value gets the same additions in the same
/// order as from a scatter of the matrix, so the same bits.
pub(crate) struct Scatter<'a> {
    pub values: &'a mut [f64],
    /// stored position of each upper entry, in [`upper_entries`] order
    pub positions: &'a [u32],
    /// the stiffness's factor in the stored values (s²: hβ + h²)
    pub scale: f64,
}

impl Scatter<'_> {
    /// Adds the upper triangle of the `nd × nd` column-major `k`.
    pub(crate) fn add_matrix(mut self, k: &[f64], nd: usize) {
        assert_eq!(
            self.positions.len(),
            upper_count(nd / 3),
            "scatter positions"
        );
        let mut positions = self.positions.iter();
        for_each_upper(nd / 3, |c, r| {
            if let Some(&pos) = positions.next() {
                self.add(pos, k[c * nd + r]);
            }
        });
    }

    /// `values[pos] += scale · v` where `pos` is stored.
    #[inline(always)]
    fn add(&mut self, pos: u32, v: f64) {
        if let Some(d) = self.values.get_mut(pos as usize) {
            *d += self.scale * v;
        } else {
            debug_assert_eq!(pos, NOT_STORED, "stored position out of range");
        }
    }
}

/// The [`Scatter`] position of an entry that is not stored.
pub(crate) const NOT_STORED: u32 = u32::MAX;

/// The upper triangle `(column, row)`, `row ≤ column`, of an `n`-node
/// element stiffness in the order a [`Scatter`] takes it: per node `b`,
/// the blocks `K_ab`, `a < b` (rows `(a, i)`, columns `(b, k)`, `i` then
/// `k`), then the upper triangle of `K_bb` (`k`, then `i ≤ k`). The
/// separable contraction's `combine` emits the entries in this order (a
/// test checks it).
pub(crate) fn upper_entries(n: usize) -> Vec<(usize, usize)> {
    let mut entries = Vec::with_capacity(upper_count(n));
    for_each_upper(n, |c, r| entries.push((c, r)));
    entries
}

/// `f(column, row)` for the [`upper_entries`], in their order.
#[inline(always)]
fn for_each_upper(n: usize, mut f: impl FnMut(usize, usize)) {
    for b in 0..n {
        for a in 0..b {
            for i in 0..3 {
                for k in 0..3 {
                    f(3 * b + k, 3 * a + i);
                }
            }
        }
        for k in 0..3 {
            for i in 0..=k {
                f(3 * b + k, 3 * b + i);
            }
        }
    }
}

/// The number of [`upper_entries`] of an `n`-node element.
pub(crate) fn upper_count(n: usize) -> usize {
    let nd = 3 * n;
    nd * (nd + 1) / 2
}

impl Stiffness<'_> {
    /// Zeros `k` if it is blank, before the first addition.
    #[inline(always)]
    fn clear_if_blank(&mut self) {
        if self.blank {
            self.k.fill(0.0);
            self.blank = false;
        }
    }

    /// Adds the block `K_ab` (`a < b`) and its mirror `K_ba = K_abᵀ`; for
    /// `a = b` the symmetric part of `blk`.
    #[inline(always)]
    fn add_block(&mut self, a: usize, b: usize, blk: &Block) {
        let nd = self.nd;
        if a == b {
            for (i, row) in symmetric_part(blk).iter().enumerate() {
                let r = 3 * a + i;
                for (kk, &v) in row.iter().enumerate().skip(i) {
                    let c = 3 * a + kk;
                    self.k[c * nd + r] += v;
                    if kk != i {
                        self.k[r * nd + c] += v;
                    }
                }
            }
        } else {
            for (i, row) in blk.iter().enumerate() {
                let r = 3 * a + i;
                for (kk, &v) in row.iter().enumerate() {
                    let c = 3 * b + kk;
                    self.k[c * nd + r] += v;
                    self.k[r * nd + c] += v;
                }
            }
        }
    }
}

/// `(B + Bᵀ) / 2`.
#[inline(always)]
fn symmetric_part(b: &Block) -> Block {
    let mut s = *b;
    for (i, row) in s.iter_mut().enumerate() {
        for (kk, v) in row.iter_mut().enumerate() {
            *v = 0.5 * (b[i][kk] + b[kk][i]);
        }
    }
    s
}

/// Adds the internal forces `f_a = −∂W_e/∂x_a` (N) to `force` and, if given,
/// the stiffness `∂²W_e/∂x∂x` (N/m, `3n × 3n`, dof `3 * local_node +
/// component`) to `stiffness`; returns the element energy `W_e` (J).
///
/// The stiffness uses the material's
/// [`energy_stress_separable_tangent`](Material::energy_stress_separable_tangent)
/// where it has one, else the 9×9 tangent (module docs).
///
/// Panics if `x`, `force`, the quadrature points and `stiffness` disagree
/// on the node count.
pub fn internal_force<M: Material + ?Sized>(
    qps: &[QuadPoint],
    x: &[Vector3<f64>],
    material: &M,
    force: &mut [Vector3<f64>],
    stiffness: Option<&mut DMatrix<f64>>,
) -> f64 {
    element_pass(qps, x, material, force, stiffness, None, false, None).0
}

/// [`internal_force`] and, from the same deformation gradients, the
/// current volume `V = Σ_q w_q det F_q` (m^3) and its gradient
/// `∂V/∂x_a = Σ_q w_q cof(F_q) ∇N_a` (m^2, written into `volume_gradient`,
/// overwritten): bit for bit what [`volume`](super::volume) and
/// [`volume_gradient`](super::volume_gradient) return, without their two
/// extra passes over the points. Returns `(W_e, V)`.
///
/// Panics on a node-count mismatch, as [`internal_force`], or if
/// `volume_gradient` has the wrong length.
pub fn internal_force_and_volume<M: Material + ?Sized>(
    qps: &[QuadPoint],
    x: &[Vector3<f64>],
    material: &M,
    force: &mut [Vector3<f64>],
    stiffness: Option<&mut DMatrix<f64>>,
    volume_gradient: &mut [Vector3<f64>],
) -> (f64, f64) {
    let volume_gradient = Some(volume_gradient);
    element_pass(
        qps,
        x,
        material,
        force,
        stiffness,
        None,
        false,
        volume_gradient,
    )
}

/// What assembly needs of an element: [`internal_force_and_volume`] (or
/// [`internal_force`], without `volume_gradient`) with the stiffness
/// **overwritten**: its previous content is never read, so the caller need
/// not clear it, and the separable contraction of a single batch (the hex
/// element's 2×2×2 rule) writes it directly instead of adding a scratch
/// copy (measured: the tentacle's assembly 0.164 → 0.155 ms, the element
/// alone 1.77 → 1.75 µs). With `scatter` (which needs `stiffness`, then
/// scratch space whose content afterwards is unspecified) the stiffness
/// goes to the stored values instead ([`Scatter`]). Returns `(W_e, V)`
/// (`V = 0` without `volume_gradient`).
pub(crate) fn element_matrices<M: Material + ?Sized>(
    qps: &[QuadPoint],
    x: &[Vector3<f64>],
    material: &M,
    force: &mut [Vector3<f64>],
    stiffness: Option<&mut DMatrix<f64>>,
    scatter: Option<Scatter>,
    volume_gradient: Option<&mut [Vector3<f64>]>,
) -> (f64, f64) {
    element_pass(
        qps,
        x,
        material,
        force,
        stiffness,
        scatter,
        true,
        volume_gradient,
    )
}

/// The element loop ([`Pass::run`]) compiled for the widest instruction
/// set the processor has (module doc): `(W_e, V)`, `V = 0` without
/// `volume_gradient`; with `overwrite` the stiffness is written, else
/// added to; with `scatter` it goes there ([`element_matrices`]).
#[allow(clippy::too_many_arguments)]
fn element_pass<M: Material + ?Sized>(
    qps: &[QuadPoint],
    x: &[Vector3<f64>],
    material: &M,
    force: &mut [Vector3<f64>],
    stiffness: Option<&mut DMatrix<f64>>,
    scatter: Option<Scatter>,
    overwrite: bool,
    volume_gradient: Option<&mut [Vector3<f64>]>,
) -> (f64, f64) {
    pulp::Arch::new().dispatch(Pass {
        qps,
        x,
        material,
        force,
        stiffness,
        scatter,
        overwrite,
        volume_gradient,
    })
}

/// One element pass: its inputs, and what it adds to or writes.
struct Pass<'a, M: ?Sized> {
    qps: &'a [QuadPoint],
    x: &'a [Vector3<f64>],
    material: &'a M,
    /// added to
    force: &'a mut [Vector3<f64>],
    /// added to, or with `overwrite` written; with `scatter` scratch
    stiffness: Option<&'a mut DMatrix<f64>>,
    scatter: Option<Scatter<'a>>,
    overwrite: bool,
    /// written
    volume_gradient: Option<&'a mut [Vector3<f64>]>,
}

impl<M: Material + ?Sized> pulp::WithSimd for Pass<'_, M> {
    type Output = (f64, f64);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        self.run()
    }
}

impl<M: Material + ?Sized> Pass<'_, M> {
    /// The element loop: `(W_e, V)` (`V = 0` without a volume gradient).
    #[inline(always)]
    fn run(self) -> (f64, f64) {
        let Pass {
            qps,
            x,
            material,
            force,
            stiffness,
            scatter,
            overwrite,
            mut volume_gradient,
        } = self;
        let n = x.len();
        assert!(n <= MAX_NODES, "internal_force: {n} nodes > {MAX_NODES}");
        assert_eq!(force.len(), n, "internal_force: force length");
        if let Some(k) = stiffness.as_deref() {
            assert_eq!(k.shape(), (3 * n, 3 * n), "internal_force: stiffness shape");
        }
        if let Some(s) = &scatter {
            assert!(
                stiffness.is_some(),
                "element_matrices: scatter without scratch"
            );
            assert_eq!(
                s.positions.len(),
                upper_count(n),
                "element_matrices: positions"
            );
        }
        for qp in qps {
            assert_eq!(
                qp.grad.len(),
                n,
                "internal_force: quadrature point node count"
            );
        }
        if let Some(vg) = volume_gradient.as_deref() {
            assert_eq!(vg.len(), n, "internal_force: volume gradient length");
        }
        let mut energy = 0.0;
        let mut volume = 0.0;
        if let Some(vg) = volume_gradient.as_deref_mut() {
            vg.fill(Vector3::zeros());
        }
        // the same operations, in the same order, as `volume` and `volume_gradient`
        let mut add_volume = |qp: &QuadPoint, f: &Matrix3<f64>| {
            if let Some(vg) = volume_gradient.as_deref_mut() {
                volume += qp.weight * f.determinant();
                let c = qp.weight * cofactor(f);
                for (g, ga) in vg.iter_mut().zip(&qp.grad) {
                    *g += c * ga;
                }
            }
        };
        let Some(k) = stiffness else {
            for batch in qps.chunks(BATCH) {
                let nb = batch.len();
                let fs = deformation_gradients(batch, x);
                let mut evaluated = [(0.0, Matrix3::zeros()); BATCH];
                material.energies_and_stresses(&fs[..nb], &mut evaluated[..nb]);
                for ((qp, f), (psi, p)) in batch.iter().zip(&fs).zip(&evaluated) {
                    energy += qp.weight * psi;
                    add_force(force, &qp.grad, p, qp.weight);
                    add_volume(qp, f);
                }
            }
            return (energy, volume);
        };
        // a single batch may contract straight into the scatter; else
        // the matrix is scattered once complete
        let (direct, afterwards) = if qps.len() <= BATCH {
            (scatter, None)
        } else {
            (None, scatter)
        };
        let mut blocks = Stiffness {
            nd: 3 * n,
            k: k.as_mut_slice(),
            blank: overwrite,
            scatter: direct,
        };
        for batch in qps.chunks(BATCH) {
            let nb = batch.len();
            let fs = deformation_gradients(batch, x);
            // the batch's points at once (the corotated law's rotations)
            let mut evaluated = [None; BATCH];
            material.energy_stress_separable_tangents(&fs[..nb], &mut evaluated[..nb]);
            // (each tangent by reference, not copied: 216 bytes a point)
            let mut separable: [Option<(&QuadPoint, &SeparableTangent)>; BATCH] = [None; BATCH];
            for (((qp, f), ev), slot) in batch.iter().zip(&fs).zip(&evaluated).zip(&mut separable) {
                let w = qp.weight;
                add_volume(qp, f);
                if let Some((psi, p, t)) = ev {
                    energy += w * psi;
                    add_force(force, &qp.grad, p, w);
                    *slot = Some((qp, t));
                } else {
                    let (psi, p, t) = material.energy_stress_tangent(f);
                    energy += w * psi;
                    add_force(force, &qp.grad, &p, w);
                    add_generic(&mut blocks, &qp.grad, w, &t);
                }
            }
            if separable.iter().any(Option::is_some) {
                separable::add_separable(&mut blocks, &separable);
            }
        }
        blocks.clear_if_blank();
        // a scatter still in `blocks`: its batch did not go there directly
        if let Some(s) = blocks.scatter.or(afterwards) {
            s.add_matrix(blocks.k, 3 * n);
        }
        (energy, volume)
    }
}

/// `F` at each point of a batch (of at most `BATCH`).
#[inline(always)]
fn deformation_gradients(batch: &[QuadPoint], x: &[Vector3<f64>]) -> [Matrix3<f64>; BATCH] {
    let mut fs = [Matrix3::zeros(); BATCH];
    for (qp, f) in batch.iter().zip(&mut fs) {
        *f = deformation_gradient(qp, x);
    }
    fs
}

#[inline(always)]
fn add_force(force: &mut [Vector3<f64>], grad: &[Vector3<f64>], p: &Matrix3<f64>, w: f64) {
    let wp = w * p;
    for (fa, ga) in force.iter_mut().zip(grad) {
        *fa -= wp * ga;
    }
}

/// Quadrature points per separable batch (the 2×2×2 Gauss rule fits one).
const BATCH: usize = 8;

/// `K_ab += w Σ_jl T[(i,j),(k,l)] g_a,j g_b,l` for a 9×9 `T`, blocks `b ≥ a`.
fn add_generic(blocks: &mut Stiffness, grad: &[Vector3<f64>], w: f64, t: &Tangent) {
    blocks.clear_if_blank();
    let n = grad.len();
    // h[b][p][k] = Σ_l T[(p, k + 3l)] ∇N_b,l
    let mut h = [[[0.0; 3]; 9]; MAX_NODES];
    for (hb, gb) in h.iter_mut().zip(grad) {
        for (pp, row) in hb.iter_mut().enumerate() {
            for (kk, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|l| t[(pp, vec_index(kk, l))] * gb[l]).sum();
            }
        }
    }
    for (a, ga) in grad.iter().enumerate() {
        for (b, hb) in h.iter().enumerate().take(n).skip(a) {
            let mut blk = [[0.0; 3]; 3];
            for (i, row) in blk.iter_mut().enumerate() {
                for (kk, v) in row.iter_mut().enumerate() {
                    *v = w * (0..3).map(|j| ga[j] * hb[vec_index(i, j)][kk]).sum::<f64>();
                }
            }
            blocks.add_block(a, b, &blk);
        }
    }
}

mod separable;
#[cfg(test)]
mod tests;
