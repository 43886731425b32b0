//! `fmu-build custom CONFIG.json [--out DIR]`: an FMU of any model file
//! with the user's own target points (electromagnetic articulography
//! sensors glued to the tongue, say) and, optionally, their own exciter
//! grouping. It is packaged exactly like the catalogue FMUs, into
//! `DIR/<name>.fmu` (default: `dist/` of the repository).
//!
//! The config file (JSON; see `fmu-build/custom-example.json` and
//! `fmu-build/README.md`):
//!
//! ```json
//! {
//!   "name": "tongue_ema",
//!   "model": "../models/tongue/tongue.json",
//!   "targets": [{"node": 339}, {"position": [0.06, 0.0, 0.098]}],
//!   "exciters": [{"name": "SL", "muscles": ["SL"]},
//!                {"name": "GG", "muscles": ["GGP_L", "GGP_R"], "weight": 2.0},
//!                {"name": "few", "fibres": [0, 5, 9]}]
//! }
//! ```
//!
//! - `name`: the FMU's name and modelIdentifier (a C identifier).
//! - `model`: the base model file. Relative paths are relative to the
//!   folder of the config file (absolute paths are kept).
//! - `targets`: the target points, in order (`target[1]`, `target[2]`, …):
//!   `{"node": N}` (0-based node index) or `{"position": [x, y, z]}` (m, in
//!   the model's rest frame). A position is embedded in the first element
//!   (lowest index) that contains it, with the natural coordinates that
//!   reproduce it through the shape functions.
//! - `exciters` (optional): replaces the model's exciters. Each has a `name`,
//!   `muscles` (bundle names of the model) and/or `fibres` (0-based fibre
//!   indices), and an optional `weight` (default 1). Absent: the model's own
//!   exciters.
//! - `description` (optional): appended to the model's description.
//! - `documentation` (optional): Markdown files (relative to the config's
//!   folder) copied into `documentation/`. Absent: the `README.md` beside the
//!   model file if there is one (the tongue's carries its licence and
//!   citations); `[]`: none.
//!
//! The FMU's model file is the base model with its target sets replaced by
//! one set named [`TARGET_SET`] and, when given, its exciters replaced; the
//! FMU drives that set with the model file's exciters.

use crate::{doc_file_name, library, package, parse, Options, CATALOGUE, USAGE};
use hydrostat_fmu::element::natural_coordinates;
use hydrostat_fmu::fmi::{Catalogue, Exciters, FmuConfig, FmuDefinition};
use hydrostat_fmu::model::file::{ExciterSpec, TargetSetSpec};
use hydrostat_fmu::model::{ExciterMode, Model, ModelFile, TargetPointSpec, NATURAL_TOLERANCE};
use serde_json::{Map, Value};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The name of the one target set of a custom FMU's model file.
pub const TARGET_SET: &str = "custom";

/// The fields a config may have.
const FIELDS: [&str; 6] = [
    "name",
    "model",
    "targets",
    "exciters",
    "description",
    "documentation",
];

/// A parsed custom-FMU config; paths are resolved against the config's
/// folder.
#[derive(Clone, Debug, PartialEq)]
pub struct CustomConfig {
    pub name: String,
    pub model: PathBuf,
    pub targets: Vec<Target>,
    /// `None`: the model's own exciters.
    pub exciters: Option<Vec<CustomExciter>>,
    pub description: Option<String>,
    /// `None`: the `README.md` beside the model file, if any.
    pub documentation: Option<Vec<PathBuf>>,
}

/// One target point of the config.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// A node (0-based index).
    Node(usize),
    /// A rest position (m), embedded in the element that contains it.
    Position([f64; 3]),
}

/// One exciter of the config.
#[derive(Clone, Debug, PartialEq)]
pub struct CustomExciter {
    pub name: String,
    /// Bundle names of the model.
    pub muscles: Vec<String>,
    /// Fibre indices of the model (0-based).
    pub fibres: Vec<usize>,
    pub weight: f64,
}

/// The `custom` command: `args` are what follows `custom`.
pub fn command(args: &[String]) -> Result<(), String> {
    let (config, rest) = match args.split_first() {
        Some((c, rest)) if !c.starts_with("--") => (PathBuf::from(c), rest),
        _ => return Err(format!("custom needs a config file\n{USAGE}")),
    };
    let o = parse(rest)?;
    if !o.only.is_empty() {
        return Err("--only does not apply to custom".into());
    }
    let built = load(&config)?;
    let out_dir = o.out.clone().unwrap_or_else(|| o.root.join("dist"));
    if o.out.is_none() {
        refuse_catalogue_name(&o, &built.def.config.name)?;
    }
    for w in &built.warnings {
        eprintln!("fmu-build: warning: {}: {w}", config.display());
    }
    let mut docs: Vec<(String, Vec<u8>)> = Vec::new();
    for p in &built.documentation {
        let text = std::fs::read(p)
            .map_err(|e| format!("cannot read documentation {}: {e}", p.display()))?;
        let name = doc_file_name(p);
        if name == "index.html" || docs.iter().any(|(n, _)| *n == name) {
            return Err(format!(
                "{}: two documentation files would be documentation/{name}",
                config.display()
            ));
        }
        docs.push((name, text));
    }
    let binary = library(&o)?;
    package(&out_dir, &built.def, &built.model_text, &binary, &docs)?;
    Ok(())
}

/// `dist/` belongs to the catalogue: a custom FMU may not overwrite one of
/// its FMUs there.
fn refuse_catalogue_name(o: &Options, name: &str) -> Result<(), String> {
    let Ok(text) = std::fs::read_to_string(o.root.join(CATALOGUE)) else {
        return Ok(());
    };
    match Catalogue::from_json(&text) {
        Ok(cat) if cat.fmus.iter().any(|e| e.name == name) => Err(format!(
            "the custom FMU {name:?} would overwrite the catalogue FMU dist/{name}.fmu: choose another name or --out DIR"
        )),
        _ => Ok(()),
    }
}

/// A custom FMU ready to package.
pub struct Built {
    pub def: FmuDefinition,
    /// The FMU's `resources/model.json`.
    pub model_text: String,
    /// Documentation files to copy into `documentation/`.
    pub documentation: Vec<PathBuf>,
    /// Things worth telling (e.g. a target point that cannot move).
    pub warnings: Vec<String>,
}

/// Reads a config file and its model and builds the FMU definition.
/// Errors name the config file (or the model file) and the bad item.
pub fn load(config: &Path) -> Result<Built, String> {
    let text = std::fs::read_to_string(config)
        .map_err(|e| format!("cannot read {}: {e}", config.display()))?;
    let dir = config.parent().unwrap_or(Path::new(""));
    let cfg =
        CustomConfig::from_json(&text, dir).map_err(|e| format!("{}: {e}", config.display()))?;
    let model_text = std::fs::read_to_string(&cfg.model).map_err(|e| {
        format!(
            "{}: cannot read the model file {}: {e}",
            config.display(),
            cfg.model.display()
        )
    })?;
    let base =
        ModelFile::from_json(&model_text).map_err(|e| format!("{}: {e}", cfg.model.display()))?;
    let base_model = Model::build(&base, ExciterMode::PerFibre)
        .map_err(|e| format!("{}: the model is invalid: {e}", cfg.model.display()))?;
    let file = customise(&cfg, &base, &base_model)
        .map_err(|e| format!("{} (model {}): {e}", config.display(), cfg.model.display()))?;
    let model_text = file.to_json();
    let def = definition(&cfg, &model_text).map_err(|e| format!("{}: {e}", config.display()))?;
    let documentation = match &cfg.documentation {
        Some(d) => d.clone(),
        None => {
            let readme = cfg.model.with_file_name("README.md");
            if readme.is_file() {
                vec![readme]
            } else {
                Vec::new()
            }
        }
    };
    let warnings = fixed_targets(&def)
        .into_iter()
        .map(|k| {
            format!(
                "targets[{k}] (target[{}]) only moves with frame-attached nodes: it cannot follow a target",
                k + 1
            )
        })
        .collect();
    Ok(Built {
        def,
        model_text,
        documentation,
        warnings,
    })
}

/// The FMU definition of a custom model file (JSON text, parsed exactly as
/// the FMU will parse its `resources/model.json`).
pub fn definition(cfg: &CustomConfig, model_text: &str) -> Result<FmuDefinition, String> {
    let config = FmuConfig {
        name: cfg.name.clone(),
        model: "model.json".into(),
        exciters: Exciters::File,
        target_set: TARGET_SET.into(),
    };
    let def = FmuDefinition::from_json(config, model_text)?;
    let mut names = BTreeSet::new();
    for v in &def.variables.variables {
        if !names.insert(v.name.as_str()) {
            return Err(format!(
                "two variables would be named {:?}: rename the exciters",
                v.name
            ));
        }
    }
    Ok(def)
}

/// Indices of the target points whose every weighted node is attached to a
/// frame.
fn fixed_targets(def: &FmuDefinition) -> Vec<usize> {
    let m = &def.model;
    m.target_sets[def.target_set]
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            p.nodes
                .iter()
                .all(|&(n, w)| w.abs() < 1e-12 || m.dof_base[n].is_none())
        })
        .map(|(k, _)| k)
        .collect()
}

/// The custom model file: `base` (already built as `model`) with its target
/// sets replaced by [`TARGET_SET`] and its exciters by the config's, if any.
pub fn customise(cfg: &CustomConfig, base: &ModelFile, model: &Model) -> Result<ModelFile, String> {
    let mut points = Vec::with_capacity(cfg.targets.len());
    for (k, t) in cfg.targets.iter().enumerate() {
        points.push(target_point(model, k, t)?);
    }
    let mut file = base.clone();
    file.target_sets = vec![TargetSetSpec {
        name: TARGET_SET.into(),
        points,
    }];
    if let Some(ex) = &cfg.exciters {
        file.exciters = exciter_specs(base, ex)?;
    }
    let embedded = cfg
        .targets
        .iter()
        .filter(|t| matches!(t, Target::Position(_)))
        .count();
    let mut description = format!(
        "{} Custom FMU {:?} (fmu-build custom): {} target points ({embedded} embedded by position), {}.",
        base.description.trim(),
        cfg.name,
        cfg.targets.len(),
        if cfg.exciters.is_some() {
            format!(
                "{} exciters from the config (replacing the model's)",
                file.exciters.len()
            )
        } else {
            "the model's exciters".to_string()
        }
    );
    if let Some(d) = &cfg.description {
        description.push(' ');
        description.push_str(d.trim());
    }
    file.description = description.trim().to_string();
    Ok(file)
}

/// The model-file target point of `targets[k]`.
pub fn target_point(model: &Model, k: usize, t: &Target) -> Result<TargetPointSpec, String> {
    let item = format!("targets[{k}] (FMU inputs target[{}].x|y|z)", k + 1);
    match *t {
        Target::Node(node) => {
            let n = model.rest.len();
            if node >= n {
                return Err(format!(
                    "{item}: node {node} out of range (the model has {n} nodes, 0-based: 0 … {})",
                    n - 1
                ));
            }
            Ok(TargetPointSpec::Node { node })
        }
        Target::Position(p) => {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(format!("{item}: the position {p:?} is not finite"));
            }
            match embed(model, p) {
                Some((element, natural)) => Ok(TargetPointSpec::Embedded { element, natural }),
                None => {
                    let (node, d) = nearest_node(model, p);
                    Err(format!(
                        "{item}: the position {p:?} m is outside the mesh of model {:?}: no element contains it \
(the nearest node is {node}, {:.3} mm away, at {:?})",
                        model.name,
                        d * 1e3,
                        node_position(model, node)
                    ))
                }
            }
        }
    }
}

/// The first element (lowest index) that contains the rest position `p`,
/// and `p`'s natural coordinates in it.
pub fn embed(model: &Model, p: [f64; 3]) -> Option<(usize, [f64; 3])> {
    model.elements.iter().enumerate().find_map(|(e, el)| {
        let x: Vec<_> = el.nodes.iter().map(|&n| model.rest[n]).collect();
        // the element lies in its nodes' bounding box (trilinear and linear
        // maps stay in the nodes' convex hull): skip Newton for the others
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for xa in &x {
            for d in 0..3 {
                lo[d] = lo[d].min(xa[d]);
                hi[d] = hi[d].max(xa[d]);
            }
        }
        let size = (0..3).map(|d| hi[d] - lo[d]).fold(0.0, f64::max);
        let margin = 1e-6 * size;
        if (0..3).any(|d| p[d] < lo[d] - margin || p[d] > hi[d] + margin) {
            return None;
        }
        natural_coordinates(el.kind, &x, &p.into(), NATURAL_TOLERANCE).map(|xi| (e, xi))
    })
}

fn node_position(model: &Model, n: usize) -> [f64; 3] {
    let x = model.rest[n];
    [x[0], x[1], x[2]]
}

/// The node nearest to `p` and its distance (m).
fn nearest_node(model: &Model, p: [f64; 3]) -> (usize, f64) {
    (0..model.rest.len())
        .map(|n| {
            let x = node_position(model, n);
            let d = (0..3).map(|i| (x[i] - p[i]).powi(2)).sum::<f64>().sqrt();
            (n, d)
        })
        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
}

/// The model-file exciters of the config's exciters, checked against the
/// base model (clear errors before `Model::build` sees them).
fn exciter_specs(base: &ModelFile, exciters: &[CustomExciter]) -> Result<Vec<ExciterSpec>, String> {
    if exciters.is_empty() {
        return Err(
            "exciters is empty: leave the field out to keep the model's own exciters".into(),
        );
    }
    let muscles: Vec<&str> = base.bundles.iter().map(|b| b.name.as_str()).collect();
    let n_fibres = base.fibres.len();
    let mut out: Vec<ExciterSpec> = Vec::with_capacity(exciters.len());
    for (j, ex) in exciters.iter().enumerate() {
        let item = format!("exciters[{j}] {:?}", ex.name);
        if ex.name.trim().is_empty() {
            return Err(format!("exciters[{j}]: the name is empty"));
        }
        if let Some(i) = out.iter().position(|o| o.name == ex.name) {
            return Err(format!(
                "{item}: duplicate exciter name (exciters[{i}] has it too)"
            ));
        }
        for m in &ex.muscles {
            if !muscles.contains(&m.as_str()) {
                return Err(format!(
                    "{item}: unknown muscle {m:?}; the model {:?} has the muscles (bundles): {}",
                    base.name,
                    muscles.join(", ")
                ));
            }
        }
        if let Some(&f) = ex.fibres.iter().find(|&&f| f >= n_fibres) {
            return Err(format!(
                "{item}: fibre index {f} out of range (the model has {n_fibres} fibres, 0-based)"
            ));
        }
        if ex.muscles.is_empty() && ex.fibres.is_empty() {
            return Err(format!(
                "{item}: it drives no fibre (give muscles or fibres)"
            ));
        }
        let mut drives = ex.fibres.iter().copied().collect::<BTreeSet<_>>();
        drives.extend(
            base.fibres
                .iter()
                .enumerate()
                .filter(|(_, f)| ex.muscles.contains(&f.bundle))
                .map(|(i, _)| i),
        );
        if drives.is_empty() {
            return Err(format!("{item}: its muscles have no fibres"));
        }
        if !(ex.weight.is_finite() && ex.weight > 0.0) {
            return Err(format!(
                "{item}: weight must be positive and finite, got {}",
                ex.weight
            ));
        }
        out.push(ExciterSpec {
            name: ex.name.clone(),
            bundles: ex.muscles.clone(),
            fibres: ex.fibres.clone(),
            weight: ex.weight,
        });
    }
    Ok(out)
}

impl CustomConfig {
    /// Parses a config; relative paths are resolved against `dir` (the
    /// config file's folder). Errors name the bad field.
    pub fn from_json(text: &str, dir: &Path) -> Result<CustomConfig, String> {
        let v: Value =
            serde_json::from_str(text).map_err(|e| format!("the config is not valid JSON: {e}"))?;
        let o = object(&v, "the config", &FIELDS)?;
        let name = string(required(o, "name", "the config")?, "name")?.to_string();
        FmuConfig {
            name: name.clone(),
            model: "model.json".into(),
            exciters: Exciters::File,
            target_set: TARGET_SET.into(),
        }
        .validate()
        .map_err(|e| format!("name: {e}"))?;
        let model = string(required(o, "model", "the config")?, "model")?;
        if model.is_empty() {
            return Err("model: the path is empty".into());
        }
        let targets = array(required(o, "targets", "the config")?, "targets")?;
        if targets.is_empty() {
            return Err("targets: there is no target point".into());
        }
        let targets = targets
            .iter()
            .enumerate()
            .map(|(k, t)| parse_target(t, k))
            .collect::<Result<Vec<_>, _>>()?;
        let exciters = match o.get("exciters") {
            None => None,
            Some(e) => Some(
                array(e, "exciters")?
                    .iter()
                    .enumerate()
                    .map(|(j, e)| parse_exciter(e, j))
                    .collect::<Result<Vec<_>, _>>()?,
            ),
        };
        let description = o
            .get("description")
            .map(|d| string(d, "description").map(str::to_string))
            .transpose()?;
        let documentation = match o.get("documentation") {
            None => None,
            Some(d) => Some(
                array(d, "documentation")?
                    .iter()
                    .enumerate()
                    .map(|(i, p)| string(p, &format!("documentation[{i}]")).map(|p| dir.join(p)))
                    .collect::<Result<Vec<_>, _>>()?,
            ),
        };
        Ok(CustomConfig {
            name,
            model: dir.join(model),
            targets,
            exciters,
            description,
            documentation,
        })
    }
}

fn parse_target(v: &Value, k: usize) -> Result<Target, String> {
    let what = format!("targets[{k}]");
    let shape = "expected {\"node\": N} or {\"position\": [x, y, z]}";
    let o = object(v, &what, &["node", "position"]).map_err(|e| format!("{e} ({shape})"))?;
    match (o.get("node"), o.get("position")) {
        (Some(n), None) => Ok(Target::Node(index(n, &format!("{what}.node"))?)),
        (None, Some(p)) => {
            let what = format!("{what}.position");
            let a = array(p, &what)?;
            if a.len() != 3 {
                return Err(format!(
                    "{what}: expected 3 coordinates (m), got {}",
                    a.len()
                ));
            }
            let mut x = [0.0; 3];
            for (d, c) in a.iter().enumerate() {
                x[d] = number(c, &format!("{what}[{d}]"))?;
            }
            Ok(Target::Position(x))
        }
        _ => Err(format!("{what}: {shape}")),
    }
}

fn parse_exciter(v: &Value, j: usize) -> Result<CustomExciter, String> {
    let what = format!("exciters[{j}]");
    let o = object(v, &what, &["name", "muscles", "fibres", "weight"])?;
    let name = string(required(o, "name", &what)?, &format!("{what}.name"))?.to_string();
    let muscles = match o.get("muscles") {
        None => Vec::new(),
        Some(m) => array(m, &format!("{what}.muscles"))?
            .iter()
            .enumerate()
            .map(|(i, m)| string(m, &format!("{what}.muscles[{i}]")).map(str::to_string))
            .collect::<Result<_, _>>()?,
    };
    let fibres = match o.get("fibres") {
        None => Vec::new(),
        Some(f) => array(f, &format!("{what}.fibres"))?
            .iter()
            .enumerate()
            .map(|(i, f)| index(f, &format!("{what}.fibres[{i}]")))
            .collect::<Result<_, _>>()?,
    };
    let weight = match o.get("weight") {
        None => 1.0,
        Some(w) => number(w, &format!("{what}.weight"))?,
    };
    Ok(CustomExciter {
        name,
        muscles,
        fibres,
        weight,
    })
}

fn object<'a>(v: &'a Value, what: &str, fields: &[&str]) -> Result<&'a Map<String, Value>, String> {
    let o = v
        .as_object()
        .ok_or_else(|| format!("{what}: expected an object"))?;
    if let Some(k) = o.keys().find(|k| !fields.contains(&k.as_str())) {
        return Err(format!(
            "{what}: unknown field {k:?} (known: {})",
            fields.join(", ")
        ));
    }
    Ok(o)
}

fn required<'a>(o: &'a Map<String, Value>, field: &str, what: &str) -> Result<&'a Value, String> {
    o.get(field)
        .ok_or_else(|| format!("{what}: the field {field:?} is missing"))
}

fn string<'a>(v: &'a Value, what: &str) -> Result<&'a str, String> {
    v.as_str()
        .ok_or_else(|| format!("{what}: expected a string, got {v}"))
}

fn array<'a>(v: &'a Value, what: &str) -> Result<&'a Vec<Value>, String> {
    v.as_array()
        .ok_or_else(|| format!("{what}: expected an array, got {v}"))
}

fn number(v: &Value, what: &str) -> Result<f64, String> {
    v.as_f64()
        .ok_or_else(|| format!("{what}: expected a number, got {v}"))
}

fn index(v: &Value, what: &str) -> Result<usize, String> {
    v.as_u64()
        .and_then(|i| usize::try_from(i).ok())
        .ok_or_else(|| {
            format!("{what}: expected a 0-based index (a non-negative integer), got {v}")
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use hydrostat_fmu::model::tentacle::tentacle;

    fn repo() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .unwrap()
            .to_path_buf()
    }

    fn tongue() -> (ModelFile, Model) {
        let text = std::fs::read_to_string(repo().join("models/tongue/tongue.json")).unwrap();
        let file = ModelFile::from_json(&text).unwrap();
        let model = Model::build(&file, ExciterMode::PerFibre).unwrap();
        (file, model)
    }

    fn config(text: &str) -> CustomConfig {
        CustomConfig::from_json(text, Path::new("/cfg")).unwrap()
    }

    fn config_err(text: &str) -> String {
        CustomConfig::from_json(text, Path::new("/cfg")).unwrap_err()
    }

    /// Σ_a N_a(ξ) X_a of an embedded point.
    fn position(model: &Model, element: usize, natural: [f64; 3]) -> [f64; 3] {
        let el = &model.elements[element];
        let w = el.kind.shape(natural);
        let mut p = [0.0; 3];
        for (&n, wa) in el.nodes.iter().zip(&w) {
            for (d, pd) in p.iter_mut().enumerate() {
                *pd += wa * model.rest[n][d];
            }
        }
        p
    }

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        (0..3).all(|d| (a[d] - b[d]).abs() <= tol)
    }

    #[test]
    fn an_embedded_position_is_reproduced_by_its_shape_function_weights() {
        let (_, model) = tongue();
        // points inside elements spread over the mesh, at off-centre natural coordinates
        let mut points: Vec<[f64; 3]> = (0..model.elements.len())
            .step_by(37)
            .map(|e| position(&model, e, [0.3, -0.55, 0.8]))
            .collect();
        points.push([0.06, 0.0, 0.098]); // the issue's example
        for p in points {
            let (element, natural) = embed(&model, p).expect("inside the tongue");
            assert!(
                model.elements[element]
                    .kind
                    .contains_natural(natural, NATURAL_TOLERANCE),
                "{natural:?}"
            );
            let w = model.elements[element].kind.shape(natural);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            let got = position(&model, element, natural);
            assert!(close(got, p, 1e-12), "{got:?} vs {p:?}");
            // and the first element that contains it (the lowest index)
            for e in 0..element {
                let x: Vec<_> = model.elements[e]
                    .nodes
                    .iter()
                    .map(|&n| model.rest[n])
                    .collect();
                assert!(
                    natural_coordinates(model.elements[e].kind, &x, &p.into(), NATURAL_TOLERANCE)
                        .is_none(),
                    "element {e} < {element} contains {p:?}"
                );
            }
        }
    }

    #[test]
    fn a_point_on_shared_faces_goes_to_the_first_element_that_has_it() {
        let (_, model) = tongue();
        // an interior node: shared by up to 8 hexahedra, it is a corner of each
        let node = model.elements[370].nodes[6];
        let p = node_position(&model, node);
        let sharing: Vec<usize> = (0..model.elements.len())
            .filter(|&e| model.elements[e].nodes.contains(&node))
            .collect();
        assert!(sharing.len() > 1, "{sharing:?}");
        let (element, natural) = embed(&model, p).unwrap();
        assert_eq!(element, sharing[0]);
        assert!(close(position(&model, element, natural), p, 1e-12));
        // the mid-point of a face shared by two elements
        let a = position(&model, element, [1.0, 0.0, 0.0]);
        let (e2, xi2) = embed(&model, a).unwrap();
        assert!(e2 <= element);
        assert!(close(position(&model, e2, xi2), a, 1e-12));
    }

    #[test]
    fn a_point_outside_the_mesh_is_an_error_naming_it() {
        let (file, model) = tongue();
        let cfg = config(
            r#"{"name": "t", "model": "m.json", "targets": [{"node": 3}, {"position": [0.2, 0.01, 0.1]}]}"#,
        );
        let e = customise(&cfg, &file, &model).unwrap_err();
        assert!(
            e.contains("targets[1]")
                && e.contains("target[2]")
                && e.contains("[0.2, 0.01, 0.1]")
                && e.contains("outside the mesh")
                && e.contains("nearest node")
                && e.contains(" mm away"),
            "{e}"
        );
        // just outside the surface: 0.1 mm beyond the node of smallest x
        let tip = (0..model.rest.len())
            .min_by(|&a, &b| model.rest[a][0].total_cmp(&model.rest[b][0]))
            .unwrap();
        let x = node_position(&model, tip);
        assert!(embed(&model, x).is_some());
        assert!(embed(&model, [x[0] - 1e-4, x[1], x[2]]).is_none());
        let e = target_point(&model, 0, &Target::Position([f64::NAN, 0.0, 0.0])).unwrap_err();
        assert!(e.contains("not finite"), "{e}");
    }

    #[test]
    fn node_targets_and_their_range() {
        let (file, model) = tongue();
        let cfg = config(
            r#"{"name": "t", "model": "m.json", "targets": [{"node": 339}, {"position": [0.06, 0.0, 0.098]}]}"#,
        );
        let out = customise(&cfg, &file, &model).unwrap();
        assert_eq!(out.target_sets.len(), 1);
        let set = &out.target_sets[0];
        assert_eq!(set.name, TARGET_SET);
        assert_eq!(set.points[0], TargetPointSpec::Node { node: 339 });
        assert!(matches!(set.points[1], TargetPointSpec::Embedded { .. }));
        assert_eq!(out.exciters, file.exciters, "no exciters: the model's own");
        let e = target_point(&model, 4, &Target::Node(948)).unwrap_err();
        assert!(
            e.contains("targets[4]") && e.contains("node 948") && e.contains("948 nodes"),
            "{e}"
        );
    }

    #[test]
    fn exciters_from_muscles_and_fibres_and_their_errors() {
        let (file, model) = tongue();
        let base = r#"{"name": "t", "model": "m.json", "targets": [{"node": 339}], "exciters": "#;
        let with = |ex: &str| config(&format!("{base}{ex}}}"));
        let cfg = with(
            r#"[{"name": "SL", "muscles": ["SL"]}, {"name": "GG", "muscles": ["GGP_L", "GGP_R", "GGM_L", "GGM_R"], "weight": 2},
                {"name": "few", "fibres": [0, 5, 9]}]"#,
        );
        let out = customise(&cfg, &file, &model).unwrap();
        let built = Model::build(&out, ExciterMode::File).unwrap();
        let names: Vec<&str> = built.exciters.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["SL", "GG", "few"]);
        assert_eq!(built.exciters[2].fibres, [0, 5, 9]);
        assert_eq!(built.exciters[1].weight, 2.0);
        let gg: usize = ["GGP_L", "GGP_R", "GGM_L", "GGM_R"]
            .iter()
            .map(|b| {
                built
                    .bundles
                    .iter()
                    .find(|x| x.name == *b)
                    .unwrap()
                    .fibres
                    .len()
            })
            .sum();
        assert_eq!(built.exciters[1].fibres.len(), gg);

        let err = |ex: &str| customise(&with(ex), &file, &model).unwrap_err();
        let e = err(
            r#"[{"name": "SL", "muscles": ["SL"]}, {"name": "X", "muscles": ["GGP_L", "XYZ"]}]"#,
        );
        assert!(
            e.contains("exciters[1] \"X\"")
                && e.contains("unknown muscle \"XYZ\"")
                && e.contains("GGP_L, GGP_R")
                && e.contains("SL"),
            "{e}"
        );
        let e = err(r#"[{"name": "few", "fibres": [0, 1574]}]"#);
        assert!(
            e.contains("fibre index 1574 out of range") && e.contains("1574 fibres"),
            "{e}"
        );
        let e = err(r#"[{"name": "A", "muscles": ["SL"]}, {"name": "A", "fibres": [1]}]"#);
        assert!(
            e.contains("exciters[1] \"A\": duplicate exciter name") && e.contains("exciters[0]"),
            "{e}"
        );
        assert!(err(r#"[{"name": "A"}]"#).contains("drives no fibre"));
        assert!(err(r#"[{"name": "A", "fibres": [1], "weight": 0}]"#).contains("weight"));
        assert!(err("[]").contains("leave the field out"));
    }

    #[test]
    fn config_errors_name_the_field() {
        let ok = r#""model": "m.json", "targets": [{"node": 1}]"#;
        assert!(config_err(&format!(r#"{{"name": "9lives", {ok}}}"#)).contains("C identifier"));
        assert!(config_err(&format!(r#"{{"name": "a-b", {ok}}}"#)).contains("C identifier"));
        assert!(config_err(&format!(r#"{{"name": "a", {ok}, "extra": 1}}"#))
            .contains("unknown field \"extra\""));
        assert!(
            config_err(r#"{"name": "a", "model": "m.json", "targets": []}"#)
                .contains("no target point")
        );
        assert!(config_err(r#"{"name": "a", "targets": [{"node": 1}]}"#).contains("\"model\""));
        let e = config_err(
            r#"{"name": "a", "model": "m", "targets": [{"node": 1, "position": [0, 0, 0]}]}"#,
        );
        assert!(e.contains("targets[0]") && e.contains("position"), "{e}");
        let e = config_err(r#"{"name": "a", "model": "m", "targets": [{"node": -1}]}"#);
        assert!(
            e.contains("targets[0].node") && e.contains("0-based"),
            "{e}"
        );
        let e = config_err(r#"{"name": "a", "model": "m", "targets": [{"position": [0, 0]}]}"#);
        assert!(
            e.contains("targets[0].position") && e.contains("3 coordinates"),
            "{e}"
        );
        let e = config_err(
            r#"{"name": "a", "model": "m", "targets": [{"node": 1}], "exciters": [{"name": "x", "muscle": ["SL"]}]}"#,
        );
        assert!(e.contains("exciters[0]") && e.contains("\"muscle\""), "{e}");
        // paths: relative to the config's folder, absolute ones kept
        let c = config(
            r#"{"name": "a", "model": "../m.json", "targets": [{"node": 1}], "documentation": ["doc.md"]}"#,
        );
        assert_eq!(c.model, Path::new("/cfg/../m.json"));
        assert_eq!(c.documentation, Some(vec![PathBuf::from("/cfg/doc.md")]));
        let c = config(r#"{"name": "a", "model": "/abs/m.json", "targets": [{"node": 1}]}"#);
        assert_eq!(c.model, Path::new("/abs/m.json"));
        assert_eq!(c.exciters, None);
        assert_eq!(c.documentation, None);
    }

    #[test]
    fn the_example_config_builds() {
        let built = load(&repo().join("fmu-build/custom-example.json")).unwrap();
        let def = &built.def;
        assert_eq!(def.config.name, "tongue_ema");
        assert_eq!(def.config.target_set, TARGET_SET);
        assert!(def.variables.n_points >= 2);
        assert!(built.warnings.is_empty(), "{:?}", built.warnings);
        assert!(
            built.documentation.iter().any(|d| d.ends_with("README.md")),
            "{:?}",
            built.documentation
        );
        // the packaged model file is what the FMU will load
        let again = FmuDefinition::from_json(def.config.clone(), &built.model_text).unwrap();
        assert_eq!(again.guid, def.guid);
    }

    #[test]
    fn packages_a_custom_fmu_like_the_catalogue_ones() {
        let dir = std::env::temp_dir().join(format!("fmu-build custom {}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("models")).unwrap();
        let mut file = tentacle();
        file.target_sets.clear(); // the custom set replaces them anyway
        std::fs::write(dir.join("models/t.json"), file.to_json()).unwrap();
        std::fs::write(dir.join("models/README.md"), "# t\n").unwrap();
        let cfg = dir.join("cfg.json");
        std::fs::write(
            &cfg,
            r#"{"name": "t_custom", "model": "models/t.json",
                "targets": [{"node": 5}, {"position": [0.05, 0.0, 0.0]}],
                "exciters": [{"name": "longs", "muscles": ["long_rp", "long_lp"]}, {"name": "f", "fibres": [3]}]}"#,
        )
        .unwrap();
        let lib = dir.join("fake.so");
        std::fs::write(&lib, b"not really a library").unwrap();
        let args: Vec<String> = [
            "custom",
            cfg.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
            "--lib",
            lib.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec();
        crate::run(&args).unwrap();
        let mut z = crate::tests::open_fmu(
            &dir.join("out/t_custom.fmu"),
            "t_custom",
            &["documentation/README.md"],
        );
        let read = crate::tests::read_entry;
        let config = FmuConfig::from_json(&read(&mut z, "resources/fmu.json")).unwrap();
        assert_eq!(config.target_set, TARGET_SET);
        let def = FmuDefinition::from_json(config, &read(&mut z, "resources/model.json")).unwrap();
        assert_eq!(def.variables.n_points, 2);
        assert_eq!(def.model.n_exciters(), 2);
        let xml = read(&mut z, "modelDescription.xml");
        assert!(
            xml.contains(&def.guid) && xml.contains("activation.longs"),
            "{xml}"
        );
        // a bad config stops before anything is written
        std::fs::write(
            &cfg,
            r#"{"name": "t_bad", "model": "models/t.json", "targets": [{"position": [1, 1, 1]}]}"#,
        )
        .unwrap();
        let mut bad = args.clone();
        bad[5] = "/nonexistent/lib.so".into();
        let e = crate::run(&bad).unwrap_err();
        assert!(
            e.contains("cfg.json") && e.contains("outside the mesh"),
            "{e}"
        );
        assert!(!dir.join("out/t_bad.fmu").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
