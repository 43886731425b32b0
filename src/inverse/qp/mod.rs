//! Box-constrained regularised least squares: the per-step QP of the inverse
//! controller.
//!
//! # Problem
//!
//! Every controller step asks for the exciter activations `x ∈ ℝⁿ` that solve
//!
//! ```text
//! minimise    f(x) = ‖A x − b‖² + Σᵢ dᵢ xᵢ² + cᵀ x
//! subject to  lower ≤ x ≤ upper
//! ```
//!
//! * `A` (m × n): the sensitivity of the `m` tracked target coordinates to the
//!   `n` exciters, with the tracking weights already folded into its rows;
//! * `b` (m): the weighted target-coordinate defect the exciters must produce;
//! * `d` (n, `dᵢ ≥ 0`): the diagonal regulariser (L2 weight × exciter weight +
//!   damping weight); some entries may be zero;
//! * `c` (n): the linear term (for the damping term `wd (x − x_prev)²` it is
//!   `−2 wd x_prev`);
//! * `lower ≤ upper` (n): finite bounds (activations normally live in `[0, 1]`).
//!
//! Units: `x` is whatever the exciters are measured in (activations are
//! dimensionless); `A x` and `b` share the units of the weighted target
//! coordinates (√weight × metres, say); `f` has the units of `‖b‖²`; `d` has
//! units of `f / x²` and `c` units of `f / x`. Nothing in this module assumes
//! particular units: every tolerance is relative (see [`kkt_error`]).
//!
//! The Hessian is `Q = 2 (AᵀA + D)`, positive semidefinite; when `m < n` and
//! some `dᵢ = 0` it can be singular, so the minimiser need not be unique (the
//! minimum value is). The box is non-empty and bounded, so a minimiser always
//! exists.
//!
//! # Optimality measure
//!
//! With the gradient `g = ∇f(x) = 2 Aᵀ(A x − b) + 2 d∘x + c`, the projected
//! gradient is `gᵢ` for a variable strictly inside its box, `min(gᵢ, 0)` at its
//! lower bound, `max(gᵢ, 0)` at its upper bound and `0` for a fixed variable
//! (`lowerᵢ == upperᵢ`). [`kkt_error`] returns its largest magnitude divided by
//! the gradient scale
//!
//! ```text
//! S = max( ‖Q x‖∞, ‖c − 2 Aᵀb‖∞, maxᵢ Qᵢᵢ · maxᵢ (upperᵢ − lowerᵢ) )
//! ```
//!
//! i.e. the magnitude of the two parts of the gradient at `x` and the largest
//! change of a gradient entry across the box. The result is dimensionless and
//! invariant under multiplying `f` by a positive constant; `0` means `x` is
//! exactly optimal.
//!
//! # Backends
//!
//! * [`dense`] ([`QpBackend::Dense`], the default): a primal–dual active-set
//!   method warm-started from the previous step's solution (consecutive
//!   controller steps differ little, so it usually finishes in one to three
//!   linear solves), with an interior-point fallback and an exact crossover
//!   for the problems on which active-set iterations do not converge.
//! * [`clarabel`] ([`QpBackend::Clarabel`]): the Clarabel
//!   interior-point solver, slower but independent; kept as a reference and
//!   for cross-checking.
//!
//! Both honour the same contract: on return `x` is finite and inside the box,
//! whatever happened (on failure it is a best-effort point), and the
//! [`QpReport`] says how much it can be trusted.

#![forbid(unsafe_code)]

pub mod clarabel;
pub mod dense;

pub use self::clarabel::{ClarabelFormulation, ClarabelOptions, ClarabelSolver};
pub use self::dense::{DenseOptions, DenseSolver};

use std::fmt;

use faer::MatRef;

/// One instance of the box-constrained least-squares QP (see the module
/// documentation for the meaning and units of each field).
#[derive(Clone, Copy, Debug)]
pub struct LsqBoxProblem<'a> {
    /// `m × n` sensitivity matrix, weights already folded in.
    pub a: MatRef<'a, f64>,
    /// Target vector, length `m`.
    pub b: &'a [f64],
    /// Diagonal regulariser `d ≥ 0`, length `n`.
    pub diag: &'a [f64],
    /// Linear term `c`, length `n`.
    pub linear: &'a [f64],
    /// Lower bounds, length `n`.
    pub lower: &'a [f64],
    /// Upper bounds, length `n` (`lower ≤ upper`, both finite).
    pub upper: &'a [f64],
}

impl LsqBoxProblem<'_> {
    /// Number of target rows `m`.
    pub fn nrows(&self) -> usize {
        self.a.nrows()
    }

    /// Number of variables (exciters) `n`.
    pub fn nvars(&self) -> usize {
        self.a.ncols()
    }
}

/// Outcome of a QP solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(i32)]
pub enum QpStatus {
    /// The optimality tolerance of the backend was met.
    Optimal = 0,
    /// The iteration limit was reached first; `x` is the best point found.
    IterationLimit = 1,
    /// Invalid input (NaN/Inf, inconsistent dimensions, crossed bounds) or a
    /// breakdown of the linear algebra; `x` is only guaranteed to be finite
    /// and (if the bounds are valid) inside the box.
    NumericalFailure = 2,
}

impl QpStatus {
    /// Integer code, e.g. for an FMI output variable.
    pub fn code(self) -> i32 {
        self as i32
    }

    /// `true` for [`QpStatus::Optimal`].
    pub fn is_optimal(self) -> bool {
        self == QpStatus::Optimal
    }
}

impl fmt::Display for QpStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            QpStatus::Optimal => "optimal",
            QpStatus::IterationLimit => "iteration limit",
            QpStatus::NumericalFailure => "numerical failure",
        })
    }
}

/// What a solve did.
#[derive(Clone, Debug)]
pub struct QpReport {
    /// How the solve ended.
    pub status: QpStatus,
    /// Backend iterations: linear solves with a new active set for
    /// [`DenseSolver`], interior-point iterations for [`ClarabelSolver`].
    pub iterations: usize,
    /// `f(x)` at the returned `x` (`+∞` if it cannot be evaluated).
    pub objective: f64,
    /// [`kkt_error`] at the returned `x` (`+∞` if it cannot be evaluated).
    pub kkt_error: f64,
}

impl QpReport {
    /// Report for a call that could not be attempted (invalid input); the
    /// objective and KKT error are evaluated if the data allow it.
    pub(crate) fn failure(p: &LsqBoxProblem<'_>, x: &[f64], iterations: usize) -> Self {
        let (objective, kkt) = if validate(p).is_ok() && x.len() == p.nvars() {
            (objective(p, x), kkt_error(p, x))
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        QpReport {
            status: QpStatus::NumericalFailure,
            iterations,
            objective: if objective.is_finite() {
                objective
            } else {
                f64::INFINITY
            },
            kkt_error: if kkt.is_finite() { kkt } else { f64::INFINITY },
        }
    }
}

/// A QP backend. Implementations keep their scratch buffers between calls, so
/// one solver object should be reused for the whole simulation.
pub trait QpSolver: Send {
    /// Short backend name for logs.
    fn name(&self) -> &'static str;

    /// Solves `p`. On entry `x` is a warm start (typically the previous
    /// step's solution; backends may ignore it); on exit it holds the
    /// solution, which is ALWAYS finite and inside the box (best effort on
    /// failure). `x.len()` must equal `p.nvars()`, otherwise the call fails
    /// with [`QpStatus::NumericalFailure`].
    fn solve(&mut self, p: &LsqBoxProblem<'_>, x: &mut [f64]) -> QpReport;
}

/// Backend selector (model/controller parameter).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpBackend {
    /// [`DenseSolver`]: active-set method, fast and warm-startable.
    #[default]
    Dense,
    /// [`ClarabelSolver`]: interior point, slower, independent reference.
    Clarabel,
}

impl QpBackend {
    /// A fresh solver with default options.
    pub fn solver(self) -> Box<dyn QpSolver> {
        match self {
            QpBackend::Dense => Box::new(DenseSolver::new()),
            QpBackend::Clarabel => Box::new(ClarabelSolver::new()),
        }
    }

    /// Integer code of the FMI parameter: 0 = dense, 1 = clarabel.
    pub fn code(self) -> i32 {
        match self {
            QpBackend::Dense => 0,
            QpBackend::Clarabel => 1,
        }
    }

    /// Inverse of [`QpBackend::code`]; `None` for unknown codes.
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(QpBackend::Dense),
            1 => Some(QpBackend::Clarabel),
            _ => None,
        }
    }

    /// Lower-case name, as in the serialised form.
    pub fn name(self) -> &'static str {
        match self {
            QpBackend::Dense => "dense",
            QpBackend::Clarabel => "clarabel",
        }
    }
}

impl fmt::Display for QpBackend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Checks dimensions, finiteness of all data, `d ≥ 0` and `lower ≤ upper`.
pub fn validate(p: &LsqBoxProblem<'_>) -> Result<(), String> {
    let (m, n) = (p.nrows(), p.nvars());
    for (name, len, want) in [
        ("b", p.b.len(), m),
        ("diag", p.diag.len(), n),
        ("linear", p.linear.len(), n),
        ("lower", p.lower.len(), n),
        ("upper", p.upper.len(), n),
    ] {
        if len != want {
            return Err(format!("qp: `{name}` has length {len}, expected {want}"));
        }
    }
    for j in 0..n {
        for i in 0..m {
            let v = p.a[(i, j)];
            if !v.is_finite() {
                return Err(format!("qp: A[{i}, {j}] = {v} is not finite"));
            }
        }
    }
    for (name, v) in [
        ("b", p.b),
        ("diag", p.diag),
        ("linear", p.linear),
        ("lower", p.lower),
        ("upper", p.upper),
    ] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(format!("qp: {name}[{i}] = {} is not finite", v[i]));
        }
    }
    if let Some(i) = p.diag.iter().position(|&d| d < 0.0) {
        return Err(format!("qp: diag[{i}] = {} is negative", p.diag[i]));
    }
    if let Some(i) = (0..n).find(|&i| p.lower[i] > p.upper[i]) {
        return Err(format!(
            "qp: lower[{i}] = {} exceeds upper[{i}] = {}",
            p.lower[i], p.upper[i]
        ));
    }
    Ok(())
}

/// `f(x) = ‖A x − b‖² + Σ dᵢ xᵢ² + cᵀx`, evaluated through the residual (no
/// cancellation against `‖b‖²`). Panics only if the lengths are inconsistent.
pub fn objective(p: &LsqBoxProblem<'_>, x: &[f64]) -> f64 {
    let r = residual(p, x);
    let mut f = r.iter().map(|v| v * v).sum::<f64>();
    for (j, &xj) in x.iter().enumerate().take(p.nvars()) {
        f += (p.diag[j] * xj + p.linear[j]) * xj;
    }
    f
}

/// Scaled projected-gradient violation at `x` (see the module
/// documentation): `max |projected gradient| / S`, dimensionless, `0` at an
/// exact minimiser. Points outside the box are treated as sitting on the
/// bound they violate. Returns `+∞` if anything is not finite.
pub fn kkt_error(p: &LsqBoxProblem<'_>, x: &[f64]) -> f64 {
    let (m, n) = (p.nrows(), p.nvars());
    let r = residual(p, x);
    let ax: Vec<f64> = (0..m).map(|i| r[i] + p.b[i]).collect();
    let mut qx = vec![0.0; n];
    let mut q = vec![0.0; n];
    let mut curvature: f64 = 0.0;
    for j in 0..n {
        let col = p.a.col(j);
        let (mut atax, mut atb, mut norm2) = (0.0, 0.0, 0.0);
        for i in 0..m {
            let aij = col[i];
            atax += aij * ax[i];
            atb += aij * p.b[i];
            norm2 += aij * aij;
        }
        qx[j] = 2.0 * (atax + p.diag[j] * x[j]);
        q[j] = p.linear[j] - 2.0 * atb;
        curvature = curvature.max(2.0 * (norm2 + p.diag[j]));
    }
    let width = (0..n)
        .map(|j| p.upper[j] - p.lower[j])
        .fold(0.0_f64, f64::max);
    let scale = inf_norm(&qx).max(inf_norm(&q)).max(curvature * width);
    let viol =
        max_abs((0..n).map(|j| projected_gradient(qx[j] + q[j], x[j], p.lower[j], p.upper[j])));
    scaled_violation(viol, scale)
}

/// Projected gradient of one coordinate (see the module documentation).
#[inline]
pub(crate) fn projected_gradient(g: f64, x: f64, lo: f64, hi: f64) -> f64 {
    if lo >= hi {
        0.0
    } else if x <= lo {
        g.min(0.0)
    } else if x >= hi {
        g.max(0.0)
    } else {
        g
    }
}

/// `viol / scale` with the conventions of [`kkt_error`]: `0/0 = 0`, anything
/// non-finite maps to `+∞`.
#[inline]
pub(crate) fn scaled_violation(viol: f64, scale: f64) -> f64 {
    if !(viol.is_finite() && scale.is_finite()) {
        f64::INFINITY
    } else if viol == 0.0 {
        0.0
    } else if scale > 0.0 {
        viol / scale
    } else {
        f64::INFINITY
    }
}

/// Largest magnitude; NaN if any entry is NaN (unlike `f64::max`).
pub(crate) fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0_f64, |acc, x| {
        if x.is_nan() || acc.is_nan() {
            f64::NAN
        } else {
            acc.max(x.abs())
        }
    })
}

#[inline]
pub(crate) fn inf_norm(v: &[f64]) -> f64 {
    max_abs(v.iter().copied())
}

/// `A x − b` (column-oriented loop, `A` may have any strides).
fn residual(p: &LsqBoxProblem<'_>, x: &[f64]) -> Vec<f64> {
    let mut r: Vec<f64> = p.b.iter().map(|v| -v).collect();
    for (j, &xj) in x.iter().enumerate().take(p.nvars()) {
        if xj != 0.0 {
            let col = p.a.col(j);
            for (i, ri) in r.iter_mut().enumerate() {
                *ri += col[i] * xj;
            }
        }
    }
    r
}

/// Makes `x` finite and, as far as the bounds allow, inside the box: NaN
/// entries (and, when a bound is unusable, ±∞) go to the lower bound, the rest
/// are clamped. Non-finite bounds are ignored; crossed bounds give the lower
/// one. Never panics, whatever the lengths.
pub(crate) fn sanitize_into_box(p: &LsqBoxProblem<'_>, x: &mut [f64]) {
    for (i, xi) in x.iter_mut().enumerate() {
        let lo = p.lower.get(i).copied().filter(|v| v.is_finite());
        let hi = p.upper.get(i).copied().filter(|v| v.is_finite());
        let mut v = *xi;
        if v.is_nan() {
            v = lo.or(hi).unwrap_or(0.0);
        }
        if let Some(h) = hi {
            v = v.min(h);
        }
        if let Some(l) = lo {
            v = v.max(l);
        }
        if !v.is_finite() {
            v = 0.0;
        }
        *xi = v;
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    //! Small deterministic problem generator shared by the backend tests.
    use faer::Mat;

    /// xorshift64* — deterministic and dependency free.
    pub struct Rng(u64);

    impl Rng {
        pub fn new(seed: u64) -> Self {
            Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
        }
        pub fn next_u64(&mut self) -> u64 {
            let mut x = self.0;
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            self.0 = x;
            x.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }
        /// Uniform in [0, 1).
        pub fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        /// Uniform in [lo, hi).
        pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.uniform()
        }
        /// Approximately standard normal (sum of uniforms).
        pub fn normal(&mut self) -> f64 {
            (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
        }
    }

    /// Owned problem data.
    #[derive(Clone, Debug)]
    pub struct OwnedProblem {
        pub a: Mat<f64>,
        pub b: Vec<f64>,
        pub diag: Vec<f64>,
        pub linear: Vec<f64>,
        pub lower: Vec<f64>,
        pub upper: Vec<f64>,
    }

    impl OwnedProblem {
        pub fn view(&self) -> super::LsqBoxProblem<'_> {
            super::LsqBoxProblem {
                a: self.a.as_ref(),
                b: &self.b,
                diag: &self.diag,
                linear: &self.linear,
                lower: &self.lower,
                upper: &self.upper,
            }
        }
    }

    /// Kind of box for [`random_problem`].
    #[derive(Clone, Copy, Debug)]
    pub enum BoxKind {
        /// Activations in [0, 1], target partly out of reach.
        Unit,
        /// Narrow random boxes: most bounds active.
        Tight,
        /// Wide boxes: few bounds active.
        #[allow(dead_code)]
        Loose,
    }

    /// Random muscle-like problem: `zero_d_fraction` of the `dᵢ` are zero.
    pub fn random_problem(
        rng: &mut Rng,
        m: usize,
        n: usize,
        zero_d_fraction: f64,
        kind: BoxKind,
    ) -> OwnedProblem {
        let a = Mat::from_fn(m, n, |_, _| rng.normal());
        // A target reachable by an interior activation plus an unreachable
        // part, so that some bounds are active.
        let x_true: Vec<f64> = (0..n).map(|_| rng.range(-0.5, 1.5)).collect();
        let b: Vec<f64> = (0..m)
            .map(|i| (0..n).map(|j| a[(i, j)] * x_true[j]).sum::<f64>() + 0.3 * rng.normal())
            .collect();
        let diag: Vec<f64> = (0..n)
            .map(|_| {
                if rng.uniform() < zero_d_fraction {
                    0.0
                } else {
                    rng.range(1e-3, 1.0)
                }
            })
            .collect();
        let linear: Vec<f64> = (0..n).map(|_| 0.5 * rng.normal()).collect();
        let (lower, upper): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|_| match kind {
                BoxKind::Unit => (0.0, 1.0),
                BoxKind::Tight => {
                    let c = rng.range(-0.5, 1.5);
                    let w = rng.range(0.0, 0.2);
                    (c - w, c + w)
                }
                BoxKind::Loose => (-10.0, 10.0),
            })
            .unzip();
        OwnedProblem {
            a,
            b,
            diag,
            linear,
            lower,
            upper,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_support::*;
    use super::*;
    use faer::Mat;

    fn in_box(p: &LsqBoxProblem<'_>, x: &[f64]) -> bool {
        x.iter()
            .enumerate()
            .all(|(i, &v)| v.is_finite() && v >= p.lower[i] && v <= p.upper[i])
    }

    #[test]
    fn backend_codes_round_trip() {
        for b in [QpBackend::Dense, QpBackend::Clarabel] {
            assert_eq!(QpBackend::from_code(b.code()), Some(b));
            let json = serde_json::to_string(&b).unwrap();
            assert_eq!(json, format!("\"{}\"", b.name()));
            let back: QpBackend = serde_json::from_str(&json).unwrap();
            assert_eq!(back, b);
            assert_eq!(b.solver().name(), b.name());
        }
        assert_eq!(QpBackend::from_code(7), None);
        assert_eq!(QpBackend::default(), QpBackend::Dense);
        assert_eq!(QpStatus::IterationLimit.code(), 1);
        assert_eq!(QpStatus::NumericalFailure.to_string(), "numerical failure");
    }

    #[test]
    fn validate_rejects_bad_input() {
        let mut rng = Rng::new(3);
        let good = random_problem(&mut rng, 4, 3, 0.0, BoxKind::Unit);
        assert!(validate(&good.view()).is_ok());

        let mut bad = good.clone();
        bad.b[1] = f64::NAN;
        assert!(validate(&bad.view()).is_err());
        let mut bad = good.clone();
        bad.a[(2, 1)] = f64::INFINITY;
        assert!(validate(&bad.view()).is_err());
        let mut bad = good.clone();
        bad.lower[0] = 2.0;
        assert!(validate(&bad.view()).is_err());
        let mut bad = good.clone();
        bad.diag[2] = -1.0;
        assert!(validate(&bad.view()).is_err());
        let mut bad = good.clone();
        bad.linear.pop();
        assert!(validate(&bad.view()).is_err());
    }

    #[test]
    fn objective_and_kkt_error_by_hand() {
        // f(x) = (2x − 1)² + x² + x on [0, 1]: f' = 10x − 3, minimiser 0.3.
        let a = Mat::from_fn(1, 1, |_, _| 2.0);
        let p = LsqBoxProblem {
            a: a.as_ref(),
            b: &[1.0],
            diag: &[1.0],
            linear: &[1.0],
            lower: &[0.0],
            upper: &[1.0],
        };
        assert!((objective(&p, &[0.5]) - (0.0 + 0.25 + 0.5)).abs() < 1e-15);
        assert_eq!(kkt_error(&p, &[0.3]), 0.0);
        // At x = 0 the gradient −3 points into the box: violation 3, scale
        // max(|Qx| = 0, |q| = 3, Q₀₀·width = 10) = 10.
        assert!((kkt_error(&p, &[0.0]) - 0.3).abs() < 1e-15);
        // At x = 1 the gradient 7 points out of the box: no violation.
        let p_upper = LsqBoxProblem { upper: &[0.2], ..p };
        assert_eq!(kkt_error(&p_upper, &[0.2]), 0.0);
        assert_eq!(kkt_error(&p, &[f64::NAN]), f64::INFINITY);
    }

    #[test]
    fn sanitize_handles_nan_and_bad_bounds() {
        let a = Mat::<f64>::zeros(0, 3);
        let p = LsqBoxProblem {
            a: a.as_ref(),
            b: &[],
            diag: &[0.0; 3],
            linear: &[0.0; 3],
            lower: &[0.0, f64::NAN, 1.0],
            upper: &[1.0, 2.0, 0.0],
        };
        let mut x = [f64::NAN, f64::NEG_INFINITY, 0.5];
        sanitize_into_box(&p, &mut x);
        assert_eq!(x, [0.0, 0.0, 1.0]);
        assert!(x.iter().all(|v| v.is_finite()));
        let good = LsqBoxProblem {
            lower: &[0.0; 3],
            upper: &[1.0; 3],
            ..p
        };
        let mut y = [f64::NAN, f64::INFINITY, -3.0];
        sanitize_into_box(&good, &mut y);
        assert!(in_box(&good, &y));
        assert_eq!(y, [0.0, 1.0, 0.0]);
    }

    fn both() -> [Box<dyn QpSolver>; 2] {
        [QpBackend::Dense.solver(), QpBackend::Clarabel.solver()]
    }

    #[test]
    fn backends_agree_on_random_problems() {
        let mut rng = Rng::new(2024);
        let mut dense = DenseSolver::new();
        let mut clar = ClarabelSolver::new();
        let sizes = [
            (48, 16),
            (16, 48),
            (20, 20),
            (10, 3),
            (3, 10),
            (42, 300),
            (1, 5),
            (6, 1),
        ];
        let mut cases = 0;
        let mut active = 0;
        for &(m, n) in &sizes {
            for zero_d in [0.0, 0.5, 1.0] {
                for kind in [BoxKind::Unit, BoxKind::Tight, BoxKind::Loose] {
                    let prob = random_problem(&mut rng, m, n, zero_d, kind);
                    let p = prob.view();
                    let mut xd = vec![0.0; n];
                    let mut xc = vec![0.0; n];
                    let rd = dense.solve(&p, &mut xd);
                    let rc = clar.solve(&p, &mut xc);
                    let tag = format!("m={m} n={n} zero_d={zero_d} {kind:?}");
                    assert_eq!(rd.status, QpStatus::Optimal, "dense {tag}: {rd:?}");
                    assert_eq!(rc.status, QpStatus::Optimal, "clarabel {tag}: {rc:?}");
                    assert!(in_box(&p, &xd) && in_box(&p, &xc), "{tag}");
                    let kd = kkt_error(&p, &xd);
                    assert!(kd <= 1e-9, "dense kkt {kd:e} {tag}");
                    let (fd, fc) = (objective(&p, &xd), objective(&p, &xc));
                    let scale = fd.abs().max(1.0);
                    assert!(
                        (fd - fc).abs() <= 1e-6 * scale,
                        "{tag}: dense {fd} clarabel {fc}"
                    );
                    // The exact active-set solution is never worse than the
                    // interior-point one (beyond rounding).
                    assert!(fd <= fc + 1e-12 * scale, "{tag}: dense {fd} clarabel {fc}");
                    assert!((rd.objective - fd).abs() <= 1e-12 * scale);
                    active += (0..n)
                        .filter(|&i| xd[i] == p.lower[i] || xd[i] == p.upper[i])
                        .count();
                    cases += 1;
                }
            }
        }
        assert_eq!(cases, sizes.len() * 9);
        assert!(active > 0, "no bound was active in any case");
    }

    #[test]
    fn unreachable_target_ends_on_the_bounds() {
        // A = [I; I] (m = 6, n = 3) and its transpose-shaped sibling (m = 2,
        // n = 4): the target needs x = ±10 but the box is [0, 1].
        let tall = Mat::from_fn(6, 3, |i, j| if i % 3 == j { 1.0 } else { 0.0 });
        let wide = Mat::from_fn(2, 4, |i, j| if j % 2 == i { 1.0 } else { 0.0 });
        for (a, b, want) in [
            (
                tall.as_ref(),
                vec![10.0, -10.0, 10.0, 10.0, -10.0, 10.0],
                vec![1.0, 0.0, 1.0],
            ),
            (wide.as_ref(), vec![20.0, -20.0], vec![1.0, 0.0, 1.0, 0.0]),
        ] {
            let n = a.ncols();
            let (d, c) = (vec![1e-3; n], vec![0.0; n]);
            let (lo, hi) = (vec![0.0; n], vec![1.0; n]);
            let p = LsqBoxProblem {
                a,
                b: &b,
                diag: &d,
                linear: &c,
                lower: &lo,
                upper: &hi,
            };
            for mut s in both() {
                let mut x = vec![0.5; n];
                let rep = s.solve(&p, &mut x);
                assert_eq!(rep.status, QpStatus::Optimal, "{}", s.name());
                assert_eq!(x, want, "{}", s.name());
                assert_eq!(rep.kkt_error, 0.0, "{}", s.name());
            }
        }
    }

    #[test]
    fn degenerate_problems() {
        let mut rng = Rng::new(99);
        // n = 1.
        let one = random_problem(&mut rng, 3, 1, 0.0, BoxKind::Unit);
        // All-zero A, with and without regularisation: x = clamp(−c / 2d),
        // or the bound favoured by c when d = 0 as well.
        let zero_a = |d: f64| OwnedProblem {
            a: Mat::zeros(4, 5),
            b: vec![1.0, -2.0, 3.0, 0.5],
            diag: vec![d; 5],
            linear: vec![1.0, -1.0, 0.5, -0.25, 0.0],
            lower: vec![-1.0; 5],
            upper: vec![1.0; 5],
        };
        // lower == upper everywhere, and for some variables only.
        let mut all_fixed = random_problem(&mut rng, 8, 5, 0.0, BoxKind::Unit);
        all_fixed.upper = vec![0.3, 0.0, 1.0, 0.5, 0.7];
        all_fixed.lower = all_fixed.upper.clone();
        let mut some_fixed = random_problem(&mut rng, 6, 20, 0.3, BoxKind::Unit);
        for i in (0..20).step_by(3) {
            some_fixed.lower[i] = 0.25;
            some_fixed.upper[i] = 0.25;
        }
        // No target rows at all (m = 0).
        let mut no_rows = random_problem(&mut rng, 0, 4, 0.0, BoxKind::Loose);
        no_rows.diag = vec![1.0, 0.5, 2.0, 1.0];
        // Rank-deficient A (duplicate columns) with d = 0 and m > n.
        let mut dup = random_problem(&mut rng, 10, 4, 1.0, BoxKind::Unit);
        for i in 0..10 {
            dup.a[(i, 3)] = dup.a[(i, 0)];
        }

        let cases: Vec<(&str, OwnedProblem, Option<Vec<f64>>)> = vec![
            ("n = 1", one, None),
            (
                "zero A, d > 0",
                zero_a(1.0),
                Some(vec![-0.5, 0.5, -0.25, 0.125, 0.0]),
            ),
            (
                "zero A, d = 0",
                zero_a(0.0),
                Some(vec![-1.0, 1.0, -1.0, 1.0, f64::NAN]),
            ),
            ("all fixed", all_fixed, Some(vec![0.3, 0.0, 1.0, 0.5, 0.7])),
            ("some fixed", some_fixed, None),
            ("m = 0", no_rows, None),
            ("duplicate columns", dup, None),
        ];
        for (name, prob, want) in &cases {
            let p = prob.view();
            let mut results = Vec::new();
            for mut s in both() {
                let n = p.nvars();
                let mut x = vec![0.1; n];
                let rep = s.solve(&p, &mut x);
                let who = format!("{name} / {}", s.name());
                assert_eq!(rep.status, QpStatus::Optimal, "{who}: {rep:?}");
                assert!(in_box(&p, &x), "{who}: {x:?}");
                if let Some(w) = want {
                    for (i, (&xi, &wi)) in x.iter().zip(w).enumerate() {
                        // NaN: any value in the box is optimal.
                        assert!(
                            wi.is_nan() || (xi - wi).abs() <= 1e-7,
                            "{who}: x[{i}] = {xi}"
                        );
                    }
                }
                for (i, &xi) in x.iter().enumerate() {
                    if p.lower[i] == p.upper[i] {
                        assert_eq!(xi, p.lower[i], "{who}");
                    }
                }
                results.push(objective(&p, &x));
                if s.name() == "dense" {
                    assert!(rep.kkt_error <= 1e-9, "{who}: {rep:?}");
                }
            }
            let scale = results[0].abs().max(1.0);
            assert!(
                (results[0] - results[1]).abs() <= 1e-6 * scale,
                "{name}: {results:?}"
            );
        }
    }

    #[test]
    fn bad_input_fails_cleanly() {
        let mut rng = Rng::new(7);
        let good = random_problem(&mut rng, 5, 8, 0.0, BoxKind::Unit);
        let mut nan_b = good.clone();
        nan_b.b[2] = f64::NAN;
        let mut nan_a = good.clone();
        nan_a.a[(1, 1)] = f64::NAN;
        let mut inf_c = good.clone();
        inf_c.linear[0] = f64::INFINITY;
        for (name, prob) in [
            ("NaN in b", &nan_b),
            ("NaN in A", &nan_a),
            ("Inf in c", &inf_c),
        ] {
            let p = prob.view();
            for mut s in both() {
                let mut x = vec![0.5, f64::NAN, 2.0, -1.0, f64::INFINITY, 0.2, 0.3, 0.4];
                let rep = s.solve(&p, &mut x);
                assert_eq!(
                    rep.status,
                    QpStatus::NumericalFailure,
                    "{name} / {}",
                    s.name()
                );
                assert!(in_box(&p, &x), "{name} / {}: {x:?}", s.name());
                assert_eq!(x, [0.5, 0.0, 1.0, 0.0, 1.0, 0.2, 0.3, 0.4]);
                assert!(!rep.objective.is_nan() && !rep.kkt_error.is_nan());
            }
        }
        // Wrong length of x: no panic, failure reported.
        for mut s in both() {
            let mut x = vec![0.5; 3];
            let rep = s.solve(&good.view(), &mut x);
            assert_eq!(rep.status, QpStatus::NumericalFailure);
            assert!(x.iter().all(|v| v.is_finite()));
        }
        // A NaN warm start on a valid problem is simply replaced.
        for mut s in both() {
            let mut x = vec![f64::NAN; 8];
            let rep = s.solve(&good.view(), &mut x);
            assert_eq!(rep.status, QpStatus::Optimal, "{}", s.name());
            assert!(in_box(&good.view(), &x));
        }
    }
}
