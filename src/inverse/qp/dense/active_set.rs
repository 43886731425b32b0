//! Stages 2–3 of the [module documentation](super): the primal–dual
//! active-set method (PDAS) with the block-principal-pivoting safeguard,
//! and its face solve (Newton step plus refinement).

use super::workspace::{hash_state, Work, FREE, LOWER, PINNED, UPPER};
use super::{MAX_REFINE, REFINE_REL, SLACK_REL};
use crate::inverse::qp::problem::max_abs;
use crate::inverse::qp::QpStatus;

/// Non-improving full exchanges before Murty's single exchange (Kim & Park
/// use 3).
const BPP_BUDGET: usize = 3;

impl Work {
    /// PDAS with the block-principal-pivoting safeguard (see the module
    /// documentation), from the bounds `self.x` lies on. Returns
    /// `Optimal` when no variable is infeasible and the KKT check passes;
    /// `IterationLimit` at the limit, on a cycle or at a singular face (the
    /// interior-point fallback takes over); `NumericalFailure` if the linear
    /// algebra broke down.
    pub(super) fn active_set(&mut self, max_iter: usize, tol: f64) -> (QpStatus, usize) {
        let n = self.n;
        for i in 0..n {
            if self.state[i] != PINNED {
                self.state[i] = self.bound_of_warm_start(i);
            }
        }
        self.history.clear();
        self.history.push(hash_state(&self.state));
        let mut iterations = 0;
        let mut best = usize::MAX;
        let mut budget = BPP_BUDGET;
        while iterations < max_iter {
            self.snap_to_active();
            self.gradient();
            self.collect_free();
            iterations += 1;
            if self.surely_singular() {
                return (QpStatus::IterationLimit, iterations);
            }
            if !self.free.is_empty() {
                match self.factor() {
                    Err(()) => return (QpStatus::NumericalFailure, iterations),
                    Ok(true) => return (QpStatus::IterationLimit, iterations),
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
                return (self.kkt_status(tol, QpStatus::IterationLimit), iterations);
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
        if self.state[i] == FREE {
            self.x[i] < self.lo[i] - xs || self.x[i] > self.hi[i] + xs
        } else {
            self.multiplier_violation(i).is_some_and(|v| v > gslack)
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

    /// Initial state of variable `i`: the bound the warm start lies on, free
    /// if it lies on none. (See the module documentation for why its
    /// multiplier is not consulted.)
    #[inline]
    fn bound_of_warm_start(&self, i: usize) -> u8 {
        if self.x[i] == self.lo[i] {
            LOWER
        } else if self.x[i] == self.hi[i] {
            UPPER
        } else {
            FREE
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

    /// Face solve: Newton step on the free set from `self.x` (gradient in
    /// `self.g`, factorisation current), followed by up to [`MAX_REFINE`]
    /// refinement steps with the exact gradient. Leaves `self.g` current.
    fn face_newton(&mut self) {
        for pass in 0..=MAX_REFINE {
            self.rhs_from_gradient();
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
}
