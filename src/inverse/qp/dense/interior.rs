//! Stage 4 of the [module documentation](super): the interior-point
//! fallback, a Mehrotra predictor–corrector primal–dual method on the box,
//! its buffers, and the choice of its starting point.

use super::workspace::{dot, fit, resize, Work, FREE, PINNED};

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
/// Iterations after which the interior-point method gives up (the
/// crossover finishes from its point) when its gap has met the tolerance
/// and its dual residual has not: 5 without the residual falling below 0.9
/// of its smallest value so far. At the end, where slacks reach their
/// rounding floor, the barrier diagonal loses the accuracy the dual
/// residual needs: measured (session 21), a 30 × 10 problem whose gap had
/// reached 4e-17 stalled at a dual residual of 9.7e-12 (its tolerance
/// 1e-12) for the remaining 88 of its 100 iterations, each a
/// factorisation. (Counted from the start instead, the rule stopped slow
/// starts whose gap fell 0.1–1 % an iteration: review.)
const IPM_STALL_ITER: usize = 5;

/// Interior-point buffers (length `n`; unused entries stay zero).
#[derive(Default)]
pub(super) struct Ipm {
    /// Multipliers of the lower and upper bounds.
    pub(super) zl: Vec<f64>,
    pub(super) zu: Vec<f64>,
    /// Slacks `x − lower` and `upper − x`.
    sl: Vec<f64>,
    su: Vec<f64>,
    /// Direction of `x` and of the multipliers.
    dx: Vec<f64>,
    dzl: Vec<f64>,
    dzu: Vec<f64>,
}

impl Ipm {
    /// Zeroes every buffer at length `n`.
    fn reset(&mut self, n: usize) {
        for v in [
            &mut self.zl,
            &mut self.zu,
            &mut self.sl,
            &mut self.su,
            &mut self.dx,
            &mut self.dzl,
            &mut self.dzu,
        ] {
            resize(v, n);
        }
    }
}

impl Work {
    /// Replaces `self.x` by the better of the clipped current iterate and
    /// the clipped warm start, and keeps a copy in `self.x0`.
    pub(super) fn restart_from_best(&mut self) {
        let n = self.n;
        let finite = self.x.iter().all(|v| v.is_finite());
        for i in 0..n {
            self.x[i] = if finite {
                self.x[i].clamp(self.lo[i], self.hi[i])
            } else {
                self.x0[i]
            };
        }
        self.take_x0_if(|f_warm, f_cur| f_warm <= f_cur || f_cur.is_nan());
        self.x0.clone_from(&self.x);
    }

    /// The interior-point fallback from `self.x`: returns whether it
    /// converged to [`IPM_TOL`], and the iteration count. Leaves the
    /// multipliers in `self.ipm` for the crossover and the factorisation
    /// diagonal reset to `d` (with no capacitance matrix kept for it).
    pub(super) fn interior_point(&mut self, max_iter: usize) -> (bool, usize) {
        self.in_ipm = true;
        let result = self.ipm_iterations(max_iter);
        self.in_ipm = false;
        self.dfac.clone_from(&self.d);
        self.capacitance.invalidate();
        result
    }

    /// Mehrotra predictor–corrector on the non-pinned variables, from
    /// `self.x` pushed [`IPM_START_MARGIN`] into the box.
    fn ipm_iterations(&mut self, max_iter: usize) -> (bool, usize) {
        let (nfree, fscale0) = self.ipm_start();
        if nfree == 0 {
            return (true, 0);
        }
        let scale = self.ipm_initial_multipliers();
        let mut iterations = 0;
        let (mut best_rd, mut stalled) = (f64::INFINITY, 0);
        while iterations < max_iter {
            self.gradient();
            let (rd, mu) = self.ipm_residuals(nfree);
            if !(rd.is_finite() && mu.is_finite()) {
                return (false, iterations);
            }
            // Duality gap in units of f (2 × the half-unit complementarity).
            let gap = 4.0 * mu * nfree as f64;
            let fscale = self.objective().abs().max(fscale0);
            if rd <= IPM_TOL * scale && gap <= IPM_TOL * fscale {
                return (true, iterations);
            }
            if gap > IPM_TOL * fscale || rd < 0.9 * best_rd {
                stalled = 0;
            } else {
                stalled += 1;
                if stalled >= IPM_STALL_ITER {
                    return (false, iterations);
                }
            }
            best_rd = best_rd.min(rd);
            iterations += 1;
            self.ipm_barrier_diagonal();
            self.collect_free();
            if self.factor().is_err() {
                return (false, iterations);
            }
            // Predictor (affine scaling): (H + Σ) dx = −ĝ.
            self.ipm_direction(0.0, false);
            let alpha_aff = self.ipm_step_length();
            let mu_aff = self.ipm_complementarity_after(alpha_aff) / (2 * nfree) as f64;
            let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
            // Corrector with centring σμ and the second-order term.
            self.ipm_direction(sigma * mu, true);
            let alpha = (IPM_STEP_FRACTION * self.ipm_step_length()).min(1.0);
            if alpha.is_nan() || alpha <= 0.0 {
                return (false, iterations);
            }
            self.ipm_step(alpha);
        }
        (false, iterations)
    }

    /// Resets the buffers, frees and pushes the non-pinned variables
    /// [`IPM_START_MARGIN`] into the box; returns their number and the
    /// typical size of `f` over the box, `‖b‖² + Σ |cᵢ| widthᵢ`.
    fn ipm_start(&mut self) -> (usize, f64) {
        let n = self.n;
        self.ipm.reset(n);
        let mut nfree = 0usize;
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
        (nfree, fscale0)
    }

    /// Starting multipliers: the gradient split by sign plus a tenth of the
    /// gradient scale, so that both start well inside the cone. Returns
    /// that gradient scale (at least the smallest positive `f64`).
    fn ipm_initial_multipliers(&mut self) -> f64 {
        self.gradient();
        let scale = self.grad_scale().max(f64::MIN_POSITIVE);
        for i in 0..self.n {
            if self.state[i] == PINNED {
                continue;
            }
            self.ipm.zl[i] = self.g[i].max(0.0) + 0.1 * scale;
            self.ipm.zu[i] = (-self.g[i]).max(0.0) + 0.1 * scale;
        }
        scale
    }

    /// Updates the slacks from `self.x` and returns the dual residual
    /// `max |ĝ − z_l + z_u|` and the mean complementarity `μ` over the
    /// `nfree` non-pinned variables (uses `self.g`).
    fn ipm_residuals(&mut self, nfree: usize) -> (f64, f64) {
        let mut rd: f64 = 0.0;
        let mut mu = 0.0;
        for i in 0..self.n {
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
        (rd, mu)
    }

    /// Factorisation diagonal `d + Σ`, `Σ = z_l/s_l + z_u/s_u`, on the
    /// non-pinned variables (`d` on the pinned ones).
    fn ipm_barrier_diagonal(&mut self) {
        for i in 0..self.n {
            self.dfac[i] = if self.state[i] == PINNED {
                self.d[i]
            } else {
                self.d[i] + self.ipm.zl[i] / self.ipm.sl[i] + self.ipm.zu[i] / self.ipm.su[i]
            };
        }
    }

    /// Total complementarity `Σ (s_l z_l + s_u z_u)` after a step `alpha`
    /// along the current direction.
    fn ipm_complementarity_after(&self, alpha: f64) -> f64 {
        let p = &self.ipm;
        let mut total = 0.0;
        for &i in &self.free {
            total += (p.sl[i] + alpha * p.dx[i]) * (p.zl[i] + alpha * p.dzl[i])
                + (p.su[i] - alpha * p.dx[i]) * (p.zu[i] + alpha * p.dzu[i]);
        }
        total
    }

    /// Interior-point direction for the centring target `target`; with
    /// `corrector`, the second-order terms of the previous (affine)
    /// direction in `ipm.dx/dzl/dzu` are included. Complementarity rows:
    /// `z_l Δx + s_l Δz_l = w_l`, `−z_u Δx + s_u Δz_u = w_u`, so that
    /// `(H + Σ) Δx = −(ĝ − z_l + z_u) + w_l/s_l − w_u/s_u`.
    fn ipm_direction(&mut self, target: f64, corrector: bool) {
        let k = self.free.len();
        fit(&mut self.rhs, k);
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

    /// Takes the step `alpha` along the current direction, keeping `x` in
    /// the box and the multipliers positive.
    fn ipm_step(&mut self, alpha: f64) {
        for &i in &self.free {
            let p = &mut self.ipm;
            self.x[i] = (self.x[i] + alpha * p.dx[i]).clamp(self.lo[i], self.hi[i]);
            p.zl[i] = (p.zl[i] + alpha * p.dzl[i]).max(f64::MIN_POSITIVE);
            p.zu[i] = (p.zu[i] + alpha * p.dzu[i]).max(f64::MIN_POSITIVE);
        }
    }
}
