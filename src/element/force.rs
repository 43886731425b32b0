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
//! diagonal ones symmetrised, so `K` is exactly symmetric. Two paths:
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
//!   of up to `BATCH` = 8 (one batch for the 2×2×2 Gauss rule): first
//!   the per-node vectors of every point are staged with the point as the
//!   innermost index (the coefficients and `w` folded into the left-hand
//!   factors `l_m,a = w Σ_n c_mn u_n,a`, `w τ u_s,a`, `w σ ∇N_a`), then
//!   each entry of `K_ab` is a sum over the points of `r + 1` products
//!   (`r ≤ 2` the rank) plus, on the diagonal, the dot product — short
//!   contiguous loops over the points that compile to packed SIMD. About
//!   30 multiply-adds per block and point for Mooney-Rivlin (`r = 2`).
//!   When all points share `σ`, `c`, `τ` and `r = 1` with the swap term on
//!   the same matrix (the warped corotated tangent `μ 𝕀 + λ R ⊗ R + μ 𝒮(R)`),
//!   `K_ab = σ L_ab I + c Q_ab + τ Q_abᵀ` with `Q_ab = Σ_q w u_a u_bᵀ`,
//!   `L_ab = Σ_q w ∇N_a · ∇N_b`: one product per entry and point.
//!   Translation invariance: when `Σ_a ∇N_a = 0` at every point (the
//!   partition of unity; checked to 1e-12), every term of `K_ab` is linear
//!   in `∇N_b`, so `Σ_b K_ab = 0` and the blocks of the last node are minus
//!   the sums of the others' (28 instead of 36 blocks for a hex; equal to
//!   the direct sums up to round-off).
//!   A batch whose points disagree in structure (rank, swap matrix) falls
//!   back to the generic path per point via the 9×9 form.
//! - **generic** (a 9×9 `T`, e.g. the exact corotated tangent): per point,
//!   in two stages, `H_b = T · ∇N_b` over `l`, then over `j`.
//!
//! [`internal_force_and_volume`] also returns the current volume and its
//! gradient from the same deformation gradients (what the incompressibility
//! constraint needs), bit for bit equal to the separate passes of
//! [`super::volume`] and [`super::volume_gradient`].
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
}

impl Stiffness<'_> {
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
    element_pass(qps, x, material, force, stiffness, None).0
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
    assert_eq!(
        volume_gradient.len(),
        x.len(),
        "internal_force_and_volume: volume gradient length"
    );
    element_pass(qps, x, material, force, stiffness, Some(volume_gradient))
}

/// The element loop: `(W_e, V)` (`V = 0` without `volume_gradient`).
#[inline]
fn element_pass<M: Material + ?Sized>(
    qps: &[QuadPoint],
    x: &[Vector3<f64>],
    material: &M,
    force: &mut [Vector3<f64>],
    stiffness: Option<&mut DMatrix<f64>>,
    mut volume_gradient: Option<&mut [Vector3<f64>]>,
) -> (f64, f64) {
    let n = x.len();
    assert!(n <= MAX_NODES, "internal_force: {n} nodes > {MAX_NODES}");
    assert_eq!(force.len(), n, "internal_force: force length");
    if let Some(k) = stiffness.as_deref() {
        assert_eq!(k.shape(), (3 * n, 3 * n), "internal_force: stiffness shape");
    }
    for qp in qps {
        assert_eq!(
            qp.grad.len(),
            n,
            "internal_force: quadrature point node count"
        );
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
        for qp in qps {
            let f = deformation_gradient(qp, x);
            let (psi, p) = material.energy_and_stress(&f);
            energy += qp.weight * psi;
            add_force(force, &qp.grad, &p, qp.weight);
            add_volume(qp, &f);
        }
        return (energy, volume);
    };
    let mut blocks = Stiffness {
        nd: 3 * n,
        k: k.as_mut_slice(),
    };
    for batch in qps.chunks(BATCH) {
        let mut tangents: [Option<SeparableTangent>; BATCH] = [None; BATCH];
        for (qp, slot) in batch.iter().zip(&mut tangents) {
            let f = deformation_gradient(qp, x);
            let w = qp.weight;
            add_volume(qp, &f);
            if let Some((psi, p, t)) = material.energy_stress_separable_tangent(&f) {
                energy += w * psi;
                add_force(force, &qp.grad, &p, w);
                *slot = Some(t);
            } else {
                let (psi, p, t) = material.energy_stress_tangent(&f);
                energy += w * psi;
                add_force(force, &qp.grad, &p, w);
                add_generic(&mut blocks, &qp.grad, w, &t);
            }
        }
        let nq = batch.len();
        let start = tangents[..nq].iter().position(Option::is_some);
        if let Some(start) = start {
            // the separable points (all of them, for the laws here)
            let end = nq
                - tangents[..nq]
                    .iter()
                    .rev()
                    .position(Option::is_some)
                    .unwrap_or(0);
            add_separable(&mut blocks, &batch[start..end], &tangents[start..end]);
        }
    }
    (energy, volume)
}

#[inline]
fn add_force(force: &mut [Vector3<f64>], grad: &[Vector3<f64>], p: &Matrix3<f64>, w: f64) {
    let wp = w * p;
    for (fa, ga) in force.iter_mut().zip(grad) {
        *fa -= wp * ga;
    }
}

/// Quadrature points per separable batch (the 2×2×2 Gauss rule fits one):
/// the points of a batch are the SIMD lanes of its contraction.
const BATCH: usize = 8;

/// A value at every point of a batch (zero past its points).
type Lanes = [f64; BATCH];

/// A per-node vector at every point of a batch: `v[node][component][point]`.
type Staged = [[Lanes; 3]; MAX_NODES];

const STAGED_ZERO: Staged = [[[0.0; BATCH]; 3]; MAX_NODES];

/// `Σ_q Σ_t x_t[q] y_t[q]`, vectorised over the points `q`.
#[inline(always)]
fn dot_lanes<const T: usize>(x: [&Lanes; T], y: [&Lanes; T]) -> f64 {
    let mut s = [0.0; BATCH];
    for (q, sq) in s.iter_mut().enumerate() {
        let mut v = x[0][q] * y[0][q];
        for t in 1..T {
            v += x[t][q] * y[t][q];
        }
        *sq = v;
    }
    // pairwise, so that the partial sums stay in SIMD registers
    ((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))
}

/// `v[q] = Σ_j m[j][q] g[j][q]`
#[inline(always)]
fn mat_vec_lanes(m: &[Lanes; 3], g: &[Lanes; 3]) -> Lanes {
    let mut v = [0.0; BATCH];
    for (q, vq) in v.iter_mut().enumerate() {
        *vq = m[0][q] * g[0][q] + m[1][q] * g[1][q] + m[2][q] * g[2][q];
    }
    v
}

/// `v[q] = s[q] x[q]`
#[inline(always)]
fn scale_lanes(s: &Lanes, x: &Lanes) -> Lanes {
    let mut v = [0.0; BATCH];
    for (q, vq) in v.iter_mut().enumerate() {
        *vq = s[q] * x[q];
    }
    v
}

/// Whether the separable tangents of a batch share the structure the
/// staged contraction needs: all present, rank `≤ 2`, the swap term on a
/// basis matrix. Returns the common rank (at least 1) and swap index.
fn uniform_structure(tangents: &[Option<SeparableTangent>]) -> Option<(usize, usize)> {
    let first = tangents.first()?.as_ref()?;
    let rank = first.rank.clamp(1, 2);
    let s = first.swap_index;
    let ok = tangents.iter().all(|t| {
        t.as_ref()
            .is_some_and(|t| t.rank <= 2 && t.rank.max(1) == rank && t.swap_index == s)
    });
    (ok && s < rank).then_some((rank, s))
}

/// `K_ab += Σ_q w_q Σ_jl T_q[(i,j),(k,l)] g_a,j g_b,l` over a batch of
/// points with separable tangents (module docs); `tangents[q]` belongs to
/// `batch[q]`.
fn add_separable(
    blocks: &mut Stiffness,
    batch: &[QuadPoint],
    tangents: &[Option<SeparableTangent>],
) {
    debug_assert!(batch.len() <= BATCH && batch.len() == tangents.len());
    let Some((rank, s)) = uniform_structure(tangents) else {
        // mixed structures (no law here does that): per point, 9×9
        for (qp, t) in batch.iter().zip(tangents) {
            if let Some(t) = t {
                add_generic(blocks, &qp.grad, qp.weight, &t.to_tangent());
            }
        }
        return;
    };
    let n = batch[0].grad.len();
    // per-point coefficients (× w) and basis matrices, as lanes
    let mut w = [0.0; BATCH];
    let mut sig = [0.0; BATCH];
    let mut tau = [0.0; BATCH];
    let mut c = [[[0.0; BATCH]; 2]; 2];
    let mut basis = [[[[0.0; BATCH]; 3]; 3]; 2]; // [m][k][j][q]
    let mut g = STAGED_ZERO;
    // Σ_a ∇N_a = 0 at every point (partition of unity) lets the last node's
    // blocks follow from the others (translation invariance).
    let mut invariant = n >= 2;
    for (q, (qp, t)) in batch.iter().zip(tangents).enumerate() {
        let t = t.as_ref().expect("uniform batch");
        w[q] = qp.weight;
        sig[q] = qp.weight * t.identity;
        tau[q] = qp.weight * t.swap;
        for (m, bm) in basis.iter_mut().enumerate().take(t.rank) {
            for (nn, cn) in c[m].iter_mut().enumerate().take(t.rank) {
                cn[q] = qp.weight * t.coefficients[m][nn];
            }
            for (k, row) in bm.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    v[q] = t.basis[m][(k, j)];
                }
            }
        }
        let mut sum = Vector3::zeros();
        let mut scale = 0.0;
        for (ga, gs) in qp.grad.iter().zip(&mut g) {
            sum += ga;
            scale += ga.abs().sum();
            for (j, gj) in gs.iter_mut().enumerate() {
                gj[q] = ga[j];
            }
        }
        invariant &= sum.amax() <= 1e-12 * scale;
    }
    let t0 = tangents[0].as_ref().expect("uniform batch");
    let coefficients_constant = rank == 1
        && tangents.iter().flatten().all(|t| {
            (t.identity, t.swap, t.coefficients[0][0])
                == (t0.identity, t0.swap, t0.coefficients[0][0])
        });
    if coefficients_constant {
        // T = (σ 𝕀 + c M ⊗ M + τ 𝒮(M)) at every point with σ, c, τ fixed:
        // K_ab = σ L_ab I + c Q_ab + τ Q_abᵀ, Q_ab = Σ_q w u_a u_bᵀ,
        // L_ab = Σ_q w g_a · g_b.
        let (sigma, cc, tt) = (t0.identity, t0.coefficients[0][0], t0.swap);
        let mut u = STAGED_ZERO;
        let mut uw = STAGED_ZERO;
        let mut gw = STAGED_ZERO;
        for a in 0..n {
            for k in 0..3 {
                u[a][k] = mat_vec_lanes(&basis[0][k], &g[a]);
                uw[a][k] = scale_lanes(&w, &u[a][k]);
                gw[a][k] = scale_lanes(&w, &g[a][k]);
            }
        }
        contract(blocks, n, invariant, |a, b| {
            let l = sigma
                * dot_lanes(
                    [&gw[a][0], &gw[a][1], &gw[a][2]],
                    [&g[b][0], &g[b][1], &g[b][2]],
                );
            let mut qab = [[0.0; 3]; 3];
            for (i, row) in qab.iter_mut().enumerate() {
                for (kk, v) in row.iter_mut().enumerate() {
                    *v = dot_lanes([&uw[a][i]], [&u[b][kk]]);
                }
            }
            let mut blk = [[0.0; 3]; 3];
            for i in 0..3 {
                for kk in 0..3 {
                    blk[i][kk] = cc * qab[i][kk] + tt * qab[kk][i];
                }
                blk[i][i] += l;
            }
            blk
        });
        return;
    }
    // right-hand factors u_m = M_m g; left-hand l_m = w Σ_n c_mn u_n,
    // sw = w τ u_s, gs = w σ g
    let mut u = [STAGED_ZERO; 2];
    let mut l = [STAGED_ZERO; 2];
    let mut sw = STAGED_ZERO;
    let mut gs = STAGED_ZERO;
    for a in 0..n {
        for k in 0..3 {
            for m in 0..rank {
                u[m][a][k] = mat_vec_lanes(&basis[m][k], &g[a]);
            }
            for m in 0..rank {
                let mut v = [0.0; BATCH];
                for (q, vq) in v.iter_mut().enumerate() {
                    *vq = c[m][0][q] * u[0][a][k][q] + c[m][1][q] * u[1][a][k][q];
                }
                l[m][a][k] = v;
            }
            sw[a][k] = scale_lanes(&tau, &u[s][a][k]);
            gs[a][k] = scale_lanes(&sig, &g[a][k]);
        }
    }
    let us = &u[s];
    let (u0, u1, l0, l1) = (&u[0], &u[1], &l[0], &l[1]);
    let block = |a: usize, b: usize| {
        let d = dot_lanes(
            [&gs[a][0], &gs[a][1], &gs[a][2]],
            [&g[b][0], &g[b][1], &g[b][2]],
        );
        let mut blk = [[0.0; 3]; 3];
        for (i, row) in blk.iter_mut().enumerate() {
            for (kk, v) in row.iter_mut().enumerate() {
                // swap term u_s,b u_s,aᵀ, then Σ_m l_m,a u_m,bᵀ
                *v = if rank == 2 {
                    dot_lanes(
                        [&us[b][i], &l0[a][i], &l1[a][i]],
                        [&sw[a][kk], &u0[b][kk], &u1[b][kk]],
                    )
                } else {
                    dot_lanes([&us[b][i], &l0[a][i]], [&sw[a][kk], &u0[b][kk]])
                };
            }
            row[i] += d;
        }
        blk
    };
    contract(blocks, n, invariant, block);
}

/// Adds the blocks `K_ab = block(a, b)`, `a ≤ b`, and their mirrors to
/// `blocks` (the diagonal ones symmetrised); with `invariant` (`Σ_a K_ab = 0`, translation
/// invariance) only those of the first `n − 1` nodes are evaluated and the
/// last node's are minus the sums of the others'.
#[inline(always)]
fn contract(
    blocks: &mut Stiffness,
    n: usize,
    invariant: bool,
    block: impl Fn(usize, usize) -> Block,
) {
    let m = if invariant { n - 1 } else { n };
    // −Σ_{b<m} K_ab: the blocks K_az of the last node z = m (if invariant)
    let mut last = [[[0.0; 3]; 3]; MAX_NODES];
    for a in 0..m {
        for b in a..m {
            let mut blk = block(a, b);
            if a == b {
                blk = symmetric_part(&blk);
            }
            blocks.add_block(a, b, &blk);
            if invariant {
                for i in 0..3 {
                    for kk in 0..3 {
                        last[a][i][kk] -= blk[i][kk];
                    }
                }
                if a != b {
                    for i in 0..3 {
                        for kk in 0..3 {
                            last[b][i][kk] -= blk[kk][i];
                        }
                    }
                }
            }
        }
    }
    if invariant {
        let z = m;
        let mut kzz = [[0.0; 3]; 3];
        for (a, la) in last.iter().enumerate().take(m) {
            blocks.add_block(a, z, la);
            for i in 0..3 {
                for kk in 0..3 {
                    kzz[i][kk] -= la[i][kk];
                }
            }
        }
        blocks.add_block(z, z, &kzz);
    }
}

/// `K_ab += w Σ_jl T[(i,j),(k,l)] g_a,j g_b,l` for a 9×9 `T`, blocks `b ≥ a`.
fn add_generic(blocks: &mut Stiffness, grad: &[Vector3<f64>], w: f64, t: &Tangent) {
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

#[cfg(test)]
mod tests;
