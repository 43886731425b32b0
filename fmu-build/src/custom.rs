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
        // the folder a relative `model` was taken from, spelled out
        let folder = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
        format!(
            "{}: cannot read the model file {} (a relative model path is relative to the config file's folder, {}): {e}",
            config.display(),
            cfg.model.display(),
            folder.display()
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
mod tests;
