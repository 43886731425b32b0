//! Reference backend: the box-constrained least-squares QP handed to the
//! Clarabel interior-point solver.
//!
//! # Problem
//!
//! `minimise ‖A x − b‖² + Σ dᵢ xᵢ² + cᵀx  subject to  lower ≤ x ≤ upper`
//! (see the [parent module](super)). Clarabel solves
//! `min ½ zᵀPz + qᵀz  s.t.  Â z + s = b̂,  s ∈ K` with `P` given by its upper
//! triangle in CSC form. There is no box cone, so each non-degenerate bound
//! pair becomes two rows of a non-negative cone, `xᵢ + s = upperᵢ` and
//! `−xᵢ + s = −lowerᵢ`; a variable with `lowerᵢ == upperᵢ` becomes one
//! equality row `xᵢ = lowerᵢ` of the zero cone instead (a zero-width box
//! would have no interior).
//!
//! # Formulations
//!
//! * **Dense Hessian:** `z = x`, `P = 2 (AᵀA + D)` (`n(n+1)/2` stored
//!   entries), `q = c − 2 Aᵀb`. Cheaper than carrying `m` extra variables
//!   when there are at least as many rows as exciters (0.11 ms instead of
//!   0.5 ms for `n = 16, m = 48`).
//! * **Residual form:** `z = (x, r)`, the `m` equality rows `A x − r = b`
//!   (zero cone), objective `‖r‖² + Σ dᵢ xᵢ² + cᵀx`, so `P = diag(2d, 2·1)`
//!   stays diagonal and the KKT matrix has `O(m n)` entries instead of the
//!   `n²/2` of a dense `P` (1.2·10⁶ for `n = 1574`).
//!
//! [`ClarabelFormulation::Auto`] (the default) uses the dense Hessian when
//! `n ≤ m` and the residual form otherwise. The residual form is also the
//! more accurate one when the rows of `A` are scaled very differently (it
//! never squares `A`): with rows scaled over 10⁻³…10³, the dense form
//! missed the optimum by up to 10⁻³ relative (once with a numerical
//! failure), the residual form by ≤ 2·10⁻⁶. Choose
//! [`ClarabelFormulation::Residual`] for such problems.
//!
//! The constant `‖b‖²` is dropped in both; the reported objective is
//! re-evaluated with [`objective`] at the returned point.
//!
//! # Result handling
//!
//! Clarabel's `Solved` maps to [`QpStatus::Optimal`]; `AlmostSolved` (its
//! reduced-accuracy thresholds, ≈ 10⁻⁴ … 5·10⁻⁵ relative) also maps to
//! `Optimal`, because the interior-point point is still a good solution for
//! a reference and the caller can judge it by `kkt_error`; `MaxIterations`
//! and `MaxTime` map to [`QpStatus::IterationLimit`]; everything else
//! (infeasibility certificates, which cannot be genuine for a non-empty box,
//! numerical errors, insufficient progress) to
//! [`QpStatus::NumericalFailure`]. Interior-point iterates sit slightly
//! inside (or, within the feasibility tolerance, outside) the box, so the
//! result is clipped into the bounds and a variable within
//! `snap_rel × width` of a bound whose gradient pushes it outwards is moved
//! onto that bound, which lowers `f` (to first order) and makes `kkt_error`
//! meaningful. The warm start is not used (interior-point methods do not
//! benefit from one), except as the fallback point on failure.

use ::clarabel::algebra::CscMatrix;
use ::clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::problem::{accepts, max_width, residual, sanitize_into_box};
use super::{kkt_error, objective, LsqBoxProblem, QpReport, QpSolver, QpStatus};

/// Which conic formulation [`ClarabelSolver`] builds (see the module
/// documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ClarabelFormulation {
    /// Dense Hessian when `n ≤ m`, residual form otherwise.
    #[default]
    Auto,
    /// Always `P = 2 (AᵀA + D)`.
    DenseHessian,
    /// Always the residual variables `r = A x − b`.
    Residual,
}

/// Settings of [`ClarabelSolver`].
#[derive(Clone, Debug, PartialEq)]
pub struct ClarabelOptions {
    /// Conic formulation. Default [`ClarabelFormulation::Auto`].
    pub formulation: ClarabelFormulation,
    /// Interior-point iteration limit. Default `200` (Clarabel's own
    /// default): these QPs take 10–30 iterations, so hitting it means
    /// trouble, not slowness.
    pub max_iter: u32,
    /// Absolute and relative duality-gap and feasibility tolerance handed to
    /// Clarabel, for the problem scaled to unit gradients ([`UnitScaled`]).
    /// Default `1e-12` (Clarabel's default is `1e-8`). Measured over 100
    /// steps each of the tentacle (16 exciters and 276 fibres, three
    /// scenarios) and the tongue (21 muscles, /r/): activations within
    /// 6e-6 of the dense optimum, `kkt_error` above 1e-6 at one step
    /// (1.9e-6); at `1e-11` the tongue had five such steps (worst 3.2e-6,
    /// activations 1.4e-5 off); before the scaling, at `1e-9`, `kkt_error`
    /// was 1e-5–3e-4 at most steps and activations up to 4.5e-4 off (review,
    /// session 20). The tentacle's single steps took 11–14 iterations
    /// against 9–12 at `1e-9`.
    pub tol: f64,
    /// Snap distance to a bound, as a fraction of the box width. Default
    /// `1e-7`: two orders above the distance at which the interior-point
    /// iterates stop short of active bounds at `tol` (1e-9 and less), far below any
    /// physically meaningful activation difference.
    pub snap_rel: f64,
}

impl Default for ClarabelOptions {
    fn default() -> Self {
        ClarabelOptions {
            formulation: ClarabelFormulation::Auto,
            max_iter: 200,
            tol: 1e-12,
            snap_rel: 1e-7,
        }
    }
}

/// Clarabel-based reference backend; see the module documentation.
#[derive(Default)]
pub struct ClarabelSolver {
    /// Iteration limit, tolerance, snapping.
    pub options: ClarabelOptions,
}

impl ClarabelSolver {
    /// Solver with [`ClarabelOptions::default`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Solver with the given options.
    pub fn with_options(options: ClarabelOptions) -> Self {
        ClarabelSolver { options }
    }
}

/// The data Clarabel needs, in its own format.
struct ConicForm {
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

/// Builds either formulation (see the module documentation).
fn conic_form(p: &LsqBoxProblem<'_>, formulation: ClarabelFormulation) -> ConicForm {
    let (m, n) = (p.nrows(), p.nvars());
    let residual_form = match formulation {
        ClarabelFormulation::Auto => n > m,
        ClarabelFormulation::DenseHessian => false,
        ClarabelFormulation::Residual => true,
    };
    let nz = if residual_form { n + m } else { n };

    // Objective.
    let mut atb = vec![0.0; n];
    for (j, v) in atb.iter_mut().enumerate() {
        let col = p.a.col(j);
        *v = (0..m).map(|i| col[i] * p.b[i]).sum();
    }
    let (pm, q) = if residual_form {
        let mut colptr = Vec::with_capacity(nz + 1);
        let mut rowval = Vec::with_capacity(nz);
        let mut nzval = Vec::with_capacity(nz);
        colptr.push(0);
        for j in 0..nz {
            let v = if j < n { 2.0 * p.diag[j] } else { 2.0 };
            if v != 0.0 {
                rowval.push(j);
                nzval.push(v);
            }
            colptr.push(rowval.len());
        }
        let mut q = p.linear.to_vec();
        q.resize(nz, 0.0);
        (CscMatrix::new(nz, nz, colptr, rowval, nzval), q)
    } else {
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(n * (n + 1) / 2);
        let mut nzval = Vec::with_capacity(n * (n + 1) / 2);
        colptr.push(0);
        for j in 0..n {
            let cj = p.a.col(j);
            for i in 0..=j {
                let ci = p.a.col(i);
                let mut v: f64 = (0..m).map(|k| ci[k] * cj[k]).sum();
                if i == j {
                    v += p.diag[j];
                }
                if v != 0.0 {
                    rowval.push(i);
                    nzval.push(2.0 * v);
                }
            }
            colptr.push(rowval.len());
        }
        let q = (0..n).map(|j| p.linear[j] - 2.0 * atb[j]).collect();
        (CscMatrix::new(n, n, colptr, rowval, nzval), q)
    };

    // Constraint rows: [residual rows | fixed rows] (zero cone), then the
    // box rows (non-negative cone), two per non-fixed variable.
    let m_res = if residual_form { m } else { 0 };
    let fixed: Vec<bool> = (0..n).map(|j| p.lower[j] == p.upper[j]).collect();
    let nfixed = fixed.iter().filter(|&&f| f).count();
    let nbox = n - nfixed;
    let nzero = m_res + nfixed;
    let nrows = nzero + 2 * nbox;
    let mut bvec = vec![0.0; nrows];
    bvec[..m_res].copy_from_slice(&p.b[..m_res]);
    let mut colptr = Vec::with_capacity(nz + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    let (mut next_fixed, mut next_box) = (m_res, nzero);
    for (j, &is_fixed) in fixed.iter().enumerate() {
        if residual_form {
            let col = p.a.col(j);
            for i in 0..m {
                if col[i] != 0.0 {
                    rowval.push(i);
                    nzval.push(col[i]);
                }
            }
        }
        if is_fixed {
            rowval.push(next_fixed);
            nzval.push(1.0);
            bvec[next_fixed] = p.lower[j];
            next_fixed += 1;
        } else {
            rowval.extend([next_box, next_box + 1]);
            nzval.extend([1.0, -1.0]);
            bvec[next_box] = p.upper[j];
            bvec[next_box + 1] = -p.lower[j];
            next_box += 2;
        }
        colptr.push(rowval.len());
    }
    if residual_form {
        for i in 0..m {
            rowval.push(i);
            nzval.push(-1.0);
            colptr.push(rowval.len());
        }
    }
    let mut cones = Vec::with_capacity(2);
    if nzero > 0 {
        cones.push(SupportedConeT::ZeroConeT(nzero));
    }
    if nbox > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(2 * nbox));
    }
    ConicForm {
        p: pm,
        q,
        a: CscMatrix::new(nrows, nz, colptr, rowval, nzval),
        b: bvec,
        cones,
    }
}

/// Runs Clarabel; `None` if it refused the data or panicked.
fn run_clarabel(form: &ConicForm, opts: &ClarabelOptions) -> Option<(SolverStatus, Vec<f64>, u32)> {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(opts.max_iter)
        .tol_gap_abs(opts.tol)
        .tol_gap_rel(opts.tol)
        .tol_feas(opts.tol)
        .build()
        .ok()?;
    // Clarabel validates its input and returns errors, but a panic deep in
    // a third-party factorisation must not unwind through the FMU.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut solver =
            DefaultSolver::new(&form.p, &form.q, &form.a, &form.b, &form.cones, settings).ok()?;
        solver.solve();
        let sol = &solver.solution;
        Some((sol.status, sol.x.clone(), sol.iterations))
    }))
    .ok()
    .flatten()
}

impl QpSolver for ClarabelSolver {
    fn name(&self) -> &'static str {
        "clarabel"
    }

    fn solve(&mut self, p: &LsqBoxProblem<'_>, x: &mut [f64]) -> QpReport {
        if !accepts(p, x) {
            return QpReport::failure(p, x, 0);
        }
        let n = p.nvars();
        if n == 0 {
            return QpReport {
                status: QpStatus::Optimal,
                iterations: 0,
                objective: objective(p, x),
                kkt_error: 0.0,
            };
        }
        let unit = UnitScaled::new(p);
        let form = conic_form(&unit.problem(p), self.options.formulation);
        let Some((cl_status, z, iters)) = run_clarabel(&form, &self.options) else {
            return QpReport::failure(p, x, 0);
        };
        let status = match cl_status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => QpStatus::Optimal,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::IterationLimit,
            _ => QpStatus::NumericalFailure,
        };
        let iterations = iters as usize;
        if z.len() < n || !z[..n].iter().all(|v| v.is_finite()) {
            return QpReport::failure(p, x, iterations);
        }
        x.copy_from_slice(&z[..n]);
        sanitize_into_box(p, x);
        snap_to_bounds(p, x, self.options.snap_rel);
        QpReport {
            status,
            iterations,
            objective: objective(p, x),
            kkt_error: kkt_error(p, x),
        }
    }
}

/// The problem times `s` (`A` and `b` times `√s`, `d` and `c` times `s`),
/// with `s` the reciprocal of the largest gradient entry over the box (the
/// largest of `|c − 2Aᵀb|` and the curvature times the box width): the
/// same minimiser, gradients of about unit size. Clarabel's duality-gap
/// test is absolute as well as relative (a gap below `tol` passes), so on
/// the controller's problems as they come (the tentacle's first step has
/// `‖b‖² = 4.8e-6`) `Solved` had meant a relative accuracy of 1e-4–1e-3,
/// `kkt_error` 1e-5–3e-4 (review, session 20). One scale for the whole
/// problem: with the columns of `A` spread over 10⁻³…10³ this backend
/// reports `Optimal` up to 4 times the dense backend's minimum (its
/// `kkt_error` says so: 0.13–1.2; review, session 21); units per variable
/// as the dense backend's (tried, session 21) made it worse on the
/// controller-sized problems of its tests (activations 3.5e-5 from the
/// dense optimum at 42 × 21).
struct UnitScaled {
    a: faer::Mat<f64>,
    b: Vec<f64>,
    diag: Vec<f64>,
    linear: Vec<f64>,
}

impl UnitScaled {
    fn new(p: &LsqBoxProblem<'_>) -> UnitScaled {
        let (m, n) = (p.nrows(), p.nvars());
        let mut gradient: f64 = 0.0;
        let mut curvature: f64 = 0.0;
        for j in 0..n {
            let col = p.a.col(j);
            let (atb, norm2) = (0..m).fold((0.0, 0.0), |(g, c), i| {
                (g + col[i] * p.b[i], c + col[i] * col[i])
            });
            gradient = gradient.max((p.linear[j] - 2.0 * atb).abs());
            curvature = curvature.max(2.0 * (norm2 + p.diag[j]));
        }
        let size = gradient.max(curvature * max_width(p.lower, p.upper));
        let s = if size > 0.0 && size.is_finite() {
            1.0 / size
        } else {
            1.0
        };
        let r = s.sqrt();
        UnitScaled {
            a: faer::Mat::from_fn(m, n, |i, j| r * p.a[(i, j)]),
            b: p.b.iter().map(|v| r * v).collect(),
            diag: p.diag.iter().map(|v| s * v).collect(),
            linear: p.linear.iter().map(|v| s * v).collect(),
        }
    }

    /// The scaled problem, with `p`'s bounds.
    fn problem<'a>(&'a self, p: &LsqBoxProblem<'a>) -> LsqBoxProblem<'a> {
        LsqBoxProblem {
            a: self.a.as_ref(),
            b: &self.b,
            diag: &self.diag,
            linear: &self.linear,
            lower: p.lower,
            upper: p.upper,
        }
    }
}

/// Moves variables within `rel × width` of a bound onto it when the gradient
/// points out of the box there.
fn snap_to_bounds(p: &LsqBoxProblem<'_>, x: &mut [f64], rel: f64) {
    let (m, n) = (p.nrows(), p.nvars());
    let r = residual(p, x);
    for (j, xj) in x.iter_mut().enumerate().take(n) {
        let col = p.a.col(j);
        let g = 2.0 * ((0..m).map(|i| col[i] * r[i]).sum::<f64>() + p.diag[j] * *xj) + p.linear[j];
        let tol = rel * (p.upper[j] - p.lower[j]);
        if g > 0.0 && *xj - p.lower[j] <= tol {
            *xj = p.lower[j];
        } else if g < 0.0 && p.upper[j] - *xj <= tol {
            *xj = p.upper[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::*;

    /// Regression (review, session 20): on problems of the size the
    /// controller hands over (gradients ~1e-6, not ~1), Clarabel's absolute
    /// gap tolerance passed points 1e-4 off in relative terms, reported as
    /// Optimal. Scaled to unit size, it reaches the dense solver's optimum.
    #[test]
    fn small_problems_are_solved_to_the_tolerance_of_unit_ones() {
        let mut rng = Rng::new(7);
        for &(m, n) in &[(48, 16), (42, 21), (12, 40)] {
            let mut prob = random_problem(&mut rng, m, n, 0.3, BoxKind::Unit);
            let k = 1e-3;
            prob.a = faer::Mat::from_fn(m, n, |i, j| k * prob.a[(i, j)]);
            prob.b.iter_mut().for_each(|v| *v *= k);
            prob.diag.iter_mut().for_each(|v| *v *= k * k);
            prob.linear.iter_mut().for_each(|v| *v *= k * k);
            let p = prob.view();
            let mut x = vec![0.0; n];
            let rep = ClarabelSolver::new().solve(&p, &mut x);
            assert_eq!(rep.status, QpStatus::Optimal);
            assert!(rep.kkt_error <= 1e-7, "m={m} n={n}: {rep:?}");
            let mut xd = vec![0.0; n];
            crate::inverse::qp::DenseSolver::new().solve(&p, &mut xd);
            let gap = x
                .iter()
                .zip(&xd)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                gap <= 1e-6,
                "m={m} n={n}: activations {gap:.2e} from the dense optimum"
            );
        }
    }

    #[test]
    fn formulations_agree() {
        let mut rng = Rng::new(31);
        for &(m, n) in &[(20, 8), (8, 20), (12, 12)] {
            for kind in [BoxKind::Unit, BoxKind::Tight] {
                let prob = random_problem(&mut rng, m, n, 0.3, kind);
                let p = prob.view();
                let mut objectives = Vec::new();
                for formulation in [
                    ClarabelFormulation::DenseHessian,
                    ClarabelFormulation::Residual,
                ] {
                    let mut s = ClarabelSolver::with_options(ClarabelOptions {
                        formulation,
                        ..ClarabelOptions::default()
                    });
                    let mut x = vec![0.0; n];
                    let rep = s.solve(&p, &mut x);
                    assert_eq!(rep.status, QpStatus::Optimal, "{formulation:?} m={m} n={n}");
                    assert!(in_box(&p, &x));
                    assert!(
                        rep.kkt_error <= 1e-6,
                        "{formulation:?} m={m} n={n}: {rep:?}"
                    );
                    objectives.push(rep.objective);
                }
                let scale = objectives[0].abs().max(1.0);
                assert!(
                    (objectives[0] - objectives[1]).abs() <= 1e-7 * scale,
                    "{objectives:?}"
                );
            }
        }
    }
}
