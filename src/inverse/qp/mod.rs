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
//! (`lowerᵢ == upperᵢ`). [`kkt_error`] measures each variable by what
//! moving it alone could gain, on the scale of the square root of the size
//! of `f` (less its constant `‖b‖²`) over the box:
//!
//! ```text
//! vᵢ = min( |pgᵢ| / √Qᵢᵢ, √(|pgᵢ| wᵢ) )          (wᵢ = upperᵢ − lowerᵢ)
//! F  = max( ‖A x‖² + Σ dᵢ xᵢ², maxᵢ |qᵢ| wᵢ, maxᵢ Qᵢᵢ wᵢ² / 2 )   (q = c − 2Aᵀb)
//! kkt_error = maxᵢ vᵢ / √F
//! ```
//!
//! (At a bound, and inside the box where the Newton step of variable `i`
//! alone stays in it, `vᵢ²/2` is the decrease of `f` that step reaches, to
//! within a factor 2; near a bound it overstates it, since `wᵢ` is the
//! box's width, not the distance to the bound; for `Qᵢᵢ = 0` the first
//! term is `+∞`.) The result is dimensionless, invariant under
//! multiplying `f` by a positive constant and under rescaling single
//! variables (`xᵢ → xᵢ/σᵢ` with the `i`-th column of `A` times `σᵢ`, `dᵢ`
//! times `σᵢ²`, `cᵢ` times `σᵢ`, the bounds divided by `σᵢ`: an exciter
//! measured in other units), and `0` exactly at a minimiser. As any
//! scale taken as a largest term, `F` can be set by one variable whose
//! linear term dwarfs the others' (`|qᵢ| wᵢ` 10²⁰⁰ times theirs), which
//! then look optimal; the part of `b` outside the range of `A`, which
//! no activation changes, does not enter it. (Until session 21 the
//! measure was the largest projected gradient over the largest gradient
//! entry, `max(‖Qx‖∞, ‖q‖∞, maxᵢ Qᵢᵢ maxᵢ wᵢ)`, so a variable whose column
//! was 10⁶ times shorter than another's had a gradient 10¹² times below
//! the scale, which no tolerance resolved: with columns scaled over
//! 10⁻³…10³ the dense backend reported `Optimal` up to 8.2 times the
//! minimum; over 10⁻²…10², within 5·10⁻¹² of it, measured. A gradient
//! scale weighed per variable by `Qᵢᵢ^{-1/2}`, tried next, was dominated
//! by a variable of tiny curvature and a nonzero `cᵢ`: review.)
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
mod problem;
#[cfg(test)]
pub(crate) mod test_support;
#[cfg(test)]
mod tests;

pub use self::clarabel::{ClarabelFormulation, ClarabelOptions, ClarabelSolver};
pub use self::dense::{DenseOptions, DenseSolver};
pub use self::problem::{kkt_error, objective, validate, LsqBoxProblem};

use std::fmt;

use self::problem::{accepts, sanitize_into_box};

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
    /// Report for a call that could not be attempted (invalid input) or
    /// broke down: `x` is first made finite and put inside the box as far as
    /// the bounds allow ([`sanitize_into_box`]); the objective and KKT error
    /// are evaluated if the data allow it.
    pub(crate) fn failure(p: &LsqBoxProblem<'_>, x: &mut [f64], iterations: usize) -> Self {
        sanitize_into_box(p, x);
        let (objective, kkt) = if accepts(p, x) {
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
