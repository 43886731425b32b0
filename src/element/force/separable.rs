//! The separable stiffness contraction as sums of outer products.
//!
//! At a point with the separable tangent
//! `T = σ 𝕀 + Σ_mn c_mn M_m ⊗ M_n + τ 𝒮(M_s)` (see [`crate::material`]) and
//! weight `w`, with `u_m,a = M_m ∇N_a`, the blocks of the element stiffness
//! are (N/m)
//!
//! ```text
//! K_ab += σ w (∇N_a · ∇N_b) I  +  Σ_m l_m,a u_m,bᵀ  +  τ w u_s,b u_s,aᵀ,
//! l_m,a = w Σ_n c_mn u_n,a.
//! ```
//!
//! With the element's dofs `r = 3a + i` stacked into columns of length
//! `3n`, each term is an outer product of two such columns, summed over
//! the points of a batch:
//!
//! ```text
//! P = Σ_q Σ_m l_m uᵀ_m        (the basis terms, 3n × 3n)
//! X = Σ_q τ w u_s u_sᵀ        (the swap terms; K gets X[(a,k),(b,i)])
//! L = Σ_q Σ_j σ w g_j g_jᵀ    (n × n, g_j,a = ∂N_a/∂X_j; K gets L_ab δ_ik)
//! ```
//!
//! Only the upper triangle `r ≤ c` of each is formed, in tiles of 4
//! columns × 8 rows whose accumulators stay in SIMD registers (no
//! horizontal sums); the products are then combined block by block into
//! the batch's `K`, each entry with its mirror (so `K` is exactly
//! symmetric), which is added to the element's in one contiguous pass, or,
//! when the element's matrix is still blank (an element's one batch,
//! written by [`element_matrices`](super::element_matrices)), combined
//! straight into assembly's stored values ([`Scatter`](super::Scatter),
//! upper triangle only) or, without one, into the matrix if it has the
//! full `3 MAX_NODES` size (a hex element's).
//! When every point has rank 1 with the swap on its basis matrix and the
//! same ratio `τ / c₀₀` (the warped corotated tangent
//! `μ 𝕀 + λ R ⊗ R + μ 𝒮(R)`: `μ / λ`), `X = (τ / c₀₀) P` is not formed;
//! when besides every basis matrix is orthogonal (`R`) with the same
//! `σ / c₀₀`, neither is `L`: `u_a · u_b = g_a · g_b` makes it
//! `L_ab = (σ / c₀₀) tr P_ab` (measured: the corotated hex element with
//! stiffness 2.16–2.28 → 1.93–2.04 µs).
//! The staging columns and products live in a per-thread scratch
//! (27 KB) that is never cleared: every entry read has been written by
//! the same call. The kernel is compiled for the widest instruction set
//! the processor has (`pulp` dispatch: AVX2 with fused multiply-adds on
//! x86-64, plain code elsewhere), so the last bits of `K` depend on the
//! processor; no test compares them bit for bit. Every point may have its
//! own rank, coefficients and swap matrix.

use super::super::{QuadPoint, MAX_NODES};
use super::{Stiffness, BATCH};
use crate::material::SeparableTangent;
use pulp::{Arch, Simd, WithSimd};
use std::cell::RefCell;

/// Rows of a stacked dof column, `3 × MAX_NODES`.
const ND: usize = 3 * MAX_NODES;

/// Columns of an output tile of [`Terms::upper`]; divides `ND` and
/// `MAX_NODES`, so a tile never runs past a buffer.
const TILE_COLUMNS: usize = 4;
const _: () = assert!(ND.is_multiple_of(TILE_COLUMNS) && MAX_NODES.is_multiple_of(TILE_COLUMNS));

/// Outer-product terms `Σ_t left_t right_tᵀ` on columns of `R` rows.
struct Terms<const T: usize, const R: usize> {
    left: [[f64; R]; T],
    right: [[f64; R]; T],
    count: usize,
}

impl<const T: usize, const R: usize> Terms<T, R> {
    const EMPTY: Self = Terms {
        left: [[0.0; R]; T],
        right: [[0.0; R]; T],
        count: 0,
    };

    /// The next term's two columns (their entries are stale until written).
    #[inline(always)]
    fn push(&mut self) -> (&mut [f64; R], &mut [f64; R]) {
        let t = self.count;
        self.count += 1;
        (&mut self.left[t], &mut self.right[t])
    }

    /// `out[c][r] = Σ_t left_t[r] right_t[c]` for the columns `c < n` and
    /// at least the rows `r ≤ c`, in tiles of [`TILE_COLUMNS`] columns and
    /// two SIMD vectors of rows (one where `R` is not a multiple of two).
    /// Entries of a tile outside `r ≤ c`, `c < n` are written too and are
    /// not to be read (they may come from stale rows).
    #[inline(always)]
    fn upper<S: Simd>(&self, simd: S, n: usize, out: &mut [[f64; R]; R]) {
        if R.is_multiple_of(2 * S::F64_LANES) {
            self.upper_tiles::<S, 2>(simd, n, out);
        } else {
            self.upper_tiles::<S, 1>(simd, n, out);
        }
    }

    #[inline(always)]
    fn upper_tiles<S: Simd, const V: usize>(&self, simd: S, n: usize, out: &mut [[f64; R]; R]) {
        let rows = V * S::F64_LANES;
        let terms = &self.left[..self.count];
        for c0 in (0..n).step_by(TILE_COLUMNS) {
            // the rows up to the tile's last column
            for r0 in (0..(c0 + TILE_COLUMNS).min(n)).step_by(rows) {
                let mut acc = [[simd.splat_f64s(0.0); V]; TILE_COLUMNS];
                for (left, right) in terms.iter().zip(&self.right) {
                    let (l, _) = S::as_simd_f64s(&left[r0..r0 + rows]);
                    let right = &right[c0..c0 + TILE_COLUMNS];
                    for (acc_j, &rj) in acc.iter_mut().zip(right) {
                        let r = simd.splat_f64s(rj);
                        for (a, &lv) in acc_j.iter_mut().zip(l) {
                            *a = simd.mul_add_e_f64s(lv, r, *a);
                        }
                    }
                }
                for (col, acc_j) in out[c0..c0 + TILE_COLUMNS].iter_mut().zip(&acc) {
                    let (col, _) = S::as_mut_simd_f64s(&mut col[r0..r0 + rows]);
                    col.copy_from_slice(acc_j);
                }
            }
        }
    }
}

/// The staged terms and their products (module docs).
struct Scratch {
    basis: Terms<{ 2 * BATCH }, ND>,
    swap: Terms<BATCH, ND>,
    identity: Terms<{ 3 * BATCH }, MAX_NODES>,
    p: [[f64; ND]; ND],
    x: [[f64; ND]; ND],
    l: [[f64; MAX_NODES]; MAX_NODES],
    /// the batch's `K` (both triangles), `k[column][row]`
    k: [[f64; ND]; ND],
}

impl Scratch {
    const EMPTY: Self = Scratch {
        basis: Terms::EMPTY,
        swap: Terms::EMPTY,
        identity: Terms::EMPTY,
        p: [[0.0; ND]; ND],
        x: [[0.0; ND]; ND],
        l: [[0.0; MAX_NODES]; MAX_NODES],
        k: [[0.0; ND]; ND],
    };
}

thread_local! {
    // Constant-initialised and without a destructor (plain arrays): no
    // lazy initialisation on access, and nothing registered to run at
    // thread exit, which matters when the FMU's library is unloaded while
    // the master's threads live on.
    static SCRATCH: RefCell<Scratch> = const { RefCell::new(Scratch::EMPTY) };
}

/// `K_ab += Σ_q w_q Σ_jl T_q[(i,j),(k,l)] g_a,j g_b,l` over the points of
/// a batch that have a separable tangent (module docs); every point has
/// the stiffness's node count.
pub(super) fn add_separable(
    blocks: &mut Stiffness,
    points: &[Option<(&QuadPoint, &SeparableTangent)>],
) {
    SCRATCH.with_borrow_mut(|scratch| {
        Arch::new().dispatch(Contraction {
            blocks,
            points,
            scratch,
        })
    });
}

struct Contraction<'a, 'b, 'c> {
    blocks: &'a mut Stiffness<'b>,
    points: &'a [Option<(&'c QuadPoint, &'c SeparableTangent)>],
    scratch: &'a mut Scratch,
}

impl WithSimd for Contraction<'_, '_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Contraction {
            blocks,
            points,
            scratch: sc,
        } = self;
        debug_assert!(points.len() <= BATCH);
        let n = blocks.nd / 3;
        let nd = 3 * n;
        let (ratio, identity_ratio) = uniform_ratios(points).unzip();
        let identity_ratio = identity_ratio.flatten();
        // a hex element's node count as a constant, so that the staging
        // loops have a fixed length (the same code either way; measured:
        // the tentacle's assembly 76.2 → 73.5 µs, best of 8 interleaved
        // runs of 2000)
        if n == MAX_NODES {
            stage(sc, points, MAX_NODES, ratio, identity_ratio);
        } else {
            stage(sc, points, n, ratio, identity_ratio);
        }
        sc.basis.upper(simd, nd, &mut sc.p);
        // (`element_pass` has checked n ≤ MAX_NODES; restated here so that
        // the fixed-size indexing below needs no bounds checks)
        assert!(n <= MAX_NODES);
        match identity_ratio {
            // L_ab = (σ / c₀₀) tr P_ab: Σ_i u_a,i u_b,i = g_a · g_b
            Some(q) => {
                let p = &sc.p;
                for b in 0..n {
                    for a in 0..=b {
                        let trace: f64 = (0..3).map(|i| p[3 * b + i][3 * a + i]).sum();
                        sc.l[b][a] = q * trace;
                    }
                }
            }
            None => sc.identity.upper(simd, n, &mut sc.l),
        }
        let (x, x_scale) = match ratio {
            Some(ratio) => (&sc.p, ratio),
            None => {
                sc.swap.upper(simd, nd, &mut sc.x);
                (&sc.x, 1.0)
            }
        };
        // the first writer: K straight into assembly's stored values (an
        // element's single batch) or into a matrix of the full size (a hex
        // element's), no scratch copy to add
        if blocks.blank {
            if let Some(mut scatter) = blocks.scatter.take() {
                let mut positions = scatter.positions.iter();
                combine(n, &sc.p, x, x_scale, &sc.l, |_, _, v| {
                    if let Some(&pos) = positions.next() {
                        scatter.add(pos, v);
                    }
                });
                blocks.blank = false;
                return;
            }
        }
        let full: Option<&mut [[f64; ND]; ND]> = match blocks.k.as_chunks_mut::<ND>() {
            (columns, []) if blocks.blank => columns.try_into().ok(),
            _ => None,
        };
        if let Some(k) = full {
            combine(n, &sc.p, x, x_scale, &sc.l, |c, r, v| {
                k[c][r] = v;
                k[r][c] = v;
            });
            blocks.blank = false;
        } else {
            let kk = &mut sc.k;
            combine(n, &sc.p, x, x_scale, &sc.l, |c, r, v| {
                kk[c][r] = v;
                kk[r][c] = v;
            });
            blocks.clear_if_blank();
            for (col, kc) in blocks.k.chunks_exact_mut(nd).zip(kk.iter()) {
                for (v, &add) in col.iter_mut().zip(kc) {
                    *v += add;
                }
            }
        }
    }
}

/// Stages the batch's outer-product terms (module docs) for `n`-node points.
#[inline(always)]
fn stage(
    sc: &mut Scratch,
    points: &[Option<(&QuadPoint, &SeparableTangent)>],
    n: usize,
    ratio: Option<f64>,
    identity_ratio: Option<f64>,
) {
    let nd = 3 * n;
    sc.basis.count = 0;
    sc.swap.count = 0;
    sc.identity.count = 0;
    for (qp, t) in points.iter().flatten() {
        debug_assert_eq!(qp.grad.len(), n);
        let grad = &qp.grad[..n];
        let w = qp.weight;
        let rank = t.rank.min(2);
        // u_m = M_m g for the basis matrices used (the swap's included)
        let mut u = [[0.0; ND]; 2];
        for (um, mm) in u.iter_mut().zip(&t.basis).take(rank.max(t.swap_index + 1)) {
            for (a, ga) in grad.iter().enumerate() {
                um[3 * a..3 * a + 3].copy_from_slice((mm * ga).as_slice());
            }
        }
        for (m, um) in u.iter().enumerate().take(rank) {
            let (left, right) = sc.basis.push();
            let c = t.coefficients[m];
            if rank == 1 {
                for r in 0..nd {
                    left[r] = w * c[0] * u[0][r];
                }
            } else {
                for r in 0..nd {
                    left[r] = w * (c[0] * u[0][r] + c[1] * u[1][r]);
                }
            }
            right[..nd].copy_from_slice(&um[..nd]);
        }
        if ratio.is_none() && t.swap != 0.0 {
            let (left, right) = sc.swap.push();
            let us = &u[t.swap_index.min(1)];
            for r in 0..nd {
                left[r] = w * t.swap * us[r];
            }
            right[..nd].copy_from_slice(&us[..nd]);
        }
        if identity_ratio.is_none() {
            for j in 0..3 {
                let (left, right) = sc.identity.push();
                for (a, ga) in grad.iter().enumerate() {
                    left[a] = w * t.identity * ga[j];
                    right[a] = ga[j];
                }
            }
        }
    }
}

/// `K[(a,i),(b,k)] = P[(a,i),(b,k)] + s X[(a,k),(b,i)] + δ_ik L_ab`, `a ≤ b`,
/// from the upper triangles (`out[column][row]`, row ≤ column): each entry
/// of K's upper triangle given to `put(column, row, value)`, in
/// [`upper_entries`](super::upper_entries) order.
#[inline(always)]
fn combine(
    n: usize,
    p: &[[f64; ND]; ND],
    x: &[[f64; ND]; ND],
    s: f64,
    l: &[[f64; MAX_NODES]; MAX_NODES],
    mut put: impl FnMut(usize, usize, f64),
) {
    // (`element_pass` has checked n ≤ MAX_NODES; restated here so that the
    // fixed-size indexing below needs no bounds checks)
    assert!(n <= MAX_NODES);
    for b in 0..n {
        for a in 0..b {
            for i in 0..3 {
                for k in 0..3 {
                    let mut v = p[3 * b + k][3 * a + i] + s * x[3 * b + i][3 * a + k];
                    if i == k {
                        v += l[b][a];
                    }
                    put(3 * b + k, 3 * a + i, v);
                }
            }
        }
        // the diagonal block: its upper triangle, X_bb symmetric
        for k in 0..3 {
            for i in 0..=k {
                let (r, c) = (3 * b + i, 3 * b + k);
                let mut v = p[c][r] + s * x[c][r];
                if i == k {
                    v += l[b][b];
                }
                put(c, r, v);
            }
        }
    }
}

/// `τ / c₀₀` when every point has rank 1, the swap on its basis matrix and
/// this same ratio (then `X = (τ / c₀₀) P`); with it `σ / c₀₀` when besides
/// every basis matrix is orthogonal and this ratio is the same too (then
/// `L_ab = (σ / c₀₀) tr P_ab`, since `(M g_a) · (M g_b) = g_a · g_b`).
fn uniform_ratios(
    points: &[Option<(&QuadPoint, &SeparableTangent)>],
) -> Option<(f64, Option<f64>)> {
    let mut ratios = None;
    for (_, t) in points.iter().flatten() {
        let c = t.coefficients[0][0];
        if t.rank != 1 || t.swap_index != 0 || c == 0.0 {
            return None;
        }
        let swap = t.swap / c;
        let identity = Some(t.identity / c).filter(|q| t.orthogonal_basis && q.is_finite());
        ratios = match ratios {
            _ if !swap.is_finite() => return None,
            None => Some((swap, identity)),
            Some((s, _)) if s != swap => return None,
            Some((s, q)) => Some((s, if q == identity { q } else { None })),
        };
    }
    ratios
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `combine` emits K's upper triangle in `upper_entries` order, which
    /// the scatter's positions follow.
    #[test]
    fn combine_emits_the_upper_entries_in_order() {
        let p = [[0.0; ND]; ND];
        let l = [[0.0; MAX_NODES]; MAX_NODES];
        for n in [1, 4, MAX_NODES] {
            let mut emitted = Vec::new();
            combine(n, &p, &p, 1.0, &l, |c, r, _| emitted.push((c, r)));
            let expected = super::super::upper_entries(n);
            assert_eq!(emitted, expected, "{n} nodes");
            assert_eq!(emitted.len(), super::super::upper_count(n));
        }
    }
}
