//! The immutable model: geometry, elements with their rest quadrature,
//! lumped masses, fibres, exciters, attachment frames and target points,
//! validated and precomputed from a [`ModelFile`].
//!
//! Lumped mass: m_a = Σ_e ρ_e ∫_e N_a dV (the row sum of the consistent mass
//! matrix, exact 2×2×2 quadrature), kg per node.
//!
//! Degrees of freedom: every node not attached to a frame is free and owns
//! three velocity unknowns, numbered in node order (`dof_base[node]`).
//! Attached nodes follow their frame rigidly (identity pose for now) and are
//! eliminated from the system.

#![forbid(unsafe_code)]

pub mod file;
pub mod names;
pub mod tentacle;
pub mod tongue;

pub use file::{Incompressibility, ModelFile, SimulationSpec, TargetPointSpec};

use crate::element::{self, ElementKind, QuadPoint};
use crate::material::MaterialSpec;
use nalgebra::Vector3;
use std::collections::{BTreeSet, HashMap};

/// A model-file error that names the bad item.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelError {
    /// The item, e.g. `element 12` or `exciter "long_sa"`.
    pub item: String,
    pub message: String,
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.item, self.message)
    }
}

impl std::error::Error for ModelError {}

fn err<T>(item: impl Into<String>, message: impl Into<String>) -> Result<T, ModelError> {
    Err(ModelError {
        item: item.into(),
        message: message.into(),
    })
}

/// How exciters are formed when a model is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExciterMode {
    /// The exciters of the file.
    File,
    /// One exciter per fibre segment, named `<bundle>.<k>` (k-th fibre of the bundle).
    PerFibre,
}

#[derive(Clone, Debug)]
pub struct Element {
    pub kind: ElementKind,
    pub nodes: Vec<usize>,
    pub material: usize,
    pub quadrature: Vec<QuadPoint>,
    /// m³
    pub rest_volume: f64,
}

#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub density: f64,
    pub law: MaterialSpec,
}

#[derive(Clone, Debug)]
pub struct Fibre {
    pub nodes: [usize; 2],
    /// N
    pub max_force: f64,
    /// N·s/m
    pub damping: f64,
    pub bundle: usize,
    /// m
    pub rest_length: f64,
}

#[derive(Clone, Debug)]
pub struct Bundle {
    pub name: String,
    pub fibres: Vec<usize>,
    pub elements: Vec<usize>,
}

#[derive(Clone, Debug)]
pub struct Exciter {
    pub name: String,
    /// Sorted, distinct fibre indices.
    pub fibres: Vec<usize>,
    pub weight: f64,
}

#[derive(Clone, Debug)]
pub struct Frame {
    pub name: String,
    pub nodes: Vec<usize>,
    /// m, the origin at rest (see [`crate::frame`])
    pub origin: Vector3<f64>,
}

/// A target point as a weighted combination of nodes.
#[derive(Clone, Debug)]
pub struct TargetPoint {
    pub nodes: Vec<(usize, f64)>,
}

#[derive(Clone, Debug)]
pub struct TargetSet {
    pub name: String,
    pub points: Vec<TargetPoint>,
}

/// The immutable, validated model.
#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub description: String,
    /// Rest positions, m.
    pub rest: Vec<Vector3<f64>>,
    /// Lumped nodal masses, kg.
    pub mass: Vec<f64>,
    pub materials: Vec<Material>,
    pub elements: Vec<Element>,
    pub fibres: Vec<Fibre>,
    pub bundles: Vec<Bundle>,
    pub exciters: Vec<Exciter>,
    /// For each fibre, the exciters that drive it.
    pub fibre_exciters: Vec<Vec<usize>>,
    pub frames: Vec<Frame>,
    pub target_sets: Vec<TargetSet>,
    pub simulation: SimulationSpec,
    /// First velocity unknown of each node, `None` for attached nodes.
    pub dof_base: Vec<Option<usize>>,
    /// Number of velocity unknowns (3 × free nodes).
    pub n_dofs: usize,
    /// FNV-1a hash of the canonical model file (identifies the model in saved states).
    pub hash: u64,
}

impl Model {
    /// Parses JSON text and builds the model.
    pub fn from_json(text: &str, mode: ExciterMode) -> Result<Model, ModelError> {
        let file = ModelFile::from_json(text).map_err(|m| ModelError {
            item: "model file".into(),
            message: m,
        })?;
        Model::build(&file, mode)
    }

    /// Validates a model file and precomputes everything the simulation needs.
    pub fn build(file: &ModelFile, mode: ExciterMode) -> Result<Model, ModelError> {
        if let Some(m) = names::text_error(&file.description) {
            return err("description", m);
        }
        let n_nodes = file.nodes.len();
        if n_nodes == 0 {
            return err("nodes", "the model has no nodes");
        }
        let rest: Vec<Vector3<f64>> = file
            .nodes
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect();
        for (i, p) in rest.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return err(
                    format!("node {i}"),
                    format!("coordinate is not finite: {:?}", file.nodes[i]),
                );
            }
        }
        let check_node = |item: &dyn Fn() -> String, n: usize| -> Result<(), ModelError> {
            if n >= n_nodes {
                return err(
                    item(),
                    format!("node index {n} out of range (the model has {n_nodes} nodes)"),
                );
            }
            Ok(())
        };

        let mut materials = Vec::new();
        let mut material_index = HashMap::new();
        for m in &file.materials {
            let item = format!("material {:?}", m.name);
            if material_index
                .insert(m.name.clone(), materials.len())
                .is_some()
            {
                return err(item, "duplicate material name");
            }
            if !(m.density.is_finite() && m.density > 0.0) {
                return err(
                    item,
                    format!("density must be positive and finite, got {}", m.density),
                );
            }
            m.law.validate().map_err(|message| ModelError {
                item: item.clone(),
                message,
            })?;
            materials.push(Material {
                name: m.name.clone(),
                density: m.density,
                law: m.law.clone(),
            });
        }

        let mut elements = Vec::new();
        let mut mass = vec![0.0; n_nodes];
        for (e, spec) in file.elements.iter().enumerate() {
            let item = || format!("element {e}");
            if spec.nodes.len() != spec.kind.n_nodes() {
                return err(
                    item(),
                    format!(
                        "{:?} needs {} nodes, got {}",
                        spec.kind,
                        spec.kind.n_nodes(),
                        spec.nodes.len()
                    ),
                );
            }
            for &n in &spec.nodes {
                check_node(&item, n)?;
            }
            if spec.nodes.iter().collect::<BTreeSet<_>>().len() != spec.nodes.len() {
                return err(item(), "a node appears twice");
            }
            let material = *material_index
                .get(&spec.material)
                .ok_or_else(|| ModelError {
                    item: item(),
                    message: format!("unknown material {:?}", spec.material),
                })?;
            let x: Vec<_> = spec.nodes.iter().map(|&n| rest[n]).collect();
            let quadrature = element::rest_quadrature(spec.kind, &x).map_err(|g| ModelError {
                item: item(),
                message: g.to_string(),
            })?;
            let rest_volume = element::volume(&quadrature, &x);
            let rho = materials[material].density;
            for qp in &quadrature {
                for (a, &n) in spec.nodes.iter().enumerate() {
                    mass[n] += rho * qp.weight * qp.shape[a];
                }
            }
            elements.push(Element {
                kind: spec.kind,
                nodes: spec.nodes.clone(),
                material,
                quadrature,
                rest_volume,
            });
        }
        if elements.is_empty() {
            return err("elements", "the model has no elements");
        }

        let mut bundles: Vec<Bundle> = Vec::new();
        let mut bundle_index = HashMap::new();
        for b in &file.bundles {
            let item = || format!("bundle {:?}", b.name);
            if bundle_index.insert(b.name.clone(), bundles.len()).is_some() {
                return err(item(), "duplicate bundle name");
            }
            if let Some(m) = names::exciter_name_error(&b.name) {
                return err(
                    item(),
                    format!("{m} (a bundle names its per-fibre exciters)"),
                );
            }
            if let Some(&e) = b.elements.iter().find(|&&e| e >= elements.len()) {
                return err(
                    item(),
                    format!(
                        "element index {e} out of range ({} elements)",
                        elements.len()
                    ),
                );
            }
            bundles.push(Bundle {
                name: b.name.clone(),
                fibres: Vec::new(),
                elements: b.elements.clone(),
            });
        }

        let mut fibres = Vec::new();
        for (f, spec) in file.fibres.iter().enumerate() {
            let item = || format!("fibre {f}");
            for &n in &spec.nodes {
                check_node(&item, n)?;
            }
            let rest_length = (rest[spec.nodes[1]] - rest[spec.nodes[0]]).norm();
            if rest_length <= 0.0 {
                return err(item(), "its two nodes coincide (zero length)");
            }
            if !(spec.max_force.is_finite() && spec.max_force >= 0.0) {
                return err(
                    item(),
                    format!(
                        "max_force must be finite and non-negative, got {}",
                        spec.max_force
                    ),
                );
            }
            if !(spec.damping.is_finite() && spec.damping >= 0.0) {
                return err(
                    item(),
                    format!(
                        "damping must be finite and non-negative, got {}",
                        spec.damping
                    ),
                );
            }
            let bundle = *bundle_index.get(&spec.bundle).ok_or_else(|| ModelError {
                item: item(),
                message: format!("unknown bundle {:?}", spec.bundle),
            })?;
            bundles[bundle].fibres.push(f);
            fibres.push(Fibre {
                nodes: spec.nodes,
                max_force: spec.max_force,
                damping: spec.damping,
                bundle,
                rest_length,
            });
        }

        let exciters = match mode {
            ExciterMode::File => file_exciters(file, &bundle_index, &bundles, fibres.len())?,
            ExciterMode::PerFibre => per_fibre_exciters(&bundles),
        };
        let mut fibre_exciters = vec![Vec::new(); fibres.len()];
        for (j, ex) in exciters.iter().enumerate() {
            for &f in &ex.fibres {
                fibre_exciters[f].push(j);
            }
        }

        let mut frames = Vec::new();
        let mut attached = vec![false; n_nodes];
        let mut names = BTreeSet::new();
        for fr in &file.frames {
            let item = || format!("frame {:?}", fr.name);
            if !names.insert(fr.name.clone()) {
                return err(item(), "duplicate frame name");
            }
            if !names::is_identifier(&fr.name) {
                return err(
                    item(),
                    "a frame name must be an identifier (letters, digits, _)",
                );
            }
            if fr.nodes.is_empty() {
                return err(item(), "a frame needs at least one node");
            }
            for &n in &fr.nodes {
                check_node(&item, n)?;
                if attached[n] {
                    return err(item(), format!("node {n} is already attached to a frame"));
                }
                attached[n] = true;
            }
            let origin = match fr.origin {
                Some(o) if o.iter().all(|c| c.is_finite()) => Vector3::from(o),
                Some(_) => return err(item(), "origin is not finite"),
                None => {
                    fr.nodes.iter().map(|&n| rest[n]).sum::<Vector3<f64>>() / fr.nodes.len() as f64
                }
            };
            frames.push(Frame {
                name: fr.name.clone(),
                nodes: fr.nodes.clone(),
                origin,
            });
        }
        let mut dof_base = vec![None; n_nodes];
        let mut n_dofs = 0;
        for n in 0..n_nodes {
            if !attached[n] {
                if mass[n] <= 0.0 {
                    return err(
                        format!("node {n}"),
                        "free node belongs to no element (it has no mass)",
                    );
                }
                dof_base[n] = Some(n_dofs);
                n_dofs += 3;
            }
        }
        if n_dofs == 0 {
            return err(
                "frames",
                "every node is attached to a frame: the model has nothing to simulate",
            );
        }

        let mut target_sets = Vec::new();
        let mut names = BTreeSet::new();
        for ts in &file.target_sets {
            let item = || format!("target set {:?}", ts.name);
            if !names.insert(ts.name.clone()) {
                return err(item(), "duplicate target set name");
            }
            if ts.points.is_empty() {
                return err(item(), "it has no points");
            }
            let mut points = Vec::new();
            for (k, p) in ts.points.iter().enumerate() {
                points.push(target_point(p, &elements, n_nodes).map_err(|m| ModelError {
                    item: format!("{} point {k}", item()),
                    message: m,
                })?);
            }
            target_sets.push(TargetSet {
                name: ts.name.clone(),
                points,
            });
        }

        validate_simulation(&file.simulation)?;
        let canonical = serde_json::to_vec(file).expect("model file serialises");
        Ok(Model {
            name: file.name.clone(),
            description: file.description.clone(),
            rest,
            mass,
            materials,
            elements,
            fibres,
            bundles,
            exciters,
            fibre_exciters,
            frames,
            target_sets,
            simulation: file.simulation.clone(),
            dof_base,
            n_dofs,
            hash: fnv1a(&canonical) ^ (mode as u64),
        })
    }

    /// Number of exciters (activations).
    pub fn n_exciters(&self) -> usize {
        self.exciters.len()
    }

    /// Number of volume constraints with the given incompressibility.
    pub fn n_constraints(&self, incompressibility: Incompressibility) -> usize {
        match incompressibility {
            Incompressibility::Soft => 0,
            Incompressibility::Hard => self.elements.len(),
        }
    }

    /// The target set of that name.
    pub fn target_set(&self, name: &str) -> Option<&TargetSet> {
        self.target_sets.iter().find(|t| t.name == name)
    }

    /// The exciter index of that name.
    pub fn exciter_index(&self, name: &str) -> Option<usize> {
        self.exciters.iter().position(|e| e.name == name)
    }
}

fn file_exciters(
    file: &ModelFile,
    bundle_index: &HashMap<String, usize>,
    bundles: &[Bundle],
    n_fibres: usize,
) -> Result<Vec<Exciter>, ModelError> {
    let mut names = BTreeSet::new();
    let mut out = Vec::new();
    for ex in &file.exciters {
        let item = || format!("exciter {:?}", ex.name);
        if !names.insert(ex.name.clone()) {
            return err(item(), "duplicate exciter name");
        }
        if let Some(m) = names::exciter_name_error(&ex.name) {
            return err(item(), m);
        }
        if !(ex.weight.is_finite() && ex.weight > 0.0) {
            return err(
                item(),
                format!("weight must be positive and finite, got {}", ex.weight),
            );
        }
        let mut fibres = BTreeSet::new();
        for b in &ex.bundles {
            let bi = *bundle_index.get(b).ok_or_else(|| ModelError {
                item: item(),
                message: format!("unknown bundle {b:?}"),
            })?;
            fibres.extend(bundles[bi].fibres.iter().copied());
        }
        for &f in &ex.fibres {
            if f >= n_fibres {
                return err(
                    item(),
                    format!("fibre index {f} out of range ({n_fibres} fibres)"),
                );
            }
            fibres.insert(f);
        }
        if fibres.is_empty() {
            return err(item(), "it drives no fibre");
        }
        out.push(Exciter {
            name: ex.name.clone(),
            fibres: fibres.into_iter().collect(),
            weight: ex.weight,
        });
    }
    Ok(out)
}

fn per_fibre_exciters(bundles: &[Bundle]) -> Vec<Exciter> {
    let mut out: Vec<Exciter> = bundles
        .iter()
        .flat_map(|b| {
            b.fibres.iter().enumerate().map(move |(k, &f)| Exciter {
                name: format!("{}.{k}", b.name),
                fibres: vec![f],
                weight: 1.0,
            })
        })
        .collect();
    out.sort_by_key(|e| e.fibres[0]);
    out
}

/// How far (natural units) an embedded target point may lie outside its
/// element: 1e-9, round-off only, so that a point on a face or at a node
/// (such as one `fmu-build custom` embeds) is accepted; a point farther out
/// would move with the element by extrapolation, not as a point of the
/// body.
pub const NATURAL_TOLERANCE: f64 = 1e-9;

fn target_point(
    p: &TargetPointSpec,
    elements: &[Element],
    n_nodes: usize,
) -> Result<TargetPoint, String> {
    match *p {
        TargetPointSpec::Node { node } => {
            if node >= n_nodes {
                return Err(format!(
                    "node index {node} out of range (the model has {n_nodes} nodes)"
                ));
            }
            Ok(TargetPoint {
                nodes: vec![(node, 1.0)],
            })
        }
        TargetPointSpec::Embedded { element, natural } => {
            let e = elements.get(element).ok_or_else(|| {
                format!(
                    "element index {element} out of range ({} elements)",
                    elements.len()
                )
            })?;
            if !e.kind.contains_natural(natural, NATURAL_TOLERANCE) {
                return Err(format!(
                    "natural coordinates {natural:?} are not inside the {:?} element {element}",
                    e.kind
                ));
            }
            let w = e.kind.shape(natural);
            Ok(TargetPoint {
                nodes: e.nodes.iter().copied().zip(w.iter().copied()).collect(),
            })
        }
    }
}

fn validate_simulation(s: &SimulationSpec) -> Result<(), ModelError> {
    let item = "simulation";
    if !(s.step.is_finite() && s.step > 0.0) {
        return err(
            item,
            format!("step must be positive and finite, got {}", s.step),
        );
    }
    for (name, v) in [
        ("rayleigh_mass", s.rayleigh_mass),
        ("rayleigh_stiffness", s.rayleigh_stiffness),
        ("activation_stiffening", s.activation_stiffening),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return err(
                item,
                format!("{name} must be finite and non-negative, got {v}"),
            );
        }
    }
    if !s.gravity.iter().all(|g| g.is_finite()) {
        return err(item, format!("gravity is not finite: {:?}", s.gravity));
    }
    if s.matrix_reuse == 0 {
        return err(
            item,
            "matrix_reuse must be at least 1 (a step matrix serves at least its own step)",
        );
    }
    Ok(())
}

/// 64-bit FNV-1a.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}
