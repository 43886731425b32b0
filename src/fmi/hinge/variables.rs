//! The variables of a hinge FMU: its parameters ([`HingeParam`], their
//! values [`HingeSettings`]), what each variable stands for
//! ([`HingeBinding`]) and the table ([`HingeTable`], the single source of
//! truth for its `modelDescription.xml` and its value references). The
//! value-reference layout is in the [module doc](super).

#![forbid(unsafe_code)]

use crate::fmi::variables::{Causality, Initial, Value, Variability, Variable, Variables};
use crate::hinge::{Drive, Hinge, MAX_STEP};

pub const VR_ANGLE: u32 = 100;
pub const VR_ANGULAR_VELOCITY: u32 = 101;
pub const VR_ANGLE_REF: u32 = 102;
pub const VR_DRIVE_TORQUE: u32 = 103;
pub const VR_GRAVITY_TORQUE: u32 = 104;
pub const VR_LOAD_TORQUE: u32 = 105;
/// the frame ports, as the tissue's first frame (`super::ports`)
pub const VR_PORT_BASE: u32 = 5_000_000;

/// Units of the hinge FMU with their (kg, m, s) exponents.
pub const HINGE_UNITS: [(&str, [i32; 3]); 8] = [
    ("m", [0, 1, 0]),
    ("s", [0, 0, 1]),
    ("rad", [0, 0, 0]),
    ("rad/s", [0, 0, -1]),
    ("N", [1, 1, -2]),
    ("N.m", [1, 2, -2]),
    ("N.m/rad", [1, 2, -2]),
    ("N.m.s/rad", [1, 2, -1]),
];

/// The parameters of a hinge FMU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum HingeParam {
    H,
    DriveOn,
    Amplitude,
    Start,
    Duration,
    Kp,
    Kd,
}

impl HingeParam {
    pub const ALL: [HingeParam; 7] = [
        HingeParam::H,
        HingeParam::DriveOn,
        HingeParam::Amplitude,
        HingeParam::Start,
        HingeParam::Duration,
        HingeParam::Kp,
        HingeParam::Kd,
    ];
}

/// The parameter values of an instance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HingeSettings {
    /// s, in (0, 1 ms]
    pub h: f64,
    pub drive_on: bool,
    pub drive: Drive,
}

impl HingeSettings {
    /// `h` = 1 ms ([`MAX_STEP`]), the drive of the hinge file, on.
    pub fn defaults(hinge: &Hinge) -> HingeSettings {
        HingeSettings {
            h: MAX_STEP,
            drive_on: true,
            drive: hinge.drive,
        }
    }

    pub fn get(&self, p: HingeParam) -> Value {
        let d = &self.drive;
        match p {
            HingeParam::H => Value::Real(self.h),
            HingeParam::DriveOn => Value::Boolean(self.drive_on),
            HingeParam::Amplitude => Value::Real(d.amplitude),
            HingeParam::Start => Value::Real(d.start),
            HingeParam::Duration => Value::Real(d.duration),
            HingeParam::Kp => Value::Real(d.kp),
            HingeParam::Kd => Value::Real(d.kd),
        }
    }

    /// Sets a parameter, refusing a wrong type or an invalid value.
    pub fn set(&mut self, p: HingeParam, v: Value, name: &str) -> Result<(), String> {
        let mut next = *self;
        match (p, v) {
            (HingeParam::DriveOn, Value::Boolean(b)) => next.drive_on = b,
            (HingeParam::DriveOn, _) => return Err(format!("{name} is a Boolean parameter")),
            (_, Value::Real(x)) => match p {
                HingeParam::H => {
                    if !(x > 0.0 && x <= MAX_STEP) {
                        return Err(format!(
                            "{name} = {x} s is invalid: the internal step must be in (0, {MAX_STEP}] s"
                        ));
                    }
                    next.h = x
                }
                HingeParam::Amplitude => next.drive.amplitude = x,
                HingeParam::Start => next.drive.start = x,
                HingeParam::Duration => next.drive.duration = x,
                HingeParam::Kp => next.drive.kp = x,
                HingeParam::Kd => next.drive.kd = x,
                HingeParam::DriveOn => unreachable!("matched above"),
            },
            _ => return Err(format!("{name} is a Real parameter")),
        }
        next.drive
            .check()
            .map_err(|e| format!("{name} = {}: {e}", v.xml()))?;
        *self = next;
        Ok(())
    }

    /// 8 bytes per parameter, in [`HingeParam::ALL`] order.
    pub fn to_bytes(self, out: &mut Vec<u8>) {
        for p in HingeParam::ALL {
            out.extend_from_slice(&self.get(p).to_bits().to_le_bytes());
        }
    }
}

/// What a hinge variable stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HingeBinding {
    Param(HingeParam),
    Angle,
    AngularVelocity,
    AngleRef,
    DriveTorque,
    GravityTorque,
    LoadTorque,
    /// c = 0, 1, 2
    Position(usize),
    Rotation(usize),
    RotationRate(usize),
    Force(usize),
    Moment(usize),
}

/// One scalar variable of a hinge FMU.
pub type HingeVariable = Variable<HingeBinding>;

/// The variables of a hinge FMU (the single source of truth for its
/// `modelDescription.xml` and its value references).
pub type HingeTable = Variables<HingeBinding>;

const AXES: [&str; 3] = ["x", "y", "z"];

/// The table of the hinge FMU whose frame (and FMU) is named `frame`.
pub fn hinge_table(frame: &str, hinge: &Hinge) -> Result<HingeTable, String> {
    let s = HingeSettings::defaults(hinge);
    let mut v = Vec::new();
    let param = |p: HingeParam,
                 vr: u32,
                 name: &str,
                 unit: Option<&'static str>,
                 min: Option<Value>,
                 max: Option<Value>,
                 d: String| HingeVariable {
        name: name.into(),
        value_reference: vr,
        ty: s.get(p).ty(),
        causality: Causality::Parameter,
        variability: Variability::Tunable,
        initial: Some(Initial::Exact),
        start: Some(s.get(p)),
        unit,
        min,
        max,
        description: d,
        binding: HingeBinding::Param(p),
    };
    let r0 = Some(Value::Real(0.0));
    v.push(param(HingeParam::H, 1, "h", Some("s"), None, Some(Value::Real(MAX_STEP)),
        format!("Internal step of the RK4 integration (0 < h <= {MAX_STEP} s; default {MAX_STEP} s: RK4 error ~1e-6 relative for the 30 rad/s drive loop); a communication step is split into equal steps no longer than h")));
    v.push(param(HingeParam::DriveOn, 2, "drive_on", None, None, None,
        "true: the jaw-opening PD drive acts (kp (q_ref - q) + kd (q_ref' - q') + J q_ref'' - tau_w(q_ref)); false: no drive, the body swings under gravity and the load".into()));
    v.push(param(HingeParam::Amplitude, 3, "drive.amplitude", Some("rad"), None, None,
        format!("Final opening A of the reference q_ref(t) = A s^2 (3 - 2 s), s = clamp((t - start)/duration, 0, 1) (default from the hinge file: {} rad)", hinge.drive.amplitude)));
    v.push(param(
        HingeParam::Start,
        4,
        "drive.start",
        Some("s"),
        None,
        None,
        format!(
            "Time at which q_ref starts to move (default from the hinge file: {} s)",
            hinge.drive.start
        ),
    ));
    v.push(param(
        HingeParam::Duration,
        5,
        "drive.duration",
        Some("s"),
        None,
        None,
        format!(
            "Duration (> 0) of the q_ref ramp (default from the hinge file: {} s)",
            hinge.drive.duration
        ),
    ));
    v.push(param(HingeParam::Kp, 6, "drive.kp", Some("N.m/rad"), r0, None,
        format!("Stiffness of the PD drive (default from the hinge file: {} N.m/rad, with kd a critically damped ~30 rad/s loop)", hinge.drive.kp)));
    v.push(param(
        HingeParam::Kd,
        7,
        "drive.kd",
        Some("N.m.s/rad"),
        r0,
        None,
        format!(
            "Damping of the PD drive (default from the hinge file: {} N.m.s/rad)",
            hinge.drive.kd
        ),
    ));
    let out = |vr: u32, name: String, unit: &'static str, d: String, b: HingeBinding| {
        HingeVariable::continuous_real(name, vr, unit, None, d, b)
    };
    let a = hinge.axis;
    let o = hinge.point;
    v.push(out(VR_ANGLE, format!("{frame}.angle"), "rad", format!("Hinge angle q, right-handed about the axis ({}, {}, {}); q > 0 opens the jaw; 0 at the start", a.x, a.y, a.z), HingeBinding::Angle));
    v.push(out(
        VR_ANGULAR_VELOCITY,
        format!("{frame}.angular_velocity"),
        "rad/s",
        "Hinge angular velocity dq/dt".into(),
        HingeBinding::AngularVelocity,
    ));
    v.push(out(
        VR_ANGLE_REF,
        format!("{frame}.angle_ref"),
        "rad",
        "The drive's reference q_ref(t) at the current time (also when the drive is off)".into(),
        HingeBinding::AngleRef,
    ));
    v.push(out(
        VR_DRIVE_TORQUE,
        format!("{frame}.drive_torque"),
        "N.m",
        "Torque of the drive about the axis at the current state (0 when drive_on is false)".into(),
        HingeBinding::DriveTorque,
    ));
    v.push(out(
        VR_GRAVITY_TORQUE,
        format!("{frame}.gravity_torque"),
        "N.m",
        "Torque of the body's weight about the axis at the current angle".into(),
        HingeBinding::GravityTorque,
    ));
    v.push(out(VR_LOAD_TORQUE, format!("{frame}.load_torque"), "N.m", format!("Torque about the axis of the current {frame}.force / {frame}.moment inputs (what the next step applies)"), HingeBinding::LoadTorque));
    for (c, axis) in AXES.iter().enumerate() {
        v.push(out(VR_PORT_BASE + c as u32, format!("{frame}.position.{}", axis), "m",
            format!("Position {} of the frame origin: the hinge point ({}, {}, {}) m, constant (its derivative is 0)", axis, o.x, o.y, o.z), HingeBinding::Position(c)));
    }
    for (c, axis) in AXES.iter().enumerate() {
        v.push(out(
            VR_PORT_BASE + 3 + c as u32,
            format!("{frame}.rotation.{}", axis),
            "rad",
            format!(
                "Rotation vector {} of the body about the frame origin, world axes: q * axis",
                axis
            ),
            HingeBinding::Rotation(c),
        ));
    }
    // the wrench inputs: held over the next step
    let input = |vr: u32, name: String, unit: &'static str, d: String, b: HingeBinding| {
        HingeVariable::continuous_real(name, vr, unit, Some(0.0), d, b)
    };
    for (c, axis) in AXES.iter().enumerate() {
        v.push(input(VR_PORT_BASE + 6 + c as u32, format!("{frame}.force.{}", axis), "N",
            format!("Force {} that the tissue exerts on the body (world axes), held over the next step; only its moment matters on the hinge", axis), HingeBinding::Force(c)));
    }
    for (c, axis) in AXES.iter().enumerate() {
        v.push(input(VR_PORT_BASE + 9 + c as u32, format!("{frame}.moment.{}", axis), "N.m",
            format!("Moment {} of the tissue's action on the body about {frame}.position (the hinge point), world axes, held over the next step", axis), HingeBinding::Moment(c)));
    }
    for (c, axis) in AXES.iter().enumerate() {
        v.push(out(VR_PORT_BASE + 12 + c as u32, format!("{frame}.rotation_rate.{}", axis), "rad/s",
            format!("Time derivative {} of {frame}.rotation: dq/dt * axis (for the input derivatives of a tissue's frame)", axis), HingeBinding::RotationRate(c)));
    }
    Variables::new(v)
}
