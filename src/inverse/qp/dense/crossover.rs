//! Stage 5 of the [module documentation](super): the crossover from the
//! interior-point solution to an exact one. The active set is read off the
//! multipliers and the point snapped onto it; if that misses the tolerance,
//! a feasible active-set Newton method finishes.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use super::workspace::{dot, fit, hash_state, Mode, Work, FREE, LOWER, PINNED, UPPER};
use super::{MAX_REFINE, REFINE_REL, SLACK_REL};
use crate::inverse::qp::problem::max_abs;
use crate::inverse::qp::QpStatus;

/// Armijo sufficient-decrease constant of the crossover (textbook value).
const ARMIJO: f64 = 1e-4;

impl Work {
    /// Crossover after [`Work::interior_point`] (whose multipliers it reads
    /// from `self.ipm`); `ipm_ok` says whether that converged, which decides
    /// between `IterationLimit` and `NumericalFailure` when the crossover
    /// does not reach `tol` either.
    pub(super) fn crossover(
        &mut self,
        max_iter: usize,
        tol: f64,
        ipm_ok: bool,
    ) -> (QpStatus, usize) {
        self.active_set_from_multipliers();
        self.snap_to_active();
        // The snapped point may already be optimal (typically when the
        // minimiser is not unique and the interior-point method stopped
        // inside the optimal face); otherwise cross over to an exact
        // solution.
        self.gradient();
        if self.kkt() <= tol {
            return (QpStatus::Optimal, 0);
        }
        let (status, iterations) = self.feasible_newton(max_iter, tol);
        if status == QpStatus::Optimal {
            return (status, iterations);
        }
        // The crossover is monotone from the snapped interior-point point;
        // keep the fallback's starting point (`self.x0`) if that is still
        // better.
        self.take_x0_if(|f_start, f_end| f_start < f_end || f_end.is_nan());
        self.gradient();
        let otherwise = if ipm_ok {
            QpStatus::IterationLimit
        } else {
            QpStatus::NumericalFailure
        };
        (self.kkt_status(tol, otherwise), iterations)
    }

    /// Active set read off the multipliers: a bound is active when its
    /// multiplier (relative to the gradient scale) exceeds its slack
    /// (relative to the box width).
    fn active_set_from_multipliers(&mut self) {
        self.gradient();
        let scale = self.grad_scale().max(f64::MIN_POSITIVE);
        for i in 0..self.n {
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
    }

    /// Feasible active-set Newton method from `self.x` (clipped).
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
        self.clip_into_box();
        for i in 0..self.n {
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
                match self.newton_step_on_face() {
                    Err(()) => return (QpStatus::NumericalFailure, iterations),
                    Ok(true) => refinements = 0,
                    Ok(false) => refinements += 1,
                }
                continue;
            }
            // At the minimum of the current face: check the multipliers.
            refinements = 0;
            let gslack = SLACK_REL * scale;
            let (any, worst) = self.wrong_signed(gslack);
            if !any {
                return (self.kkt_status(tol, QpStatus::NumericalFailure), iterations);
            }
            self.release_wrong_signed(gslack, worst);
        }
        self.gradient();
        (self.kkt_status(tol, QpStatus::IterationLimit), iterations)
    }

    /// One Newton step on the current face (see [`Work::feasible_newton`]).
    /// Returns whether a bound blocked the full Newton step, or `Err` if
    /// the linear algebra broke down.
    fn newton_step_on_face(&mut self) -> Result<bool, ()> {
        if self.factor().is_err() {
            return Err(());
        }
        self.rhs_from_gradient();
        self.solve_free();
        if !self.rhs.iter().all(|v| v.is_finite()) {
            return Err(());
        }
        let (alpha, block) = self.ratio_test();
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
            // Every variable the projection stopped joins the working set.
            for i in 0..self.n {
                self.x[i] += self.step[i];
            }
            for i in 0..self.n {
                if self.state[i] == FREE {
                    self.state[i] = self.at_bound(i);
                }
            }
        } else if let Some((b, bound)) = block {
            // Only the blocking variable joins the working set.
            for (ii, &i) in self.free.iter().enumerate() {
                self.x[i] = (self.x[i] + alpha * self.rhs[ii]).clamp(self.lo[i], self.hi[i]);
            }
            self.x[b] = if bound == LOWER {
                self.lo[b]
            } else {
                self.hi[b]
            };
            self.state[b] = bound;
        }
        Ok(block.is_some())
    }

    /// Ratio test along the Newton step in `self.rhs`: the largest
    /// `α ≤ 1` that stays in the box, and the first variable to reach its
    /// bound on the way with that bound (`None` if the full step fits).
    fn ratio_test(&self) -> (f64, Option<(usize, u8)>) {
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
        (alpha, block)
    }

    /// Whether any variable on a bound has a multiplier of the wrong sign
    /// beyond `gslack`, and the worst of them relative to `√Hᵢᵢ` (`None` if
    /// that ratio underflows to zero).
    fn wrong_signed(&self, gslack: f64) -> (bool, Option<usize>) {
        let mut worst = None;
        let mut worst_val = 0.0;
        let mut any = false;
        for i in 0..self.n {
            let Some(viol) = self.multiplier_violation(i) else {
                continue;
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
        (any, worst)
    }

    /// Releases every wrong-signed variable, unless this working set was
    /// already a face minimum before: then the last release-all made no
    /// progress and only the `worst` one is released, which guarantees a
    /// strictly positive step.
    fn release_wrong_signed(&mut self, gslack: f64, worst: Option<usize>) {
        let hsh = hash_state(&self.state);
        let single = self.history.contains(&hsh);
        self.history.push(hsh);
        if single {
            if let Some(i) = worst {
                self.state[i] = FREE;
            }
        } else {
            for i in 0..self.n {
                if self.multiplier_violation(i).is_some_and(|v| v > gslack) {
                    self.state[i] = FREE;
                }
            }
        }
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

    /// `sᵀ H s` for `s = self.step`.
    fn quad_step(&mut self) -> f64 {
        let (m, n) = (self.m, self.n);
        let sv = MatRef::from_column_major_slice(&self.step[..n], n, 1);
        let mut acc = 0.0;
        match self.mode {
            Some(Mode::Gram) => {
                let gm = MatRef::from_column_major_slice(&self.gram[..n * n], n, n);
                fit(&mut self.dir, n);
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
}
