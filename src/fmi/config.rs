//! What makes one FMU: its name (the `modelIdentifier`), the model file,
//! how the exciters are formed and which target set the inputs drive.
//!
//! Inside an FMU this is `resources/fmu.json`:
//!
//! ```json
//! {"name": "tentacle", "model": "model.json", "exciters": "file", "target_set": "tip"}
//! ```
//!
//! `model` is a path relative to the `resources/` folder; `exciters` is
//! `"file"` (the exciters of the model file) or `"per_fibre"` (one exciter
//! per fibre segment). The list of FMUs that `fmu-build` packages is a
//! [`Catalogue`] (`fmu-build/fmus.json`): the same fields plus the model's
//! path in the repository. A new FMU (the tongue, say) is one more entry.
//!
//! One library serves every FMU: `fmu.json`'s optional `kind` says which
//! model an FMU is. `"tissue"` (the default, so the files above stay valid)
//! is the FEM tissue ([`FmuConfig`]); `"hinge"` is a rigid body on a hinge
//! ([`HingeConfig`], `jaw.fmu`):
//!
//! ```json
//! {"kind": "hinge", "name": "jaw", "model": "model.json"}
//! ```
//!
//! The catalogue lists the hinge FMUs under `hinges` and the SSP systems
//! that couple a hinge FMU with a tissue FMU under `systems`.

#![forbid(unsafe_code)]

use crate::model::ExciterMode;
use serde::{Deserialize, Serialize};

/// The name of the configuration file inside `resources/`.
pub const CONFIG_FILE: &str = "fmu.json";

/// How exciters are formed (`ExciterMode` in the model).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Exciters {
    File,
    PerFibre,
}

impl Exciters {
    pub fn mode(self) -> ExciterMode {
        match self {
            Exciters::File => ExciterMode::File,
            Exciters::PerFibre => ExciterMode::PerFibre,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Exciters::File => "file",
            Exciters::PerFibre => "per_fibre",
        }
    }
}

/// Which model an FMU is (`fmu.json`'s `kind`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// the FEM tissue with its controller ([`FmuConfig`])
    #[default]
    Tissue,
    /// a rigid body on a hinge ([`HingeConfig`])
    Hinge,
}

/// The `kind` of an `fmu.json` text (absent: [`Kind::Tissue`]).
pub fn kind_of(text: &str) -> Result<Kind, String> {
    #[derive(Deserialize)]
    struct Probe {
        #[serde(default)]
        kind: Kind,
    }
    let p: Probe = serde_json::from_str(text).map_err(|e| e.to_string())?;
    Ok(p.kind)
}

fn c_identifier(name: &str) -> Result<(), String> {
    if crate::model::names::is_identifier(name) {
        Ok(())
    } else {
        Err(format!(
            "FMU name {name:?} is not a C identifier (letters, digits, _)"
        ))
    }
}

/// The text of a configuration: pretty JSON and a final newline.
fn pretty_json(c: &impl Serialize) -> String {
    let mut s = serde_json::to_string_pretty(c).expect("config serialises");
    s.push('\n');
    s
}

/// Every configuration's checks: the name a C identifier, a model file.
fn name_and_model(name: &str, model: &str) -> Result<(), String> {
    c_identifier(name)?;
    if model.is_empty() {
        return Err("the model file name is empty".into());
    }
    Ok(())
}

/// `resources/fmu.json` of a hinge FMU.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HingeConfig {
    /// always [`Kind::Hinge`]
    pub kind: Kind,
    /// the FMU's name and `modelIdentifier` (a C identifier)
    pub name: String,
    /// the hinge file (`models/jaw/jaw.json` format), relative to `resources/`
    pub model: String,
}

impl HingeConfig {
    pub fn from_json(text: &str) -> Result<HingeConfig, String> {
        let c: HingeConfig = serde_json::from_str(text).map_err(|e| e.to_string())?;
        c.validate()?;
        Ok(c)
    }

    pub fn to_json(&self) -> String {
        pretty_json(self)
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.kind != Kind::Hinge {
            return Err("a hinge FMU configuration needs \"kind\": \"hinge\"".into());
        }
        name_and_model(&self.name, &self.model)
    }
}

/// `resources/fmu.json` of a tissue FMU (an explicit `"kind": "tissue"`
/// is accepted and not written).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuConfig {
    /// The FMU's name and `modelIdentifier` (a C identifier).
    pub name: String,
    /// The model file, relative to `resources/`.
    pub model: String,
    pub exciters: Exciters,
    pub target_set: String,
}

impl FmuConfig {
    pub fn from_json(text: &str) -> Result<FmuConfig, String> {
        let mut v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        if let Some(obj) = v.as_object_mut() {
            match obj.get("kind").and_then(|k| k.as_str()) {
                None if !obj.contains_key("kind") => {}
                Some("tissue") => {
                    obj.remove("kind");
                }
                _ => {
                    return Err(format!(
                        "kind {} is not \"tissue\": this is not a tissue FMU configuration",
                        obj["kind"]
                    ))
                }
            }
        }
        let c: FmuConfig = serde_json::from_value(v).map_err(|e| e.to_string())?;
        c.validate()?;
        Ok(c)
    }

    pub fn to_json(&self) -> String {
        pretty_json(self)
    }

    /// The name must be a C identifier (it names the shared library and,
    /// for source FMUs, prefixes the functions).
    pub fn validate(&self) -> Result<(), String> {
        name_and_model(&self.name, &self.model)?;
        if self.target_set.is_empty() {
            return Err("the target set name is empty".into());
        }
        Ok(())
    }
}

/// One FMU of the catalogue.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CatalogueEntry {
    pub name: String,
    /// The model file, relative to the repository root.
    pub model_source: String,
    pub exciters: Exciters,
    pub target_set: String,
    /// Optional extra documentation (Markdown, relative to the repository
    /// root) copied into the FMU's `documentation/`.
    #[serde(default)]
    pub documentation: Option<String>,
}

impl CatalogueEntry {
    /// The configuration written into the FMU (`model.json` beside it).
    pub fn config(&self) -> FmuConfig {
        FmuConfig {
            name: self.name.clone(),
            model: "model.json".into(),
            exciters: self.exciters,
            target_set: self.target_set.clone(),
        }
    }
}

/// One hinge FMU of the catalogue (`hinges`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HingeEntry {
    pub name: String,
    /// the hinge file, relative to the repository root
    pub model_source: String,
    /// optional extra documentation (Markdown, relative to the repository root)
    #[serde(default)]
    pub documentation: Option<String>,
}

impl HingeEntry {
    /// The configuration written into the FMU (`model.json` beside it).
    pub fn config(&self) -> HingeConfig {
        HingeConfig {
            kind: Kind::Hinge,
            name: self.name.clone(),
            model: "model.json".into(),
        }
    }
}

/// An SSP system of the catalogue (`systems`): a hinge FMU and a tissue FMU
/// coupled through one attachment frame of the tissue (the hinge's pose
/// drives the frame, the frame's wrench loads the hinge).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemEntry {
    /// the `.ssp` file's name
    pub name: String,
    /// the hinge FMU (a name of `hinges`), also the component's name
    pub hinge: String,
    /// the tissue FMU (a name of `fmus`), also the component's name
    pub tissue: String,
    /// the tissue's attachment frame the hinge moves (e.g. `jaw`)
    pub frame: String,
    /// the tissue's `mode` in the system (0 inverse, 1 forward)
    pub tissue_mode: i32,
    /// the default experiment: stop time and communication step (s)
    pub stop_time: f64,
    pub step_size: f64,
}

/// The FMUs to build (`fmu-build/fmus.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Catalogue {
    pub fmus: Vec<CatalogueEntry>,
    #[serde(default)]
    pub hinges: Vec<HingeEntry>,
    #[serde(default)]
    pub systems: Vec<SystemEntry>,
}

impl Catalogue {
    pub fn from_json(text: &str) -> Result<Catalogue, String> {
        let c: Catalogue = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let mut names = std::collections::BTreeSet::new();
        // (an entry's config always names `model.json`: the file it is
        // built from is its `model_source`, checked here)
        let mut entry = |name: &str, source: &str| {
            if source.is_empty() {
                return Err(format!("FMU {name:?}: its model_source is empty"));
            }
            if !names.insert(name.to_string()) {
                return Err(format!("FMU {name:?} is listed twice"));
            }
            Ok(())
        };
        for e in &c.fmus {
            e.config().validate()?;
            entry(&e.name, &e.model_source)?;
        }
        for e in &c.hinges {
            e.config().validate()?;
            entry(&e.name, &e.model_source)?;
        }
        for s in &c.systems {
            c_identifier(&s.name).map_err(|e| format!("system: {e}"))?;
            if !c.hinges.iter().any(|h| h.name == s.hinge) {
                return Err(format!(
                    "system {:?}: {:?} is not a hinge FMU of the catalogue",
                    s.name, s.hinge
                ));
            }
            if !c.fmus.iter().any(|f| f.name == s.tissue) {
                return Err(format!(
                    "system {:?}: {:?} is not a tissue FMU of the catalogue",
                    s.name, s.tissue
                ));
            }
            if !(0..=1).contains(&s.tissue_mode) {
                return Err(format!(
                    "system {:?}: tissue_mode {} is not 0 or 1",
                    s.name, s.tissue_mode
                ));
            }
            if !(s.step_size > 0.0 && s.stop_time > s.step_size) {
                return Err(format!(
                    "system {:?}: step_size and stop_time must be positive, stop > step",
                    s.name
                ));
            }
        }
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_round_trip_and_checks() {
        let c = FmuConfig::from_json(r#"{"name": "tentacle", "model": "model.json", "exciters": "per_fibre", "target_set": "tip"}"#)
            .unwrap();
        assert_eq!(c.exciters, Exciters::PerFibre);
        assert_eq!(FmuConfig::from_json(&c.to_json()).unwrap(), c);
        assert!(FmuConfig::from_json(
            r#"{"name": "9x", "model": "m", "exciters": "file", "target_set": "t"}"#
        )
        .is_err());
        assert!(FmuConfig::from_json(
            r#"{"name": "x", "model": "m", "exciters": "all", "target_set": "t"}"#
        )
        .is_err());
    }

    #[test]
    fn kinds() {
        assert_eq!(kind_of(r#"{"name": "t"}"#).unwrap(), Kind::Tissue);
        assert_eq!(kind_of(r#"{"kind": "hinge"}"#).unwrap(), Kind::Hinge);
        assert!(kind_of(r#"{"kind": "bone"}"#).is_err());
        let t = r#"{"kind": "tissue", "name": "t", "model": "m", "exciters": "file", "target_set": "tip"}"#;
        assert_eq!(FmuConfig::from_json(t).unwrap().name, "t");
        let h = r#"{"kind": "hinge", "name": "jaw", "model": "model.json"}"#;
        assert!(FmuConfig::from_json(h).is_err());
        let c = HingeConfig::from_json(h).unwrap();
        assert_eq!(HingeConfig::from_json(&c.to_json()).unwrap(), c);
        assert!(
            HingeConfig::from_json(r#"{"kind": "tissue", "name": "jaw", "model": "m"}"#).is_err()
        );
        assert!(
            HingeConfig::from_json(r#"{"kind": "hinge", "name": "1jaw", "model": "m"}"#).is_err()
        );
    }

    /// A catalogue with one tissue FMU, one hinge FMU and one system, with
    /// `edit` applied to its JSON value.
    fn catalogue(edit: impl FnOnce(&mut serde_json::Value)) -> Result<Catalogue, String> {
        let mut v = serde_json::json!({
            "fmus": [{"name": "jaw_tissue", "model_source": "m.json",
                      "exciters": "file", "target_set": "tip"}],
            "hinges": [{"name": "jaw", "model_source": "jaw.json"}],
            "systems": [{"name": "jaw_system", "hinge": "jaw", "tissue": "jaw_tissue",
                         "frame": "jaw", "tissue_mode": 1, "stop_time": 0.5,
                         "step_size": 0.01}]
        });
        edit(&mut v);
        Catalogue::from_json(&v.to_string())
    }

    #[test]
    fn a_catalogue_names_its_bad_entries() {
        assert!(catalogue(|_| {}).is_ok());
        let refused = |edit: fn(&mut serde_json::Value), why: &str| {
            let e = catalogue(edit).expect_err(why);
            assert!(e.contains(why), "{why}: {e}");
        };
        refused(
            |v| v["hinges"][0]["name"] = "jaw_tissue".into(),
            "\"jaw_tissue\" is listed twice",
        );
        refused(
            |v| {
                let fmu = v["fmus"][0].clone();
                v["fmus"].as_array_mut().unwrap().push(fmu)
            },
            "\"jaw_tissue\" is listed twice",
        );
        refused(
            |v| v["fmus"][0]["target_set"] = "".into(),
            "the target set name is empty",
        );
        // (regression: an empty model_source was accepted, and failed
        // only when fmu-build read the repository root as the model)
        refused(
            |v| v["fmus"][0]["model_source"] = "".into(),
            "FMU \"jaw_tissue\": its model_source is empty",
        );
        refused(
            |v| v["hinges"][0]["model_source"] = "".into(),
            "FMU \"jaw\": its model_source is empty",
        );
        refused(
            |v| v["systems"][0]["hinge"] = "skull".into(),
            "\"skull\" is not a hinge FMU",
        );
        refused(
            |v| v["systems"][0]["tissue"] = "jaw".into(),
            "\"jaw\" is not a tissue FMU",
        );
        refused(
            |v| v["systems"][0]["tissue_mode"] = 2.into(),
            "tissue_mode 2 is not 0 or 1",
        );
        refused(
            |v| v["systems"][0]["tissue_mode"] = (-1).into(),
            "tissue_mode -1 is not 0 or 1",
        );
        refused(|v| v["systems"][0]["step_size"] = 0.0.into(), "stop > step");
        refused(
            |v| v["systems"][0]["stop_time"] = 0.01.into(),
            "stop > step",
        );
        refused(
            |v| v["systems"][0]["name"] = "2jaw".into(),
            "system: FMU name \"2jaw\"",
        );
        assert!(catalogue(|v| v["systems"][0]["tissue_mode"] = 0.into()).is_ok());
    }
}
