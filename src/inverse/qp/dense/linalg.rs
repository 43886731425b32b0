//! Linear algebra of the face systems `(H_FF + E) y = r`: the free-set
//! ordering, the factorisations in Gram mode (Cholesky of `G_FF + D_F + E_F`)
//! and Woodbury mode (`M = I + B Bᵀ`, kept up to date by
//! [`capacitance`](super::capacitance), and the Schur complement `S₀`), the
//! semidefinite Cholesky with its singularity check, and the solve (see
//! "Linear algebra" in the [module documentation](super)).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as tri_matmul, BlockStructure};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, MatMut, MatRef, Par};

use super::capacitance::Plus;
use super::workspace::{fit, resize, Mode, Work, FREE};

/// Singularity threshold of the semidefinite Cholesky factorisations,
/// relative to the largest diagonal entry: 10³ ε, well above the rounding
/// noise of a zero pivot (≈ k ε), well below any pivot of a well-posed face.
const REG_REL: f64 = 1e-13;
/// Variables with `dᵢ ≤ WOODBURY_D_REL ‖aᵢ‖²` are treated as unregularised
/// (`F₀`) in Woodbury mode, which bounds `cond(M)` by ≈ 10⁸.
const WOODBURY_D_REL: f64 = 1e-8;

/// Cholesky factorisation `L Lᵀ` in place (lower triangle of the
/// column-major `k × k` matrix in `buf`); `Ok(true)` if it had to be
/// regularised.
///
/// With `semidefinite`, a factorisation whose smallest pivot is below
/// [`REG_REL`] × the largest diagonal entry counts as numerically singular:
/// the matrix is restored from `backup` and refactored with that shift
/// (×100 per retry) on the diagonal. (faer's built-in dynamic
/// regularisation is not used: in its blocked path, sizes ≥ 128, the
/// regularised pivots of a rank-deficient matrix let the factor overflow.)
fn cholesky(
    buf: &mut [f64],
    backup: &mut Vec<f64>,
    k: usize,
    semidefinite: bool,
    stack: &mut MemStack,
) -> Result<bool, ()> {
    if k == 0 {
        return Ok(false);
    }
    let maxdiag = (0..k).fold(0.0_f64, |acc, i| acc.max(buf[i + i * k]));
    if !maxdiag.is_finite() {
        return Err(());
    }
    if semidefinite {
        backup.clear();
        backup.extend_from_slice(&buf[..k * k]);
    }
    let plain_ok = llt_in_place(buf, k, stack);
    if !semidefinite {
        return if plain_ok { Ok(false) } else { Err(()) };
    }
    let threshold = REG_REL * maxdiag;
    if plain_ok && (0..k).all(|i| buf[i + i * k] * buf[i + i * k] >= threshold) {
        return Ok(false);
    }
    let mut shift = threshold.max(f64::MIN_POSITIVE);
    for _ in 0..4 {
        buf[..k * k].copy_from_slice(backup);
        for i in 0..k {
            buf[i + i * k] += shift;
        }
        if llt_in_place(buf, k, stack) {
            return Ok(true);
        }
        shift *= 100.0;
    }
    Err(())
}

/// faer's plain Cholesky of the `k × k` matrix in `buf`; whether it
/// succeeded.
fn llt_in_place(buf: &mut [f64], k: usize, stack: &mut MemStack) -> bool {
    let mat = MatMut::from_column_major_slice_mut(&mut buf[..k * k], k, k);
    cholesky_in_place(mat, Default::default(), Par::Seq, stack, Default::default()).is_ok()
}

impl Work {
    /// Makes sure the factorisation scratch space fits matrices of order
    /// `dim` (reallocated only when a larger problem arrives).
    pub(super) fn reserve_factor_scratch(&mut self, dim: usize) {
        if self.stack.is_none() || self.stack_dim < dim {
            let req = cholesky_in_place_scratch::<f64>(dim, Par::Seq, Default::default());
            self.stack = Some(MemBuffer::new(req));
            self.stack_dim = dim;
        }
    }

    /// Collects the free set (`state == FREE`) in solve order.
    pub(super) fn collect_free(&mut self) {
        self.free.clear();
        if self.mode == Some(Mode::Gram) {
            self.free
                .extend((0..self.n).filter(|&i| self.state[i] == FREE));
            self.nplus = self.free.len();
        } else {
            // ‖aᵢ‖² = hᵢ − dᵢ. Inside the interior-point method every
            // diagonal is positive and all of F goes to F₊: these are the
            // classical normal equations A Σ⁻¹ Aᵀ of interior-point
            // methods, whose errors along tiny Σ are benign.
            let all_plus = self.in_ipm;
            let plus = |i: usize| {
                if all_plus {
                    self.dfac[i] > 0.0
                } else {
                    self.dfac[i] > WOODBURY_D_REL * (self.h[i] - self.d[i])
                }
            };
            self.free
                .extend((0..self.n).filter(|&i| self.state[i] == FREE && plus(i)));
            self.nplus = self.free.len();
            self.free
                .extend((0..self.n).filter(|&i| self.state[i] == FREE && !plus(i)));
        }
    }

    /// Whether `H_FF` is singular by a rank count, without factorising: in
    /// Woodbury mode, more than `m` free variables with a diagonal below the
    /// singularity threshold make `S₀` rank deficient. (Spares the
    /// `|F₀|³/3` factorisation that would only report it.)
    pub(super) fn surely_singular(&self) -> bool {
        if self.mode == Some(Mode::Gram) {
            return false;
        }
        let flat = self.free[self.nplus..]
            .iter()
            .filter(|&&i| self.dfac[i] <= REG_REL * (self.h[i] - self.d[i]))
            .count();
        flat > self.m
    }

    /// Factorises `H_FF + diag(dfac − d)_F` for the current free set;
    /// `Ok(true)` if it is numerically singular (see [`cholesky`]).
    pub(super) fn factor(&mut self) -> Result<bool, ()> {
        let (m, n) = (self.m, self.n);
        let k = self.free.len();
        let stack = MemStack::new(self.stack.as_mut().ok_or(())?);
        match self.mode {
            Some(Mode::Gram) => {
                resize(&mut self.lfac, k * k);
                for (jj, &j) in self.free.iter().enumerate() {
                    for (ii, &i) in self.free.iter().enumerate().skip(jj) {
                        self.lfac[ii + jj * k] = self.gram[i + j * n];
                    }
                    self.lfac[jj + jj * k] += self.dfac[j];
                }
                cholesky(&mut self.lfac, &mut self.backup, k, true, stack)
            }
            _ => {
                let kp = self.nplus;
                let k0 = k - kp;
                fit(&mut self.sdi, kp);
                fit(&mut self.bmat, m * kp);
                for (jj, &j) in self.free[..kp].iter().enumerate() {
                    let s = 1.0 / self.dfac[j].sqrt();
                    self.sdi[jj] = s;
                    let src = &self.a[j * m..(j + 1) * m];
                    for (dst, &v) in self.bmat[jj * m..(jj + 1) * m].iter_mut().zip(src) {
                        *dst = v * s;
                    }
                }
                let plus = Plus {
                    a: &self.a,
                    dfac: &self.dfac,
                    m,
                    plus: &self.free[..kp],
                    bmat: &self.bmat,
                };
                let keep = !self.in_ipm;
                let updated = self.capacitance.form(&plus, keep, &mut self.lfac);
                if cholesky(&mut self.lfac, &mut self.backup, m, false, stack).is_err() {
                    if !updated {
                        return Err(());
                    }
                    // an updated M that rounding made indefinite: afresh
                    self.capacitance.invalidate();
                    self.capacitance.form(&plus, keep, &mut self.lfac);
                    cholesky(&mut self.lfac, &mut self.backup, m, false, stack)?;
                }
                let mut singular = false;
                if k0 > 0 {
                    fit(&mut self.cmat, m * k0);
                    for (jj, &j) in self.free[kp..].iter().enumerate() {
                        self.cmat[jj * m..(jj + 1) * m]
                            .copy_from_slice(&self.a[j * m..(j + 1) * m]);
                    }
                    let lm = MatRef::from_column_major_slice(&self.lfac[..m * m], m, m);
                    let cm = MatMut::from_column_major_slice_mut(&mut self.cmat[..m * k0], m, k0);
                    solve_lower_triangular_in_place(lm, cm, Par::Seq);
                    resize(&mut self.s0, k0 * k0);
                    {
                        let cm = MatRef::from_column_major_slice(&self.cmat[..m * k0], m, k0);
                        let sm =
                            MatMut::from_column_major_slice_mut(&mut self.s0[..k0 * k0], k0, k0);
                        tri_matmul::matmul(
                            sm,
                            BlockStructure::TriangularLower,
                            Accum::Replace,
                            cm.transpose(),
                            BlockStructure::Rectangular,
                            cm,
                            BlockStructure::Rectangular,
                            1.0,
                            Par::Seq,
                        );
                    }
                    for (jj, &j) in self.free[kp..].iter().enumerate() {
                        self.s0[jj + jj * k0] += self.dfac[j];
                    }
                    singular = cholesky(&mut self.s0, &mut self.backup, k0, true, stack)?;
                }
                Ok(singular)
            }
        }
    }

    /// Solves `H_FF y = self.rhs` in place (after [`Work::factor`]).
    pub(super) fn solve_free(&mut self) {
        let m = self.m;
        let k = self.free.len();
        match self.mode {
            Some(Mode::Gram) => {
                let lm = MatRef::from_column_major_slice(&self.lfac[..k * k], k, k);
                let mut rv = MatMut::from_column_major_slice_mut(&mut self.rhs[..k], k, 1);
                solve_lower_triangular_in_place(lm, rv.as_mut(), Par::Seq);
                solve_upper_triangular_in_place(lm.transpose(), rv, Par::Seq);
            }
            _ => {
                let kp = self.nplus;
                let k0 = k - kp;
                let (rp, r0) = self.rhs[..k].split_at_mut(kp);
                for (v, s) in rp.iter_mut().zip(&self.sdi) {
                    *v *= s;
                }
                let bm = MatRef::from_column_major_slice(&self.bmat[..m * kp], m, kp);
                let lm = MatRef::from_column_major_slice(&self.lfac[..m * m], m, m);
                // t = B v₊, u = L⁻¹ t.
                {
                    let pv = MatRef::from_column_major_slice(&rp[..], kp, 1);
                    let tv = MatMut::from_column_major_slice_mut(&mut self.tm[..m], m, 1);
                    matmul(tv, Accum::Replace, bm, pv, 1.0, Par::Seq);
                }
                solve_lower_triangular_in_place(
                    lm,
                    MatMut::from_column_major_slice_mut(&mut self.tm[..m], m, 1),
                    Par::Seq,
                );
                if k0 > 0 {
                    // x₀ = S₀⁻¹ (r₀ − Cᵀu), then u += C x₀.
                    let cm = MatRef::from_column_major_slice(&self.cmat[..m * k0], m, k0);
                    {
                        let uv = MatRef::from_column_major_slice(&self.tm[..m], m, 1);
                        let zv = MatMut::from_column_major_slice_mut(&mut r0[..], k0, 1);
                        matmul(zv, Accum::Add, cm.transpose(), uv, -1.0, Par::Seq);
                    }
                    let sm = MatRef::from_column_major_slice(&self.s0[..k0 * k0], k0, k0);
                    let mut zv = MatMut::from_column_major_slice_mut(&mut r0[..], k0, 1);
                    solve_lower_triangular_in_place(sm, zv.as_mut(), Par::Seq);
                    solve_upper_triangular_in_place(sm.transpose(), zv, Par::Seq);
                    let xv = MatRef::from_column_major_slice(&r0[..], k0, 1);
                    let uv = MatMut::from_column_major_slice_mut(&mut self.tm[..m], m, 1);
                    matmul(uv, Accum::Add, cm, xv, 1.0, Par::Seq);
                }
                // w = L⁻ᵀ u, x₊ = D₊^{-1/2} (v₊ − Bᵀw).
                solve_upper_triangular_in_place(
                    lm.transpose(),
                    MatMut::from_column_major_slice_mut(&mut self.tm[..m], m, 1),
                    Par::Seq,
                );
                let wv = MatRef::from_column_major_slice(&self.tm[..m], m, 1);
                let pv = MatMut::from_column_major_slice_mut(&mut rp[..], kp, 1);
                matmul(pv, Accum::Add, bm.transpose(), wv, -1.0, Par::Seq);
                for (v, s) in rp.iter_mut().zip(&self.sdi) {
                    *v *= s;
                }
            }
        }
    }

    /// `self.rhs = −ĝ_F`, the right-hand side of a Newton step on the
    /// current free set.
    pub(super) fn rhs_from_gradient(&mut self) {
        fit(&mut self.rhs, self.free.len());
        for (ii, &i) in self.free.iter().enumerate() {
            self.rhs[ii] = -self.g[i];
        }
    }
}
