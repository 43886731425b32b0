//! The sparse symmetric KKT system of one constrained step: the volume
//! constraints condensed into the velocity block, which faer's supernodal
//! Cholesky LLᵀ factorises; iterative refinement against the exact system.
//!
//! The system is
//!
//! ```text
//!     K = [ A   Gᵀ ]     A = M + h D + h² K_t   (n_u × n_u, symmetric positive definite)
//!         [ G   0  ]     G = ∂g/∂q              (n_c × n_u, one row per volume constraint)
//! ```
//!
//! **Condensation.** K is indefinite; it is not factorised itself. Its
//! neighbour with the constraint block −W⁻¹, W = w I,
//!
//! ```text
//!     P = [ A   Gᵀ   ]   =   condensed:  A_w = A + w GᵀG  (positive definite, A's pattern)
//!         [ G   −W⁻¹ ]       P⁻¹ [r_u; r_c]:  u = A_w⁻¹ (r_u + w Gᵀ r_c),  μ = w (G u − r_c)
//! ```
//!
//! is, and it needs only the factors of A_w, whose pattern is A's (each
//! constraint row couples the nodes of one element, which A couples already):
//! 3233 → 2493 rows for the tongue; measured in isolation against
//! factorising K itself with regularised pivots, the numeric factorisation
//! 7.6 → 6.9 ms and one solve 0.44 → 0.32 ms, while forming A_w (a copy and
//! w GᵀG) costs about 0.2 ms. w = 1/(δ s), s the largest diagonal of A and δ = [`PENALTY_DELTA`],
//! is the constraint pivot the LDLᵀ of K regularised to (−δ s), so one
//! solve with P is as accurate as one with those factors was: relative
//! error ≈ 1e-9, which the unrefined sensitivities accept. One step of
//! iterative refinement against K itself (r = b − K x, x += P⁻¹ r) contracts
//! that by another ~1e-9: measured relative residual 2e-14–7e-14 on the hard
//! tentacle, 4e-12–2e-10 on the tongue, whose system is worse conditioned
//! (without constraints a solve is at round-off, 1e-16–1e-15, at once). A
//! and G are kept as assembled (A_w is a separate copy), so K x is exact.
//!
//! A_w is factorised by Cholesky LLᵀ with dynamic regularisation of
//! non-positive pivots (`src/kkt/factor.rs`); the refinement removes the
//! perturbation.
//!
//! **Updated constraint rows.** G can be rewritten after the
//! factorisation ([`KktSolver::constraint_values_mut`]): K, the system
//! the refinement solves, then has the new G, while P keeps the A_w and
//! the G it was factorised with (a copy), so P⁻¹ is a preconditioner of K
//! whose error is the change of G. [`KktSolver::refine_until`] iterates
//! until the residual is small enough. (A reused step matrix, see
//! [`crate::integrator`], takes G at its own q_k this way: a lagged G
//! would put the pressure's force Gᵀμ in the wrong direction.)
//!
//! The sparsity pattern is fixed per model: the symbolic analysis (AMD
//! ordering, supernodal structure) is done once in [`KktSolver::new`]; each
//! step refills the values through positions precomputed by the caller
//! ([`KktSolver::position`]) and refactorises numerically. A's values are
//! stored already in the AMD order, as the lower triangle, which is the
//! form the supernodal factorisation works on, so a step never permutes
//! the matrix (faer would copy it into that form at every factorisation);
//! right-hand sides are permuted on the way in and out. A forward
//! substitution can skip the supernodes a sparse right-hand side never
//! reaches ([`KktSolver::back_substitute_supported`]). Everything runs
//! sequentially (`Par::Seq`): faer's parallel mode is slower at these sizes.

#![forbid(unsafe_code)]

pub(crate) mod factor;

use crate::lanes::max_abs;
use factor::Factor;
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::{Mat, MatMut, MatRef};

/// Relative pivot threshold of the dynamic regularisation (times the largest
/// diagonal magnitude): below it a pivot counts as zero. 1e-13 sits just above
/// round-off of the assembled diagonal.
const REG_EPSILON: f64 = 1e-13;
/// Relative value a regularised pivot is set to (times the largest diagonal
/// magnitude); iterative refinement removes the perturbation it causes.
const REG_DELTA: f64 = 1e-9;
/// The condensation's constraint compliance relative to the largest
/// diagonal of A (w = 1/(δ s), see the module doc): 1e-9, the pivot the
/// regularised LDLᵀ of the full KKT matrix gave a constraint row, so an
/// unrefined solve keeps its measured accuracy (≈ 1e-9 relative); smaller
/// would make A_w more ill-conditioned for no gain after refinement.
const PENALTY_DELTA: f64 = 1e-9;

/// Steps of iterative refinement after each solve: one removes the
/// condensation's and the regularisation's perturbation (relative residual
/// 1e-14 on the hard tentacle, 1e-12–1e-10 on the tongue; module doc).
const REFINEMENT_STEPS: usize = 1;

/// Why a factorisation failed.
#[derive(Debug, Clone, PartialEq)]
pub enum KktError {
    /// A matrix value is NaN or infinite.
    NonFinite { position: usize },
    /// The factors came out NaN or infinite (a matrix too ill-conditioned
    /// for the regularised factorisation, e.g. after inverted elements).
    NonFiniteFactor,
    /// A pivot was not a positive number even after regularisation (NaN).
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

/// The rows of G, stored by constraint: row e holds the entries
/// `start[e]..start[e + 1]` of `dof` (velocity unknowns, increasing), and
/// `stored` is each entry's unknown in the AMD order.
#[derive(Debug)]
struct ConstraintRows {
    start: Vec<usize>,
    dof: Vec<usize>,
    stored: Vec<usize>,
}

impl ConstraintRows {
    fn row(&self, e: usize) -> std::ops::Range<usize> {
        self.start[e]..self.start[e + 1]
    }
}

/// A KKT matrix with a fixed pattern, its values, and the LLᵀ factors of
/// its condensed velocity block.
pub struct KktSolver {
    n_u: usize,
    n_c: usize,
    /// the lower triangle of A in the AMD order
    pattern: SymbolicSparseColMat<usize>,
    /// the LLᵀ factor of A_w
    factor: Factor,
    /// new index → original index, and original → new (velocity unknowns)
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    g_rows: ConstraintRows,
    /// The stored values of K: A (permuted lower triangle, in the
    /// pattern's CSC order), then G (row by row, as `g_rows`).
    values: Vec<f64>,
    /// G as it was when A_w was factorised (P's G; see the module doc)
    g_factorised: Vec<f64>,
    /// per constraint entry pair (k ≤ l of one row): the stored entry of A
    /// that w g_k g_l is added to in A_w
    penalty_pairs: Vec<(u32, u32, u32)>,
    /// A_w = A + w GᵀG (with constraints; else A is factorised as stored)
    condensed: Vec<f64>,
    /// the current w (1/(δ s))
    weight: f64,
    /// stored position of each diagonal entry of A, in the permuted order
    diagonal_positions: Vec<usize>,
    /// largest stored magnitude of the factorised values (residual scale)
    max_abs: f64,
    factorised: bool,
    /// identifies the current factorisation, unique in the process
    factorisation_id: u64,
}

/// The source of [`KktSolver::factorisation_id`].
static NEXT_FACTORISATION: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl std::fmt::Debug for KktSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KktSolver")
            .field("n_u", &self.n_u)
            .field("n_c", &self.n_c)
            .field("nnz", &self.values.len())
            .field("nnz_l", &self.factor.nnz())
            .finish()
    }
}

impl KktSolver {
    /// Analyses the pattern given as (row, column) pairs of the upper triangle
    /// (row ≤ column; duplicates allowed) of an (n_u + n_c)² matrix: A's
    /// entries (both < n_u) and G's (row < n_u ≤ column; the constraint
    /// block is zero). A's diagonal is always part of the pattern, and so are
    /// the pairs of unknowns that share a constraint row.
    pub fn new(n_u: usize, n_c: usize, entries: &[(usize, usize)]) -> Result<Self, KktError> {
        let mut pairs: Vec<Pair<usize, usize>> = Vec::with_capacity(entries.len() + n_u);
        let mut g_entries: Vec<(usize, usize)> = Vec::new();
        for &(r, c) in entries {
            debug_assert!(r <= c && c < n_u + n_c);
            if c < n_u {
                pairs.push(Pair { row: r, col: c });
            } else if r < n_u {
                g_entries.push((c - n_u, r));
            } else {
                return Err(KktError::Symbolic(format!(
                    "entry ({r}, {c}) in the zero constraint block"
                )));
            }
        }
        g_entries.sort_unstable();
        g_entries.dedup();
        let mut start = vec![0; n_c + 1];
        for &(e, _) in &g_entries {
            start[e + 1] += 1;
        }
        for e in 0..n_c {
            start[e + 1] += start[e];
        }
        let mut g_rows = ConstraintRows {
            start,
            dof: g_entries.iter().map(|&(_, d)| d).collect(),
            stored: Vec::new(),
        };
        // the condensed block couples the unknowns of each constraint row
        for e in 0..n_c {
            let dofs = &g_rows.dof[g_rows.row(e)];
            for (k, &r) in dofs.iter().enumerate() {
                pairs.extend(dofs[k..].iter().map(|&c| Pair { row: r, col: c }));
            }
        }
        pairs.extend((0..n_u).map(|i| Pair { row: i, col: i }));

        let factor::Analysis {
            factor,
            pattern,
            perm,
            perm_inv,
        } = Factor::analyse(n_u, &pairs)?;
        // the scatter lists index with u32
        if pattern.row_idx().len() + g_entries.len() > u32::MAX as usize {
            return Err(KktError::Symbolic("more than 2³² stored entries".into()));
        }
        g_rows.stored = g_rows.dof.iter().map(|&d| perm_inv[d]).collect();
        let mut solver = KktSolver {
            n_u,
            n_c,
            diagonal_positions: Vec::new(),
            values: vec![0.0; pattern.row_idx().len() + g_rows.dof.len()],
            g_factorised: vec![0.0; g_rows.dof.len()],
            condensed: if n_c > 0 {
                vec![0.0; pattern.row_idx().len()]
            } else {
                Vec::new()
            },
            pattern,
            factor,
            perm,
            perm_inv,
            g_rows,
            penalty_pairs: Vec::new(),
            weight: 0.0,
            max_abs: 0.0,
            factorised: false,
            factorisation_id: 0,
        };
        let a_position = |s: &KktSolver, r, c| s.position(r, c).expect("entry in pattern");
        solver.diagonal_positions = (0..n_u)
            .map(|k| {
                let i = solver.perm[k];
                a_position(&solver, i, i)
            })
            .collect();
        let mut penalty_pairs = Vec::new();
        for e in 0..n_c {
            let range = solver.g_rows.row(e);
            for k in range.clone() {
                for l in k..range.end {
                    let (r, c) = (solver.g_rows.dof[k], solver.g_rows.dof[l]);
                    penalty_pairs.push((k as u32, l as u32, a_position(&solver, r, c) as u32));
                }
            }
        }
        penalty_pairs.sort_unstable_by_key(|&(_, _, p)| p);
        solver.penalty_pairs = penalty_pairs;
        Ok(solver)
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
        self.factor.nnz()
    }

    /// Stored entries of A: the first position of G in the stored values.
    pub fn nnz_a(&self) -> usize {
        self.pattern.row_idx().len()
    }

    /// Index into [`Self::values_mut`] of the entry (row, col), given in
    /// either order; `None` if it is not in the pattern (the constraint
    /// block is not stored: it is zero).
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let (lo, hi) = (row.min(col), row.max(col));
        if hi >= self.n_u {
            if lo >= self.n_u {
                return None;
            }
            let range = self.g_rows.row(hi - self.n_u);
            let start = range.start;
            return self.g_rows.dof[range]
                .binary_search(&lo)
                .ok()
                .map(|k| self.nnz_a() + start + k);
        }
        factor::stored_position(&self.pattern, &self.perm_inv, row, col)
    }

    /// Identifies the current factorisation (unique in the process; 0
    /// before the first): solutions kept under it stay valid while it is
    /// unchanged.
    pub fn factorisation_id(&self) -> u64 {
        if self.factorised {
            self.factorisation_id
        } else {
            0
        }
    }

    /// The stored values (A's permuted lower triangle in CSC order, then
    /// G's rows), for the caller to fill through [`Self::position`].
    /// Writing them invalidates the factorisation.
    pub fn values_mut(&mut self) -> &mut [f64] {
        self.factorised = false;
        &mut self.values
    }

    /// G's stored values in K (position − [`Self::nnz_a`] of
    /// [`Self::position`]). Unlike [`Self::values_mut`], writing them keeps
    /// the factorisation, which then solves with the G it was made with
    /// (see the module doc).
    pub fn constraint_values_mut(&mut self) -> &mut [f64] {
        let nnz_a = self.nnz_a();
        &mut self.values[nnz_a..]
    }

    /// Condenses the constraints into A_w and factorises it (LLᵀ).
    pub fn factorise(&mut self) -> Result<(), KktError> {
        self.factorised = false;
        // one pass: the largest magnitude is finite iff every value is
        let largest = max_abs(&self.values);
        if !largest.is_finite() {
            let position = self.values.iter().position(|v| !v.is_finite());
            return Err(KktError::NonFinite {
                position: position.unwrap_or(0),
            });
        }
        self.max_abs = largest;
        let scale = self.diagonal_scale();
        let nnz_a = self.nnz_a();
        let a_values = if self.n_c > 0 {
            self.weight = 1.0 / (PENALTY_DELTA * scale);
            let (a, g) = self.values.split_at(nnz_a);
            self.condensed.copy_from_slice(a);
            self.g_factorised.copy_from_slice(g);
            for &(k, l, p) in &self.penalty_pairs {
                self.condensed[p as usize] += self.weight * g[k as usize] * g[l as usize];
            }
            &self.condensed[..]
        } else {
            &self.values[..nnz_a]
        };
        let matrix = SparseColMatRef::new(self.pattern.as_ref(), a_values);
        let perm = &self.perm;
        self.factor
            .factorise(matrix, REG_DELTA * scale, REG_EPSILON * scale)
            .map_err(|e| match e {
                KktError::ZeroPivot { index } => KktError::ZeroPivot {
                    index: perm.get(index).copied().unwrap_or(index),
                },
                e => e,
            })?;
        self.factorised = true;
        self.factorisation_id =
            NEXT_FACTORISATION.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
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
        self.refine_in_place(rhs, b.as_ref());
    }

    /// Iterative refinement of an approximate solution `x` of K x = b, such
    /// as one back-substitution or a combination of them:
    /// `REFINEMENT_STEPS` times r = b − K x, x += P⁻¹ r.
    fn refine_in_place(&mut self, mut x: MatMut<'_, f64>, b: MatRef<'_, f64>) {
        assert!(
            self.factorised,
            "KKT refinement before a successful factorisation"
        );
        for _ in 0..REFINEMENT_STEPS {
            let mut r = self.residual(x.as_ref(), b);
            self.back_substitute(r.as_mut());
            x += &r;
        }
    }

    /// Iterative refinement of `x` towards K x = b until the relative
    /// residual ([`Self::relative_residual`]) is at most `tolerance`, at
    /// most `max_steps` steps (r = b − K x, x += P⁻¹ r); returns the
    /// relative residual of the final `x`. One step and a residual, as
    /// [`Self::refine_in_place`] and [`Self::relative_residual`] would
    /// give, cost the same.
    pub fn refine_until(
        &mut self,
        mut x: MatMut<'_, f64>,
        b: MatRef<'_, f64>,
        max_steps: usize,
        tolerance: f64,
    ) -> f64 {
        assert!(
            self.factorised,
            "KKT refinement before a successful factorisation"
        );
        let mut steps = 0;
        loop {
            let mut r = self.residual(x.as_ref(), b);
            let residual = self.relative(r.as_ref(), x.as_ref(), b);
            if residual.is_nan() || residual <= tolerance || steps == max_steps {
                return residual;
            }
            self.back_substitute(r.as_mut());
            x += &r;
            steps += 1;
        }
    }

    /// One solve with P (module doc), no refinement: relative error ≈ 1e-9.
    pub fn back_substitute(&mut self, rhs: MatMut<'_, f64>) {
        self.solve_condensed(rhs, None);
    }

    /// [`Self::back_substitute`] for right-hand sides whose velocity rows
    /// vanish outside `support` (unknowns, original numbering) and whose
    /// constraint rows vanish (e.g. the adjoint right-hand sides J_mᵀ): the
    /// forward substitution visits only the supernodes on the paths from
    /// `support` to the roots of the elimination tree (measured on the
    /// tongue's 14 target nodes: 60% of L). The same result as
    /// [`Self::back_substitute`] up to round-off. A nonzero outside the
    /// support is a programming error (checked in debug builds).
    pub fn back_substitute_supported(&mut self, rhs: MatMut<'_, f64>, support: &[usize]) {
        debug_assert!({
            let mut inside = vec![false; self.n_u];
            support.iter().for_each(|&d| inside[d] = true);
            (0..rhs.ncols()).all(|j| {
                (0..rhs.nrows()).all(|i| rhs[(i, j)] == 0.0 || (i < self.n_u && inside[i]))
            })
        });
        let path = self.factor.paths(support.iter().map(|&d| self.perm_inv[d]));
        self.solve_condensed(rhs, Some(&path));
    }

    /// P⁻¹ rhs (module doc); the forward substitution over `forward` only
    /// (supernodes in increasing order), or over all.
    fn solve_condensed(&mut self, mut rhs: MatMut<'_, f64>, forward: Option<&[usize]>) {
        let ncols = rhs.ncols();
        let (n_u, n_c, w) = (self.n_u, self.n_c, self.weight);
        // r_u + w Gᵀ r_c, in the stored order
        let mut xp = self.permuted(rhs.as_ref());
        let rc = rhs.as_ref().subrows(n_u, n_c).to_owned();
        let g = &self.g_factorised;
        for j in 0..ncols {
            self.add_g_transpose(g, w, rc.col_as_slice(j), xp.col_as_slice_mut(j));
        }
        self.factor.solve(xp.as_mut(), forward);
        // μ = w (G u − r_c)
        let gu = self.multiply_g_columns(g, xp.as_ref());
        for j in 0..ncols {
            for e in 0..n_c {
                rhs[(n_u + e, j)] = w * (gu[(j, e)] - rc[(e, j)]);
            }
            let mut col = rhs.as_mut().col_mut(j);
            for (&old, &v) in self.perm.iter().zip(xp.col_as_slice(j)) {
                col[old] = v;
            }
        }
    }

    /// (G X)ᵀ for the columns of `x` (stored order, contiguous columns):
    /// one row of the result per column. A few columns are gathered one by
    /// one; many are transposed first, so that each entry of G scales a
    /// contiguous row of X (for the tongue's 42 adjoint columns, measured
    /// sensitivities 4.06 → 3.93 ms; for one column the transposition costs
    /// more than it saves).
    fn multiply_g_columns(&self, g: &[f64], x: MatRef<'_, f64>) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(x.ncols(), self.n_c);
        let stored = &self.g_rows.stored;
        if x.ncols() < 4 {
            for j in 0..x.ncols() {
                let xj = x.col(j).try_as_col_major().expect("contiguous").as_slice();
                for e in 0..self.n_c {
                    let row = self.g_rows.row(e);
                    out[(j, e)] = g[row.clone()]
                        .iter()
                        .zip(&stored[row])
                        .map(|(gk, &i)| gk * xj[i])
                        .sum();
                }
            }
            return out;
        }
        let rows = x.transpose().to_owned();
        for e in 0..self.n_c {
            let row = self.g_rows.row(e);
            let acc = out.col_as_slice_mut(e);
            for (gk, &i) in g[row.clone()].iter().zip(&stored[row]) {
                for (a, xv) in acc.iter_mut().zip(rows.col_as_slice(i)) {
                    *a += gk * xv;
                }
            }
        }
        out
    }

    /// out += s Gᵀ y (G's values `g`: K's or P's), with `out` in the
    /// stored order (nothing for y = 0, the constraint part of every
    /// sensitivity right-hand side).
    fn add_g_transpose(&self, g: &[f64], s: f64, y: &[f64], out: &mut [f64]) {
        for (e, &ye) in y.iter().enumerate() {
            if ye != 0.0 {
                let se = s * ye;
                let row = self.g_rows.row(e);
                for (gk, &i) in g[row.clone()].iter().zip(&self.g_rows.stored[row]) {
                    out[i] += gk * se;
                }
            }
        }
    }

    /// The velocity rows of `x` in the stored (AMD) order.
    fn permuted(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        // column by column from slices (faer's `from_fn`, a closure and an
        // index computation per entry, took twice as long)
        let mut out = Mat::zeros(self.n_u, x.ncols());
        for j in 0..x.ncols() {
            let dst = out.col_as_slice_mut(j);
            match x.col(j).try_as_col_major() {
                Some(col) => {
                    let src = col.as_slice();
                    for (o, &p) in dst.iter_mut().zip(&self.perm) {
                        *o = src[p];
                    }
                }
                None => {
                    for (o, &p) in dst.iter_mut().zip(&self.perm) {
                        *o = x[(p, j)];
                    }
                }
            }
        }
        out
    }

    /// r = b − K x (the refinement's residual and the relative residual's).
    fn residual(&self, x: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
        let mut r = b.to_owned();
        self.multiply_sub(x, r.as_mut());
        r
    }

    /// out −= K x, with K = [A Gᵀ; G 0] as stored; `x` and `out` in the
    /// original order.
    pub fn multiply_sub(&self, x: MatRef<'_, f64>, mut out: MatMut<'_, f64>) {
        let (n_u, n_c) = (self.n_u, self.n_c);
        let xp = self.permuted(x);
        let mut yp = Mat::<f64>::zeros(n_u, x.ncols());
        let g = &self.values[self.nnz_a()..];
        let gu = self.multiply_g_columns(g, xp.as_ref());
        for j in 0..x.ncols() {
            let y = yp.col_as_slice_mut(j);
            self.multiply_a(xp.col_as_slice(j), y);
            let mu: Vec<f64> = (0..n_c).map(|e| x[(n_u + e, j)]).collect();
            self.add_g_transpose(g, 1.0, &mu, y);
            let mut col = out.as_mut().col_mut(j);
            for (&old, yk) in self.perm.iter().zip(y.iter()) {
                col[old] -= yk;
            }
            for e in 0..n_c {
                col[n_u + e] -= gu[(j, e)];
            }
        }
    }

    /// y += A x in the stored order, from the stored lower triangle in one
    /// pass: each entry (r, c) adds to y_r and, off the diagonal, to y_c
    /// (half the memory traffic of a product with L and one with Lᵀ).
    fn multiply_a(&self, x: &[f64], y: &mut [f64]) {
        let values = &self.values[..self.nnz_a()];
        let (col_ptr, row_idx) = (self.pattern.col_ptr(), self.pattern.row_idx());
        for c in 0..self.n_u {
            let (start, end) = (col_ptr[c], col_ptr[c + 1]);
            let xc = x[c];
            let mut yc = 0.0;
            for (&r, &v) in row_idx[start..end].iter().zip(&values[start..end]) {
                y[r] += v * xc;
                yc += v * x[r];
            }
            // the diagonal (the first entry of its column) was added twice
            debug_assert_eq!(row_idx[start], c);
            y[c] += yc - values[start] * xc;
        }
    }

    /// max over columns of ‖K x − b‖∞ / (‖K‖∞-ish scale · ‖x‖∞ + ‖b‖∞): the
    /// relative residual of a solve, for tests and diagnostics.
    pub fn relative_residual(&self, x: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
        let r = self.residual(x, b);
        self.relative(r.as_ref(), x, b)
    }

    /// [`Self::relative_residual`] from the residual r = b − K x. Its
    /// scale ‖K‖ is taken at the factorisation (with the G of then, when
    /// [`Self::constraint_values_mut`] has changed it since: a scale, and
    /// the same for every step of the factors).
    fn relative(&self, r: MatRef<'_, f64>, x: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
        let kmax = if self.factorised {
            self.max_abs
        } else {
            max_abs(&self.values)
        };
        // NaN anywhere in r, x or b makes the result NaN (f64::max would
        // drop it and report the rest)
        let column_max = |m: MatRef<'_, f64>, k: usize| match m.col(k).try_as_col_major() {
            Some(col) => max_abs(col.as_slice()),
            None => max_abs(&m.col(k).iter().copied().collect::<Vec<_>>()),
        };
        let mut worst: f64 = 0.0;
        for k in 0..x.ncols() {
            let (rn, xn, bn) = (
                column_max(r.as_ref(), k),
                column_max(x, k),
                column_max(b, k),
            );
            let denom = kmax * xn + bn;
            if rn.is_nan() || denom.is_nan() {
                return f64::NAN;
            }
            if denom > 0.0 {
                worst = worst.max(rn / denom);
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests;
