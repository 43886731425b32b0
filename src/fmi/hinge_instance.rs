//! The FMI instance of a hinge FMU (`jaw.fmu`): a rigid body on a hinge
//! ([`crate::hinge`]) driven by the tissue's reaction, with the pose as
//! output. It shares the FMI glue of the tissue FMUs (`ffi`, the state
//! machine, the logger, [`FmiError`], the variable types and the
//! `modelDescription.xml` writer); its variable table is its own.
//!
//! | value reference | variable | causality | unit |
//! |---|---|---|---|
//! | 1 | `h`: internal RK4 step, ≤ 1 ms | parameter (tunable) | s |
//! | 2 | `drive_on`: the jaw.json drive acts (false: free swing) | parameter (tunable) | |
//! | 3 … 7 | `drive.amplitude`, `drive.start`, `drive.duration`, `drive.kp`, `drive.kd` | parameter (tunable) | rad, s, s, N.m/rad, N.m.s/rad |
//! | 100 | `<f>.angle` q | output | rad |
//! | 101 | `<f>.angular_velocity` q̇ | output | rad/s |
//! | 102 | `<f>.angle_ref` q_r(t) of the drive | output | rad |
//! | 103 | `<f>.drive_torque` τ_drive | output | N.m |
//! | 104 | `<f>.gravity_torque` τ_w(q) | output | N.m |
//! | 105 | `<f>.load_torque` τ_ext from the current inputs | output | N.m |
//! | 5 000 000 + c | `<f>.position.x|y|z` = the hinge point (constant) | output | m |
//! | 5 000 000 + 3 + c | `<f>.rotation.x|y|z` = q · axis | output | rad |
//! | 5 000 000 + 6 + c | `<f>.force.x|y|z`: force of the tissue on the bone | input | N |
//! | 5 000 000 + 9 + c | `<f>.moment.x|y|z`: its moment about `<f>.position` | input | N.m |
//! | 5 000 000 + 12 + c | `<f>.rotation_rate.x|y|z` = q̇ · axis (the rotation's derivative, for a master's input derivatives) | output | rad/s |
//!
//! `<f>` is the FMU's name (`jaw`), so the pose outputs and wrench inputs
//! have the names (and value references) of the tongue FMU's `jaw` frame
//! ports, with the causalities swapped, and connect one to one.
//!
//! Stepping: `fmi2DoStep(t, H)` holds the inputs over [t, t + H]
//! (they are the tissue's means over its last step) and integrates with
//! RK4 in ⌈H/h⌉ equal steps; the outputs are the state at t + H. The FMU
//! does not interpolate inputs (`canInterpolateInputs = false`).
//!
//! FMU state: everything that changes (state, time, inputs, parameters,
//! the experiment, the state-machine state), serialised as
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `HSTATHNG` |
//! | 4 | format version ([`HINGE_FORMAT_VERSION`]) |
//! | 4 | zero |
//! | 8 | model hash (the hinge file) |
//! | 8 | payload length |
//! | 8 | checksum: FNV-1a 64 of the 32 bytes above and the payload |
//! | n | payload (fixed length) |
//!
//! the same framing as the tissue's (`saved_state`), with its own magic.

#![forbid(unsafe_code)]

use super::component::{Body, Component, ComponentState};
use super::config::HingeConfig;
use super::instance::{FmiError, FmiResult, TIME_TOLERANCE};
use super::logger::{Category, LogSink, Logger};
use super::model_description::{write_model_description, Identity, VariableXml};
use super::resources;
use super::state_machine::{Function, MachineState};
use super::types::{Status, StatusKind};
use super::variables::{Causality, Initial, Value, VarType, Variability};
use crate::hinge::{Drive, Hinge, HingeSim, HingeState, MAX_STEP};
use crate::model::fnv1a;
use nalgebra::Vector3;
use std::collections::HashMap;
use std::sync::Arc;

/// Version of the hinge variable layout; part of the GUID.
pub const HINGE_LAYOUT_VERSION: u32 = 1;
pub const HINGE_FORMAT_VERSION: u32 = 1;
pub const HINGE_MAGIC: &[u8; 8] = b"HSTATHNG";
const HEADER: usize = 40;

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

    fn to_bytes(self, out: &mut Vec<u8>) {
        for p in HingeParam::ALL {
            let bits = match self.get(p) {
                Value::Real(x) => x.to_bits(),
                Value::Boolean(b) => b as u64,
                Value::Integer(i) => i as i64 as u64,
            };
            out.extend_from_slice(&bits.to_le_bytes());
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
#[derive(Clone, Debug, PartialEq)]
pub struct HingeVariable {
    pub name: String,
    pub value_reference: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub start: Option<Value>,
    pub unit: Option<&'static str>,
    pub min: Option<Value>,
    pub max: Option<Value>,
    pub description: String,
    pub binding: HingeBinding,
}

/// The variables of a hinge FMU (the single source of truth for its
/// `modelDescription.xml` and its value references).
#[derive(Clone, Debug)]
pub struct HingeTable {
    pub variables: Vec<HingeVariable>,
    by_vr: HashMap<u32, usize>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl HingeTable {
    pub fn new(frame: &str, hinge: &Hinge) -> Result<HingeTable, String> {
        let s = HingeSettings::defaults(hinge);
        let mut v = Vec::new();
        let param = |p: HingeParam, vr: u32, name: &str, unit: Option<&'static str>, min: Option<Value>, max: Option<Value>, d: String| HingeVariable {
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
        v.push(param(HingeParam::Start, 4, "drive.start", Some("s"), None, None,
            format!("Time at which q_ref starts to move (default from the hinge file: {} s)", hinge.drive.start)));
        v.push(param(HingeParam::Duration, 5, "drive.duration", Some("s"), None, None,
            format!("Duration (> 0) of the q_ref ramp (default from the hinge file: {} s)", hinge.drive.duration)));
        v.push(param(HingeParam::Kp, 6, "drive.kp", Some("N.m/rad"), r0, None,
            format!("Stiffness of the PD drive (default from the hinge file: {} N.m/rad, with kd a critically damped ~30 rad/s loop)", hinge.drive.kp)));
        v.push(param(HingeParam::Kd, 7, "drive.kd", Some("N.m.s/rad"), r0, None,
            format!("Damping of the PD drive (default from the hinge file: {} N.m.s/rad)", hinge.drive.kd)));
        let out = |vr: u32, name: String, unit: &'static str, d: String, b: HingeBinding| HingeVariable {
            name,
            value_reference: vr,
            ty: VarType::Real,
            causality: Causality::Output,
            variability: Variability::Continuous,
            initial: Some(Initial::Calculated),
            start: None,
            unit: Some(unit),
            min: None,
            max: None,
            description: d,
            binding: b,
        };
        let a = hinge.axis;
        let o = hinge.point;
        v.push(out(VR_ANGLE, format!("{frame}.angle"), "rad", format!("Hinge angle q, right-handed about the axis ({}, {}, {}); q > 0 opens the jaw; 0 at the start", a.x, a.y, a.z), HingeBinding::Angle));
        v.push(out(VR_ANGULAR_VELOCITY, format!("{frame}.angular_velocity"), "rad/s", "Hinge angular velocity dq/dt".into(), HingeBinding::AngularVelocity));
        v.push(out(VR_ANGLE_REF, format!("{frame}.angle_ref"), "rad", "The drive's reference q_ref(t) at the current time (also when the drive is off)".into(), HingeBinding::AngleRef));
        v.push(out(VR_DRIVE_TORQUE, format!("{frame}.drive_torque"), "N.m", "Torque of the drive about the axis at the current state (0 when drive_on is false)".into(), HingeBinding::DriveTorque));
        v.push(out(VR_GRAVITY_TORQUE, format!("{frame}.gravity_torque"), "N.m", "Torque of the body's weight about the axis at the current angle".into(), HingeBinding::GravityTorque));
        v.push(out(VR_LOAD_TORQUE, format!("{frame}.load_torque"), "N.m", format!("Torque about the axis of the current {frame}.force / {frame}.moment inputs (what the next step applies)"), HingeBinding::LoadTorque));
        for c in 0..3 {
            v.push(out(VR_PORT_BASE + c as u32, format!("{frame}.position.{}", AXES[c]), "m",
                format!("Position {} of the frame origin: the hinge point ({}, {}, {}) m, constant (its derivative is 0)", AXES[c], o.x, o.y, o.z), HingeBinding::Position(c)));
        }
        for c in 0..3 {
            v.push(out(VR_PORT_BASE + 3 + c as u32, format!("{frame}.rotation.{}", AXES[c]), "rad",
                format!("Rotation vector {} of the body about the frame origin, world axes: q * axis", AXES[c]), HingeBinding::Rotation(c)));
        }
        for c in 0..3 {
            v.push(HingeVariable {
                name: format!("{frame}.force.{}", AXES[c]),
                value_reference: VR_PORT_BASE + 6 + c as u32,
                ty: VarType::Real,
                causality: Causality::Input,
                variability: Variability::Continuous,
                initial: None,
                start: Some(Value::Real(0.0)),
                unit: Some("N"),
                min: None,
                max: None,
                description: format!("Force {} that the tissue exerts on the body (world axes), held over the next step; only its moment matters on the hinge", AXES[c]),
                binding: HingeBinding::Force(c),
            });
        }
        for c in 0..3 {
            v.push(HingeVariable {
                name: format!("{frame}.moment.{}", AXES[c]),
                value_reference: VR_PORT_BASE + 9 + c as u32,
                ty: VarType::Real,
                causality: Causality::Input,
                variability: Variability::Continuous,
                initial: None,
                start: Some(Value::Real(0.0)),
                unit: Some("N.m"),
                min: None,
                max: None,
                description: format!("Moment {} of the tissue's action on the body about {frame}.position (the hinge point), world axes, held over the next step", AXES[c]),
                binding: HingeBinding::Moment(c),
            });
        }
        for c in 0..3 {
            v.push(out(VR_PORT_BASE + 12 + c as u32, format!("{frame}.rotation_rate.{}", AXES[c]), "rad/s",
                format!("Time derivative {} of {frame}.rotation: dq/dt * axis (for the input derivatives of a tissue's frame)", AXES[c]), HingeBinding::RotationRate(c)));
        }
        let mut by_vr = HashMap::new();
        for (k, x) in v.iter().enumerate() {
            if by_vr.insert(x.value_reference, k).is_some() {
                return Err(format!("value reference {} is used twice", x.value_reference));
            }
        }
        Ok(HingeTable { variables: v, by_vr })
    }

    pub fn get(&self, vr: u32) -> Option<&HingeVariable> {
        self.by_vr.get(&vr).map(|&k| &self.variables[k])
    }

    pub fn by_name(&self, name: &str) -> Option<&HingeVariable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

/// A hinge FMU: configuration, hinge, variable table, GUID.
pub struct HingeDefinition {
    pub config: HingeConfig,
    pub hinge: Arc<Hinge>,
    pub variables: HingeTable,
    pub guid: String,
}

impl HingeDefinition {
    pub fn from_json(config: HingeConfig, text: &str) -> Result<HingeDefinition, String> {
        config.validate()?;
        let hinge = Hinge::from_json(text)?;
        let variables = HingeTable::new(&config.name, &hinge)?;
        let key = format!(
            "hydrostat-fmu|hinge layout {HINGE_LAYOUT_VERSION}|{}|{:016x}",
            config.name, hinge.hash
        );
        let a = fnv1a(key.as_bytes());
        let b = fnv1a(format!("{key}|second half").as_bytes());
        let hex = format!("{a:016x}{b:016x}");
        let guid = format!(
            "{{{}-{}-{}-{}-{}}}",
            &hex[0..8],
            &hex[8..12],
            &hex[12..16],
            &hex[16..20],
            &hex[20..32]
        );
        Ok(HingeDefinition {
            config,
            hinge: Arc::new(hinge),
            variables,
            guid,
        })
    }

    /// Reads `fmu.json` and the hinge file from a resources folder.
    pub fn load(dir: &std::path::Path) -> Result<HingeDefinition, String> {
        let path = dir.join(super::config::CONFIG_FILE);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let config = HingeConfig::from_json(&text)
            .map_err(|e| format!("{} is not a valid hinge FMU configuration: {e}", path.display()))?;
        let model_path = dir.join(&config.model);
        let model = std::fs::read_to_string(&model_path)
            .map_err(|e| format!("cannot read the hinge file {}: {e}", model_path.display()))?;
        HingeDefinition::from_json(config, &model)
            .map_err(|e| format!("hinge file {}: {e}", model_path.display()))
    }

    /// The FMU's `modelDescription.xml`.
    pub fn model_description(&self) -> String {
        let h = &self.hinge;
        let description = format!(
            "Rigid body {:?} on a hinge (mass {} kg, hinge inertia J = {:.6e} kg m^2, axis ({}, {}, {}) through ({}, {}, {}) m) with gravity and a PD opening drive; inputs: the tissue's force and moment on it, outputs: its pose. RK4, internal step <= 1 ms.",
            h.name,
            h.mass,
            h.inertia_about_axis(),
            h.axis.x,
            h.axis.y,
            h.axis.z,
            h.point.x,
            h.point.y,
            h.point.z
        );
        let vars: Vec<VariableXml> = self
            .variables
            .variables
            .iter()
            .map(|v| VariableXml {
                name: &v.name,
                value_reference: v.value_reference,
                ty: v.ty,
                causality: v.causality,
                variability: v.variability,
                initial: v.initial,
                start: v.start,
                unit: v.unit,
                min: v.min,
                max: v.max,
                description: &v.description,
                // the outputs start from the rest state q = q' = 0; the
                // torques and q_ref depend on the drive parameters and
                // load_torque on the inputs: listed as "all" is not
                // possible, so the exact dependencies are given
                initial_dependencies: match v.binding {
                    HingeBinding::AngleRef => (2..=4).collect(),
                    HingeBinding::DriveTorque => (2..=7).collect(),
                    HingeBinding::LoadTorque => self.input_indices(),
                    _ => Vec::new(),
                },
            })
            .collect();
        write_model_description(
            &Identity {
                name: &self.config.name,
                guid: &self.guid,
                description: &description,
                can_interpolate_inputs: false,
            },
            &HINGE_UNITS,
            &vars,
        )
    }

    fn input_indices(&self) -> Vec<usize> {
        self.variables
            .variables
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Input)
            .map(|(k, _)| k + 1)
            .collect()
    }
}

/// A saved FMU state of a hinge instance.
#[derive(Clone, Debug, PartialEq)]
pub struct HingeSavedState {
    pub model_hash: u64,
    pub machine: MachineState,
    pub settings: HingeSettings,
    pub state: HingeState,
    pub steps: u64,
    pub force: [f64; 3],
    pub moment: [f64; 3],
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub last_successful_time: f64,
}

const PAYLOAD: usize = 4 + 4 + 8 * HingeParam::ALL.len() + 3 * 8 + 8 + 6 * 8 + 3 * 8 + 1;

impl HingeSavedState {
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(PAYLOAD);
        p.extend_from_slice(&self.machine.code().to_le_bytes());
        p.extend_from_slice(&0u32.to_le_bytes());
        self.settings.to_bytes(&mut p);
        for x in [self.state.t, self.state.q, self.state.qd] {
            p.extend_from_slice(&x.to_le_bytes());
        }
        p.extend_from_slice(&self.steps.to_le_bytes());
        for x in self.force.iter().chain(&self.moment) {
            p.extend_from_slice(&x.to_le_bytes());
        }
        for x in [
            self.start_time,
            self.stop_time.unwrap_or(f64::NAN),
            self.last_successful_time,
        ] {
            p.extend_from_slice(&x.to_le_bytes());
        }
        p.push(self.stop_time.is_some() as u8);
        debug_assert_eq!(p.len(), PAYLOAD);
        let mut out = Vec::with_capacity(HEADER + p.len());
        out.extend_from_slice(HINGE_MAGIC);
        out.extend_from_slice(&HINGE_FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&self.model_hash.to_le_bytes());
        out.extend_from_slice(&(p.len() as u64).to_le_bytes());
        let mut all = out.clone();
        all.extend_from_slice(&p);
        out.extend_from_slice(&fnv1a(&all).to_le_bytes());
        out.extend_from_slice(&p);
        out
    }

    /// Parses serialised bytes, refusing another model, another version,
    /// corrupted or truncated bytes and invalid values.
    pub fn from_bytes(bytes: &[u8], model_hash: u64, defaults: &HingeSettings) -> Result<HingeSavedState, String> {
        if bytes.len() < HEADER {
            return Err(format!(
                "{} bytes are too short for a saved FMU state (the header alone is {HEADER})",
                bytes.len()
            ));
        }
        if &bytes[0..8] != HINGE_MAGIC {
            return Err("the bytes are not a saved state of this (hinge) FMU (wrong magic)".into());
        }
        let u32_at = |k: usize| u32::from_le_bytes(bytes[k..k + 4].try_into().expect("4 bytes"));
        let u64_at = |k: usize| u64::from_le_bytes(bytes[k..k + 8].try_into().expect("8 bytes"));
        let version = u32_at(8);
        if version != HINGE_FORMAT_VERSION {
            return Err(format!(
                "saved state format version {version} is not supported (this FMU reads version {HINGE_FORMAT_VERSION})"
            ));
        }
        let len = u64_at(24);
        if len != (bytes.len() - HEADER) as u64 || len != PAYLOAD as u64 {
            return Err(format!(
                "saved state is truncated or corrupted: {} payload bytes (header: {len}, expected {PAYLOAD})",
                bytes.len() - HEADER
            ));
        }
        let mut all = bytes[..32].to_vec();
        all.extend_from_slice(&bytes[HEADER..]);
        if fnv1a(&all) != u64_at(32) {
            return Err("saved state is corrupted (checksum mismatch)".into());
        }
        let hash = u64_at(16);
        if hash != model_hash {
            return Err(format!(
                "saved state belongs to another model (model hash {hash:016x}, this FMU's model is {model_hash:016x})"
            ));
        }
        let p = &bytes[HEADER..];
        let mut pos = 0;
        let mut take = |n: usize| {
            let b = &p[pos..pos + n];
            pos += n;
            b
        };
        let code = u32::from_le_bytes(take(4).try_into().expect("4"));
        let machine = MachineState::from_code(code).ok_or(format!("saved state is invalid: unknown state-machine code {code}"))?;
        take(4);
        let f = |b: &[u8]| f64::from_le_bytes(b.try_into().expect("8"));
        let mut settings = *defaults;
        for param in HingeParam::ALL {
            let bits = u64::from_le_bytes(take(8).try_into().expect("8"));
            let v = match param {
                HingeParam::DriveOn => Value::Boolean(bits != 0),
                _ => Value::Real(f64::from_bits(bits)),
            };
            settings
                .set(param, v, &format!("{param:?}"))
                .map_err(|e| format!("saved state is invalid: {e}"))?;
        }
        let state = HingeState {
            t: f(take(8)),
            q: f(take(8)),
            qd: f(take(8)),
        };
        let steps = u64::from_le_bytes(take(8).try_into().expect("8"));
        let mut w = [0.0; 6];
        for x in &mut w {
            *x = f(take(8));
        }
        let (start_time, stop, last_successful_time) = (f(take(8)), f(take(8)), f(take(8)));
        let stop_defined = take(1)[0] != 0;
        if ![state.t, state.q, state.qd, start_time, last_successful_time].iter().chain(&w).all(|x| x.is_finite()) {
            return Err("saved state is invalid: non-finite values".into());
        }
        Ok(HingeSavedState {
            model_hash,
            machine,
            settings,
            state,
            steps,
            force: [w[0], w[1], w[2]],
            moment: [w[3], w[4], w[5]],
            start_time,
            stop_time: stop_defined.then_some(stop),
            last_successful_time,
        })
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= TIME_TOLERANCE * 1f64.max(a.abs()).max(b.abs())
}

/// One hinge FMU instance.
pub struct HingeInstance {
    pub name: String,
    pub def: Arc<HingeDefinition>,
    logger: Logger,
    machine: MachineState,
    sim: HingeSim,
    settings: HingeSettings,
    defaults: HingeSettings,
    force: Vector3<f64>,
    moment: Vector3<f64>,
    start_time: f64,
    stop_time: Option<f64>,
    last_successful_time: f64,
}

impl HingeInstance {
    /// `fmi2Instantiate` of a hinge FMU: loads the resources, checks the GUID.
    pub fn instantiate(
        name: &str,
        guid: &str,
        resource_location: &str,
        sink: Option<Box<dyn LogSink>>,
        logging_on: bool,
    ) -> Result<HingeInstance, (String, Logger)> {
        let logger = Logger::new(sink, logging_on);
        let result = (|| {
            let dir = resources::resource_dir(resource_location)?;
            let def = HingeDefinition::load(&dir)?;
            if def.guid != guid {
                return Err(format!(
                    "the GUID {guid:?} does not match this FMU's {:?} (hinge {:?} in {}): the modelDescription.xml and the resources do not belong together",
                    def.guid,
                    def.config.name,
                    dir.display()
                ));
            }
            Ok((def, dir))
        })();
        match result {
            Ok((def, dir)) => {
                let inst = HingeInstance::new(name, Arc::new(def), logger);
                inst.event(&format!(
                    "instantiated hinge FMU {:?}: body {:?}, J = {:.6e} kg m^2, {} variables; resources in {}",
                    inst.def.config.name,
                    inst.def.hinge.name,
                    inst.sim.j,
                    inst.def.variables.variables.len(),
                    dir.display()
                ));
                Ok(inst)
            }
            Err(e) => Err((format!("fmi2Instantiate: {e}"), logger)),
        }
    }

    /// An instance of a loaded definition (no GUID check).
    pub fn new(name: &str, def: Arc<HingeDefinition>, logger: Logger) -> HingeInstance {
        let defaults = HingeSettings::defaults(&def.hinge);
        let sim = HingeSim::new((*def.hinge).clone());
        let mut inst = HingeInstance {
            name: name.into(),
            def,
            logger,
            machine: MachineState::Instantiated,
            sim,
            settings: defaults,
            defaults,
            force: Vector3::zeros(),
            moment: Vector3::zeros(),
            start_time: 0.0,
            stop_time: None,
            last_successful_time: 0.0,
        };
        inst.apply_settings();
        inst
    }

    pub fn simulation(&self) -> &HingeSim {
        &self.sim
    }

    fn apply_settings(&mut self) {
        self.sim.h = self.settings.h;
        self.sim.drive = self.settings.drive_on.then_some(self.settings.drive);
    }

    fn event(&self, message: &str) {
        self.logger.log(Status::Ok, Category::Events, message);
    }

    fn variable(&self, vr: u32, ty: VarType) -> FmiResult<&HingeVariable> {
        let v = self.def.variables.get(vr).ok_or_else(|| {
            FmiError::rejected(format!(
                "unknown value reference {vr} (this FMU has no variable with it)"
            ))
        })?;
        if v.ty != ty {
            return Err(FmiError::rejected(format!(
                "value reference {vr} is {} ({}), not a {} variable",
                v.name,
                v.ty.name(),
                ty.name()
            )));
        }
        Ok(v)
    }

    /// τ_ext of the current inputs: the moment is about `<f>.position`,
    /// which is the hinge point.
    fn load_torque(&self) -> f64 {
        let h = &self.def.hinge;
        h.axis_moment(self.force, self.moment, h.point)
    }

    fn value(&self, b: HingeBinding) -> Value {
        let h = &self.def.hinge;
        let s = self.sim.state;
        Value::Real(match b {
            HingeBinding::Param(p) => return self.settings.get(p),
            HingeBinding::Angle => s.q,
            HingeBinding::AngularVelocity => s.qd,
            HingeBinding::AngleRef => self.settings.drive.reference(s.t).0,
            HingeBinding::DriveTorque => h.drive_torque(self.sim.drive.as_ref(), s.t, s.q, s.qd),
            HingeBinding::GravityTorque => h.gravity_torque(s.q),
            HingeBinding::LoadTorque => self.load_torque(),
            HingeBinding::Position(c) => h.point[c],
            HingeBinding::Rotation(c) => s.q * h.axis[c],
            HingeBinding::RotationRate(c) => s.qd * h.axis[c],
            HingeBinding::Force(c) => self.force[c],
            HingeBinding::Moment(c) => self.moment[c],
        })
    }

    fn get_values(&self, vrs: &[u32], ty: VarType) -> FmiResult<Vec<Value>> {
        vrs.iter()
            .map(|&vr| Ok(self.value(self.variable(vr, ty)?.binding)))
            .collect()
    }

    fn set_values(&mut self, vrs: &[u32], values: Vec<Value>) -> FmiResult<Status> {
        // validate everything first: a refused call changes nothing
        let mut settings = self.settings;
        let mut force = self.force;
        let mut moment = self.moment;
        for (&vr, &val) in vrs.iter().zip(&values) {
            let v = self.variable(vr, val.ty())?;
            if let Value::Real(x) = val {
                if !x.is_finite() {
                    return Err(FmiError::rejected(format!(
                        "{} = {x} is not finite: the value was not set",
                        v.name
                    )));
                }
            }
            match (v.binding, val) {
                (HingeBinding::Param(p), val) => settings
                    .set(p, val, &v.name)
                    .map_err(FmiError::rejected)?,
                (HingeBinding::Force(c), Value::Real(x)) => force[c] = x,
                (HingeBinding::Moment(c), Value::Real(x)) => moment[c] = x,
                _ => {
                    return Err(FmiError::rejected(format!(
                        "{} is an output: outputs cannot be set",
                        v.name
                    )))
                }
            }
        }
        self.settings = settings;
        self.force = force;
        self.moment = moment;
        self.apply_settings();
        Ok(Status::Ok)
    }

    fn fresh(&mut self) {
        self.sim = HingeSim::new((*self.def.hinge).clone());
        self.settings = self.defaults;
        self.apply_settings();
        self.force = Vector3::zeros();
        self.moment = Vector3::zeros();
        self.start_time = 0.0;
        self.stop_time = None;
        self.last_successful_time = 0.0;
    }
}

impl Component for HingeInstance {
    fn machine_state(&self) -> MachineState {
        self.machine
    }

    fn call(&mut self, f: Function, body: Body<'_>) -> Status {
        if let Err(m) = f.check(self.machine) {
            self.logger.status(Status::Error, &m);
            return Status::Error;
        }
        match body(self) {
            Ok(s) => s,
            Err(e) => {
                self.logger
                    .status(e.status, &format!("{}: {}", f.name(), e.message));
                if let Some(next) = e.next {
                    self.machine = next;
                }
                e.status
            }
        }
    }

    fn on_panic(&mut self, f: Function, message: &str) {
        self.machine = MachineState::Error;
        self.logger.status(
            Status::Error,
            &format!(
                "{}: internal error (panic: {message}); the instance is in the error state: call fmi2Reset or restore a saved FMU state",
                f.name()
            ),
        );
    }

    fn log_error(&self, message: &str) {
        self.logger.status(Status::Error, message);
    }

    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> FmiResult<Status> {
        let unknown = self.logger.set_debug_logging(on, categories);
        if unknown.is_empty() {
            return Ok(Status::Ok);
        }
        self.logger.status(
            Status::Warning,
            &format!(
                "fmi2SetDebugLogging: unknown log categories ignored: {}",
                unknown.join(", ")
            ),
        );
        Ok(Status::Warning)
    }

    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> FmiResult<Status> {
        if !start.is_finite() {
            return Err(FmiError::rejected(format!("startTime {start} is not finite")));
        }
        if let Some(s) = stop {
            if !(s.is_finite() && s >= start) {
                return Err(FmiError::rejected(format!(
                    "stopTime {s} is not finite or before startTime {start}"
                )));
            }
        }
        self.start_time = start;
        self.stop_time = stop;
        self.sim.state.t = start;
        self.last_successful_time = start;
        Ok(Status::Ok)
    }

    fn enter_initialization_mode(&mut self) -> FmiResult<Status> {
        self.machine = MachineState::InitializationMode;
        self.event("entered initialization mode");
        Ok(Status::Ok)
    }

    fn exit_initialization_mode(&mut self) -> FmiResult<Status> {
        self.machine = MachineState::StepComplete;
        self.last_successful_time = self.sim.state.t;
        self.event(&format!(
            "exited initialization mode at t = {} s: drive {}, h = {} s",
            self.sim.state.t,
            if self.settings.drive_on { "on" } else { "off" },
            self.settings.h
        ));
        Ok(Status::Ok)
    }

    fn terminate(&mut self) -> FmiResult<Status> {
        self.machine = MachineState::Terminated;
        self.event(&format!(
            "terminated at t = {} s after {} internal steps",
            self.sim.state.t, self.sim.steps
        ));
        Ok(Status::Ok)
    }

    fn reset(&mut self) -> FmiResult<Status> {
        self.fresh();
        self.machine = MachineState::Instantiated;
        self.event("reset: back to the instantiated state with the start values");
        Ok(Status::Ok)
    }

    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> FmiResult<Status> {
        for (o, v) in out.iter_mut().zip(self.get_values(vrs, VarType::Real)?) {
            if let Value::Real(x) = v {
                *o = x;
            }
        }
        Ok(Status::Ok)
    }

    fn get_integer(&mut self, vrs: &[u32], _out: &mut [i32]) -> FmiResult<Status> {
        self.get_values(vrs, VarType::Integer).map(|_| Status::Ok)
    }

    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> FmiResult<Status> {
        for (o, v) in out.iter_mut().zip(self.get_values(vrs, VarType::Boolean)?) {
            if let Value::Boolean(x) = v {
                *o = x;
            }
        }
        Ok(Status::Ok)
    }

    fn no_strings(&mut self, vrs: &[u32]) -> FmiResult<Status> {
        match vrs.first() {
            None => Ok(Status::Ok),
            Some(&vr) => Err(FmiError::rejected(match self.def.variables.get(vr) {
                None => format!("unknown value reference {vr} (this FMU has no String variables)"),
                Some(v) => format!(
                    "value reference {vr} is {} ({}); this FMU has no String variables",
                    v.name,
                    v.ty.name()
                ),
            })),
        }
    }

    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmiResult<Status> {
        self.set_values(vrs, values.iter().map(|&x| Value::Real(x)).collect())
    }

    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> FmiResult<Status> {
        self.set_values(vrs, values.iter().map(|&x| Value::Integer(x)).collect())
    }

    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> FmiResult<Status> {
        self.set_values(vrs, values.iter().map(|&x| Value::Boolean(x)).collect())
    }

    fn set_real_input_derivatives(&mut self, vrs: &[u32], _o: &[i32], _v: &[f64]) -> FmiResult<Status> {
        if vrs.is_empty() {
            return Ok(Status::Ok);
        }
        Err(FmiError::rejected(
            "this FMU does not interpolate inputs (canInterpolateInputs = false): the load is held over each step",
        ))
    }

    fn do_step(&mut self, t: f64, step: f64) -> FmiResult<Status> {
        if !(t.is_finite() && step.is_finite() && step > 0.0) {
            return Err(FmiError::rejected(format!(
                "currentCommunicationPoint = {t} s and communicationStepSize = {step} s: both must be finite and the step positive"
            )));
        }
        let now = self.sim.state.t;
        if !close(t, now) {
            return Err(FmiError::rejected(format!(
                "currentCommunicationPoint {t} s is not the FMU's time {now} s (a master that wants to go back restores a saved FMU state)"
            )));
        }
        if let Some(stop) = self.stop_time {
            if !(t + step <= stop || close(t + step, stop)) {
                return Err(FmiError::rejected(format!(
                    "the step to {} s goes beyond the stopTime {stop} s",
                    t + step
                )));
            }
        }
        let before = self.sim.clone();
        self.sim.state.t = t;
        let tau = self.load_torque();
        match self.sim.advance(step, tau) {
            Ok(()) => {
                self.last_successful_time = self.sim.state.t;
                self.logger.log(
                    Status::Ok,
                    Category::Step,
                    &format!(
                        "t = {t} -> {} s: {} internal steps, q = {:.6e} rad, q' = {:.6e} rad/s, load torque {:.6e} N.m",
                        self.sim.state.t,
                        self.sim.steps - before.steps,
                        self.sim.state.q,
                        self.sim.state.qd,
                        tau
                    ),
                );
                Ok(Status::Ok)
            }
            Err(e) => {
                self.sim = before;
                Err(FmiError {
                    status: Status::Discard,
                    message: format!(
                        "the step from {t} s to {} s was not completed ({e}); the outputs show the state at t = {t} s (fmi2LastSuccessfulTime); restore a saved FMU state or call fmi2Reset",
                        t + step
                    ),
                    next: Some(MachineState::StepFailed),
                })
            }
        }
    }

    fn get_status(&mut self, kind: StatusKind) -> FmiResult<Status> {
        Err(FmiError::discard(format!(
            "{} is not available: this FMU steps synchronously (fmi2GetStatus)",
            kind.name()
        )))
    }

    fn get_real_status(&mut self, kind: StatusKind) -> FmiResult<f64> {
        match kind {
            StatusKind::LastSuccessfulTime => Ok(self.last_successful_time),
            k => Err(FmiError::discard(format!("{} is not a Real status", k.name()))),
        }
    }

    fn get_boolean_status(&mut self, kind: StatusKind) -> FmiResult<bool> {
        match kind {
            StatusKind::Terminated => Ok(false),
            k => Err(FmiError::discard(format!("{} is not a Boolean status", k.name()))),
        }
    }

    fn save(&self) -> ComponentState {
        ComponentState::Hinge(HingeSavedState {
            model_hash: self.def.hinge.hash,
            machine: self.machine,
            settings: self.settings,
            state: self.sim.state,
            steps: self.sim.steps,
            force: self.force.into(),
            moment: self.moment.into(),
            start_time: self.start_time,
            stop_time: self.stop_time,
            last_successful_time: self.last_successful_time,
        })
    }

    fn restore(&mut self, s: &ComponentState) -> FmiResult<Status> {
        let s = match s {
            ComponentState::Hinge(s) if s.model_hash == self.def.hinge.hash => s,
            _ => return Err(FmiError::rejected("the FMU state belongs to another model")),
        };
        self.settings = s.settings;
        self.apply_settings();
        self.sim.state = s.state;
        self.sim.steps = s.steps;
        self.force = s.force.into();
        self.moment = s.moment.into();
        self.start_time = s.start_time;
        self.stop_time = s.stop_time;
        self.last_successful_time = s.last_successful_time;
        self.machine = s.machine;
        self.event(&format!(
            "FMU state restored: t = {} s, state {}",
            self.sim.state.t,
            self.machine.name()
        ));
        Ok(Status::Ok)
    }

    fn deserialize(&self, bytes: &[u8]) -> FmiResult<ComponentState> {
        HingeSavedState::from_bytes(bytes, self.def.hinge.hash, &self.defaults)
            .map(ComponentState::Hinge)
            .map_err(FmiError::rejected)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn def() -> Arc<HingeDefinition> {
        let config = HingeConfig {
            kind: super::super::config::Kind::Hinge,
            name: "jaw".into(),
            model: "model.json".into(),
        };
        Arc::new(HingeDefinition::from_json(config, include_str!("../../models/jaw/jaw.json")).unwrap())
    }

    fn ready() -> HingeInstance {
        let mut i = HingeInstance::new("j", def(), Logger::new(None, false));
        assert_eq!(i.call(Function::SetupExperiment, &mut |c| c.setup_experiment(0.0, None)), Status::Ok);
        assert_eq!(i.call(Function::EnterInitializationMode, &mut |c| c.enter_initialization_mode()), Status::Ok);
        assert_eq!(i.call(Function::ExitInitializationMode, &mut |c| c.exit_initialization_mode()), Status::Ok);
        i
    }

    #[test]
    fn names_and_references_follow_the_tongue_ports() {
        let d = def();
        let t = &d.variables;
        for (name, vr) in [("jaw.position.x", 5_000_000), ("jaw.rotation.y", 5_000_004), ("jaw.force.z", 5_000_008), ("jaw.moment.x", 5_000_009)] {
            assert_eq!(t.by_name(name).unwrap().value_reference, vr, "{name}");
        }
        assert_eq!(t.by_name("jaw.force.x").unwrap().causality, Causality::Input);
        assert_eq!(t.by_name("jaw.rotation.x").unwrap().causality, Causality::Output);
        assert_eq!(t.by_name("drive.kp").unwrap().start, Some(Value::Real(0.8)));
    }

    #[test]
    fn steps_outputs_and_saved_states() {
        let mut i = ready();
        let my = 5_000_010;
        // a closing tongue moment about the hinge: q lags q_ref
        assert_eq!(i.call(Function::SetReal, &mut |c| c.set_real(&[my], &[0.01])), Status::Ok);
        let mut t = 0.0;
        for _ in 0..30 {
            assert_eq!(i.call(Function::DoStep, &mut |c| c.do_step(t, 0.01)), Status::Ok);
            t += 0.01;
        }
        let saved = i.save();
        let t_saved = t;
        let bytes = saved.to_bytes();
        let mut out = [0.0; 4];
        i.call(Function::GetReal, &mut |c| c.get_real(&[VR_ANGLE, VR_ANGLE_REF, 5_000_004, VR_LOAD_TORQUE], &mut out));
        // a = (0, -1, 0): the moment +0.01 about y is -0.01 about the axis
        assert!((out[3] + 0.01).abs() < 1e-15);
        assert!(out[0] < out[1], "lags the reference: {out:?}");
        assert_eq!(out[2], -out[0]);
        for _ in 0..5 {
            i.call(Function::DoStep, &mut |c| c.do_step(t, 0.01));
            t += 0.01;
        }
        let mut end = [0.0];
        i.call(Function::GetReal, &mut |c| c.get_real(&[VR_ANGLE], &mut end));
        // deserialise into a fresh instance and continue identically
        let mut j = ready();
        let s = j.deserialize(&bytes).unwrap();
        assert_eq!(s, saved);
        assert_eq!(j.call(Function::SetFmuState, &mut |c| c.restore(&s)), Status::Ok);
        let mut tj = t_saved;
        for _ in 0..5 {
            j.call(Function::DoStep, &mut |c| c.do_step(tj, 0.01));
            tj += 0.01;
        }
        let mut end_j = [0.0];
        j.call(Function::GetReal, &mut |c| c.get_real(&[VR_ANGLE], &mut end_j));
        assert_eq!(end, end_j);
        // corrupted, truncated and foreign bytes are refused
        let mut bad = bytes.clone();
        bad[HEADER + 20] ^= 1;
        assert!(j.deserialize(&bad).unwrap_err().message.contains("checksum"));
        assert!(j.deserialize(&bytes[..bytes.len() - 1]).is_err());
        assert!(j.deserialize(b"HSTATFMU and more bytes than the header has....").is_err());
    }

    #[test]
    fn refused_calls_change_nothing() {
        let mut i = ready();
        let before = i.save();
        // NaN input, output set, bad h, time mismatch, wrong type
        assert_eq!(i.call(Function::SetReal, &mut |c| c.set_real(&[5_000_006, 5_000_007], &[1.0, f64::NAN])), Status::Error);
        assert_eq!(i.call(Function::SetReal, &mut |c| c.set_real(&[VR_ANGLE], &[1.0])), Status::Error);
        assert_eq!(i.call(Function::SetReal, &mut |c| c.set_real(&[1], &[0.01])), Status::Error);
        assert_eq!(i.call(Function::SetReal, &mut |c| c.set_real(&[5], &[0.0])), Status::Error);
        assert_eq!(i.call(Function::SetReal, &mut |c| c.set_real(&[2], &[1.0])), Status::Error);
        assert_eq!(i.call(Function::DoStep, &mut |c| c.do_step(0.5, 0.01)), Status::Error);
        assert_eq!(i.save(), before);
        assert_eq!(i.machine_state(), MachineState::StepComplete);
        // the drive switched off: free swing opens the jaw faster than the drive
        assert_eq!(i.call(Function::SetBoolean, &mut |c| c.set_boolean(&[2], &[false])), Status::Ok);
        assert_eq!(i.call(Function::DoStep, &mut |c| c.do_step(0.0, 0.05)), Status::Ok);
        let mut q = [0.0];
        i.call(Function::GetReal, &mut |c| c.get_real(&[VR_ANGLE], &mut q));
        assert!(q[0] > 0.01, "{q:?}");
    }
}
