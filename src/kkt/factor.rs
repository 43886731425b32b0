//! The supernodal Cholesky factor L Lᵀ of the condensed velocity block
//! A_w (see [`super`]): the symbolic analysis in the AMD order (once per
//! pattern), the numeric factorisation (each step) and the substitutions.
//!
//! The substitutions are done here, supernode by supernode with faer's
//! dense kernels (the operations of faer's own supernodal solve, at the
//! same speed on dense right-hand sides), so that a forward substitution
//! can skip the supernodes a sparse right-hand side never reaches: those
//! off the elimination-tree paths from its nonzero rows to the roots
//! ([`Factor::paths`]).
//!
//! Cholesky LLᵀ with *dynamic regularisation*: every pivot of A_w is
//! expected positive; a pivot below `epsilon` (negative or tiny: an
//! indefinite material tangent) is replaced by `delta`, and the caller's
//! iterative refinement removes the perturbation. (faer's LDLᵀ with every
//! pivot's sign given as positive applies the same rule; the LLᵀ has no D
//! to scale by: measured numeric factorisation of the tongue 6.8 → 6.5 ms,
//! of the tentacle 0.183 → 0.169 ms.)

#![forbid(unsafe_code)]

use super::KktError;
use crate::lanes::all_finite;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltError, LltRegularization};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::{SupernodalThreshold, SymbolicSupernodalParams};
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::{Accum, MatMut, MatRef, Par, Side};

/// Supernode amalgamation of the symbolic analysis: two adjacent supernodes
/// of together at most `n` columns are merged while the merged block has a
/// share of explicit zeros below `z`. Looser than faer's default
/// `[(4, 1.0), (16, 0.8), (48, 0.1), (∞, 0.05)]`: the velocity unknowns come
/// in triples of one node, so narrow supernodes are common, and a few more
/// stored zeros cost less than the many small dense kernels they replace
/// (measured numeric factorisation of the tongue 6.9 → 6.8 ms, of the
/// tentacle 0.191 → 0.182 ms; more merging than this was slower again).
const SUPERNODE_RELAX: &[(usize, f64)] = &[(8, 1.0), (32, 0.8), (96, 0.2), (usize::MAX, 0.1)];

/// What [`Factor::analyse`] finds for a pattern.
pub(crate) struct Analysis {
    pub(crate) factor: Factor,
    /// the pattern's lower triangle in the AMD order (the form the numeric
    /// factorisation reads)
    pub(crate) pattern: SymbolicSparseColMat<usize>,
    /// the AMD order: new index → original, and original → new
    pub(crate) perm: Vec<usize>,
    pub(crate) perm_inv: Vec<usize>,
}

/// The factor's structure, its numeric values and workspace.
pub(crate) struct Factor {
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    /// the supernode of each stored unknown, and each supernode's parent in
    /// the elimination tree (`u32::MAX` for a root)
    supernode_of: Vec<u32>,
    supernode_parent: Vec<u32>,
    mem: MemBuffer,
    /// [`Factor::solve`]'s scratch, kept between solves: the right-hand
    /// sides row by row, and a supernode's products below its diagonal
    /// block
    rows: Vec<f64>,
    below: Vec<f64>,
}

impl Factor {
    /// The analysis of the n × n symmetric pattern given as upper-triangle
    /// pairs.
    pub(crate) fn analyse(n: usize, pairs: &[Pair<usize, usize>]) -> Result<Analysis, KktError> {
        let (pattern, symbolic, perm, perm_inv) = analyse_in_amd_order(n, pairs)?;
        let (supernode_of, supernode_parent) = supernode_tree(&symbolic)?;
        let factor = Factor {
            l_values: vec![0.0; symbolic.len_val()],
            mem: MemBuffer::new(
                symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            ),
            symbolic,
            supernode_of,
            supernode_parent,
            rows: Vec::new(),
            below: Vec::new(),
        };
        Ok(Analysis {
            factor,
            pattern,
            perm,
            perm_inv,
        })
    }

    /// Stored entries of L.
    pub(crate) fn nnz(&self) -> usize {
        self.l_values.len()
    }

    /// Factorises the matrix whose lower triangle (in the stored order) is
    /// `matrix`, with pivots below `epsilon` replaced by `delta`. A
    /// [`KktError::ZeroPivot`] names the stored index.
    pub(crate) fn factorise(
        &mut self,
        matrix: SparseColMatRef<'_, usize, f64>,
        delta: f64,
        epsilon: f64,
    ) -> Result<(), KktError> {
        let regularization = LltRegularization {
            dynamic_regularization_delta: delta,
            dynamic_regularization_epsilon: epsilon,
        };
        self.symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                matrix,
                Side::Lower,
                regularization,
                Par::Seq,
                MemStack::new(&mut self.mem),
                Default::default(),
            )
            .map_err(|e| match e {
                LltError::NonPositivePivot { index } => KktError::ZeroPivot { index },
            })?;
        if !all_finite(&self.l_values) {
            return Err(KktError::NonFiniteFactor);
        }
        Ok(())
    }

    /// The supernodes, in increasing order, on the elimination-tree paths
    /// from the stored unknowns `support` to the roots: the only ones a
    /// forward substitution of a right-hand side that vanishes outside
    /// `support` reaches.
    pub(crate) fn paths(&self, support: impl IntoIterator<Item = usize>) -> Vec<usize> {
        let mut on_path = vec![false; self.supernode_parent.len()];
        for k in support {
            let mut s = self.supernode_of[k];
            while s != u32::MAX && !on_path[s as usize] {
                on_path[s as usize] = true;
                s = self.supernode_parent[s as usize];
            }
        }
        (0..on_path.len()).filter(|&s| on_path[s]).collect()
    }

    /// A_w⁻¹ x in the stored order with the supernodal factor L Lᵀ:
    /// forward substitution (over `forward` only, if given), then backward
    /// substitution, each supernode a dense triangular solve and product.
    /// The right-hand sides are copied in row by row (each unknown's
    /// values contiguous), so that the scatter and gather of a supernode's
    /// rows below its diagonal block move a row of all right-hand sides at
    /// a time instead of one value per column: the same operations on each
    /// value, so the same bits (measured in three interleaved runs, the
    /// sensitivities' time over the factorisation's: the tongue's 22
    /// direct columns 0.345–0.353 → 0.306–0.314, its 42 adjoint ones about
    /// 5 % less; a single column, its own rows, as before).
    pub(crate) fn solve(&mut self, mut x: MatMut<'_, f64>, forward: Option<&[usize]>) {
        let (n, k) = (x.nrows(), x.ncols());
        if k == 1 {
            // (one column is its own rows)
            return self.substitute(column(x, 0), 1, forward);
        }
        let mut rows = std::mem::take(&mut self.rows);
        // (every entry is written before it is read)
        rows.resize(n * k, 0.0);
        for j in 0..k {
            for (i, &v) in column(x.as_mut(), j).iter().enumerate() {
                rows[i * k + j] = v;
            }
        }
        self.substitute(&mut rows, k, forward);
        for j in 0..k {
            for (i, v) in column(x.as_mut(), j).iter_mut().enumerate() {
                *v = rows[i * k + j];
            }
        }
        self.rows = rows;
    }

    /// [`Factor::solve`] on `k` right-hand sides stored row by row in `x`.
    fn substitute(&mut self, x: &mut [f64], k: usize, forward: Option<&[usize]>) {
        let SymbolicCholeskyRaw::Supernodal(symbolic) = self.symbolic.raw() else {
            unreachable!("the analysis is forced supernodal")
        };
        let factor = SupernodalLltRef::new(symbolic, &self.l_values);
        let ns = symbolic.n_supernodes();
        let widest = symbolic.nnz_per_super().iter().max().copied().unwrap_or(0);
        let below = &mut self.below;
        // (every entry is written before it is read)
        below.resize(widest * k, 0.0);
        let row = |i: usize| i * k..(i + 1) * k;
        let all: Vec<usize>;
        let forward = match forward {
            Some(f) => f,
            None => {
                all = (0..ns).collect();
                &all
            }
        };
        for &s in forward {
            let node = factor.supernode(s);
            let (size, pattern) = (node.val().ncols(), node.pattern());
            let (top, bottom) = node.val().split_at_row(size);
            let xs = &mut x[node.start() * k..(node.start() + size) * k];
            let mut xs = MatMut::from_row_major_slice_mut(xs, size, k);
            solve_lower_triangular_in_place(top, xs.as_mut(), Par::Seq);
            let t = &mut below[..pattern.len() * k];
            matmul(
                MatMut::from_row_major_slice_mut(t, pattern.len(), k),
                Accum::Replace,
                bottom,
                xs.as_ref(),
                1.0,
                Par::Seq,
            );
            if k == 1 {
                for (&i, tv) in pattern.iter().zip(t.iter()) {
                    x[i] -= tv;
                }
            } else {
                for (&i, ti) in pattern.iter().zip(t.chunks_exact(k)) {
                    for (xv, tv) in x[row(i)].iter_mut().zip(ti) {
                        *xv -= tv;
                    }
                }
            }
        }
        for s in (0..ns).rev() {
            let node = factor.supernode(s);
            let (size, pattern) = (node.val().ncols(), node.pattern());
            let (top, bottom) = node.val().split_at_row(size);
            let t = &mut below[..pattern.len() * k];
            if k == 1 {
                for (&i, tv) in pattern.iter().zip(t.iter_mut()) {
                    *tv = x[i];
                }
            } else {
                for (&i, ti) in pattern.iter().zip(t.chunks_exact_mut(k)) {
                    ti.copy_from_slice(&x[row(i)]);
                }
            }
            let xs = &mut x[node.start() * k..(node.start() + size) * k];
            let mut xs = MatMut::from_row_major_slice_mut(xs, size, k);
            matmul(
                xs.as_mut(),
                Accum::Add,
                bottom.transpose(),
                MatRef::from_row_major_slice(t, pattern.len(), k),
                -1.0,
                Par::Seq,
            );
            solve_upper_triangular_in_place(top.transpose(), xs.as_mut(), Par::Seq);
        }
    }
}

/// The stored index of entry (`row`, `col`) (original numbering, either
/// triangle) of a lower-triangle `pattern` in the order `perm_inv`
/// (original → new), if it is in the pattern.
pub(crate) fn stored_position(
    pattern: &SymbolicSparseColMat<usize>,
    perm_inv: &[usize],
    row: usize,
    col: usize,
) -> Option<usize> {
    let (a, b) = (perm_inv[row], perm_inv[col]);
    let (r, c) = (a.max(b), a.min(b));
    let (start, end) = (pattern.col_ptr()[c], pattern.col_ptr()[c + 1]);
    pattern.row_idx()[start..end]
        .binary_search(&r)
        .ok()
        .map(|k| start + k)
}

/// Column `j` of a column-major matrix as a slice.
fn column(x: MatMut<'_, f64>, j: usize) -> &mut [f64] {
    x.col_mut(j)
        .try_as_col_major_mut()
        .expect("a column-major right-hand side")
        .as_slice_mut()
}

/// The supernode of each column and each supernode's parent (the supernode
/// of the first row below its diagonal block; `u32::MAX` for a root).
type SupernodeTree = (Vec<u32>, Vec<u32>);

fn supernode_tree(symbolic: &SymbolicCholesky<usize>) -> Result<SupernodeTree, KktError> {
    let SymbolicCholeskyRaw::Supernodal(s) = symbolic.raw() else {
        return Err(KktError::Symbolic("the analysis is not supernodal".into()));
    };
    let mut of = vec![0u32; s.nrows()];
    for k in 0..s.n_supernodes() {
        of[s.supernode_begin()[k]..s.supernode_end()[k]].fill(k as u32);
    }
    let parent = (0..s.n_supernodes())
        .map(|k| {
            let below = &s.row_idx()[s.col_ptr_for_row_idx()[k]..][..s.nnz_per_super()[k]];
            below.first().map_or(u32::MAX, |&r| of[r])
        })
        .collect();
    Ok((of, parent))
}

/// The pattern's lower triangle in its AMD order, the symbolic analysis,
/// and the order (see [`Analysis`]).
type Ordered = (
    SymbolicSparseColMat<usize>,
    SymbolicCholesky<usize>,
    Vec<usize>,
    Vec<usize>,
);

fn analyse_in_amd_order(n: usize, pairs: &[Pair<usize, usize>]) -> Result<Ordered, KktError> {
    let symbolic_error = |e: &dyn std::fmt::Debug| KktError::Symbolic(format!("{e:?}"));
    let pattern_of = |pairs: &[Pair<usize, usize>]| {
        SymbolicSparseColMat::try_new_from_indices(n, n, pairs)
            .map(|(pattern, _)| pattern)
            .map_err(|e| symbolic_error(&e))
    };
    // faer analyses the upper triangle of a pattern
    let analyse = |upper: &SymbolicSparseColMat<usize>, ordering| {
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            supernodal_params: SymbolicSupernodalParams {
                relax: Some(SUPERNODE_RELAX),
            },
            ..Default::default()
        };
        factorize_symbolic_cholesky(upper.as_ref(), Side::Upper, ordering, params)
            .map_err(|e| symbolic_error(&e))
    };
    // the AMD order of the upper triangle…
    let amd = analyse(&pattern_of(pairs)?, SymmetricOrdering::Amd)?;
    let (perm, perm_inv): (Vec<usize>, Vec<usize>) = match amd.perm() {
        Some(p) => {
            let (fwd, inv) = p.arrays();
            (fwd.to_vec(), inv.to_vec())
        }
        None => ((0..n).collect(), (0..n).collect()),
    };
    // …and the pattern stored in it, lower triangle, factorised as it is
    let permuted = |p: &Pair<usize, usize>, lower: bool| {
        let (a, b) = (perm_inv[p.row], perm_inv[p.col]);
        let (hi, lo) = (a.max(b), a.min(b));
        if lower {
            Pair { row: hi, col: lo }
        } else {
            Pair { row: lo, col: hi }
        }
    };
    let lower: Vec<_> = pairs.iter().map(|p| permuted(p, true)).collect();
    let upper: Vec<_> = pairs.iter().map(|p| permuted(p, false)).collect();
    let pattern = pattern_of(&lower)?;
    let symbolic = analyse(&pattern_of(&upper)?, SymmetricOrdering::Identity)?;
    Ok((pattern, symbolic, perm, perm_inv))
}
