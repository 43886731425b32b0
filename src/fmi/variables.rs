//! The variable table: the single source of truth for the FMU's variables.
//! `modelDescription.xml` is generated from it and the instance resolves
//! every value reference through it.
//!
//! Value references are laid out by kind, so that they are stable across
//! models and readable in logs (i is the 1-based target point, c = 0, 1, 2
//! for x, y, z, j the 0-based exciter index):
//!
//! | value references | variables | causality | type |
//! |---|---|---|---|
//! | 1 … 99 | parameters (`mode`, `h`, `w_motion`, …) | parameter | Real, Integer, Boolean |
//! | 100 | `tracking_error` (m) | output | Real |
//! | 101 | `qp_status` | output | Integer |
//! | 1 000 000 + 3(i − 1) + c | `target[i].x|y|z` (m) | input | Real |
//! | 2 000 000 + 3(i − 1) + c | `marker[i].x|y|z` (m) | output | Real |
//! | 3 000 000 + j | `excitation.<exciter>` | input | Real |
//! | 4 000 000 + j | `activation.<exciter>` | output | Real |
//! | 5 000 000 + 16 f + k | `<frame>.position|rotation|force|moment.x|y|z` | input (pose), output (wrench) | Real |
//!
//! The frame ports (pose in, wrench out) are documented in [`super::ports`].
//!
//! Exciter names become structured-name components: a name made of
//! identifiers separated by dots stays as it is (`long_sa`); a numeric
//! component written without leading zeros becomes a 1-based array index
//! of the component before it (the per-fibre exciter `long_rp.3` is
//! `activation.long_rp[4]`); any other component is quoted (`'…'`, with
//! `'`, `"` and `\` escaped). Which names a model may give its exciters:
//! [`crate::model::names`]. The description always gives the exciter's
//! own name.
//!
//! Semantics: the target inputs are the positions the target points should
//! have at the current communication point. With input derivatives
//! (`fmi2SetRealInputDerivatives`, order 1, m/s) the controller uses them as
//! the target velocity and extrapolates the target linearly within the
//! step; an input set without a derivative is held over the step. The
//! excitation inputs are used in forward mode only (clamped to [0, 1]).
//! With `target_frame` = f > 0 the targets are coordinates in the rest
//! coordinates of the model's f-th frame (they ride on it); markers are
//! always world coordinates.
//! `tracking_error` is the RMS over the target points of |marker − target|
//! at the end of the last internal step (before the first step: against the
//! current inputs); `qp_status` is 0 optimal, 1 iteration limit, 2
//! numerical failure, −1 forward mode or no step yet.

#![forbid(unsafe_code)]

use super::session::{FmiError, FmiResult};
pub use super::settings::{Param, ParamInfo, Settings};
use super::types::Status;
use crate::inverse::Controller;
use crate::model::Model;
use std::collections::HashMap;

pub const VR_TRACKING_ERROR: u32 = 100;
pub const VR_QP_STATUS: u32 = 101;
pub const VR_TARGET_BASE: u32 = 1_000_000;
pub const VR_MARKER_BASE: u32 = 2_000_000;
pub const VR_EXCITATION_BASE: u32 = 3_000_000;
pub const VR_ACTIVATION_BASE: u32 = 4_000_000;
/// Largest number of target points or exciters the layout has room for.
pub const VR_BLOCK: u32 = 1_000_000;

/// Units used by the variables (each is declared in `<UnitDefinitions>`),
/// with their SI base-unit exponents (kg, m, s).
pub const UNITS: [(&str, [i32; 3]); 6] = [
    ("m", [0, 1, 0]),
    ("s", [0, 0, 1]),
    ("1/s", [0, 0, -1]),
    ("rad", [0, 0, 0]),
    ("N", [1, 1, -2]),
    ("N.m", [1, 2, -2]),
];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
}

impl VarType {
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

impl Causality {
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

impl Variability {
    pub fn name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Calculated,
}

impl Initial {
    pub fn name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Calculated => "calculated",
        }
    }
}

/// A value of one of the FMU's types.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

impl Value {
    pub fn ty(self) -> VarType {
        match self {
            Value::Real(_) => VarType::Real,
            Value::Integer(_) => VarType::Integer,
            Value::Boolean(_) => VarType::Boolean,
        }
    }

    /// The text of a `start`, `min` or `max` attribute (shortest text that
    /// reads back to the same f64).
    pub fn xml(self) -> String {
        match self {
            Value::Real(v) => format!("{v:?}"),
            Value::Integer(v) => v.to_string(),
            Value::Boolean(v) => v.to_string(),
        }
    }

    /// The value's 64 bits (as FMU states store it).
    pub fn to_bits(self) -> u64 {
        match self {
            Value::Real(v) => v.to_bits(),
            Value::Integer(v) => v as i64 as u64,
            Value::Boolean(v) => v as u64,
        }
    }

    pub fn from_bits(ty: VarType, bits: u64) -> Value {
        match ty {
            VarType::Real => Value::Real(f64::from_bits(bits)),
            VarType::Integer => Value::Integer(bits as i64 as i32),
            VarType::Boolean => Value::Boolean(bits != 0),
        }
    }
}

/// What a variable stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Binding {
    Param(Param),
    /// point index (0-based), axis 0..3
    Target {
        point: usize,
        axis: usize,
    },
    Excitation(usize),
    Activation(usize),
    Marker {
        point: usize,
        axis: usize,
    },
    TrackingError,
    QpStatus,
    /// frame index, k = 0..3 position, 3..6 rotation vector
    FramePose {
        frame: usize,
        k: usize,
    },
    /// frame index, k = 0..3 force, 3..6 moment
    FrameWrench {
        frame: usize,
        k: usize,
    },
}

/// One scalar variable; `B` is what it stands for in its model (the
/// tissue's [`Binding`], the hinge's `HingeBinding`).
#[derive(Clone, Debug, PartialEq)]
pub struct Variable<B = Binding> {
    pub name: String,
    pub value_reference: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    /// `None` for inputs (the attribute is not allowed there).
    pub initial: Option<Initial>,
    pub start: Option<Value>,
    pub unit: Option<&'static str>,
    pub min: Option<Value>,
    pub max: Option<Value>,
    pub description: String,
    pub binding: B,
}

impl<B> Variable<B> {
    /// A continuous Real variable without bounds: an input when it has a
    /// start value, else a calculated output (the frame ports of both FMU
    /// kinds).
    pub fn continuous_real(
        name: String,
        value_reference: u32,
        unit: &'static str,
        input_start: Option<f64>,
        description: String,
        binding: B,
    ) -> Variable<B> {
        let input = input_start.is_some();
        Variable {
            name,
            value_reference,
            ty: VarType::Real,
            causality: if input {
                Causality::Input
            } else {
                Causality::Output
            },
            variability: Variability::Continuous,
            initial: (!input).then_some(Initial::Calculated),
            start: input_start.map(Value::Real),
            unit: Some(unit),
            min: None,
            max: None,
            description,
            binding,
        }
    }
}

/// A structured-name component for an exciter name (see the module doc).
pub fn exciter_component(name: &str) -> String {
    let quote = |s: &str| {
        let escaped = s
            .replace('\\', "\\\\")
            .replace('\'', "\\'")
            .replace('"', "\\\"");
        format!("'{escaped}'")
    };
    let mut out = String::new();
    for part in name.split('.') {
        // an index only as written canonically (`3`, not `03`, which would
        // name the same variable) and while its 1-based form fits
        let canonical =
            part == "0" || (!part.starts_with('0') && part.chars().all(|c| c.is_ascii_digit()));
        match part.parse::<u64>().ok().and_then(|k| k.checked_add(1)) {
            Some(k) if canonical && !out.is_empty() => out.push_str(&format!("[{k}]")),
            _ => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(&if crate::model::names::is_identifier(part) {
                    part.to_string()
                } else {
                    quote(part)
                });
            }
        }
    }
    if out.is_empty() {
        out = quote(name);
    }
    out
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// Variables by value reference, in `<ModelVariables>` order.
#[derive(Clone, Debug)]
pub struct Variables<B> {
    pub variables: Vec<Variable<B>>,
    by_vr: HashMap<u32, usize>,
}

impl<B> Variables<B> {
    /// Refuses a value reference used twice.
    pub fn new(variables: Vec<Variable<B>>) -> Result<Variables<B>, String> {
        let mut by_vr = HashMap::new();
        for (k, var) in variables.iter().enumerate() {
            if by_vr.insert(var.value_reference, k).is_some() {
                return Err(format!(
                    "value reference {} is used twice",
                    var.value_reference
                ));
            }
        }
        Ok(Variables { variables, by_vr })
    }

    /// The variable with this value reference.
    pub fn get(&self, vr: u32) -> Option<&Variable<B>> {
        self.by_vr.get(&vr).map(|&k| &self.variables[k])
    }

    pub fn by_name(&self, name: &str) -> Option<&Variable<B>> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The variable of a value reference given with type `ty` (an
    /// `fmi2Get…`/`fmi2Set…` call), refusing an unknown one or another type.
    pub fn typed(&self, vr: u32, ty: VarType) -> FmiResult<&Variable<B>> {
        let v = self.get(vr).ok_or_else(|| {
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

    /// `fmi2GetString`/`fmi2SetString`: there are no String variables, any
    /// value reference is refused.
    pub fn no_strings(&self, vrs: &[u32]) -> FmiResult<Status> {
        match vrs.first() {
            None => Ok(Status::Ok),
            Some(&vr) => Err(FmiError::rejected(match self.get(vr) {
                None => format!("unknown value reference {vr} (this FMU has no String variables)"),
                Some(v) => format!(
                    "value reference {vr} is {} ({}); this FMU has no String variables",
                    v.name,
                    v.ty.name()
                ),
            })),
        }
    }
}

/// The variables of one tissue FMU (the list and its counts; the list's
/// methods through `Deref`).
#[derive(Clone, Debug)]
pub struct VariableTable {
    pub list: Variables<Binding>,
    pub n_points: usize,
    pub n_exciters: usize,
}

impl std::ops::Deref for VariableTable {
    type Target = Variables<Binding>;
    fn deref(&self) -> &Variables<Binding> {
        &self.list
    }
}

impl VariableTable {
    /// The table for a model and a target set (index into `model.target_sets`).
    pub fn new(model: &Model, target_set: usize) -> Result<VariableTable, String> {
        let defaults = Settings::defaults(model);
        let rest_points = Controller::points(model, target_set, &model.rest);
        let n_points = rest_points.len();
        let n_exciters = model.n_exciters();
        if 3 * n_points as u64 >= VR_BLOCK as u64 || n_exciters as u64 >= VR_BLOCK as u64 {
            return Err(format!("{n_points} target points or {n_exciters} exciters are too many for the value reference layout"));
        }
        let set_name = &model.target_sets[target_set].name;
        let mut v = Vec::new();
        for p in Param::ALL {
            let i = p.info();
            v.push(Variable {
                name: i.name.into(),
                value_reference: i.value_reference,
                ty: i.ty,
                causality: Causality::Parameter,
                variability: i.variability,
                initial: Some(Initial::Exact),
                start: Some(defaults.get(p)),
                unit: i.unit,
                min: i.min,
                // the frame count bounds target_frame
                max: match p {
                    Param::TargetFrame => Some(Value::Integer(model.frames.len() as i32)),
                    _ => i.max,
                },
                description: i.description.into(),
                binding: Binding::Param(p),
            });
        }
        for (point, x) in rest_points.iter().enumerate() {
            for axis in 0..3 {
                v.push(Variable {
                    name: format!("target[{}].{}", point + 1, AXES[axis]),
                    value_reference: VR_TARGET_BASE + (3 * point + axis) as u32,
                    ty: VarType::Real,
                    causality: Causality::Input,
                    variability: Variability::Continuous,
                    initial: None,
                    start: Some(Value::Real(x[axis])),
                    unit: Some("m"),
                    min: None,
                    max: None,
                    description: format!(
                        "Target {} position of point {} of target set {set_name:?} at the communication point (start: its rest position)",
                        AXES[axis],
                        point + 1
                    ),
                    binding: Binding::Target { point, axis },
                });
            }
        }
        for (j, ex) in model.exciters.iter().enumerate() {
            v.push(Variable {
                name: format!("excitation.{}", exciter_component(&ex.name)),
                value_reference: VR_EXCITATION_BASE + j as u32,
                ty: VarType::Real,
                causality: Causality::Input,
                variability: Variability::Continuous,
                initial: None,
                start: Some(Value::Real(0.0)),
                unit: None,
                min: None,
                max: None,
                description: format!("Excitation of exciter {:?} in forward mode (clamped to [0, 1]; ignored in inverse mode)", ex.name),
                binding: Binding::Excitation(j),
            });
        }
        for (j, ex) in model.exciters.iter().enumerate() {
            v.push(Variable {
                name: format!("activation.{}", exciter_component(&ex.name)),
                value_reference: VR_ACTIVATION_BASE + j as u32,
                ty: VarType::Real,
                causality: Causality::Output,
                variability: Variability::Continuous,
                initial: Some(Initial::Calculated),
                start: None,
                unit: None,
                min: Some(Value::Real(0.0)),
                max: Some(Value::Real(1.0)),
                description: format!(
                    "Activation of exciter {:?} applied in the last internal step",
                    ex.name
                ),
                binding: Binding::Activation(j),
            });
        }
        for point in 0..n_points {
            for (axis, axis_name) in AXES.iter().enumerate() {
                v.push(Variable {
                    name: format!("marker[{}].{axis_name}", point + 1),
                    value_reference: VR_MARKER_BASE + (3 * point + axis) as u32,
                    ty: VarType::Real,
                    causality: Causality::Output,
                    variability: Variability::Continuous,
                    initial: Some(Initial::Calculated),
                    start: None,
                    unit: Some("m"),
                    min: None,
                    max: None,
                    description: format!(
                        "Actual {axis_name} position of point {} of target set {set_name:?}",
                        point + 1
                    ),
                    binding: Binding::Marker { point, axis },
                });
            }
        }
        v.push(Variable {
            name: "tracking_error".into(),
            value_reference: VR_TRACKING_ERROR,
            ty: VarType::Real,
            causality: Causality::Output,
            variability: Variability::Continuous,
            initial: Some(Initial::Calculated),
            start: None,
            unit: Some("m"),
            min: Some(Value::Real(0.0)),
            max: None,
            description: "RMS over the target points of |marker - target| at the end of the last internal step".into(),
            binding: Binding::TrackingError,
        });
        v.push(Variable {
            name: "qp_status".into(),
            value_reference: VR_QP_STATUS,
            ty: VarType::Integer,
            causality: Causality::Output,
            variability: Variability::Discrete,
            initial: Some(Initial::Calculated),
            start: None,
            unit: None,
            min: None,
            max: None,
            description: "Status of the last QP: 0 optimal, 1 iteration limit, 2 numerical failure, -1 forward mode or no step yet".into(),
            binding: Binding::QpStatus,
        });
        if model.frames.len() as u64 * super::ports::VR_FRAME_STRIDE as u64 >= VR_BLOCK as u64 {
            return Err(format!(
                "{} frames are too many for the value reference layout",
                model.frames.len()
            ));
        }
        v.extend(super::ports::port_variables(model));
        let list = Variables::new(v)?;
        let mut names = std::collections::HashSet::new();
        for var in &list.variables {
            if !names.insert(var.name.as_str()) {
                return Err(format!(
                    "variable name {:?} is used twice (two exciters map to the same name)",
                    var.name
                ));
            }
        }
        Ok(VariableTable {
            list,
            n_points,
            n_exciters,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exciter_names_become_structured_names() {
        assert_eq!(exciter_component("long_sa"), "long_sa");
        assert_eq!(exciter_component("long_rp.3"), "long_rp[4]");
        assert_eq!(exciter_component("GG.A"), "GG.A");
        assert_eq!(exciter_component("2x"), "'2x'");
        assert_eq!(exciter_component("a b.0"), "'a b'[1]");
        assert_eq!(exciter_component("it's"), "'it\\'s'");
        assert_eq!(exciter_component("say \"a\""), "'say \\\"a\\\"'");
        // regression: the index of `a.18446744073709551615` wrapped to `a[0]`
        assert_eq!(
            exciter_component("a.18446744073709551615"),
            "a.'18446744073709551615'"
        );
        assert_eq!(
            exciter_component("a.18446744073709551614"),
            "a[18446744073709551615]"
        );
        assert_eq!(exciter_component("a.03"), "a.'03'");
        assert_eq!(exciter_component("a.0"), "a[1]");
    }

    #[test]
    fn a_value_reference_used_twice_is_refused() {
        let vars: Vec<Variable<()>> = [7u32, 3, 100]
            .iter()
            .map(|&vr| {
                Variable::continuous_real(format!("v{vr}"), vr, "m", None, String::new(), ())
            })
            .collect();
        let table = Variables::new(vars).unwrap();
        assert_eq!(table.get(3).map(|v| v.name.as_str()), Some("v3"));
        assert!(table.get(8).is_none());
        let twice = vec![table.variables[0].clone(), table.variables[0].clone()];
        assert!(Variables::new(twice).unwrap_err().contains("used twice"));
    }
}
