//! The ICP tongue model converter: reads the published ICP/GIPSA-lab
//! hexahedral tongue (as distributed with ArtiSynth Models, `tongue3d`) from
//! `models/tongue/source/` and builds [`ModelFile`]s. The licence, the
//! citations and the facts are in `models/tongue/README.md`.
//!
//! Units are SI throughout: m, kg, s, N, Pa.
//!
//! ## The model
//!
//! - **Nodes**: the 946 nodes of `tongue.node` (index = id − 1) and the two
//!   styloid points (946 = STY_L, 947 = STY_R; see [`mesh`]): 948.
//! - **Elements**: the 740 trilinear hexahedra of `tongue.elem`, node order
//!   as written (it is the standard order; every Gauss point has
//!   det J0 > 0). Total rest volume 102.3 cm³.
//! - **Material** `tongue`: Mooney-Rivlin with a volumetric penalty,
//!
//!   ```text
//!   W = C10 (Ī1 − 3) + C20 (Ī1 − 3)² + (κ/2)(J − 1)²   (J/m³),  Ī1 = J^(−2/3) tr(FᵀF)
//!   ```
//!
//!   C10 = [`C10`], C20 = [`C20`], κ = [`BULK`] = 10·C10, ρ = [`DENSITY`].
//!   Activation stiffening scales C10, C20 and κ of an element by
//!   1 + [`ACTIVATION_STIFFENING`]·a, a the largest activation of the muscles
//!   occupying it (previous step).
//! - **Fixed nodes** (frames): `jaw` (59 nodes of `jawAttachments.txt`),
//!   `hyoid` (56 of `hyoidAttachments.txt`), `styloid` (the 2 styloid
//!   points): 117 fixed, 831 free nodes, 2493 degrees of freedom.
//!   The `jaw` frame's origin is [`JAW_ORIGIN`], the temporomandibular
//!   hinge of `models/jaw/jaw.json` (so the jaw's rotation inputs turn the
//!   mandible about its condyles); `hyoid` and `styloid` have their nodes'
//!   centroids as origins.
//! - **Muscles**: 21 bundles (`GGP_L`, `GGP_R`, …, `IL_R`, `SL`) with their
//!   elements of `CreateMuscles.mac`; 1574 fibre segments of the 308
//!   polylines of `Fibers.mac`, force a·F_s (N), F_s by [`ForceScaling`]
//!   (see [`muscles`]); no fibre damping.
//! - **Exciters** ([`ExciterGrouping`]): 21 (one per muscle, `tongue.json`)
//!   or 11 (bilateral pairs + SL, `tongue_bilateral.json`); one per segment
//!   with [`crate::model::ExciterMode::PerFibre`] at build time (named
//!   `<bundle>.<k>`).
//! - **Target sets**: `tip14` and `tip40` (see [`targets`]), with the
//!   `upbend_final.txt` trajectory ([`Tongue::trajectory`], see
//!   [`trajectory`]).
//! - **Simulation**: h = [`STEP`], Rayleigh D = αM + βK with α =
//!   [`RAYLEIGH_MASS`], β = [`RAYLEIGH_STIFFNESS`], no gravity, hard
//!   incompressibility (one volume constraint per hexahedron) with
//!   post-stabilisation.
//!
//! Regenerate the checked-in files with [`write_models`] (`models/tongue`).

#![forbid(unsafe_code)]

pub mod mesh;
pub mod muscles;
pub mod source;
pub mod targets;
pub mod trajectory;

pub use muscles::{ExciterGrouping, ForceScaling, Segment, WeightRule};
pub use source::Source;
pub use trajectory::{Cubic, KnotTrajectory};

use crate::element::ElementKind;
use crate::material::MaterialSpec;
use crate::model::file::*;
use nalgebra::Vector3;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// kg/m³, tissue density (Buchaillard et al. 2009).
pub const DENSITY: f64 = 1040.0;
/// Pa, Mooney-Rivlin C10 (Buchaillard et al. 2009: Gérard's cadaver values
/// scaled to living muscle at rest).
pub const C10: f64 = 1037.0;
/// Pa, Mooney-Rivlin C20 (Buchaillard et al. 2009).
pub const C20: f64 = 486.0;
/// Pa, bulk modulus κ = 10·C10 of the soft volumetric term (the published
/// toolkit's value; with hard incompressibility the constraints, not κ,
/// keep the volume).
pub const BULK: f64 = 10.0 * C10;
/// s, time step (the published model's maximum step).
pub const STEP: f64 = 0.01;
/// 1/s, Rayleigh mass coefficient α (Buchaillard et al. 2009).
pub const RAYLEIGH_MASS: f64 = 40.0;
/// s, Rayleigh stiffness coefficient β (Buchaillard et al. 2009).
pub const RAYLEIGH_STIFFNESS: f64 = 0.03;
/// Dimensionless s of the moduli factor 1 + s·a (the published toolkit's
/// `FemMuscleStiffener`, on by default there); 0 switches it off.
pub const ACTIVATION_STIFFENING: f64 = 9.0;
/// The name of the tissue material.
pub const MATERIAL: &str = "tongue";
/// m, the origin of the `jaw` frame: the midpoint of the temporomandibular
/// hinge axis of `models/jaw/jaw.json` (where it is sourced; a test checks
/// they agree).
pub const JAW_ORIGIN: [f64; 3] = [0.132658, 0.0, 0.133275];

/// One converted model: its exciters and its fibre force scaling.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Variant {
    pub exciters: ExciterGrouping,
    pub scaling: ForceScaling,
}

impl Variant {
    /// 21 exciters, fascicle scaling: `tongue.json`.
    pub const TONGUE: Variant = Variant {
        exciters: ExciterGrouping::PerMuscle,
        scaling: ForceScaling::Fascicle,
    };
    /// 11 exciters, fascicle scaling: `tongue_bilateral.json`.
    pub const BILATERAL: Variant = Variant {
        exciters: ExciterGrouping::Bilateral,
        scaling: ForceScaling::Fascicle,
    };

    /// `tongue`, `tongue_bilateral`, with `_volume_share` for that scaling.
    pub fn name(&self) -> String {
        let mut name = String::from("tongue");
        if self.exciters == ExciterGrouping::Bilateral {
            name.push_str("_bilateral");
        }
        if self.scaling == ForceScaling::VolumeShare {
            name.push_str("_volume_share");
        }
        name
    }
}

/// The variants checked in under `models/tongue/` as `<name>.json`.
pub const CHECKED_IN: [Variant; 2] = [Variant::TONGUE, Variant::BILATERAL];

/// `models/tongue` of this crate.
pub fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join("tongue")
}

/// The checked-in `models/tongue/tongue.json` with its file's exciters:
/// the tongue the unit tests step.
#[cfg(test)]
pub(crate) fn checked_in_model() -> crate::model::Model {
    let text = std::fs::read_to_string(models_dir().join("tongue.json")).unwrap();
    crate::model::Model::from_json(&text, crate::model::ExciterMode::File).unwrap()
}

/// The parsed source with everything derived from it.
#[derive(Clone, Debug)]
pub struct Tongue {
    pub source: Source,
    /// The 948 model nodes, m.
    pub nodes: Vec<[f64; 3]>,
    /// Rest volume of each hexahedron, m³.
    pub volumes: Vec<f64>,
    /// Maximum force of each muscle, N.
    pub muscle_max: Vec<f64>,
    pub segments: Vec<Segment>,
    /// Nodes on boundary faces.
    pub surface: BTreeSet<usize>,
    /// Nodes attached to a frame (jaw, hyoid, styloid).
    pub attached: BTreeSet<usize>,
    pub tip14: Vec<usize>,
    pub tip40: Vec<usize>,
    /// `upbend_final.txt` for the `tip14` nodes.
    pub upbend: KnotTrajectory,
}

impl Tongue {
    /// Reads `models/tongue/source/` of this crate.
    pub fn load() -> Result<Tongue, String> {
        Tongue::read(&models_dir().join("source"))
    }

    /// Reads and checks the source files in `dir`.
    pub fn read(dir: &Path) -> Result<Tongue, String> {
        let source = Source::read(dir)?;
        if source.nodes.len() != mesh::MESH_NODES {
            return Err(format!(
                "tongue.node has {} nodes, expected {}",
                source.nodes.len(),
                mesh::MESH_NODES
            ));
        }
        check_styloids(&source)?;
        let mut nodes = source.nodes.clone();
        nodes.extend(mesh::STYLOIDS.iter().map(|s| s.position));
        let volumes = mesh::element_volumes(&nodes, &source.hexes)?;
        let muscle_max = muscles::muscle_max_forces(&source)?;
        let segments = muscles::segments(&source, &volumes)?;
        let mut attached = BTreeSet::new();
        for &n in source.jaw.iter().chain(&source.hyoid) {
            if !attached.insert(n) {
                return Err(format!(
                    "node {n} is attached to both the jaw and the hyoid"
                ));
            }
        }
        attached.extend(mesh::MESH_NODES..nodes.len());
        let surface = mesh::surface_nodes(&source.hexes);
        let upbend =
            KnotTrajectory::parse(&source.upbend).map_err(|e| format!("upbend_final.txt: {e}"))?;
        let tip14 = targets::tip14(&nodes, &upbend, &surface, &attached)?;
        let tip40 = targets::tip40(&nodes, &surface, &attached);
        Ok(Tongue {
            source,
            nodes,
            volumes,
            muscle_max,
            segments,
            surface,
            attached,
            tip14,
            tip40,
            upbend,
        })
    }

    /// The maximum force of every segment, N.
    pub fn segment_forces(&self, scaling: ForceScaling) -> Vec<f64> {
        muscles::segment_forces(&self.segments, &self.muscle_max, scaling)
    }

    /// How many segments got their weight from a fallback rule.
    pub fn fallback_count(&self) -> usize {
        self.segments
            .iter()
            .filter(|s| s.rule != WeightRule::Surrounding)
            .count()
    }

    /// The target positions of a target set over time: `tip14` follows
    /// `upbend_final.txt`; `tip40` moves each node by the mean displacement
    /// of the 14-node arc. `None` for another name.
    pub fn trajectory(&self, target_set: &str) -> Option<KnotTrajectory> {
        match target_set {
            "tip14" => Some(self.upbend.clone()),
            "tip40" => {
                let start: Vec<Vector3<f64>> = self
                    .tip40
                    .iter()
                    .map(|&n| Vector3::from(self.nodes[n]))
                    .collect();
                Some(self.upbend.translated_to(&start))
            }
            _ => None,
        }
    }

    /// The model file of a variant.
    pub fn model_file(&self, variant: Variant) -> ModelFile {
        let src = &self.source;
        let forces = self.segment_forces(variant.scaling);
        let fibres = self
            .segments
            .iter()
            .zip(&forces)
            .map(|(s, &max_force)| FibreSpec {
                nodes: s.nodes,
                max_force,
                bundle: src.muscles[s.muscle].name.clone(),
                damping: 0.0,
            })
            .collect();
        let elements = src
            .hexes
            .iter()
            .map(|h| ElementSpec {
                kind: ElementKind::Hex8,
                nodes: h.to_vec(),
                material: MATERIAL.into(),
            })
            .collect();
        let nodes_of = |set: &[usize]| {
            set.iter()
                .map(|&node| TargetPointSpec::Node { node })
                .collect()
        };
        let exciters = match variant.exciters {
            ExciterGrouping::PerMuscle => "one exciter per muscle (21)",
            ExciterGrouping::Bilateral => {
                "the left and right muscles of each pair driven together, SL alone (11 exciters)"
            }
        };
        let scaling = match variant.scaling {
            ForceScaling::Fascicle => "fascicle scaling (the published toolkit's default)",
            ForceScaling::VolumeShare => {
                "volume shares (segment forces of a muscle add up to its maximum)"
            }
        };
        ModelFile {
            format: FORMAT_TAG.into(),
            version: FORMAT_VERSION,
            name: variant.name(),
            description: format!(
                "ICP/GIPSA-lab hexahedral tongue (Gérard 2002, Buchaillard et al. 2009) as distributed with ArtiSynth \
                 Models (tongue3d): Mooney-Rivlin tissue, hard incompressibility, 21 muscles of point-to-point fibres \
                 with {scaling}; {exciters}. Converted by hydrostat_fmu::model::tongue from models/tongue/source; \
                 licence and citations in models/tongue/README.md."
            ),
            nodes: self.nodes.clone(),
            materials: vec![NamedMaterial {
                name: MATERIAL.into(),
                density: DENSITY,
                law: MaterialSpec::MooneyRivlin { c10: C10, c20: C20, bulk: BULK },
            }],
            elements,
            bundles: muscles::bundles(src),
            fibres,
            exciters: muscles::exciters(src, variant.exciters),
            frames: vec![
                FrameSpec { name: "jaw".into(), nodes: src.jaw.clone(), origin: Some(JAW_ORIGIN) },
                FrameSpec { name: "hyoid".into(), nodes: src.hyoid.clone(), origin: None },
                FrameSpec { name: "styloid".into(), nodes: (mesh::MESH_NODES..self.nodes.len()).collect(), origin: None },
            ],
            target_sets: vec![
                TargetSetSpec { name: "tip14".into(), points: nodes_of(&self.tip14) },
                TargetSetSpec { name: "tip40".into(), points: nodes_of(&self.tip40) },
            ],
            simulation: SimulationSpec {
                step: STEP,
                rayleigh_mass: RAYLEIGH_MASS,
                rayleigh_stiffness: RAYLEIGH_STIFFNESS,
                gravity: [0.0; 3],
                incompressibility: Incompressibility::Hard,
                post_stabilisation: true,
                activation_stiffening: ACTIVATION_STIFFENING,
                matrix_reuse: 1,
            },
        }
    }
}

/// Each styloid point is used by its own muscle only, and none of that
/// muscle's other fibre nodes lies on the other side (y of the opposite
/// sign; midline nodes, y = 0, are allowed).
fn check_styloids(source: &Source) -> Result<(), String> {
    for s in &mesh::STYLOIDS {
        for m in &source.muscles {
            let uses = m.fibres.iter().flatten().any(|&a| a == s.ansys);
            if uses != (m.name == s.muscle) {
                return Err(format!(
                    "styloid node {} is used by muscle {} (expected {} only)",
                    s.ansys, m.name, s.muscle
                ));
            }
            if uses {
                let wrong_side = m
                    .fibres
                    .iter()
                    .flatten()
                    .filter(|&&a| a != s.ansys)
                    .filter_map(|&a| source.nodes.get(a.wrapping_sub(1)))
                    .any(|p| p[1] * s.position[1] < 0.0);
                if wrong_side {
                    return Err(format!(
                        "muscle {} has nodes on the other side of its styloid point",
                        m.name
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The model file of a variant, from `models/tongue/source/`.
pub fn tongue(variant: Variant) -> Result<ModelFile, String> {
    Ok(Tongue::load()?.model_file(variant))
}

/// The checked-in files regenerated from `dir/source/`: (file name, JSON text).
pub fn generate(dir: &Path) -> Result<Vec<(String, String)>, String> {
    let t = Tongue::read(&dir.join("source"))?;
    Ok(CHECKED_IN
        .iter()
        .map(|v| (format!("{}.json", v.name()), t.model_file(*v).to_json()))
        .collect())
}

/// Regenerates `dir/tongue.json` and `dir/tongue_bilateral.json` from
/// `dir/source/` (`dir` is normally [`models_dir`]); returns the paths written.
pub fn write_models(dir: &Path) -> Result<Vec<PathBuf>, String> {
    generate(dir)?
        .into_iter()
        .map(|(name, text)| {
            let path = dir.join(name);
            std::fs::write(&path, text)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            Ok(path)
        })
        .collect()
}
