//! The solver's workspace: the problem copied into owned buffers (its
//! variables rescaled to about unit gradient ranges, stage 1 of the
//! [module documentation](super)), the iterate and its per-variable
//! state, and the evaluations every stage needs (half gradient, gradient
//! scale, KKT error, objective), plus small vector helpers.

use faer::dyn_stack::MemBuffer;
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use super::capacitance::Capacitance;
use super::interior::Ipm;
use crate::inverse::qp::problem::{
    inf_norm, max_abs, projected_gradient, sanitize_into_box, size_root, KktMeasure,
};
use crate::inverse::qp::{LsqBoxProblem, QpStatus};

/// How the face systems are solved, fixed per problem by its shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Mode {
    /// `n ≤ m`: `G = AᵀA` formed once.
    Gram,
    /// `n > m`: factorise through the `m × m` matrix `I + A D⁻¹ Aᵀ`.
    Woodbury,
}

// Per-variable state.
pub(super) const FREE: u8 = 0;
pub(super) const LOWER: u8 = 1;
pub(super) const UPPER: u8 = 2;
pub(super) const PINNED: u8 = 3;

/// Scratch data, reused between calls.
#[derive(Default)]
pub(super) struct Work {
    pub(super) m: usize,
    pub(super) n: usize,
    pub(super) mode: Option<Mode>,
    /// Per variable, the power of two `sⱼ` the workspace's copy is in
    /// units of: it holds the problem in `yⱼ = xⱼ / sⱼ` (column `j` of `A`
    /// times `sⱼ`, `dⱼ` times `sⱼ²`, `cⱼ` times `sⱼ`, the bounds divided
    /// by `sⱼ`): every field below, the iterate included.
    pub(super) unit: Vec<f64>,
    /// Column-major copy of `A` (`m × n`).
    pub(super) a: Vec<f64>,
    pub(super) b: Vec<f64>,
    pub(super) d: Vec<f64>,
    /// `c / 2`.
    pub(super) ch: Vec<f64>,
    pub(super) lo: Vec<f64>,
    pub(super) hi: Vec<f64>,
    /// `c/2 − Aᵀb`, the half gradient at `x = 0`.
    pub(super) q: Vec<f64>,
    /// `diag(H) = ‖aᵢ‖² + dᵢ`.
    pub(super) h: Vec<f64>,
    /// `AᵀA` (`n × n`, Gram mode only).
    pub(super) gram: Vec<f64>,
    /// Diagonal used by the factorisation: `d` (PDAS) or `d + Σ` (IPM).
    pub(super) dfac: Vec<f64>,
    /// The terms of [`Work::grad_scale`] that do not depend on `x`.
    pub(super) q_norm: f64,
    pub(super) curv_width: f64,
    /// The root of the terms of [`Work::kkt`]'s size that do not depend
    /// on `x` ([`size_root`], the largest over the variables).
    pub(super) kkt_root: f64,

    /// Current iterate and its half gradient.
    pub(super) x: Vec<f64>,
    pub(super) g: Vec<f64>,
    /// The iterate `g` (and `r`) were evaluated at: [`Work::gradient`]
    /// does not evaluate them again there (empty until the first
    /// evaluation of a solve).
    pub(super) g_at: Vec<f64>,
    /// Clipped warm start, later the interior-point starting point.
    pub(super) x0: Vec<f64>,
    /// `A x − b` (Woodbury mode) and a scratch vector, both of length `m`.
    pub(super) r: Vec<f64>,
    pub(super) tm: Vec<f64>,

    pub(super) state: Vec<u8>,
    pub(super) history: Vec<u64>,

    /// Free set in solve order (`F₊` then `F₀` in Woodbury mode).
    pub(super) free: Vec<usize>,
    pub(super) nplus: usize,
    /// `dfacᵢ^{-1/2}` on `F₊`.
    pub(super) sdi: Vec<f64>,
    /// `B = A₊ D₊^{-1/2}` (`m × |F₊|`).
    pub(super) bmat: Vec<f64>,
    /// Cholesky factor of `M` (Woodbury, `m × m`) or of `H_FF` (Gram).
    pub(super) lfac: Vec<f64>,
    /// `C = L⁻¹ A₀` (`m × |F₀|`).
    pub(super) cmat: Vec<f64>,
    /// Cholesky factor of `S₀` (`|F₀| × |F₀|`).
    pub(super) s0: Vec<f64>,
    /// Copy of a matrix being factorised (for the shifted retry).
    pub(super) backup: Vec<f64>,
    /// Right-hand side / solution on the free set.
    pub(super) rhs: Vec<f64>,
    /// Trial step of the crossover and a scratch vector (length `n`).
    pub(super) step: Vec<f64>,
    pub(super) dir: Vec<f64>,
    /// `M` of Woodbury mode, kept between face solves.
    pub(super) capacitance: Capacitance,
    /// Interior-point variables and directions.
    pub(super) ipm: Ipm,
    /// Set while the interior-point method runs.
    pub(super) in_ipm: bool,

    pub(super) stack: Option<MemBuffer>,
    pub(super) stack_dim: usize,
}

/// Empties `v` and fills it with `len` zeros.
pub(super) fn resize(v: &mut Vec<f64>, len: usize) {
    v.clear();
    v.resize(len, 0.0);
}

/// Gives `v` the length `len` without clearing what it holds, for a
/// buffer the caller then overwrites entirely (growth is zero-filled);
/// [`resize`] for one that is only partly written (such as a triangle).
/// Zero-filling the `m × n` copies of `A` (the problem's at every solve,
/// the scaled `B` at every face) was 4.5 % of the 276-fibre tentacle
/// step's instructions (callgrind, `matrix_reuse` = 4).
pub(super) fn fit(v: &mut Vec<f64>, len: usize) {
    v.truncate(len);
    v.resize(len, 0.0);
}

/// Makes `v` a copy of `src`, reusing its allocation.
fn assign(v: &mut Vec<f64>, src: &[f64]) {
    v.clear();
    v.extend_from_slice(src);
}

/// FNV-1a hash of an active set.
pub(super) fn hash_state(state: &[u8]) -> u64 {
    state.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &s| {
        (h ^ u64::from(s)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[inline(always)]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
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

/// [`Work::setup_columns`] under `pulp`'s dispatch.
struct Columns<'a, 'b> {
    w: &'a mut Work,
    p: &'a LsqBoxProblem<'b>,
}

impl pulp::WithSimd for Columns<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        self.w.setup_columns(self.p)
    }
}

/// The unit `s` (a power of two) of variable `j` in which its gradient
/// range `γ = (‖aⱼ‖² + dⱼ) wⱼ + |q|` (half units: how far its half
/// gradient moves across its box of width `wⱼ`, and where it starts,
/// `q = cⱼ/2 − aⱼᵀb`) is about 1 ([`unit_gradient`]), so that the
/// solver's tolerances, relative to the largest gradient, resolve each
/// variable; 1 where the rescaled data would overflow or a bound would not
/// come back as itself (bounds or `c` near the largest or the smallest
/// float). The variable in these units is `xⱼ / s`: column `j` of `A`
/// times `s`, `dⱼ` times `s²`, `cⱼ` times `s`, the bounds divided by `s`.
/// `norm2` is `‖aⱼ‖²`.
#[inline(always)]
pub(super) fn variable_unit(p: &LsqBoxProblem<'_>, j: usize, norm2: f64, q: f64) -> f64 {
    let (lo, hi) = (p.lower[j], p.upper[j]);
    let s = unit_gradient((norm2 + p.diag[j]) * (hi - lo) + q.abs());
    let exact = |v: f64| (v / s).is_finite() && (v / s) * s == v;
    if exact(lo)
        && exact(hi)
        && (p.linear[j] * s).is_finite()
        && ((norm2 + p.diag[j]) * s * s).is_finite()
    {
        s
    } else {
        1.0
    }
}

/// A power of two `s` near `1/γ`, so that `γ s` lies in `[1, 2)`
/// ([`variable_unit`]); 1 for `γ` 0 or below the normal range. Powers of
/// two make the rescaling exact: the objective and every product `aᵢⱼ xⱼ`
/// keep their bits, and a bound comes back as itself. Without it, a column
/// 10⁶ times shorter than another had a gradient 10¹² times smaller, under
/// every tolerance (tests: `columns_scaled_over_six_decades`); scaled to
/// unit curvature instead (`s ≈ (‖aⱼ‖² + dⱼ)^{-1/2}`, tried first), a
/// variable of tiny curvature and a nonzero `cⱼ` got a gradient 10¹³
/// times the others', which then went unresolved (tests:
/// `a_variable_of_tiny_curvature_does_not_hide_the_others`).
pub(super) fn unit_gradient(gamma: f64) -> f64 {
    if !(gamma >= f64::MIN_POSITIVE && gamma.is_finite()) {
        return 1.0;
    }
    // γ = μ 2^E with μ ∈ [1, 2); s = 2^−E (E ≤ 1022: 2^−1023 is subnormal)
    let exponent = (((gamma.to_bits() >> 52) & 0x7ff) as i64 - 1023).min(1022);
    f64::from_bits(((1023 - exponent) as u64) << 52)
}

impl Work {
    /// Copies the problem into the workspace in the units of
    /// [`variable_unit`], picks the mode, precomputes
    /// `Aᵀb`, `diag(H)` and (Gram mode) `AᵀA`, and loads the warm start.
    pub(super) fn setup(&mut self, p: &LsqBoxProblem<'_>, x_in: &[f64]) {
        let (m, n) = (p.nrows(), p.nvars());
        self.m = m;
        self.n = n;
        let mode = if n <= m { Mode::Gram } else { Mode::Woodbury };
        self.mode = Some(mode);
        self.capacitance.invalidate();

        assign(&mut self.b, p.b);
        fit(&mut self.a, m * n);
        fit(&mut self.unit, n);
        fit(&mut self.d, n);
        fit(&mut self.ch, n);
        fit(&mut self.lo, n);
        fit(&mut self.hi, n);
        fit(&mut self.q, n);
        fit(&mut self.h, n);
        pulp::Arch::new().dispatch(Columns { w: self, p });
        self.dfac.clone_from(&self.d);
        self.q_norm = inf_norm(&self.q);
        // each variable's own curvature times its own width (in these
        // units the largest curvature and the widest box belong to
        // different variables: review, session 21)
        self.curv_width = max_abs((0..n).map(|j| self.h[j] * (self.hi[j] - self.lo[j])));
        // in the full units of `kkt_error` (see `kkt`)
        self.kkt_root = max_abs(
            (0..n).map(|j| size_root(2.0 * self.h[j], self.hi[j] - self.lo[j], 2.0 * self.q[j])),
        );

        if mode == Mode::Gram {
            fit(&mut self.gram, n * n);
            let am = MatRef::from_column_major_slice(&self.a[..m * n], m, n);
            let gm = MatMut::from_column_major_slice_mut(&mut self.gram[..n * n], n, n);
            matmul(gm, Accum::Replace, am.transpose(), am, 1.0, Par::Seq);
        }

        resize(&mut self.g, n);
        resize(&mut self.r, m);
        self.g_at.clear();
        resize(&mut self.tm, m);
        resize(&mut self.step, n);

        // Warm start, made finite and feasible; pinned variables.
        assign(&mut self.x, x_in);
        sanitize_into_box(p, &mut self.x);
        for (x, s) in self.x.iter_mut().zip(&self.unit) {
            *x /= s;
        }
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

        self.reserve_factor_scratch(m.max(n));
    }

    /// The per-variable part of [`Work::setup`]: each column's units,
    /// curvature and copy. Run under [`Columns`]' dispatch, so that its
    /// dots and copies are compiled for the widest instruction set (the
    /// same operations in the same order, so the same bits; measured,
    /// callgrind, 200 QP solves of the 276-fibre tentacle: the setup 48.1
    /// → 41.6 M instructions, its dots 15.3 → 6.0 M).
    #[inline(always)]
    fn setup_columns(&mut self, p: &LsqBoxProblem<'_>) {
        let (m, n) = (self.m, self.n);
        for j in 0..n {
            let col = p.a.col(j);
            let contiguous = col.try_as_col_major().map(|c| c.as_slice());
            let (norm2, atb) = match contiguous {
                Some(c) => (dot(c, c), dot(c, p.b)),
                None => (0..m).fold((0.0, 0.0), |(n2, ab), i| {
                    (n2 + col[i] * col[i], ab + col[i] * p.b[i])
                }),
            };
            let q = 0.5 * p.linear[j] - atb;
            let s = variable_unit(p, j, norm2, q);
            let copy = &mut self.a[j * m..(j + 1) * m];
            match contiguous {
                Some(c) => copy.iter_mut().zip(c).for_each(|(v, &a)| *v = a * s),
                None => copy
                    .iter_mut()
                    .enumerate()
                    .for_each(|(i, v)| *v = col[i] * s),
            }
            self.unit[j] = s;
            self.d[j] = p.diag[j] * s * s;
            self.ch[j] = 0.5 * p.linear[j] * s;
            self.lo[j] = p.lower[j] / s;
            self.hi[j] = p.upper[j] / s;
            // ch − (s aⱼ)ᵀb and ‖s aⱼ‖² + d, exactly (s a power of two)
            self.q[j] = q * s;
            self.h[j] = norm2 * s * s + self.d[j];
        }
    }

    /// `ĝ = H x − Aᵀb + c/2` at `self.x` (and `r = A x − b` in Woodbury
    /// mode), unless they are already at this `x` bit for bit: within a
    /// solve they depend on `x` alone. (The report at the end of a solve
    /// evaluated them again where PDAS had just left them; measured, its
    /// stage 9 → 4.5 µs on the tentacle's 276 fibres, and the whole QP
    /// 0.079–0.080 → 0.073 ms a step.)
    pub(super) fn gradient(&mut self) {
        if !self.gradient_is_current() {
            self.evaluate_gradient();
            assign(&mut self.g_at, &self.x);
        }
    }

    /// Whether `g` (and `r`) are at `self.x`, bit for bit.
    fn gradient_is_current(&self) -> bool {
        let same = |(a, b): (&f64, &f64)| a.to_bits() == b.to_bits();
        self.g_at.len() == self.n && self.x.iter().zip(&self.g_at).all(same)
    }

    fn evaluate_gradient(&mut self) {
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

    /// The gradient scale of the solver's slack and refinement tests at
    /// `self.x` (uses `self.g`): the largest of `|Hx|`, `|q|` and a
    /// variable's curvature times its box width, on the workspace's data,
    /// in which the variables' gradient ranges are all within a factor 2
    /// of 1 ([`variable_unit`]; but where a unit falls back to 1).
    pub(super) fn grad_scale(&self) -> f64 {
        let hx = max_abs((0..self.n).map(|j| self.g[j] - self.q[j]));
        hx.max(self.q_norm).max(self.curv_width)
    }

    /// [`kkt_error`](crate::inverse::qp::kkt_error) at `self.x` (uses
    /// `self.g`; the measure is the same in the workspace's units).
    pub(super) fn kkt(&self) -> f64 {
        // in the full units of `kkt_error`: the gradient 2ĝ, the
        // curvature 2h, c − 2Aᵀb = 2q; ‖Ax‖² + Σ dⱼxⱼ² = xᵀ(ĝ − q)
        let quadratic: f64 = (0..self.n)
            .map(|j| self.x[j] * (self.g[j] - self.q[j]))
            .sum();
        let mut measure = KktMeasure::new(quadratic);
        measure.add_size(self.kkt_root);
        for j in 0..self.n {
            let (lo, hi) = (self.lo[j], self.hi[j]);
            measure.add(
                2.0 * projected_gradient(self.g[j], self.x[j], lo, hi),
                2.0 * self.h[j],
                hi - lo,
            );
        }
        measure.value()
    }

    /// `self.x` in the problem's own units (exact: powers of two; the
    /// clamp into `p`'s box is a no-op, kept as the contract's guarantee).
    pub(super) fn solution_into(&self, p: &LsqBoxProblem<'_>, x: &mut [f64]) {
        for (j, out) in x.iter_mut().enumerate().take(self.n) {
            *out = (self.x[j] * self.unit[j]).clamp(p.lower[j], p.upper[j]);
        }
    }

    /// `f(self.x)` through the residual (Woodbury mode: the gradient's
    /// `r` where that is current, the same product).
    pub(super) fn objective(&mut self) -> f64 {
        let (m, n) = (self.m, self.n);
        let residual = if self.mode == Some(Mode::Woodbury) && self.gradient_is_current() {
            &self.r
        } else {
            for i in 0..m {
                self.tm[i] = -self.b[i];
            }
            let am = MatRef::from_column_major_slice(&self.a[..m * n], m, n);
            let xv = MatRef::from_column_major_slice(&self.x[..n], n, 1);
            let tv = MatMut::from_column_major_slice_mut(&mut self.tm[..m], m, 1);
            matmul(tv, Accum::Add, am, xv, 1.0, Par::Seq);
            &self.tm
        };
        let mut f = dot(residual, residual);
        for j in 0..n {
            f += (self.d[j] * self.x[j] + 2.0 * self.ch[j]) * self.x[j];
        }
        f
    }

    /// `status` unless the KKT error at `self.x` (uses `self.g`) meets
    /// `tol`, then [`QpStatus::Optimal`].
    pub(super) fn kkt_status(&self, tol: f64, status: QpStatus) -> QpStatus {
        if self.kkt() <= tol {
            QpStatus::Optimal
        } else {
            status
        }
    }

    /// Wrong-sign measure of the multiplier `μᵢ = ĝᵢ` of a variable on a
    /// bound (`−ĝᵢ` on the lower, `ĝᵢ` on the upper bound; positive means
    /// releasing it lowers `f`); `None` for free and pinned variables.
    #[inline]
    pub(super) fn multiplier_violation(&self, i: usize) -> Option<f64> {
        match self.state[i] {
            LOWER => Some(-self.g[i]),
            UPPER => Some(self.g[i]),
            _ => None,
        }
    }

    /// Clamps `self.x` into the box.
    pub(super) fn clip_into_box(&mut self) {
        for i in 0..self.n {
            self.x[i] = self.x[i].clamp(self.lo[i], self.hi[i]);
        }
    }

    /// Puts the variables marked `LOWER` / `UPPER` onto their bound.
    pub(super) fn snap_to_active(&mut self) {
        for i in 0..self.n {
            match self.state[i] {
                LOWER => self.x[i] = self.lo[i],
                UPPER => self.x[i] = self.hi[i],
                _ => {}
            }
        }
    }

    /// Swaps `self.x0` into `self.x` if `x0_wins(f(x0), f(x))`; otherwise
    /// both stay where they are.
    pub(super) fn take_x0_if(&mut self, x0_wins: impl FnOnce(f64, f64) -> bool) {
        let f_x = self.objective();
        std::mem::swap(&mut self.x, &mut self.x0);
        let f_x0 = self.objective();
        if !x0_wins(f_x0, f_x) {
            std::mem::swap(&mut self.x, &mut self.x0);
        }
    }
}
