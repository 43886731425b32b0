//! Dense primal–dual active-set solver for the box-constrained least-squares
//! QP (the default backend).
//!
//! # Problem
//!
//! `minimise f(x) = ‖A x − b‖² + Σ dᵢ xᵢ² + cᵀx  subject to  lower ≤ x ≤ upper`
//! with a dense `m × n` matrix `A` (see the [parent module](super) for the
//! units). Internally everything is halved: `H = AᵀA + D` and the half
//! gradient `ĝ = H x − Aᵀb + c/2 = ∇f / 2`.
//!
//! # Algorithm
//!
//! 1. **Units and pinned variables.** The problem is copied in units of
//!    each variable that give its gradient range across its box,
//!    `(‖aᵢ‖² + dᵢ) wᵢ + |cᵢ/2 − aᵢᵀb|`, a size in `[1, 2)` (`xᵢ` divided
//!    by a power of two, so exactly: the objective keeps its bits and a
//!    bound stays itself; the unit stays 1 where that would overflow or a
//!    bound would not come back exactly), so that the tolerances below,
//!    all relative to the largest gradient, resolve the short columns as
//!    well as the long ones; the result is returned in the problem's
//!    units. Variables with `lowerᵢ == upperᵢ`, and variables that do not
//!    enter the quadratic at all (zero column of `A` and `dᵢ = 0`, so `f`
//!    is linear in them and coupled to nothing), are set once (the latter
//!    to the bound that `cᵢ` favours) and never enter a linear system.
//! 2. **Primal–dual active set (PDAS)**, Hintermüller, Ito & Kunisch (SIAM J.
//!    Optim. 13, 2002), which for box constraints is the block principal
//!    pivoting method of Júdice & Pires (Comput. Oper. Res. 21, 1994). The
//!    initial active set is the set of bounds the incoming `x` (the previous
//!    step's solution) lies on: a variable on a bound starts there, the
//!    others start free. Its multipliers at the incoming `x` are not
//!    consulted: a one-variable prediction from them (start free where
//!    `xᵢ − ĝᵢ/Hᵢᵢ` is inside the box) frees many correlated fibres at once
//!    whose joint face solve overshoots, and PDAS then needs more exchanges
//!    (measured on the controller's problems: 4.7 → 1.8 iterations per
//!    solve for the tentacle's 276 fibres, 6.1 → 2.9 for the tongue's
//!    1574, 2.3 → 1.4 for its 21 muscles); the first face solve gives the
//!    multipliers with the coupling accounted for. Each iteration fixes the
//!    active variables on their bounds and solves for the free ones
//!    (`H_FF x_F = …`, done as a Newton step from the current point plus at
//!    most two refinement steps, so the result is accurate to the rounding
//!    of the gradient). A free variable outside the box or an active one
//!    whose multiplier `μᵢ = ĝᵢ` has the wrong sign is *infeasible*; if there
//!    are none, `x` satisfies the KKT conditions. Otherwise every infeasible
//!    variable is exchanged (free → the violated bound, active → free or
//!    the opposite bound by the prediction rule: on its lower bound if
//!    `xᵢ − μᵢ/Hᵢᵢ < lowerᵢ`, on its upper bound if `xᵢ − μᵢ/Hᵢᵢ > upperᵢ`,
//!    free otherwise, the `1/Hᵢᵢ` scaling making it invariant under
//!    rescaling single exciters). Consecutive controller
//!    steps differ little, so 1–3 iterations is the typical case.
//! 3. **When PDAS is not converging.** PDAS can cycle when `H` is not an
//!    M-matrix. As in Kim & Park's block principal pivoting (SIAM J. Sci.
//!    Comput. 33, 2011), full exchanges continue only while the number of
//!    infeasible variables drops, with three non-improving exchanges allowed.
//!    After that, on a repeated active set (detected by a hash), at the
//!    iteration limit, or at the first face whose `H_FF` is numerically
//!    singular (possible when `m < n` and some `dᵢ = 0`: the face solve is
//!    then not unique and PDAS has no guarantees), the solver switches to the
//!    interior-point fallback. (Kim & Park's own backup, Murty's single
//!    exchange, also terminates, but only for positive definite `H` and at
//!    one exchange per iteration, which is slower than the fallback.)
//! 4. **Interior-point fallback.** From the better of the clipped PDAS
//!    iterate and the clipped warm start, a Mehrotra predictor–corrector
//!    primal–dual interior-point method runs on the box, stopped at a scaled
//!    dual residual and duality gap of 10⁻¹², or once the gap has met
//!    its tolerance after five iterations that do not improve the dual
//!    residual (its end game at the rounding floor of the slacks, which
//!    the crossover finishes). Its Newton systems
//!    `(H + Σ) Δx = r`, `Σ = z_l/(x − l) + z_u/(u − x) > 0`, are positive
//!    definite even when `H` is singular, it needs 10–30 iterations whatever
//!    the structure of the problem, and it cannot cycle.
//! 5. **Crossover.** The bounds whose multiplier (relative to the gradient
//!    scale) exceeds their slack (relative to the box width) are taken as
//!    active and the point is snapped onto them. If that point does not
//!    already meet the tolerance, a feasible active-set Newton method
//!    finishes: Newton steps on the free variables, the projected step when
//!    it passes an Armijo test, else the step to the first bound on the way;
//!    at a face minimum the wrong-signed bounds are released (only the worst
//!    one if that working set was a face minimum before). It decreases `f`
//!    monotonically and terminates, also on flat faces, where each flat
//!    direction is pushed to a bound. From the interior-point solution it
//!    needs 1–3 iterations, unless the minimiser is not unique and the
//!    interior point sits inside the optimal face.
//!
//! (A projected Newton safeguard (Bertsekas, SIAM J. Control Optim. 20,
//! 1982) and a proximal-point loop around PDAS were tried first. On singular
//! problems (`m = 16, n = 48, d = 0`) the former stalled at a KKT error of
//! 10⁻³ after 500 iterations, because Newton directions on flat faces are
//! arbitrary and the Armijo search along the projection arc degrades to
//! projected-gradient steps; the latter converged but needed hundreds of
//! PDAS iterations for `m = 42, n = 300`. The interior-point route needs
//! 15–40 there.)
//!
//! # Linear algebra
//!
//! The system `(H_FF + E) y = r` (`E = 0` in PDAS, `E = Σ` in the
//! interior-point method) is solved in one of two ways, fixed per problem by
//! its shape:
//!
//! * **`n ≤ m` (Gram mode).** `G = AᵀA` (`m n²` flops) and `Aᵀb` are formed
//!   once per solve. With `n ≤ m` this costs no more than two gradient
//!   evaluations straight from `A`; afterwards every gradient costs `n²`
//!   instead of `2 m n`, and every factorisation is a Cholesky of the
//!   gathered `G_FF + D_F + E_F` (`|F|³/3`).
//! * **`n > m` (Woodbury mode).** `G` would cost `m n²` and its Cholesky
//!   `n³/3` (10⁸ and 1.3·10⁹ flops for `m = 42, n = 1574`), so it is never
//!   formed. The free set is split into `F₊` (`dᵢ + Eᵢ > 10⁻⁸ ‖aᵢ‖²`) and `F₀`
//!   (tiny or zero diagonal). With `D₊` the diagonal on `F₊` and
//!   `B = A₊ D₊^{-1/2}`, the `m × m` matrix `M = I + B Bᵀ = L Lᵀ` is factored
//!   (`m²|F₊|/2` flops to form it at a solve's first face; at the next
//!   faces of PDAS and the crossover, not in the interior-point method, it
//!   is updated by the `k` variables that joined or left `F₊`, `m²k/2`
//!   flops, until the columns changed since it was formed would reach
//!   `|F₊|`, module `capacitance`: on the tongue's 1574 fibres the face
//!   factorisations 0.27 → 0.18 ms per step); if `F₀` is non-empty,
//!   so is the Schur complement
//!   `S₀ = A₀ᵀ M⁻¹ A₀ + D₀ = CᵀC + D₀`, `C = L⁻¹A₀` (`m |F₀|²/2 + |F₀|³/3`).
//!   The solve uses `w = A y = M⁻¹(A₊D₊⁻¹r₊ + A₀y₀)`,
//!   `y₊ = D₊⁻¹(r₊ − A₊ᵀw)` and `S₀ y₀ = r₀ − A₀ᵀM⁻¹A₊D₊⁻¹r₊`: plain Woodbury
//!   when `F₀ = ∅`, the normal equations `A₀ᵀA₀ y₀ = r₀` when `F₊ = ∅`. The
//!   10⁻⁸ split bounds `cond(M)` by ≈ 10⁸, which the refinement steps repair.
//!
//! In the interior-point method every diagonal is positive and everything
//! goes to `F₊`: `M` is then the classical interior-point normal-equation
//! matrix `I + A Σ⁻¹ Aᵀ`, whose errors along tiny `Σᵢ` are benign, and an
//! iteration costs `m²n/2` flops even when `d = 0`.
//!
//! `G_FF + D_F` and `S₀` may be singular. Their Cholesky factorisation is
//! checked: if a pivot falls below 10⁻¹³ × the largest diagonal entry, the
//! matrix is refactored with that shift on the diagonal (the face is then
//! reported as singular). For a right-hand side in the range this gives the
//! least-change solution; otherwise the step is large along a flat
//! direction, which is what the true problem does on such a face. In
//! Woodbury mode, more than `m` free variables with a zero diagonal make the
//! face singular by a rank count, which PDAS checks before factorising.
//!
//! All matrices live in buffers owned by the solver and are resized only
//! when a larger problem arrives, so a steady-state solve allocates nothing.
//! Everything runs with `Par::Seq`: the problems are small, and the simulator
//! parallelises over FMU instances, not inside one.

// The stages of the algorithm: 2–3 in `active_set`, 4 in `interior`, 5 in
// `crossover`; their shared state and its evaluations (gradient, objective,
// KKT error) in `workspace`; the face factorisations in `linalg`, with the
// capacitance matrix of Woodbury mode kept between faces in `capacitance`.
mod active_set;
mod capacitance;
mod crossover;
mod interior;
mod linalg;
#[cfg(test)]
mod tests;
mod workspace;

use super::problem::accepts;
use super::{LsqBoxProblem, QpReport, QpSolver, QpStatus};
use workspace::Work;

/// Tolerance and iteration limits of [`DenseSolver`].
#[derive(Clone, Debug, PartialEq)]
pub struct DenseOptions {
    /// `Optimal` means [`kkt_error`](super::kkt_error) ≤ `tol`. Default
    /// `1e-10`: about 10⁶ machine epsilons, which leaves room for the
    /// rounding of an `m × n` gradient evaluation (≈ n ε relative,
    /// 3·10⁻¹³ for n = 1574) and a moderately ill-conditioned face, while
    /// being far below anything that matters for muscle activations.
    pub tol: f64,
    /// PDAS iterations before the interior-point fallback takes over.
    /// Default `50`: warm-started solves need 1–5 and cold starts of the
    /// 1574-exciter problem about 10; the non-improvement rule normally
    /// stops a failing PDAS much earlier, so this is only a backstop.
    pub max_active_set_iter: usize,
    /// Interior-point iterations of the fallback. Default `100`: Mehrotra's
    /// method needs 10–30 on these problems; 100 only bounds pathological
    /// cases (each iteration is one factorisation, ≲ 1 ms at n = 1574).
    pub max_interior_iter: usize,
    /// Iterations of the crossover after the interior-point method.
    /// Default `1000`: from the interior-point solution it normally takes
    /// 1–3, but when the minimiser is not unique (`m < n`, some `dᵢ = 0`) and
    /// the snapped point misses the tolerance, every flat direction costs
    /// one iteration to push to a bound, at most one per free variable
    /// (≤ 400 seen for `n = 400` with badly scaled rows).
    pub max_crossover_iter: usize,
}

impl Default for DenseOptions {
    fn default() -> Self {
        DenseOptions {
            tol: 1e-10,
            max_active_set_iter: 50,
            max_interior_iter: 100,
            max_crossover_iter: 1000,
        }
    }
}

/// A face solve is refined while the free gradient exceeds this fraction of
/// the gradient scale: 100 × below the default tolerance.
const REFINE_REL: f64 = 1e-12;
/// Refinement steps per face solve; one is normally enough, two cover the
/// ill-conditioned Woodbury case.
const MAX_REFINE: usize = 2;
/// Rounding slack of the feasibility tests in PDAS, relative to the box
/// width (primal) and the gradient scale (dual). Far below the tolerance, it
/// only stops flip-flopping on rounding noise; the final KKT check is exact.
const SLACK_REL: f64 = 1e-13;

/// The default backend; see the module documentation.
pub struct DenseSolver {
    /// Tolerance and iteration limits.
    pub options: DenseOptions,
    w: Work,
}

impl DenseSolver {
    /// Solver with [`DenseOptions::default`].
    pub fn new() -> Self {
        Self::with_options(DenseOptions::default())
    }

    /// Solver with the given options.
    pub fn with_options(options: DenseOptions) -> Self {
        DenseSolver {
            options,
            w: Work::default(),
        }
    }
}

impl Default for DenseSolver {
    fn default() -> Self {
        Self::new()
    }
}

impl QpSolver for DenseSolver {
    fn name(&self) -> &'static str {
        "dense"
    }

    /// The stages of the module documentation, in order.
    fn solve(&mut self, p: &LsqBoxProblem<'_>, x: &mut [f64]) -> QpReport {
        if !accepts(p, x) {
            return QpReport::failure(p, x, 0);
        }
        let w = &mut self.w;
        let opts = &self.options;
        // 1. Copy the problem, pin variables, load the warm start.
        w.setup(p, x);
        // 2–3. Primal–dual active set from the bounds the warm start is on.
        let (mut status, mut iterations) = w.active_set(opts.max_active_set_iter, opts.tol);
        if status != QpStatus::Optimal {
            // 4. Interior-point fallback from the better of the PDAS iterate
            //    and the warm start.
            w.restart_from_best();
            let (ipm_ok, it) = w.interior_point(opts.max_interior_iter);
            iterations += it;
            // 5. Crossover to an exact active-set solution.
            let (s, it) = w.crossover(opts.max_crossover_iter, opts.tol, ipm_ok);
            status = s;
            iterations += it;
        }
        // Final clip (a no-op unless something went wrong) and report.
        w.clip_into_box();
        w.gradient();
        let kkt = w.kkt();
        let objective = w.objective();
        if !(objective.is_finite() && kkt.is_finite()) {
            return QpReport::failure(p, x, iterations);
        }
        w.solution_into(p, x);
        QpReport {
            status,
            iterations,
            objective,
            kkt_error: kkt,
        }
    }
}
