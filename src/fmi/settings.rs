//! The tissue FMU's parameters: their static facts ([`Param::info`]:
//! name, value reference, type, variability, unit, bounds, description) and
//! the values of an instance ([`Settings`]), checked, serialised in FMU
//! states and applied to the simulation. The variable table
//! ([`super::variables`]) lists them as parameter variables.

#![forbid(unsafe_code)]

use super::variables::{Value, VarType, Variability};
use crate::assembly::StepParams;
use crate::inverse::qp::QpBackend;
use crate::inverse::{InverseParams, TrackingLaw};
use crate::model::{Incompressibility, Model};
use crate::sim::{Mode, Simulation};

/// The parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Param {
    Mode,
    H,
    WMotion,
    WL2,
    WDamping,
    ChaseTime,
    QpBackend,
    NormaliseMotion,
    HardIncompressibility,
    PostStabilisation,
    RayleighMass,
    RayleighStiffness,
    ActivationStiffening,
    TargetFrame,
    MatrixReuse,
    Threads,
    ActivationTime,
    DeactivationTime,
}

/// Static facts about a parameter.
pub struct ParamInfo {
    pub name: &'static str,
    pub value_reference: u32,
    pub ty: VarType,
    pub variability: Variability,
    pub unit: Option<&'static str>,
    pub min: Option<Value>,
    pub max: Option<Value>,
    pub description: &'static str,
}

impl Param {
    pub const ALL: [Param; 18] = [
        Param::Mode,
        Param::H,
        Param::WMotion,
        Param::WL2,
        Param::WDamping,
        Param::ChaseTime,
        Param::QpBackend,
        Param::NormaliseMotion,
        Param::HardIncompressibility,
        Param::PostStabilisation,
        Param::RayleighMass,
        Param::RayleighStiffness,
        Param::ActivationStiffening,
        Param::TargetFrame,
        Param::MatrixReuse,
        Param::Threads,
        Param::ActivationTime,
        Param::DeactivationTime,
    ];

    pub fn info(self) -> ParamInfo {
        use VarType::{Boolean, Integer, Real};
        use Variability::{Fixed, Tunable};
        let zero = Some(Value::Real(0.0));
        let (name, vr, ty, variability, unit, min, max, description) = match self {
            Param::Mode => (
                "mode",
                1,
                Integer,
                Tunable,
                None,
                Some(Value::Integer(0)),
                Some(Value::Integer(1)),
                "0 = inverse: the controller computes the activations that make the target points follow the target inputs; 1 = forward: the activations are the excitation inputs",
            ),
            Param::H => ("h", 2, Real, Tunable, Some("s"), None, None, "Internal time step (> 0); a communication step is split into equal internal steps no longer than h"),
            Param::WMotion => ("w_motion", 3, Real, Tunable, None, zero, None, "Weight of the motion (tracking) term of the controller's QP"),
            Param::WL2 => ("w_l2", 4, Real, Tunable, None, zero, None, "L2 weight on the activations (divided by the sum of the exciter weights)"),
            Param::WDamping => ("w_damping", 5, Real, Tunable, None, zero, None, "Damping weight on the change of activations between steps (divided by the sum of the exciter weights)"),
            Param::ChaseTime => ("chase_time", 6, Real, Tunable, Some("s"), None, None, "Time constant T (> 0) of the chase law v* = v_t + (x_t - x)/T"),
            Param::QpBackend => (
                "qp_backend",
                7,
                Integer,
                Tunable,
                None,
                Some(Value::Integer(0)),
                Some(Value::Integer(1)),
                "QP solver: 0 = dense active-set solver, 1 = Clarabel (interior point)",
            ),
            Param::NormaliseMotion => ("normalise_motion", 8, Boolean, Tunable, None, None, None, "Scale the motion term by 1/||Hv||_F (the published normalisation)"),
            Param::HardIncompressibility => (
                "hard_incompressibility",
                9,
                Boolean,
                Fixed,
                None,
                None,
                None,
                "true: one volume constraint per element; false: the material's own volumetric term only",
            ),
            Param::PostStabilisation => ("post_stabilisation", 10, Boolean, Tunable, None, None, None, "Project positions back onto the volume constraints after each step (hard incompressibility only)"),
            Param::RayleighMass => ("rayleigh_mass", 11, Real, Tunable, Some("1/s"), zero, None, "Rayleigh mass damping coefficient alpha"),
            Param::RayleighStiffness => ("rayleigh_stiffness", 12, Real, Tunable, Some("s"), zero, None, "Rayleigh stiffness damping coefficient beta"),
            Param::ActivationStiffening => ("activation_stiffening", 13, Real, Tunable, None, zero, None, "Activation stiffening s: element moduli scale by 1 + s*a"),
            Param::TargetFrame => (
                "target_frame",
                14,
                Integer,
                Tunable,
                None,
                Some(Value::Integer(0)),
                None,
                "0 = the target inputs are world coordinates; f > 0 = they are coordinates in the rest coordinates of the f-th attachment frame (1 = the first, e.g. the tongue's jaw), so the targets ride on that frame",
            ),
            Param::MatrixReuse => (
                "matrix_reuse",
                15,
                Integer,
                Tunable,
                None,
                Some(Value::Integer(1)),
                None,
                "Internal steps one assembled and factorised step matrix serves: 1 = a fresh matrix every step (linearised backward Euler); N > 1 = the matrix of the first of N steps is reused by the others, with each step's own forces (a lagged-Jacobian step, about half the cost of a tongue step at N = 4)",
            ),
            Param::Threads => (
                "threads",
                16,
                Integer,
                Tunable,
                None,
                Some(Value::Integer(1)),
                None,
                "Threads the element loop of assembly runs on: 1 = the calling thread only; T > 1 = up to T, one per 128 elements at least (a model with fewer than 256 elements stays on one; the tongue's 740 make up to 5 shares). Restoring an FMU state restores this parameter too",
            ),
            Param::ActivationTime => ("activation_time", 17, Real, Tunable, Some("s"), zero, None, "Activation time constant tau_act of the controller (inverse mode): in a step of h an activation rises at most to a + (1 - a)(1 - exp(-h/tau_act)), as first-order activation dynamics would; 0 = no bound"),
            Param::DeactivationTime => ("deactivation_time", 18, Real, Tunable, Some("s"), zero, None, "Deactivation time constant tau_deact of the controller (inverse mode): in a step of h an activation falls at most to a exp(-h/tau_deact); 0 = no bound"),
        };
        ParamInfo {
            name,
            value_reference: vr,
            ty,
            variability,
            unit,
            min,
            max,
            description,
        }
    }
}

/// The values of all parameters of an instance.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub mode: Mode,
    /// s
    pub h: f64,
    pub w_motion: f64,
    pub w_l2: f64,
    pub w_damping: f64,
    /// s
    pub chase_time: f64,
    pub qp_backend: QpBackend,
    pub normalise_motion: bool,
    pub hard_incompressibility: bool,
    pub post_stabilisation: bool,
    /// 1/s
    pub rayleigh_mass: f64,
    /// s
    pub rayleigh_stiffness: f64,
    pub activation_stiffening: f64,
    /// 0 world, f > 0 the f-th frame (see [`Param::TargetFrame`])
    pub target_frame: i32,
    /// steps per step matrix (see [`StepParams::matrix_reuse`])
    pub matrix_reuse: i32,
    /// threads of the element loop (see [`StepParams::threads`])
    pub threads: i32,
    /// s (see [`InverseParams::activation_time`])
    pub activation_time: f64,
    /// s (see [`InverseParams::deactivation_time`])
    pub deactivation_time: f64,
}

impl Settings {
    /// The model's simulation defaults and the controller's defaults.
    pub fn defaults(model: &Model) -> Settings {
        let s = &model.simulation;
        let c = InverseParams::default();
        let chase_time = match c.law {
            TrackingLaw::Chase { time } => time,
            TrackingLaw::Pd { .. } => s.step,
        };
        Settings {
            mode: Mode::Inverse,
            h: s.step,
            w_motion: c.w_motion,
            w_l2: c.w_l2,
            w_damping: c.w_damping,
            chase_time,
            qp_backend: c.backend,
            normalise_motion: c.normalise,
            hard_incompressibility: s.incompressibility == Incompressibility::Hard,
            post_stabilisation: s.post_stabilisation,
            rayleigh_mass: s.rayleigh_mass,
            rayleigh_stiffness: s.rayleigh_stiffness,
            activation_stiffening: s.activation_stiffening,
            target_frame: 0,
            matrix_reuse: i32::try_from(s.matrix_reuse).unwrap_or(i32::MAX).max(1),
            threads: 1,
            activation_time: c.activation_time,
            deactivation_time: c.deactivation_time,
        }
    }

    pub fn get(&self, p: Param) -> Value {
        match p {
            Param::Mode => Value::Integer(match self.mode {
                Mode::Inverse => 0,
                Mode::Forward => 1,
            }),
            Param::H => Value::Real(self.h),
            Param::WMotion => Value::Real(self.w_motion),
            Param::WL2 => Value::Real(self.w_l2),
            Param::WDamping => Value::Real(self.w_damping),
            Param::ChaseTime => Value::Real(self.chase_time),
            Param::QpBackend => Value::Integer(self.qp_backend.code()),
            Param::NormaliseMotion => Value::Boolean(self.normalise_motion),
            Param::HardIncompressibility => Value::Boolean(self.hard_incompressibility),
            Param::PostStabilisation => Value::Boolean(self.post_stabilisation),
            Param::RayleighMass => Value::Real(self.rayleigh_mass),
            Param::RayleighStiffness => Value::Real(self.rayleigh_stiffness),
            Param::ActivationStiffening => Value::Real(self.activation_stiffening),
            Param::TargetFrame => Value::Integer(self.target_frame),
            Param::MatrixReuse => Value::Integer(self.matrix_reuse),
            Param::Threads => Value::Integer(self.threads),
            Param::ActivationTime => Value::Real(self.activation_time),
            Param::DeactivationTime => Value::Real(self.deactivation_time),
        }
    }

    /// Checks a value for a parameter without setting it.
    pub fn check(p: Param, v: Value) -> Result<(), String> {
        let info = p.info();
        if v.ty() != info.ty {
            return Err(format!(
                "{} is a {} parameter, not {}",
                info.name,
                info.ty.name(),
                v.ty().name()
            ));
        }
        let bad = |why: &str| Err(format!("{} = {} is invalid: {why}", info.name, v.xml()));
        match (p, v) {
            (Param::Mode, Value::Integer(m)) if !(0..=1).contains(&m) => {
                bad("0 (inverse) or 1 (forward)")
            }
            (Param::QpBackend, Value::Integer(c)) if QpBackend::from_code(c).is_none() => {
                bad("0 (dense) or 1 (clarabel)")
            }
            (Param::TargetFrame, Value::Integer(f)) if f < 0 => {
                bad("0 (world) or the 1-based index of a frame")
            }
            (Param::MatrixReuse, Value::Integer(n)) if n < 1 => {
                bad("a step matrix serves at least one step")
            }
            (Param::Threads, Value::Integer(n)) if n < 1 => {
                bad("a step runs on one thread at least")
            }
            (Param::H | Param::ChaseTime, Value::Real(x)) if !(x.is_finite() && x > 0.0) => {
                bad("it must be positive and finite")
            }
            (_, Value::Real(x)) if !(x.is_finite() && x >= 0.0) => {
                bad("it must be non-negative and finite")
            }
            _ => Ok(()),
        }
    }

    /// Sets a parameter (checked).
    pub fn set(&mut self, p: Param, v: Value) -> Result<(), String> {
        Settings::check(p, v)?;
        match (p, v) {
            (Param::Mode, Value::Integer(m)) => {
                self.mode = if m == 0 { Mode::Inverse } else { Mode::Forward }
            }
            (Param::H, Value::Real(x)) => self.h = x,
            (Param::WMotion, Value::Real(x)) => self.w_motion = x,
            (Param::WL2, Value::Real(x)) => self.w_l2 = x,
            (Param::WDamping, Value::Real(x)) => self.w_damping = x,
            (Param::ChaseTime, Value::Real(x)) => self.chase_time = x,
            (Param::QpBackend, Value::Integer(c)) => {
                self.qp_backend = QpBackend::from_code(c).expect("checked")
            }
            (Param::NormaliseMotion, Value::Boolean(b)) => self.normalise_motion = b,
            (Param::HardIncompressibility, Value::Boolean(b)) => self.hard_incompressibility = b,
            (Param::PostStabilisation, Value::Boolean(b)) => self.post_stabilisation = b,
            (Param::RayleighMass, Value::Real(x)) => self.rayleigh_mass = x,
            (Param::RayleighStiffness, Value::Real(x)) => self.rayleigh_stiffness = x,
            (Param::ActivationStiffening, Value::Real(x)) => self.activation_stiffening = x,
            (Param::TargetFrame, Value::Integer(f)) => self.target_frame = f,
            (Param::MatrixReuse, Value::Integer(n)) => self.matrix_reuse = n,
            (Param::Threads, Value::Integer(n)) => self.threads = n,
            (Param::ActivationTime, Value::Real(x)) => self.activation_time = x,
            (Param::DeactivationTime, Value::Real(x)) => self.deactivation_time = x,
            _ => unreachable!("types checked"),
        }
        Ok(())
    }

    /// Puts the settings into a simulation (a change of incompressibility
    /// rebuilds its sparsity pattern). On error nothing has changed: the
    /// target frame is checked and the step parameters set (the one part
    /// that can fail) before anything else.
    pub fn apply(&self, sim: &mut Simulation) -> Result<(), String> {
        let target_frame = self.target_frame_index(sim.model.frames.len())?;
        let mut p = StepParams::from_model(&sim.model);
        p.h = self.h;
        p.incompressibility = if self.hard_incompressibility {
            Incompressibility::Hard
        } else {
            Incompressibility::Soft
        };
        p.post_stabilisation = self.post_stabilisation;
        p.rayleigh_mass = self.rayleigh_mass;
        p.rayleigh_stiffness = self.rayleigh_stiffness;
        p.activation_stiffening = self.activation_stiffening;
        p.matrix_reuse = u32::try_from(self.matrix_reuse).expect("checked: ≥ 1");
        p.threads = u32::try_from(self.threads).expect("checked: ≥ 1");
        sim.set_step_params(p)?;
        sim.mode = self.mode;
        sim.target_frame = target_frame;
        let c = &mut sim.controller.params;
        c.w_motion = self.w_motion;
        c.w_l2 = self.w_l2;
        c.w_damping = self.w_damping;
        c.law = TrackingLaw::Chase {
            time: self.chase_time,
        };
        c.normalise = self.normalise_motion;
        c.backend = self.qp_backend;
        c.activation_time = self.activation_time;
        c.deactivation_time = self.deactivation_time;
        Ok(())
    }

    /// `target_frame` as an index into a model's `n_frames` frames (`None`:
    /// world coordinates), or why it does not fit.
    pub fn target_frame_index(&self, n_frames: usize) -> Result<Option<usize>, String> {
        match usize::try_from(self.target_frame) {
            Ok(0) => Ok(None),
            Ok(f) if f <= n_frames => Ok(Some(f - 1)),
            _ => Err(format!(
                "target_frame = {} but the model has {n_frames} frames",
                self.target_frame
            )),
        }
    }

    /// 8 bytes per parameter, in [`Param::ALL`] order.
    pub fn to_bytes(&self, out: &mut Vec<u8>) {
        for p in Param::ALL {
            out.extend_from_slice(&self.get(p).to_bits().to_le_bytes());
        }
    }

    pub const BYTES: usize = 8 * Param::ALL.len();

    pub fn from_bytes(bytes: &[u8], defaults: &Settings) -> Result<Settings, String> {
        if bytes.len() != Settings::BYTES {
            return Err("saved parameters have the wrong length".into());
        }
        let mut s = defaults.clone();
        for (k, p) in Param::ALL.into_iter().enumerate() {
            let bits = u64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().expect("8 bytes"));
            s.set(p, Value::from_bits(p.info().ty, bits))
                .map_err(|e| format!("saved parameter: {e}"))?;
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_checks() {
        let s = Param::H;
        assert!(Settings::check(s, Value::Real(0.0)).is_err());
        assert!(Settings::check(s, Value::Real(f64::NAN)).is_err());
        assert!(Settings::check(s, Value::Integer(1)).is_err());
        assert!(Settings::check(Param::Mode, Value::Integer(2)).is_err());
        assert!(Settings::check(Param::WL2, Value::Real(-1.0)).is_err());
        assert!(Settings::check(Param::WL2, Value::Real(0.0)).is_ok());
        for p in [Param::MatrixReuse, Param::Threads] {
            assert!(Settings::check(p, Value::Integer(0)).is_err());
            assert!(Settings::check(p, Value::Integer(2)).is_ok());
        }
    }
}
