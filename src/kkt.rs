//! The sparse symmetric KKT system of one constrained step, factorised with
//! faer's supernodal LDLᵀ.
//!
//! The matrix is
//!
//! ```text
//!     K = [ A   Gᵀ ]     A = M + h D + h² K_t   (n_u × n_u, symmetric positive definite)
//!         [ G   0  ]     G = ∂g/∂q              (n_c × n_u, one row per volume constraint)
//! ```
//!
//! It is symmetric indefinite (quasi-definite): LDLᵀ with *dynamic
//! regularisation by sign* — pivots of velocity rows are expected positive,
//! pivots of constraint rows negative; a pivot of the wrong sign or of
//! magnitude below `epsilon` is replaced by `±delta` — factors it without
//! pivoting. One step of iterative refinement against the exact matrix
//! removes the regularisation's error (residual ≈ 1e-15 relative).
//!
//! The sparsity pattern is fixed per model: the symbolic analysis (AMD
//! ordering, supernodal structure) is done once in [`KktSolver::new`]; each
//! step refills the values through positions precomputed by the caller
//! ([`KktSolver::position`]) and refactorises numerically. The values are
//! stored already in the AMD order, as the lower triangle, which is the
//! form the supernodal factorisation works on, so a step never permutes
//! the matrix (faer would copy it into that form at every factorisation);
//! right-hand sides are permuted on the way in and out. Everything runs sequentially
//! (`Par::Seq`): faer's parallel mode is slower at these sizes.

#![forbid(unsafe_code)]

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::linalg::matmul::sparse_dense_matmul;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::{Accum, Mat, MatMut, MatRef, Par, Side};

/// Relative pivot threshold of the dynamic regularisation (times the largest
/// diagonal magnitude): below it a pivot counts as zero. 1e-13 sits just above
/// round-off of the assembled diagonal.
const REG_EPSILON: f64 = 1e-13;
/// Relative value a regularised pivot is set to (times the largest diagonal
/// magnitude); iterative refinement removes the perturbation it causes.
const REG_DELTA: f64 = 1e-9;

/// Steps of iterative refinement after each solve: one removes the
/// regularisation's perturbation (relative residual ≈ 1e-15 on the
/// equilibrated tentacle and tongue systems).
const REFINEMENT_STEPS: usize = 1;

/// Why a factorisation failed.
#[derive(Debug, Clone, PartialEq)]
pub enum KktError {
    /// A matrix value is NaN or infinite.
    NonFinite { position: usize },
    /// The factors came out NaN or infinite (a matrix too ill-conditioned
    /// for the regularised factorisation, e.g. after inverted elements).
    NonFiniteFactor,
    /// faer reported a zero pivot.
    ZeroPivot { index: usize },
    /// The symbolic analysis failed (out of memory or bad pattern).
    Symbolic(String),
}

impl std::fmt::Display for KktError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            KktError::NonFinite { position } => {
                write!(
                    f,
                    "KKT matrix has a non-finite value (stored entry {position})"
                )
            }
            KktError::NonFiniteFactor => write!(
                f,
                "KKT factorisation produced non-finite factors (the step matrix is too ill-conditioned)"
            ),
            KktError::ZeroPivot { index } => {
                write!(f, "KKT factorisation hit a zero pivot at row {index}")
            }
            KktError::Symbolic(e) => write!(f, "KKT symbolic analysis failed: {e}"),
        }
    }
}

impl std::error::Error for KktError {}

/// A KKT matrix with a fixed pattern, its values, and its LDLᵀ factors.
pub struct KktSolver {
    n_u: usize,
    n_c: usize,
    /// the lower triangle in the AMD order
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
    /// new index → original index, and original → new
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    /// Values of the permuted lower triangle, in the pattern's CSC order.
    values: Vec<f64>,
    l_values: Vec<f64>,
    signs: Vec<i8>,
    /// stored position of each diagonal entry (permuted order)
    diagonal_positions: Vec<usize>,
    factor_mem: MemBuffer,
    factorised: bool,
}

impl std::fmt::Debug for KktSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KktSolver")
            .field("n_u", &self.n_u)
            .field("n_c", &self.n_c)
            .field("nnz", &self.values.len())
            .field("nnz_l", &self.l_values.len())
            .finish()
    }
}

impl KktSolver {
    /// Analyses the pattern given as (row, column) pairs of the upper triangle
    /// (row ≤ column; duplicates allowed) of an (n_u + n_c)² matrix. The
    /// diagonal is always part of the pattern.
    pub fn new(n_u: usize, n_c: usize, entries: &[(usize, usize)]) -> Result<Self, KktError> {
        let n = n_u + n_c;
        let mut pairs: Vec<Pair<usize, usize>> = entries
            .iter()
            .map(|&(r, c)| {
                debug_assert!(r <= c && c < n);
                Pair { row: r, col: c }
            })
            .collect();
        pairs.extend((0..n).map(|i| Pair { row: i, col: i }));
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
                ..Default::default()
            };
            factorize_symbolic_cholesky(upper.as_ref(), Side::Upper, ordering, params)
                .map_err(|e| symbolic_error(&e))
        };
        // the AMD order of the upper triangle…
        let amd = analyse(&pattern_of(&pairs)?, SymmetricOrdering::Amd)?;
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
        let nnz = pattern.row_idx().len();
        let l_values = vec![0.0; symbolic.len_val()];
        let factor_mem = MemBuffer::new(
            symbolic
                .factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default())
                .or(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq)),
        );
        let signs = perm
            .iter()
            .map(|&old| if old < n_u { 1i8 } else { -1 })
            .collect();
        let diagonal_positions = (0..n)
            .map(|c| {
                let (start, end) = (pattern.col_ptr()[c], pattern.col_ptr()[c + 1]);
                start
                    + pattern.row_idx()[start..end]
                        .binary_search(&c)
                        .expect("diagonal in pattern")
            })
            .collect();
        Ok(KktSolver {
            diagonal_positions,
            n_u,
            n_c,
            pattern,
            symbolic,
            perm,
            perm_inv,
            values: vec![0.0; nnz],
            l_values,
            signs,
            factor_mem,
            factorised: false,
        })
    }

    /// Number of velocity unknowns.
    pub fn n_u(&self) -> usize {
        self.n_u
    }

    /// Number of constraint rows.
    pub fn n_c(&self) -> usize {
        self.n_c
    }

    /// Total size n_u + n_c.
    pub fn dim(&self) -> usize {
        self.n_u + self.n_c
    }

    /// Number of nonzeros of the factor L (a cost measure).
    pub fn factor_nnz(&self) -> usize {
        self.l_values.len()
    }

    /// Index into [`Self::values_mut`] of the entry (row, col), given in
    /// either order; `None` if it is not in the pattern.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let (a, b) = (self.perm_inv[row], self.perm_inv[col]);
        let (r, c) = (a.max(b), a.min(b));
        let start = self.pattern.col_ptr()[c];
        let end = self.pattern.col_ptr()[c + 1];
        self.pattern.row_idx()[start..end]
            .binary_search(&r)
            .ok()
            .map(|k| start + k)
    }

    /// The stored values (permuted lower triangle, CSC order), for the
    /// caller to fill through [`Self::position`].
    /// Writing them invalidates the factorisation.
    pub fn values_mut(&mut self) -> &mut [f64] {
        self.factorised = false;
        &mut self.values
    }

    /// Numeric LDLᵀ factorisation of the current values.
    pub fn factorise(&mut self) -> Result<(), KktError> {
        self.factorised = false;
        if let Some(position) = self.values.iter().position(|v| !v.is_finite()) {
            return Err(KktError::NonFinite { position });
        }
        let scale = self.diagonal_scale();
        let matrix = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        let regularization = LdltRegularization {
            dynamic_regularization_signs: Some(&self.signs),
            dynamic_regularization_delta: REG_DELTA * scale,
            dynamic_regularization_epsilon: REG_EPSILON * scale,
        };
        self.symbolic
            .factorize_numeric_ldlt(
                &mut self.l_values,
                matrix,
                Side::Lower,
                regularization,
                Par::Seq,
                MemStack::new(&mut self.factor_mem),
                Default::default(),
            )
            .map_err(|e| match e {
                faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index } => {
                    KktError::ZeroPivot {
                        index: self.perm.get(index).copied().unwrap_or(index),
                    }
                }
            })?;
        // one vectorised pass: v·0 is 0 for a finite v and NaN for NaN or ±∞
        if self.l_values.iter().map(|v| v * 0.0).sum::<f64>() != 0.0 {
            return Err(KktError::NonFiniteFactor);
        }
        self.factorised = true;
        Ok(())
    }

    fn diagonal_scale(&self) -> f64 {
        let scale = self
            .diagonal_positions
            .iter()
            .fold(0.0f64, |m, &p| m.max(self.values[p].abs()));
        if scale > 0.0 {
            scale
        } else {
            1.0
        }
    }

    /// Solves K x = b for every column of `rhs` in place, with one step of
    /// iterative refinement. Panics if not factorised (a programming error).
    pub fn solve_in_place(&mut self, mut rhs: MatMut<'_, f64>) {
        assert!(
            self.factorised,
            "KKT solve before a successful factorisation"
        );
        let b = rhs.to_owned();
        self.back_substitute(rhs.as_mut());
        for _ in 0..REFINEMENT_STEPS {
            // r = b − K x, then x += K⁻¹ r
            let mut r = b.clone();
            self.multiply_sub(rhs.as_ref(), r.as_mut());
            self.back_substitute(r.as_mut());
            rhs += &r;
        }
    }

    /// One solve with the factors, no refinement: the regularised pivots
    /// leave a relative residual of about 1e-9.
    pub fn back_substitute(&mut self, mut rhs: MatMut<'_, f64>) {
        let ncols = rhs.ncols();
        let mut permuted = self.permuted(rhs.as_ref());
        let ldlt = LdltRef::new(&self.symbolic, &self.l_values);
        let req = self.symbolic.solve_in_place_scratch::<f64>(ncols, Par::Seq);
        if req.size_bytes() <= self.factor_mem.len() {
            ldlt.solve_in_place_with_conj(
                faer::Conj::No,
                permuted.as_mut(),
                Par::Seq,
                MemStack::new(&mut self.factor_mem),
            );
        } else {
            let mut mem = MemBuffer::new(req);
            ldlt.solve_in_place_with_conj(
                faer::Conj::No,
                permuted.as_mut(),
                Par::Seq,
                MemStack::new(&mut mem),
            );
        }
        for (k, &old) in self.perm.iter().enumerate() {
            for j in 0..ncols {
                rhs[(old, j)] = permuted[(k, j)];
            }
        }
    }

    /// Rows of `x` in the stored (AMD) order.
    fn permuted(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        Mat::from_fn(x.nrows(), x.ncols(), |k, j| x[(self.perm[k], j)])
    }

    /// out −= K x, with K the full symmetric matrix of the stored
    /// (permuted lower) triangle; `x` and `out` in the original order.
    pub fn multiply_sub(&self, x: MatRef<'_, f64>, mut out: MatMut<'_, f64>) {
        // K' = L + Lᵀ − diag(L) in the stored order: two sparse products,
        // then the diagonal back
        let xp = self.permuted(x);
        let mut yp = Mat::<f64>::zeros(x.nrows(), x.ncols());
        let lower = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        sparse_dense_matmul(yp.as_mut(), Accum::Add, lower, xp.as_ref(), 1.0, Par::Seq);
        sparse_dense_matmul(
            yp.as_mut(),
            Accum::Add,
            lower.transpose(),
            xp.as_ref(),
            1.0,
            Par::Seq,
        );
        for (k, &p) in self.diagonal_positions.iter().enumerate() {
            let d = self.values[p];
            for j in 0..x.ncols() {
                yp[(k, j)] -= d * xp[(k, j)];
            }
        }
        for (k, &old) in self.perm.iter().enumerate() {
            for j in 0..x.ncols() {
                out[(old, j)] -= yp[(k, j)];
            }
        }
    }

    /// max over columns of ‖K x − b‖∞ / (‖K‖∞-ish scale · ‖x‖∞ + ‖b‖∞): the
    /// relative residual of a solve, for tests and diagnostics.
    pub fn relative_residual(&self, x: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
        let mut r = b.to_owned();
        self.multiply_sub(x, r.as_mut());
        let kmax = self.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut worst: f64 = 0.0;
        for k in 0..x.ncols() {
            let rn = (0..r.nrows()).fold(0.0f64, |m, i| m.max(r[(i, k)].abs()));
            let xn = (0..x.nrows()).fold(0.0f64, |m, i| m.max(x[(i, k)].abs()));
            let bn = (0..b.nrows()).fold(0.0f64, |m, i| m.max(b[(i, k)].abs()));
            let denom = kmax * xn + bn;
            if denom > 0.0 {
                worst = worst.max(rn / denom);
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    /// A small saddle-point system: A = tridiagonal SPD, one constraint row
    /// coupling all velocities.
    fn small_system() -> (KktSolver, Vec<(usize, usize, f64)>) {
        let n_u = 6;
        let mut entries = Vec::new();
        for i in 0..n_u {
            entries.push((i, i, 4.0 + i as f64));
            if i + 1 < n_u {
                entries.push((i, i + 1, -1.0));
            }
            entries.push((i, n_u, 1.0 + 0.1 * i as f64));
        }
        let pattern: Vec<_> = entries.iter().map(|&(r, c, _)| (r, c)).collect();
        let mut kkt = KktSolver::new(n_u, 1, &pattern).unwrap();
        for &(r, c, v) in &entries {
            let p = kkt.position(r, c).unwrap();
            kkt.values_mut()[p] += v;
        }
        (kkt, entries)
    }

    #[test]
    fn saddle_point_solve_reaches_round_off() {
        let (mut kkt, _) = small_system();
        kkt.factorise().unwrap();
        let b = Mat::from_fn(7, 2, |i, j| (i as f64 + 1.0) * (j as f64 + 0.5));
        let mut x = b.clone();
        kkt.solve_in_place(x.as_mut());
        let res = kkt.relative_residual(x.as_ref(), b.as_ref());
        assert!(res < 1e-14, "residual {res}");
    }

    #[test]
    fn position_is_symmetric_and_none_outside_pattern() {
        let (kkt, _) = small_system();
        assert_eq!(kkt.position(0, 1), kkt.position(1, 0));
        assert!(kkt.position(0, 3).is_none());
    }

    #[test]
    fn non_finite_value_is_reported() {
        let (mut kkt, _) = small_system();
        let p = kkt.position(2, 2).unwrap();
        kkt.values_mut()[p] = f64::NAN;
        assert_eq!(kkt.factorise(), Err(KktError::NonFinite { position: p }));
    }
}
