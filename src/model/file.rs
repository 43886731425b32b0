//! The model file format (JSON through serde), version 1.
//!
//! One file holds everything a model needs. Units are SI throughout
//! (m, kg, s, N, Pa). Indices are 0-based.
//!
//! ```json
//! {
//!   "format": "hydrostat-model", "version": 1,
//!   "name": "tentacle", "description": "…",
//!   "nodes": [[x, y, z], …],                                  // m
//!   "materials": [{"name": "tissue", "density": 1000.0,       // kg/m³
//!                  "type": "corotated_linear", "young": 6912.0, "poisson": 0.49}],
//!   "elements": [{"kind": "hex8", "nodes": [8 indices], "material": "tissue"}, …],
//!   "bundles": [{"name": "long_rp", "elements": []}, …],      // elements: the muscle's volume (optional)
//!   "fibres": [{"nodes": [i, j], "max_force": 1.0, "bundle": "long_rp", "damping": 0.0}, …],
//!   "exciters": [{"name": "long_rp", "bundles": ["long_rp"], "fibres": [], "weight": 1.0}, …],
//!   "frames": [{"name": "base", "nodes": [...], "origin": [x, y, z]}], // nodes rigidly attached to a frame
//!   "target_sets": [{"name": "tip", "points": [{"node": 3}, {"element": 5, "natural": [0, 0, 1]}]}],
//!   "simulation": {…}                                         // see SimulationSpec
//! }
//! ```
//!
//! Hexahedra use the standard trilinear node order (bottom face
//! counter-clockwise seen from above, then the top face). A fibre pulls its two
//! nodes together with force a·max_force (N); `damping` (N·s/m, default 0) adds
//! a passive dashpot along the fibre. An exciter drives the union of the
//! fibres of its bundles and its listed fibres with one activation; `weight`
//! is its entry of the controller's diagonal L2 weight W.

#![forbid(unsafe_code)]

use crate::element::ElementKind;
use crate::material::MaterialSpec;
use serde::{Deserialize, Serialize};

/// The `format` tag every model file carries.
pub const FORMAT_TAG: &str = "hydrostat-model";
/// The format version this code reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// A whole model file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    pub format: String,
    pub version: u32,
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub nodes: Vec<[f64; 3]>,
    pub materials: Vec<NamedMaterial>,
    pub elements: Vec<ElementSpec>,
    #[serde(default)]
    pub bundles: Vec<BundleSpec>,
    #[serde(default)]
    pub fibres: Vec<FibreSpec>,
    #[serde(default)]
    pub exciters: Vec<ExciterSpec>,
    #[serde(default)]
    pub frames: Vec<FrameSpec>,
    #[serde(default)]
    pub target_sets: Vec<TargetSetSpec>,
    #[serde(default)]
    pub simulation: SimulationSpec,
}

/// A material with a name that elements refer to, and its density.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NamedMaterial {
    pub name: String,
    /// kg/m³
    pub density: f64,
    #[serde(flatten)]
    pub law: MaterialSpec,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementSpec {
    pub kind: ElementKind,
    pub nodes: Vec<usize>,
    pub material: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BundleSpec {
    pub name: String,
    /// Elements the muscle occupies (used by activation stiffening).
    #[serde(default)]
    pub elements: Vec<usize>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FibreSpec {
    pub nodes: [usize; 2],
    /// N, the force at full activation.
    pub max_force: f64,
    pub bundle: String,
    /// N·s/m, passive dashpot along the fibre.
    #[serde(default)]
    pub damping: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExciterSpec {
    pub name: String,
    #[serde(default)]
    pub bundles: Vec<String>,
    #[serde(default)]
    pub fibres: Vec<usize>,
    #[serde(default = "one")]
    pub weight: f64,
}

fn one() -> f64 {
    1.0
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    /// An identifier (letters, digits, `_`): it prefixes the FMU's
    /// `<name>.position.x` … variables.
    pub name: String,
    pub nodes: Vec<usize>,
    /// m, the frame's origin at rest (the point its pose's position is of
    /// and its rotation turns about); default: the centroid of its nodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 3]>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSetSpec {
    pub name: String,
    pub points: Vec<TargetPointSpec>,
}

/// A target point: a node, or a point embedded in an element at natural
/// coordinates (its position is the shape-function combination of the
/// element's nodes).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TargetPointSpec {
    Node { node: usize },
    Embedded { element: usize, natural: [f64; 3] },
}

/// How volume is conserved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Incompressibility {
    /// Only the material's own volumetric term.
    Soft,
    /// One bilateral volume constraint per element (rows of G).
    Hard,
}

/// Default simulation parameters stored with a model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSpec {
    /// s, internal time step. 0.01 s: the published models' step.
    pub step: f64,
    /// 1/s, Rayleigh mass coefficient α of D = αM + βK.
    pub rayleigh_mass: f64,
    /// s, Rayleigh stiffness coefficient β.
    pub rayleigh_stiffness: f64,
    /// m/s², gravity (zero: the published demos switch it off).
    pub gravity: [f64; 3],
    pub incompressibility: Incompressibility,
    /// Project positions back onto the volume constraints after each step
    /// (one extra back-solve); only with hard incompressibility.
    pub post_stabilisation: bool,
    /// Activation stiffening: an element's moduli scale by 1 + s·a, with a
    /// the largest activation of the bundles that occupy it (0 = off).
    pub activation_stiffening: f64,
    /// Steps one step matrix serves (assembled and factorised at the first
    /// of them, see [`crate::integrator`]); 1 = a fresh matrix every step.
    pub matrix_reuse: u32,
}

impl Default for SimulationSpec {
    fn default() -> Self {
        SimulationSpec {
            step: 0.01,
            rayleigh_mass: 0.0,
            rayleigh_stiffness: 0.0,
            gravity: [0.0; 3],
            incompressibility: Incompressibility::Soft,
            post_stabilisation: true,
            activation_stiffening: 0.0,
            matrix_reuse: 1,
        }
    }
}

impl ModelFile {
    /// Parses a model file from JSON text.
    pub fn from_json(text: &str) -> Result<ModelFile, String> {
        let file: ModelFile =
            serde_json::from_str(text).map_err(|e| format!("model file is not valid: {e}"))?;
        if file.format != FORMAT_TAG {
            return Err(format!(
                "model file format tag is {:?}, expected {FORMAT_TAG:?}",
                file.format
            ));
        }
        if file.version != FORMAT_VERSION {
            return Err(format!(
                "model file version {} is not supported (this build reads version {FORMAT_VERSION})",
                file.version
            ));
        }
        Ok(file)
    }

    /// Pretty JSON text (the checked-in form of generated models).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("model file serialises");
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model file without a `simulation` section gets the documented
    /// defaults: h = 0.01 s, no damping, no gravity, soft
    /// incompressibility, post-stabilisation on, no stiffening, a fresh
    /// step matrix every step.
    #[test]
    fn a_missing_simulation_section_takes_the_documented_defaults() {
        let text = r#"{"format": "hydrostat-model", "version": 1, "name": "m",
                       "nodes": [], "materials": [], "elements": []}"#;
        let s = ModelFile::from_json(text).unwrap().simulation;
        assert_eq!(
            s,
            SimulationSpec {
                step: 0.01,
                rayleigh_mass: 0.0,
                rayleigh_stiffness: 0.0,
                gravity: [0.0; 3],
                incompressibility: Incompressibility::Soft,
                post_stabilisation: true,
                activation_stiffening: 0.0,
                matrix_reuse: 1,
            }
        );
        // a partial section keeps the defaults of the fields it leaves out
        let partial = text.replace(
            r#""elements": []"#,
            r#""elements": [], "simulation": {"step": 0.005}"#,
        );
        let s = ModelFile::from_json(&partial).unwrap().simulation;
        assert_eq!(
            (s.step, s.post_stabilisation, s.matrix_reuse),
            (0.005, true, 1)
        );
    }
}
