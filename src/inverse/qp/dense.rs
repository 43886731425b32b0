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
//! 1. **Pinned variables.** Variables with `lowerᵢ == upperᵢ`, and variables
//!    that do not enter the quadratic at all (zero column of `A` and
//!    `dᵢ = 0`, so `f` is linear in them and coupled to nothing), are set once
//!    (the latter to the bound that `cᵢ` favours) and never enter a linear
//!    system.
//! 2. **Primal–dual active set (PDAS)**, Hintermüller, Ito & Kunisch (SIAM J.
//!    Optim. 13, 2002), which for box constraints is the block principal
//!    pivoting method of Júdice & Pires (Comput. Oper. Res. 21, 1994). The
//!    initial active set is predicted from the incoming `x` (the previous
//!    step's solution): with `ĝ` evaluated there, variable `i` starts on its
//!    lower bound if `xᵢ − ĝᵢ/Hᵢᵢ < lowerᵢ`, on its upper bound if
//!    `xᵢ − ĝᵢ/Hᵢᵢ > upperᵢ`, free otherwise (the `1/Hᵢᵢ` scaling makes the
//!    rule invariant under rescaling single exciters). Each iteration fixes the
//!    active variables on their bounds and solves for the free ones
//!    (`H_FF x_F = …`, done as a Newton step from the current point plus at
//!    most two refinement steps, so the result is accurate to the rounding
//!    of the gradient). A free variable outside the box or an active one
//!    whose multiplier `μᵢ = ĝᵢ` has the wrong sign is *infeasible*; if there
//!    are none, `x` satisfies the KKT conditions. Otherwise every infeasible
//!    variable is exchanged (free → the violated bound, active → free or the
//!    opposite bound, by the same prediction rule). Consecutive controller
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
//!    dual residual and duality gap of 10⁻¹². Its Newton systems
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
//!   (`m²|F₊|/2` flops); if `F₀` is non-empty, so is the Schur complement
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

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as tri_matmul, BlockStructure};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, MatMut, MatRef, Par};

use super::{
    inf_norm, max_abs, projected_gradient, sanitize_into_box, scaled_violation, validate,
    LsqBoxProblem, QpReport, QpSolver, QpStatus,
};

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

/// Singularity threshold of the semidefinite Cholesky factorisations,
/// relative to the largest diagonal entry: 10³ ε, well above the rounding
/// noise of a zero pivot (≈ k ε), well below any pivot of a well-posed face.
const REG_REL: f64 = 1e-13;
/// Variables with `dᵢ ≤ WOODBURY_D_REL ‖aᵢ‖²` are treated as unregularised
/// (`F₀`) in Woodbury mode, which bounds `cond(M)` by ≈ 10⁸.
const WOODBURY_D_REL: f64 = 1e-8;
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
/// Non-improving full exchanges before Murty's single exchange (Kim & Park
/// use 3).
const BPP_BUDGET: usize = 3;
/// Armijo sufficient-decrease constant of the crossover (textbook value).
const ARMIJO: f64 = 1e-4;
/// Interior-point stopping tolerance on the dual residual (relative to the
/// gradient scale) and the duality gap (relative to `max(|f|, ‖b‖² +
/// Σ|cᵢ| widthᵢ)`). The crossover makes the answer exact when the active
/// set is identified, but when the minimiser is not unique the snapped
/// interior point often *is* the answer, so the gap must be small against
/// the 10⁻¹⁰ tolerance; 10⁻¹² is still reached in ≈ 10–20 iterations. (A
/// gap relative to the gradient scale, tried first, stopped far too early
/// on badly scaled rows, where that scale is dominated by the largest row.)
const IPM_TOL: f64 = 1e-12;
/// Starting point of the interior-point method: at least this fraction of
/// the box width away from either bound (the usual 0.1 / 0.9 rule).
const IPM_START_MARGIN: f64 = 0.1;
/// Fraction of the step to the boundary that is taken (Mehrotra: 0.99–0.995).
const IPM_STEP_FRACTION: f64 = 0.99;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// `n ≤ m`: `G = AᵀA` formed once.
    Gram,
    /// `n > m`: factorise through the `m × m` matrix `I + A D⁻¹ Aᵀ`.
    Woodbury,
}

// Per-variable state.
const FREE: u8 = 0;
const LOWER: u8 = 1;
const UPPER: u8 = 2;
const PINNED: u8 = 3;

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

    fn solve(&mut self, p: &LsqBoxProblem<'_>, x: &mut [f64]) -> QpReport {
        if validate(p).is_err() || x.len() != p.nvars() {
            sanitize_into_box(p, x);
            return QpReport::failure(p, x, 0);
        }
        let w = &mut self.w;
        let opts = &self.options;
        w.setup(p, x);
        let (mut status, mut iterations) =
            w.active_set(opts.max_active_set_iter, opts.tol, true, true);
        if status != QpStatus::Optimal {
            w.restart_from_best();
            let (s, it) = w.interior_point(opts);
            status = s;
            iterations += it;
        }
        // Final clip (a no-op unless something went wrong) and report.
        for i in 0..w.n {
            w.x[i] = w.x[i].clamp(w.lo[i], w.hi[i]);
        }
        w.gradient();
        let kkt = w.kkt();
        let objective = w.objective();
        if !(objective.is_finite() && kkt.is_finite()) {
            sanitize_into_box(p, x);
            return QpReport::failure(p, x, iterations);
        }
        x.copy_from_slice(&w.x);
        QpReport {
            status,
            iterations,
            objective,
            kkt_error: kkt,
        }
    }
}

/// Scratch data, reused between calls.
#[derive(Default)]
struct Work {
    m: usize,
    n: usize,
    mode: Option<Mode>,
    /// Column-major copy of `A` (`m × n`).
    a: Vec<f64>,
    b: Vec<f64>,
    d: Vec<f64>,
    /// `c / 2`.
    ch: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// `c/2 − Aᵀb`, the half gradient at `x = 0`.
    q: Vec<f64>,
    /// `diag(H) = ‖aᵢ‖² + dᵢ`.
    h: Vec<f64>,
    /// `AᵀA` (`n × n`, Gram mode only).
    gram: Vec<f64>,
    /// Diagonal used by the factorisation: `d` (PDAS) or `d + Σ` (IPM).
    dfac: Vec<f64>,
    /// `S/2` terms of the KKT scale that do not depend on `x`.
    q_norm: f64,
    curv_width: f64,

    /// Current iterate and its half gradient.
    x: Vec<f64>,
    g: Vec<f64>,
    /// Clipped warm start, later the interior-point starting point.
    x0: Vec<f64>,
    /// `A x − b` (Woodbury mode) and a scratch vector, both of length `m`.
    r: Vec<f64>,
    tm: Vec<f64>,

    state: Vec<u8>,
    history: Vec<u64>,

    /// Free set in solve order (`F₊` then `F₀` in Woodbury mode).
    free: Vec<usize>,
    nplus: usize,
    /// `dfacᵢ^{-1/2}` on `F₊`.
    sdi: Vec<f64>,
    /// `B = A₊ D₊^{-1/2}` (`m × |F₊|`).
    bmat: Vec<f64>,
    /// Cholesky factor of `M` (Woodbury, `m × m`) or of `H_FF` (Gram).
    lfac: Vec<f64>,
    /// `C = L⁻¹ A₀` (`m × |F₀|`).
    cmat: Vec<f64>,
    /// Cholesky factor of `S₀` (`|F₀| × |F₀|`).
    s0: Vec<f64>,
    /// Copy of a matrix being factorised (for the shifted retry).
    backup: Vec<f64>,
    /// Right-hand side / solution on the free set.
    rhs: Vec<f64>,
    /// Trial step of the crossover and a scratch vector (length `n`).
    step: Vec<f64>,
    dir: Vec<f64>,
    /// Interior-point variables and directions.
    ipm: Ipm,
    /// Set while the interior-point method runs.
    in_ipm: bool,

    stack: Option<MemBuffer>,
    stack_dim: usize,
}

/// Interior-point buffers (length `n`; unused entries stay zero).
#[derive(Default)]
struct Ipm {
    zl: Vec<f64>,
    zu: Vec<f64>,
    sl: Vec<f64>,
    su: Vec<f64>,
    dx: Vec<f64>,
    dzl: Vec<f64>,
    dzu: Vec<f64>,
}

fn resize(v: &mut Vec<f64>, len: usize) {
    v.clear();
    v.resize(len, 0.0);
}

/// FNV-1a hash of an active set.
fn hash_state(state: &[u8]) -> u64 {
    state.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &s| {
        (h ^ u64::from(s)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Four accumulators so that the loop vectorises.
    let mut acc = [0.0; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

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
    let plain = {
        let mat = MatMut::from_column_major_slice_mut(&mut buf[..k * k], k, k);
        cholesky_in_place(
            mat,
            Default::default(),
            Par::Seq,
            &mut *stack,
            Default::default(),
        )
    };
    if !semidefinite {
        return plain.map(|_| false).map_err(|_| ());
    }
    let threshold = REG_REL * maxdiag;
    if plain.is_ok() && (0..k).all(|i| buf[i + i * k] * buf[i + i * k] >= threshold) {
        return Ok(false);
    }
    let mut shift = threshold.max(f64::MIN_POSITIVE);
    for _ in 0..4 {
        buf[..k * k].copy_from_slice(backup);
        for i in 0..k {
            buf[i + i * k] += shift;
        }
        let mat = MatMut::from_column_major_slice_mut(&mut buf[..k * k], k, k);
        if cholesky_in_place(
            mat,
            Default::default(),
            Par::Seq,
            &mut *stack,
            Default::default(),
        )
        .is_ok()
        {
            return Ok(true);
        }
        shift *= 100.0;
    }
    Err(())
}

impl Work {
    /// Copies the problem into the workspace, picks the mode, precomputes
    /// `Aᵀb`, `diag(H)` and (Gram mode) `AᵀA`, and loads the warm start.
    fn setup(&mut self, p: &LsqBoxProblem<'_>, x_in: &[f64]) {
        let (m, n) = (p.nrows(), p.nvars());
        self.m = m;
        self.n = n;
        let mode = if n <= m { Mode::Gram } else { Mode::Woodbury };
        self.mode = Some(mode);

        resize(&mut self.a, m * n);
        for j in 0..n {
            let col = p.a.col(j);
            for (i, v) in self.a[j * m..(j + 1) * m].iter_mut().enumerate() {
                *v = col[i];
            }
        }
        self.b.clear();
        self.b.extend_from_slice(p.b);
        self.d.clear();
        self.d.extend_from_slice(p.diag);
        self.dfac.clone_from(&self.d);
        self.ch.clear();
        self.ch.extend(p.linear.iter().map(|c| 0.5 * c));
        self.lo.clear();
        self.lo.extend_from_slice(p.lower);
        self.hi.clear();
        self.hi.extend_from_slice(p.upper);

        resize(&mut self.q, n);
        resize(&mut self.h, n);
        for j in 0..n {
            let col = &self.a[j * m..(j + 1) * m];
            self.q[j] = self.ch[j] - dot(col, &self.b);
            self.h[j] = dot(col, col) + self.d[j];
        }
        self.q_norm = inf_norm(&self.q);
        let width = (0..n)
            .map(|j| self.hi[j] - self.lo[j])
            .fold(0.0_f64, f64::max);
        self.curv_width = self.h.iter().fold(0.0_f64, |a, &v| a.max(v)) * width;

        if mode == Mode::Gram {
            resize(&mut self.gram, n * n);
            let am = MatRef::from_column_major_slice(&self.a[..m * n], m, n);
            let gm = MatMut::from_column_major_slice_mut(&mut self.gram[..n * n], n, n);
            matmul(gm, Accum::Replace, am.transpose(), am, 1.0, Par::Seq);
        }

        resize(&mut self.g, n);
        resize(&mut self.r, m);
        resize(&mut self.tm, m);
        resize(&mut self.step, n);

        // Warm start, made finite and feasible; pinned variables.
        self.x.clear();
        self.x.extend_from_slice(x_in);
        sanitize_into_box(p, &mut self.x);
        self.state.clear();
        self.state.resize(n, FREE);
        for i in 0..n {
            if self.lo[i] == self.hi[i] {
                self.state[i] = PINNED;
                self.x[i] = self.lo[i];
            } else if self.h[i] == 0.0 {
                self.state[i] = PINNED;
                if self.ch[i] > 0.0 {
                    self.x[i] = self.lo[i];
                } else if self.ch[i] < 0.0 {
                    self.x[i] = self.hi[i];
                }
            }
        }
        self.x0.clone_from(&self.x);

        let dim = m.max(n);
        if self.stack.is_none() || self.stack_dim < dim {
            let req = cholesky_in_place_scratch::<f64>(dim, Par::Seq, Default::default());
            self.stack = Some(MemBuffer::new(req));
            self.stack_dim = dim;
        }
    }

    /// `ĝ = H x − Aᵀb + c/2` at `self.x` (and `r = A x − b` in Woodbury mode).
    fn gradient(&mut self) {
        let (m, n) = (self.m, self.n);
        let xv = MatRef::from_column_major_slice(&self.x[..n], n, 1);
        if self.mode == Some(Mode::Gram) {
            let gm = MatRef::from_column_major_slice(&self.gram[..n * n], n, n);
            let gv = MatMut::from_column_major_slice_mut(&mut self.g[..n], n, 1);
            matmul(gv, Accum::Replace, gm, xv, 1.0, Par::Seq);
            for j in 0..n {
                self.g[j] += self.d[j] * self.x[j] + self.q[j];
            }
        } else {
            let am = MatRef::from_column_major_slice(&self.a[..m * n], m, n);
            for i in 0..m {
                self.r[i] = -self.b[i];
            }
            let rv = MatMut::from_column_major_slice_mut(&mut self.r[..m], m, 1);
            matmul(rv, Accum::Add, am, xv, 1.0, Par::Seq);
            let rv = MatRef::from_column_major_slice(&self.r[..m], m, 1);
            let gv = MatMut::from_column_major_slice_mut(&mut self.g[..n], n, 1);
            matmul(gv, Accum::Replace, am.transpose(), rv, 1.0, Par::Seq);
            for j in 0..n {
                self.g[j] += self.d[j] * self.x[j] + self.ch[j];
            }
        }
    }

    /// `S/2` of the KKT measure at `self.x` (uses `self.g`).
    fn grad_scale(&self) -> f64 {
        let hx = max_abs((0..self.n).map(|j| self.g[j] - self.q[j]));
        hx.max(self.q_norm).max(self.curv_width)
    }

    /// [`kkt_error`](super::kkt_error) at `self.x` (uses `self.g`).
    fn kkt(&self) -> f64 {
        let viol = max_abs(
            (0..self.n).map(|j| projected_gradient(self.g[j], self.x[j], self.lo[j], self.hi[j])),
        );
        scaled_violation(viol, self.grad_scale())
    }

    /// `f(self.x)` through the residual.
    fn objective(&mut self) -> f64 {
        let (m, n) = (self.m, self.n);
        for i in 0..m {
            self.tm[i] = -self.b[i];
        }
        let am = MatRef::from_column_major_slice(&self.a[..m * n], m, n);
        let xv = MatRef::from_column_major_slice(&self.x[..n], n, 1);
        let tv = MatMut::from_column_major_slice_mut(&mut self.tm[..m], m, 1);
        matmul(tv, Accum::Add, am, xv, 1.0, Par::Seq);
        let mut f = dot(&self.tm, &self.tm);
        for j in 0..n {
            f += (self.d[j] * self.x[j] + 2.0 * self.ch[j]) * self.x[j];
        }
        f
    }

    /// `sᵀ H s` for `s = self.step`.
    fn quad_step(&mut self) -> f64 {
        let (m, n) = (self.m, self.n);
        let sv = MatRef::from_column_major_slice(&self.step[..n], n, 1);
        let mut acc = 0.0;
        match self.mode {
            Some(Mode::Gram) => {
                let gm = MatRef::from_column_major_slice(&self.gram[..n * n], n, n);
                resize(&mut self.dir, n);
                let tv = MatMut::from_column_major_slice_mut(&mut self.dir[..n], n, 1);
                matmul(tv, Accum::Replace, gm, sv, 1.0, Par::Seq);
                acc += dot(&self.dir[..n], &self.step);
            }
            _ => {
                let am = MatRef::from_column_major_slice(&self.a[..m * n], m, n);
                let tv = MatMut::from_column_major_slice_mut(&mut self.tm[..m], m, 1);
                matmul(tv, Accum::Replace, am, sv, 1.0, Par::Seq);
                acc += dot(&self.tm, &self.tm);
            }
        }
        for j in 0..n {
            acc += self.d[j] * self.step[j] * self.step[j];
        }
        acc
    }

    /// Collects the free set (`state == FREE`) in solve order.
    fn collect_free(&mut self) {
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
    fn surely_singular(&self) -> bool {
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
    fn factor(&mut self) -> Result<bool, ()> {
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
                resize(&mut self.sdi, kp);
                resize(&mut self.bmat, m * kp);
                for (jj, &j) in self.free[..kp].iter().enumerate() {
                    let s = 1.0 / self.dfac[j].sqrt();
                    self.sdi[jj] = s;
                    let src = &self.a[j * m..(j + 1) * m];
                    for (dst, &v) in self.bmat[jj * m..(jj + 1) * m].iter_mut().zip(src) {
                        *dst = v * s;
                    }
                }
                resize(&mut self.lfac, m * m);
                for i in 0..m {
                    self.lfac[i + i * m] = 1.0;
                }
                {
                    let bm = MatRef::from_column_major_slice(&self.bmat[..m * kp], m, kp);
                    let mm = MatMut::from_column_major_slice_mut(&mut self.lfac[..m * m], m, m);
                    tri_matmul::matmul(
                        mm,
                        BlockStructure::TriangularLower,
                        Accum::Add,
                        bm,
                        BlockStructure::Rectangular,
                        bm.transpose(),
                        BlockStructure::Rectangular,
                        1.0,
                        Par::Seq,
                    );
                }
                cholesky(&mut self.lfac, &mut self.backup, m, false, stack)?;
                let mut singular = false;
                if k0 > 0 {
                    resize(&mut self.cmat, m * k0);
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
    fn solve_free(&mut self) {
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

    /// Face solve: Newton step on the free set from `self.x` (gradient in
    /// `self.g`, factorisation current), followed by up to [`MAX_REFINE`]
    /// refinement steps with the exact gradient. Leaves `self.g` current.
    fn face_newton(&mut self) {
        for pass in 0..=MAX_REFINE {
            let k = self.free.len();
            resize(&mut self.rhs, k);
            for (ii, &i) in self.free.iter().enumerate() {
                self.rhs[ii] = -self.g[i];
            }
            if pass > 0 && max_abs(self.rhs.iter().copied()) <= REFINE_REL * self.grad_scale() {
                return;
            }
            self.solve_free();
            for (ii, &i) in self.free.iter().enumerate() {
                self.x[i] += self.rhs[ii];
            }
            self.gradient();
        }
    }

    /// PDAS with the block-principal-pivoting safeguard (see the module
    /// documentation). With `predict`, the initial active set is predicted
    /// from `self.x`, otherwise `self.state` is used as it is. Returns
    /// `Optimal` when no variable is infeasible and the KKT check passes;
    /// `IterationLimit` at the limit, on a cycle, or (with
    /// `abort_singular`) at a singular face; `NumericalFailure` if the
    /// linear algebra broke down.
    fn active_set(
        &mut self,
        max_iter: usize,
        tol: f64,
        predict: bool,
        abort_singular: bool,
    ) -> (QpStatus, usize) {
        let n = self.n;
        if predict {
            self.gradient();
            for i in 0..n {
                if self.state[i] != PINNED {
                    self.state[i] = self.predict(i, self.g[i]);
                }
            }
        }
        self.history.clear();
        self.history.push(hash_state(&self.state));
        let mut iterations = 0;
        let mut best = usize::MAX;
        let mut budget = BPP_BUDGET;
        while iterations < max_iter {
            for i in 0..n {
                match self.state[i] {
                    LOWER => self.x[i] = self.lo[i],
                    UPPER => self.x[i] = self.hi[i],
                    _ => {}
                }
            }
            self.gradient();
            self.collect_free();
            iterations += 1;
            if abort_singular && self.surely_singular() {
                return (QpStatus::IterationLimit, iterations);
            }
            if !self.free.is_empty() {
                match self.factor() {
                    Err(()) => return (QpStatus::NumericalFailure, iterations),
                    Ok(true) if abort_singular => return (QpStatus::IterationLimit, iterations),
                    Ok(_) => {}
                }
                self.face_newton();
            }
            if !self.g.iter().all(|v| v.is_finite()) {
                return (QpStatus::NumericalFailure, iterations);
            }
            let gslack = SLACK_REL * self.grad_scale();
            let ninf = (0..n).filter(|&i| self.infeasible(i, gslack)).count();
            if ninf == 0 {
                let status = if self.kkt() <= tol {
                    QpStatus::Optimal
                } else {
                    QpStatus::IterationLimit
                };
                return (status, iterations);
            }
            // Full exchange while the number of infeasible variables drops,
            // allowing BPP_BUDGET non-improving ones; after that, or on a
            // repeated active set, PDAS is not converging and the
            // interior-point fallback is faster than single exchanges.
            if ninf < best {
                best = ninf;
                budget = BPP_BUDGET;
            } else if budget > 0 {
                budget -= 1;
            } else {
                return (QpStatus::IterationLimit, iterations);
            }
            for i in 0..n {
                if self.infeasible(i, gslack) {
                    self.state[i] = self.exchange(i);
                }
            }
            let hsh = hash_state(&self.state);
            if self.history.contains(&hsh) {
                return (QpStatus::IterationLimit, iterations);
            }
            self.history.push(hsh);
        }
        (QpStatus::IterationLimit, iterations)
    }

    /// Whether variable `i` violates primal feasibility (free) or dual
    /// feasibility (active) after a face solve, up to the rounding slack.
    #[inline]
    fn infeasible(&self, i: usize, gslack: f64) -> bool {
        let xs = SLACK_REL * (self.hi[i] - self.lo[i]);
        match self.state[i] {
            FREE => self.x[i] < self.lo[i] - xs || self.x[i] > self.hi[i] + xs,
            LOWER => self.g[i] < -gslack,
            UPPER => self.g[i] > gslack,
            _ => false,
        }
    }

    /// New state of an infeasible variable in a full exchange: the
    /// prediction rule with `μ = 0` on the free set and `μ = ĝ` on the
    /// active set.
    #[inline]
    fn exchange(&self, i: usize) -> u8 {
        match self.state[i] {
            FREE => self.predict(i, 0.0),
            _ => self.predict(i, self.g[i]),
        }
    }

    /// Active-set prediction for variable `i` with multiplier `mu`.
    #[inline]
    fn predict(&self, i: usize, mu: f64) -> u8 {
        let y = self.x[i] - mu / self.h[i];
        if y < self.lo[i] {
            LOWER
        } else if y > self.hi[i] {
            UPPER
        } else {
            FREE
        }
    }

    /// Replaces `self.x` by the better of the clipped current iterate and
    /// the clipped warm start, and keeps a copy in `self.x0`.
    fn restart_from_best(&mut self) {
        let n = self.n;
        let finite = self.x.iter().all(|v| v.is_finite());
        for i in 0..n {
            self.x[i] = if finite {
                self.x[i].clamp(self.lo[i], self.hi[i])
            } else {
                self.x0[i]
            };
        }
        let f_cur = self.objective();
        std::mem::swap(&mut self.x, &mut self.x0);
        let f_warm = self.objective();
        let use_warm = f_warm <= f_cur || f_cur.is_nan();
        if !use_warm {
            std::mem::swap(&mut self.x, &mut self.x0);
        }
        self.x0.clone_from(&self.x);
    }

    /// Feasible active-set Newton method from `self.x` (clipped); the
    /// crossover after the interior-point method.
    ///
    /// The working set is the set of variables on a bound; the others are
    /// free. Each iteration takes the Newton step `p` on the free variables
    /// (`H_FF p = −ĝ_F`). If `x + p` stays in the box the face minimum is
    /// reached; otherwise the projected step `P(x + p)` is taken when it
    /// passes the Armijo test (it can add many bounds at once), else the
    /// step to the first bound on the way (ratio test), which always
    /// decreases `f` because `p` minimises a model that majorises `f` along
    /// it. At a face minimum the variables whose multiplier has the wrong
    /// sign are released; if that working set was a face minimum before (the
    /// previous release-all made no progress), only the worst one is, which
    /// always leads to a strictly better point. `f` decreases strictly
    /// between distinct face minima, so the method terminates, also on
    /// singular (flat) faces.
    fn feasible_newton(&mut self, max_iter: usize, tol: f64) -> (QpStatus, usize) {
        let n = self.n;
        for i in 0..n {
            self.x[i] = self.x[i].clamp(self.lo[i], self.hi[i]);
            if self.state[i] != PINNED {
                self.state[i] = self.at_bound(i);
            }
        }
        self.history.clear();
        let mut refinements = 0;
        let mut iterations = 0;
        while iterations < max_iter {
            self.gradient();
            if !self.g.iter().all(|v| v.is_finite()) {
                return (QpStatus::NumericalFailure, iterations);
            }
            self.collect_free();
            let scale = self.grad_scale();
            let gfree = max_abs(self.free.iter().map(|&i| self.g[i]));
            let at_minimum = gfree <= REFINE_REL * scale || refinements >= MAX_REFINE;
            if !at_minimum {
                iterations += 1;
                if self.factor().is_err() {
                    return (QpStatus::NumericalFailure, iterations);
                }
                let k = self.free.len();
                resize(&mut self.rhs, k);
                for (ii, &i) in self.free.iter().enumerate() {
                    self.rhs[ii] = -self.g[i];
                }
                self.solve_free();
                if !self.rhs.iter().all(|v| v.is_finite()) {
                    return (QpStatus::NumericalFailure, iterations);
                }
                // Ratio test.
                let mut alpha = 1.0;
                let mut block = None;
                for (ii, &i) in self.free.iter().enumerate() {
                    let p = self.rhs[ii];
                    let t = if p < 0.0 {
                        (self.lo[i] - self.x[i]) / p
                    } else if p > 0.0 {
                        (self.hi[i] - self.x[i]) / p
                    } else {
                        continue;
                    };
                    if t < alpha {
                        alpha = t;
                        block = Some((i, if p < 0.0 { LOWER } else { UPPER }));
                    }
                }
                if block.is_none() {
                    refinements += 1;
                } else {
                    refinements = 0;
                }
                for v in self.step.iter_mut() {
                    *v = 0.0;
                }
                for (ii, &i) in self.free.iter().enumerate() {
                    let t = (self.x[i] + self.rhs[ii]).clamp(self.lo[i], self.hi[i]);
                    self.step[i] = t - self.x[i];
                }
                let accept_full = block.is_none() || {
                    let gs = dot(&self.g, &self.step);
                    gs < 0.0 && 2.0 * gs + self.quad_step() <= ARMIJO * 2.0 * gs
                };
                if accept_full {
                    // Every variable the projection stopped joins the
                    // working set.
                    for i in 0..n {
                        self.x[i] += self.step[i];
                    }
                    for i in 0..n {
                        if self.state[i] == FREE {
                            self.state[i] = self.at_bound(i);
                        }
                    }
                } else if let Some((b, bound)) = block {
                    // Only the blocking variable joins the working set.
                    for (ii, &i) in self.free.iter().enumerate() {
                        self.x[i] =
                            (self.x[i] + alpha * self.rhs[ii]).clamp(self.lo[i], self.hi[i]);
                    }
                    self.x[b] = if bound == LOWER {
                        self.lo[b]
                    } else {
                        self.hi[b]
                    };
                    self.state[b] = bound;
                }
                continue;
            }
            // At the minimum of the current face: check the multipliers.
            refinements = 0;
            let gslack = SLACK_REL * scale;
            let mut worst = None;
            let mut worst_val = 0.0;
            let mut any = false;
            for i in 0..n {
                let viol = match self.state[i] {
                    LOWER => -self.g[i],
                    UPPER => self.g[i],
                    _ => continue,
                };
                if viol > gslack {
                    any = true;
                    let v = viol / self.h[i].sqrt();
                    if v > worst_val {
                        worst_val = v;
                        worst = Some(i);
                    }
                }
            }
            if !any {
                let status = if self.kkt() <= tol {
                    QpStatus::Optimal
                } else {
                    QpStatus::NumericalFailure
                };
                return (status, iterations);
            }
            // Release every wrong-signed variable, unless this working set
            // was already a face minimum before: then the last release-all
            // made no progress and only the worst one is released, which
            // guarantees a strictly positive step.
            let hsh = hash_state(&self.state);
            let single = self.history.contains(&hsh);
            self.history.push(hsh);
            if single {
                if let Some(i) = worst {
                    self.state[i] = FREE;
                }
            } else {
                for i in 0..n {
                    let release = match self.state[i] {
                        LOWER => -self.g[i] > gslack,
                        UPPER => self.g[i] > gslack,
                        _ => false,
                    };
                    if release {
                        self.state[i] = FREE;
                    }
                }
            }
        }
        self.gradient();
        let status = if self.kkt() <= tol {
            QpStatus::Optimal
        } else {
            QpStatus::IterationLimit
        };
        (status, iterations)
    }

    /// State of a non-pinned variable from its position.
    #[inline]
    fn at_bound(&self, i: usize) -> u8 {
        if self.x[i] <= self.lo[i] {
            LOWER
        } else if self.x[i] >= self.hi[i] {
            UPPER
        } else {
            FREE
        }
    }

    /// Interior-point fallback and crossover (see the module
    /// documentation), from `self.x`.
    fn interior_point(&mut self, opts: &DenseOptions) -> (QpStatus, usize) {
        let n = self.n;
        self.in_ipm = true;
        let (ipm_ok, mut iterations) = self.ipm_iterations(opts.max_interior_iter);
        self.in_ipm = false;
        self.dfac.clone_from(&self.d);
        // Active set read off the multipliers: a bound is active when its
        // multiplier (relative to the gradient scale) exceeds its slack
        // (relative to the box width).
        self.gradient();
        let scale = self.grad_scale().max(f64::MIN_POSITIVE);
        for i in 0..n {
            if self.state[i] == PINNED {
                continue;
            }
            let w = self.hi[i] - self.lo[i];
            let (zl, zu) = (self.ipm.zl[i], self.ipm.zu[i]);
            let (sl, su) = (self.x[i] - self.lo[i], self.hi[i] - self.x[i]);
            self.state[i] = if zl >= zu && zl / scale > sl / w {
                LOWER
            } else if zu > zl && zu / scale > su / w {
                UPPER
            } else {
                FREE
            };
        }
        for i in 0..n {
            match self.state[i] {
                LOWER => self.x[i] = self.lo[i],
                UPPER => self.x[i] = self.hi[i],
                _ => {}
            }
        }
        // The snapped point may already be optimal (typically when the
        // minimiser is not unique and the interior-point method stopped
        // inside the optimal face); otherwise cross over to an exact
        // solution.
        self.gradient();
        if self.kkt() <= opts.tol {
            return (QpStatus::Optimal, iterations);
        }
        let (status, it) = self.feasible_newton(opts.max_crossover_iter, opts.tol);
        iterations += it;
        if status == QpStatus::Optimal {
            return (status, iterations);
        }
        // The crossover is monotone from the snapped interior-point point;
        // keep the starting point if that is still better.
        let f_end = self.objective();
        std::mem::swap(&mut self.x, &mut self.x0);
        let f_start = self.objective();
        let use_start = f_start < f_end || f_end.is_nan();
        if !use_start {
            std::mem::swap(&mut self.x, &mut self.x0);
        }
        self.gradient();
        let status = if self.kkt() <= opts.tol {
            QpStatus::Optimal
        } else if ipm_ok {
            QpStatus::IterationLimit
        } else {
            QpStatus::NumericalFailure
        };
        (status, iterations)
    }

    /// Mehrotra predictor–corrector on the non-pinned variables, from
    /// `self.x` pushed [`IPM_START_MARGIN`] into the box. Returns whether it
    /// converged to [`IPM_TOL`], and the iteration count.
    fn ipm_iterations(&mut self, max_iter: usize) -> (bool, usize) {
        let n = self.n;
        for v in [
            &mut self.ipm.zl,
            &mut self.ipm.zu,
            &mut self.ipm.sl,
            &mut self.ipm.su,
            &mut self.ipm.dx,
            &mut self.ipm.dzl,
            &mut self.ipm.dzu,
        ] {
            resize(v, n);
        }
        let mut nfree = 0usize;
        // Typical size of f over the box: ‖b‖² + Σ |cᵢ| widthᵢ.
        let mut fscale0 = dot(&self.b, &self.b);
        for i in 0..n {
            if self.state[i] == PINNED {
                continue;
            }
            nfree += 1;
            let w = self.hi[i] - self.lo[i];
            fscale0 += 2.0 * self.ch[i].abs() * w;
            self.x[i] = self.x[i].clamp(
                self.lo[i] + IPM_START_MARGIN * w,
                self.hi[i] - IPM_START_MARGIN * w,
            );
            self.state[i] = FREE;
        }
        if nfree == 0 {
            return (true, 0);
        }
        self.gradient();
        let scale = self.grad_scale().max(f64::MIN_POSITIVE);
        // Multipliers: the gradient split by sign plus a tenth of the
        // gradient scale, so that both start well inside the cone.
        for i in 0..n {
            if self.state[i] == PINNED {
                continue;
            }
            self.ipm.zl[i] = self.g[i].max(0.0) + 0.1 * scale;
            self.ipm.zu[i] = (-self.g[i]).max(0.0) + 0.1 * scale;
        }
        let mut iterations = 0;
        while iterations < max_iter {
            self.gradient();
            let mut rd: f64 = 0.0;
            let mut mu = 0.0;
            for i in 0..n {
                if self.state[i] == PINNED {
                    continue;
                }
                let w = self.hi[i] - self.lo[i];
                // Slacks from x, floored so that rounding cannot make them
                // vanish.
                self.ipm.sl[i] = (self.x[i] - self.lo[i]).max(1e-300_f64.max(1e-16 * w));
                self.ipm.su[i] = (self.hi[i] - self.x[i]).max(1e-300_f64.max(1e-16 * w));
                rd = rd.max((self.g[i] - self.ipm.zl[i] + self.ipm.zu[i]).abs());
                mu += self.ipm.sl[i] * self.ipm.zl[i] + self.ipm.su[i] * self.ipm.zu[i];
            }
            mu /= (2 * nfree) as f64;
            if !(rd.is_finite() && mu.is_finite()) {
                return (false, iterations);
            }
            // Duality gap in units of f (2 × the half-unit complementarity).
            let gap = 4.0 * mu * nfree as f64;
            let fscale = self.objective().abs().max(fscale0);
            if rd <= IPM_TOL * scale && gap <= IPM_TOL * fscale {
                return (true, iterations);
            }
            iterations += 1;
            for i in 0..n {
                self.dfac[i] = if self.state[i] == PINNED {
                    self.d[i]
                } else {
                    self.d[i] + self.ipm.zl[i] / self.ipm.sl[i] + self.ipm.zu[i] / self.ipm.su[i]
                };
            }
            self.collect_free();
            if self.factor().is_err() {
                return (false, iterations);
            }
            // Predictor (affine scaling): (H + Σ) dx = −ĝ.
            self.ipm_direction(0.0, false);
            let alpha_aff = self.ipm_step_length();
            let mut mu_aff = 0.0;
            for &i in &self.free {
                let p = &self.ipm;
                mu_aff += (p.sl[i] + alpha_aff * p.dx[i]) * (p.zl[i] + alpha_aff * p.dzl[i])
                    + (p.su[i] - alpha_aff * p.dx[i]) * (p.zu[i] + alpha_aff * p.dzu[i]);
            }
            mu_aff /= (2 * nfree) as f64;
            let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
            // Corrector with centring σμ and the second-order term.
            self.ipm_direction(sigma * mu, true);
            let alpha = (IPM_STEP_FRACTION * self.ipm_step_length()).min(1.0);
            if alpha.is_nan() || alpha <= 0.0 {
                return (false, iterations);
            }
            for &i in &self.free {
                let p = &mut self.ipm;
                self.x[i] = (self.x[i] + alpha * p.dx[i]).clamp(self.lo[i], self.hi[i]);
                p.zl[i] = (p.zl[i] + alpha * p.dzl[i]).max(f64::MIN_POSITIVE);
                p.zu[i] = (p.zu[i] + alpha * p.dzu[i]).max(f64::MIN_POSITIVE);
            }
        }
        (false, iterations)
    }

    /// Interior-point direction for the centring target `target`; with
    /// `corrector`, the second-order terms of the previous (affine)
    /// direction in `ipm.dx/dzl/dzu` are included. Complementarity rows:
    /// `z_l Δx + s_l Δz_l = w_l`, `−z_u Δx + s_u Δz_u = w_u`, so that
    /// `(H + Σ) Δx = −(ĝ − z_l + z_u) + w_l/s_l − w_u/s_u`.
    fn ipm_direction(&mut self, target: f64, corrector: bool) {
        let k = self.free.len();
        resize(&mut self.rhs, k);
        for (ii, &i) in self.free.iter().enumerate() {
            let p = &mut self.ipm;
            let (wl, wu) = if corrector {
                (
                    target - p.sl[i] * p.zl[i] - p.dx[i] * p.dzl[i],
                    target - p.su[i] * p.zu[i] + p.dx[i] * p.dzu[i],
                )
            } else {
                (-p.sl[i] * p.zl[i], -p.su[i] * p.zu[i])
            };
            // Keep w for the multiplier update below.
            p.dzl[i] = wl;
            p.dzu[i] = wu;
            self.rhs[ii] = -(self.g[i] - p.zl[i] + p.zu[i]) + wl / p.sl[i] - wu / p.su[i];
        }
        self.solve_free();
        for (ii, &i) in self.free.iter().enumerate() {
            let p = &mut self.ipm;
            let dx = self.rhs[ii];
            p.dx[i] = dx;
            p.dzl[i] = (p.dzl[i] - p.zl[i] * dx) / p.sl[i];
            p.dzu[i] = (p.dzu[i] + p.zu[i] * dx) / p.su[i];
        }
    }

    /// Largest `α ≤ 1` keeping slacks and multipliers non-negative along the
    /// current direction.
    fn ipm_step_length(&self) -> f64 {
        let p = &self.ipm;
        let mut alpha: f64 = 1.0;
        let mut limit = |v: f64, dv: f64| {
            if dv < 0.0 {
                alpha = alpha.min(-v / dv);
            }
        };
        for &i in &self.free {
            limit(p.sl[i], p.dx[i]);
            limit(p.su[i], -p.dx[i]);
            limit(p.zl[i], p.dzl[i]);
            limit(p.zu[i], p.dzu[i]);
        }
        alpha
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::super::{kkt_error, objective};
    use super::*;
    use faer::Mat;

    #[test]
    fn diagonal_problem_matches_analytic_solution() {
        // A = diag(a), so f separates: xᵢ* = clamp((2aᵢbᵢ − cᵢ) / (2(aᵢ² + dᵢ))).
        let n = 6;
        let av = [1.0, 2.0, 0.5, 3.0, 1.5, 0.0];
        let b = [0.5, -1.0, 4.0, 0.9, 0.3, 1.0];
        let d = [0.1, 0.0, 0.2, 0.0, 1.0, 0.5];
        let c = [0.0, 0.3, -0.1, 0.2, 0.0, -0.4];
        let lo = [0.0; 6];
        let hi = [1.0; 6];
        let a = Mat::from_fn(n, n, |i, j| if i == j { av[i] } else { 0.0 });
        let p = LsqBoxProblem {
            a: a.as_ref(),
            b: &b,
            diag: &d,
            linear: &c,
            lower: &lo,
            upper: &hi,
        };
        let expect: Vec<f64> = (0..n)
            .map(|i| {
                ((2.0 * av[i] * b[i] - c[i]) / (2.0 * (av[i] * av[i] + d[i]))).clamp(lo[i], hi[i])
            })
            .collect();
        let mut solver = DenseSolver::new();
        for warm in [[0.0; 6], [1.0; 6], [0.5; 6]] {
            let mut x = warm;
            let rep = solver.solve(&p, &mut x);
            assert_eq!(rep.status, QpStatus::Optimal);
            for i in 0..n {
                assert!(
                    (x[i] - expect[i]).abs() < 1e-14,
                    "x[{i}] = {} vs {}",
                    x[i],
                    expect[i]
                );
            }
            assert!(rep.kkt_error <= 1e-14);
            assert!(
                (rep.objective - objective(&p, &x)).abs() <= 1e-14 * (1.0 + rep.objective.abs())
            );
        }
        // The reference backend agrees to its own accuracy.
        let mut x = [0.5; 6];
        let rep = super::super::ClarabelSolver::new().solve(&p, &mut x);
        assert_eq!(rep.status, QpStatus::Optimal);
        for i in 0..n {
            assert!(
                (x[i] - expect[i]).abs() < 1e-7,
                "clarabel x[{i}] = {}",
                x[i]
            );
        }
        // Some of them sit on a bound, some inside: the test covers both.
        assert!(expect.iter().any(|&v| v == 0.0 || v == 1.0));
        assert!(expect.iter().any(|&v| v > 0.0 && v < 1.0));
    }

    #[test]
    fn warm_start_needs_fewer_iterations_than_cold() {
        let mut rng = Rng::new(11);
        let mut solver = DenseSolver::new();
        let (mut cold_total, mut warm_total) = (0, 0);
        for &(m, n) in &[(48, 16), (48, 120), (42, 400)] {
            let mut prob = random_problem(&mut rng, m, n, 0.0, BoxKind::Unit);
            let mut x = vec![0.0; n];
            let first = solver.solve(&prob.view(), &mut x);
            assert_eq!(first.status, QpStatus::Optimal);
            // Small perturbation of the target, as between two time steps.
            for v in prob.b.iter_mut() {
                *v += 1e-3 * rng.normal();
            }
            let mut xc = vec![0.0; n];
            let cold = solver.solve(&prob.view(), &mut xc);
            let warm = solver.solve(&prob.view(), &mut x);
            assert_eq!(cold.status, QpStatus::Optimal);
            assert_eq!(warm.status, QpStatus::Optimal);
            assert!(
                warm.iterations <= cold.iterations,
                "m={m} n={n}: warm {} cold {}",
                warm.iterations,
                cold.iterations
            );
            assert!(
                warm.iterations <= 3,
                "warm start took {} iterations",
                warm.iterations
            );
            let rel = (warm.objective - cold.objective).abs() / cold.objective.abs().max(1.0);
            assert!(rel < 1e-10);
            cold_total += cold.iterations;
            warm_total += warm.iterations;
        }
        assert!(
            warm_total < cold_total,
            "warm {warm_total} cold {cold_total}"
        );
    }

    #[test]
    fn interior_point_fallback_alone_reaches_the_optimum() {
        // With no active-set iterations the interior-point method and the
        // crossover must do all the work; compare with the normal path.
        let mut rng = Rng::new(5);
        let opts = DenseOptions {
            max_active_set_iter: 0,
            ..DenseOptions::default()
        };
        let mut fallback = DenseSolver::with_options(opts);
        let mut plain = DenseSolver::new();
        for &(m, n, z, kind) in &[
            (30, 10, 0.0, BoxKind::Unit),
            (20, 60, 0.3, BoxKind::Tight),
            (10, 40, 1.0, BoxKind::Unit),
            (42, 300, 0.0, BoxKind::Unit),
        ] {
            let prob = random_problem(&mut rng, m, n, z, kind);
            let mut x1 = vec![0.0; n];
            let mut x2 = vec![0.0; n];
            let r1 = fallback.solve(&prob.view(), &mut x1);
            let r2 = plain.solve(&prob.view(), &mut x2);
            assert_eq!(r1.status, QpStatus::Optimal, "{r1:?}");
            assert_eq!(r2.status, QpStatus::Optimal, "{r2:?}");
            assert!(kkt_error(&prob.view(), &x1) <= 1e-9);
            assert!(r1.iterations <= 60, "{r1:?}");
            let rel = (r1.objective - r2.objective).abs() / r2.objective.abs().max(1.0);
            assert!(rel < 1e-9, "{} vs {}", r1.objective, r2.objective);
        }
    }

    #[test]
    fn hard_problems_converge() {
        // Singular Hessians (d = 0, m < n, duplicate columns) and rows scaled
        // over six orders of magnitude: PDAS gives up on many of these and
        // the fallback must still deliver a KKT point no worse than
        // Clarabel's.
        let mut rng = Rng::new(77);
        let mut dense = DenseSolver::new();
        let mut clar = super::super::ClarabelSolver::new();
        let mut worst = 0;
        for rep in 0..3 {
            for &(m, n) in &[(16, 48), (30, 30), (5, 60), (42, 300), (60, 59)] {
                for zero_d in [0.0, 0.3, 1.0] {
                    for kind in [BoxKind::Unit, BoxKind::Tight, BoxKind::Loose] {
                        let mut prob = random_problem(&mut rng, m, n, zero_d, kind);
                        if rep == 1 {
                            for i in 0..m {
                                let s = 10f64.powf(rng.range(-3.0, 3.0));
                                for j in 0..n {
                                    prob.a[(i, j)] *= s;
                                }
                                prob.b[i] *= s;
                            }
                        }
                        if rep == 2 {
                            for j in 1..n {
                                if rng.uniform() < 0.3 {
                                    for i in 0..m {
                                        prob.a[(i, j)] = prob.a[(i, j - 1)];
                                    }
                                }
                            }
                        }
                        let p = prob.view();
                        let tag = format!("rep={rep} m={m} n={n} zero_d={zero_d} {kind:?}");
                        let mut x = vec![0.0; n];
                        let r = dense.solve(&p, &mut x);
                        assert_eq!(r.status, QpStatus::Optimal, "{tag}: {r:?}");
                        assert!(kkt_error(&p, &x) <= 1e-9, "{tag}: {r:?}");
                        worst = worst.max(r.iterations);
                        let mut xc = vec![0.0; n];
                        let rc = clar.solve(&p, &mut xc);
                        let scale = r.objective.abs().max(1.0);
                        assert!(
                            r.objective <= rc.objective + 1e-9 * scale,
                            "{tag}: {r:?} vs {rc:?}"
                        );
                    }
                }
            }
        }
        assert!(worst <= 400, "worst case took {worst} iterations");
    }

    #[test]
    fn workspace_kkt_matches_public_function() {
        let mut rng = Rng::new(8);
        let mut solver = DenseSolver::new();
        for &(m, n) in &[(12, 5), (5, 12)] {
            let prob = random_problem(&mut rng, m, n, 0.2, BoxKind::Tight);
            let mut x = vec![0.5; n];
            let rep = solver.solve(&prob.view(), &mut x);
            let k = kkt_error(&prob.view(), &x);
            assert!(
                (rep.kkt_error - k).abs() <= 1e-13,
                "{} vs {k}",
                rep.kkt_error
            );
            assert!(
                (rep.objective - objective(&prob.view(), &x)).abs()
                    <= 1e-12 * rep.objective.abs().max(1.0)
            );
        }
    }
}
