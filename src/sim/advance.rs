//! [`Simulation::advance`]: a communication interval in internal steps,
//! and the frames' mean wrench over it.
//!
//! The interval is split into n equal steps no longer than the configured
//! h. A step refused as too large ([`StepError::Crushing`]: it would crush
//! the tissue, see [`crate::compression`]) is taken again as two steps of
//! half its length, and so on, at most [`MAX_HALVINGS`] times (a step of
//! h/16), each half with a fresh step matrix. When that does not do (a half
//! step refused with a smaller ratio than its whole, so halving does not
//! help, as when a frame's pose jumps; or a step of h/16 still refused),
//! the interval's step goes back to its start and is taken as it is,
//! unchecked, as before the check existed. The mean wrench weighs every
//! step by its length.

use super::{Simulation, StepSummary};
use crate::frame::Wrench;
use crate::integrator::StepError;
use nalgebra::Vector3;

/// Most internal steps one [`Simulation::advance`] may take: 10⁶ steps of
/// 10 ms are almost three simulated hours, far beyond any communication
/// step. A longer request (a step of 1e300 s, or h set to 1e-12 s) is
/// refused before anything changes instead of blocking its caller for
/// good; one just under the limit still computes for a long time (10⁶
/// tongue steps: about 3 hours, the tentacle's: 5 minutes).
const MAX_SUBSTEPS: f64 = 1e6;

/// How often a refused step is halved: 4, down to h/16 (measured: a jump
/// of SL from rest to 0.4 on the tongue needs one halving at h = 10 ms,
/// [`crate::compression`]); a step still refused then is taken as it is
/// (module doc).
pub const MAX_HALVINGS: u32 = 4;

/// The largest relative change of an internal step that
/// [`Simulation::internal_step`] makes to keep a reused matrix: 1e-8. The
/// rounding of a master's times, 4ε|t|, stays below it for 10 ms steps up
/// to t = 1.1e5 s (10⁷ steps; fmpy's measured worst is 0.92 ε|t|); without
/// the cap, at t = 1e5 s a step of 5e-11 s after steps of 1e-10 s was
/// taken as 1e-10 s (review, session 23), twice the time the clock moved.
const MAX_SNAP: f64 = 1e-8;

/// What an interval's steps taken add up to: the frames' wrenches, each
/// step's weighted by its length in units of the interval's first step,
/// with the moments about each frame's latest origin; and the exciters
/// that reached full activation.
#[derive(Clone)]
struct Tally {
    sum: Vec<Wrench>,
    origins: Vec<Vector3<f64>>,
    weight: f64,
    /// the exciters at full activation after the last step
    /// ([`Simulation::at_full_activation`])
    at_full: Vec<usize>,
    /// those that reached it from below in a step, in the order they did
    reached_full: Vec<usize>,
}

impl Tally {
    /// Nothing taken yet: the frames' origins and the exciters at full
    /// activation where the interval starts.
    fn new(origins: Vec<Vector3<f64>>, at_full: Vec<usize>) -> Tally {
        Tally {
            sum: vec![Wrench::default(); origins.len()],
            origins,
            weight: 0.0,
            at_full,
            reached_full: Vec::new(),
        }
    }

    /// A step's exciters at full activation, `now`.
    fn full_activation(&mut self, now: Vec<usize>) {
        for &j in &now {
            if !self.at_full.contains(&j) && !self.reached_full.contains(&j) {
                self.reached_full.push(j);
            }
        }
        self.at_full = now;
    }

    /// Adds a step's wrenches (moments about the frames' origins at its
    /// end, `origins`) with its weight.
    fn add(
        &mut self,
        wrenches: &[Wrench],
        origins: impl Iterator<Item = Vector3<f64>>,
        weight: f64,
    ) {
        for ((s, o), (w, p)) in self
            .sum
            .iter_mut()
            .zip(&mut self.origins)
            .zip(wrenches.iter().zip(origins))
        {
            // the sum so far moves to the new origin before the step is
            // added, so the mean is about the origin at the interval's end
            s.moment = s.moment_about(o, &p);
            *o = p;
            *s += w.scaled(weight);
        }
        self.weight += weight;
    }
}

impl Simulation {
    /// Advances by `duration` s in equal internal steps no longer than the
    /// configured h (the last configured h is restored afterwards), each
    /// refused one halved (module doc). On error the state is the one after
    /// the last successful internal step.
    pub fn advance(&mut self, duration: f64) -> Result<StepSummary, StepError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(StepError::BadInput(format!(
                "communication step {duration} is not positive"
            )));
        }
        let h = self.integrator.params.h;
        let n = ((duration / h) - 1e-9).ceil().max(1.0);
        if n > MAX_SUBSTEPS {
            return Err(StepError::TooLong(format!(
                "{duration:e} s would take {n:.3e} internal steps of {h:e} s (at most {MAX_SUBSTEPS:e})"
            )));
        }
        self.check_world_targets(duration, n as usize)?;
        let origins = self.state.frames.iter().map(|p| p.position).collect();
        let mut sum = Tally::new(origins, self.at_full_activation());
        let result = self.steps(self.state.time, duration, n as usize, 0, &mut sum, f64::NAN);
        self.integrator.params.h = h;
        self.reached_full_activation = std::mem::take(&mut sum.reached_full);
        if sum.weight > 0.0 {
            // (the steps' weights are in units of one of the n steps: the
            // mean is their sum over the weight, not an impulse over the
            // span in seconds, whose reciprocal overflows for a subnormal
            // step)
            self.wrenches = sum.sum.iter().map(|w| w.scaled(1.0 / sum.weight)).collect();
        }
        result
    }

    /// `n` equal steps over `duration` from `t0` (the state's time), at
    /// halving depth `depth` (0: the interval's own steps), tallied into
    /// `sum` ([`Simulation::taken`]); `whole` is the ratio that refused the
    /// step they halve.
    fn steps(
        &mut self,
        t0: f64,
        duration: f64,
        n: usize,
        depth: u32,
        sum: &mut Tally,
        whole: f64,
    ) -> Result<StepSummary, StepError> {
        let mut result = Ok(self.last);
        for k in 0..n {
            let start = self.state.time;
            // keep time exact: t0 + k·h_sub, end exactly at t0 + duration
            let end = if k + 1 == n {
                t0 + duration
            } else {
                t0 + (k + 1) as f64 * duration / n as f64
            };
            self.integrator.params.h = self.internal_step(duration / n as f64, end);
            self.integrator.force_fresh |= depth > 0;
            result = match self.step() {
                Ok(summary) => Ok(self.taken(summary, sum, 0.5f64.powi(depth as i32), end)),
                // halving does not help: up to the interval's step
                Err(e @ StepError::Crushing(_, ratio)) if depth > 0 && ratio <= whole => Err(e),
                Err(StepError::Crushing(_, ratio)) if depth < MAX_HALVINGS => {
                    let halves = |sim: &mut Simulation, sum: &mut Tally| {
                        sim.steps(start, end - start, 2, depth + 1, sum, ratio)
                    };
                    if depth == 0 {
                        self.halved_or_as_it_is(halves, sum, end)
                    } else {
                        halves(self, sum)
                    }
                }
                Err(e) => Err(e),
            };
            if result.is_err() {
                break;
            }
        }
        result
    }

    /// An interval's step refused as crushing: its `halves`, or, if they
    /// are refused too, the step again from its start, unchecked (module
    /// doc).
    fn halved_or_as_it_is(
        &mut self,
        halves: impl FnOnce(&mut Simulation, &mut Tally) -> Result<StepSummary, StepError>,
        sum: &mut Tally,
        end: f64,
    ) -> Result<StepSummary, StepError> {
        let (before, sum_before) = (self.snapshot(), sum.clone());
        let h = self.integrator.params.h;
        match halves(self, sum) {
            Err(StepError::Crushing(..)) => {
                self.restore(&before).map_err(StepError::Diverged)?;
                *sum = sum_before;
                self.integrator.params.h = h;
                self.integrator.check_compression = false;
                let result = self.step();
                self.integrator.check_compression = true;
                Ok(self.taken(result?, sum, 1.0, end))
            }
            result => result,
        }
    }

    /// The internal step `h_sub` (s) of an interval, or the h of the
    /// state's reused step matrix where the two differ by no more than the
    /// rounding of times near `end`: a master's communication steps are
    /// differences of its running times (fmpy's are `t₀ + (k+1)Δ − (t₀ +
    /// kΔ)`: with Δ = 10 ms, 8 distinct values in its first 100 steps, 32
    /// changes between neighbours), and a step of another h than the
    /// matrix's assembles a fresh one ([`crate::state::Linearisation`]),
    /// so without this `matrix_reuse` would save little under such a
    /// master. The step then integrates over its matrix's h, within a few
    /// units in the last place of the time of the interval's `h_sub`, and
    /// never by more than [`MAX_SNAP`] of it; the clock still ends exactly
    /// at the interval's end.
    fn internal_step(&self, h_sub: f64, end: f64) -> f64 {
        let rounding = (4.0 * f64::EPSILON * end.abs().max(h_sub)).min(MAX_SNAP * h_sub);
        match &self.state.linearisation {
            Some(l) if (l.h - h_sub).abs() <= rounding => l.h,
            _ => h_sub,
        }
    }

    /// A step just taken, of weight `weight`, that ends at `end`: its
    /// wrenches and exciters at full activation into `sum`, the clock
    /// exactly at `end`.
    fn taken(
        &mut self,
        summary: StepSummary,
        sum: &mut Tally,
        weight: f64,
        end: f64,
    ) -> StepSummary {
        let origins = self.state.frames.iter().map(|p| p.position);
        sum.add(&self.integrator.wrenches, origins, weight);
        sum.full_activation(self.at_full_activation());
        self.state.time = end;
        summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{tentacle, ExciterMode, Model};
    use std::sync::Arc;

    /// An exciter at full activation when the interval starts is reported
    /// only once it falls below and comes back (the README's "again each
    /// time an activation comes back to full"), and each exciter once.
    #[test]
    fn an_exciter_back_at_full_activation_within_an_interval_is_reported_once() {
        let mut t = Tally::new(Vec::new(), vec![3]);
        t.full_activation(vec![3]);
        assert!(t.reached_full.is_empty(), "{:?}", t.reached_full);
        t.full_activation(Vec::new());
        t.full_activation(vec![1, 3]);
        t.full_activation(Vec::new());
        t.full_activation(vec![3]);
        assert_eq!(t.reached_full, [1, 3]);
    }

    /// Halves refused after some were taken are undone with what they
    /// tallied: the interval's step taken as it is weighs 1 and brings
    /// only its own exciters at full activation.
    #[test]
    fn undone_halves_drop_their_tally() {
        let model = Arc::new(Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap());
        let mut sim = Simulation::new(model, "tip").unwrap();
        let origins = sim.state.frames.iter().map(|p| p.position).collect();
        let mut sum = Tally::new(origins, Vec::new());
        let h = sim.integrator.params.h;
        let halves = |sim: &mut Simulation, sum: &mut Tally| {
            let origins = sim.state.frames.iter().map(|p| p.position);
            sum.add(&[Wrench::default()], origins, 0.5);
            sum.full_activation(vec![0]);
            Err(StepError::Crushing("a refused second half".into(), 0.1))
        };
        sim.halved_or_as_it_is(halves, &mut sum, h).unwrap();
        assert_eq!(sum.weight, 1.0);
        assert_eq!(sum.reached_full, Vec::<usize>::new());
        assert_eq!(sim.state.time, h);
    }
}
