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

/// `resources/fmu.json`.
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
        let c: FmuConfig = serde_json::from_str(text).map_err(|e| e.to_string())?;
        c.validate()?;
        Ok(c)
    }

    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("config serialises");
        s.push('\n');
        s
    }

    /// The name must be a C identifier (it names the shared library and,
    /// for source FMUs, prefixes the functions).
    pub fn validate(&self) -> Result<(), String> {
        let mut chars = self.name.chars();
        let ok = matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(format!(
                "FMU name {:?} is not a C identifier (letters, digits, _)",
                self.name
            ));
        }
        if self.model.is_empty() {
            return Err("the model file name is empty".into());
        }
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

/// The FMUs to build (`fmu-build/fmus.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Catalogue {
    pub fmus: Vec<CatalogueEntry>,
}

impl Catalogue {
    pub fn from_json(text: &str) -> Result<Catalogue, String> {
        let c: Catalogue = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let mut names = std::collections::BTreeSet::new();
        for e in &c.fmus {
            e.config().validate()?;
            if !names.insert(e.name.clone()) {
                return Err(format!("FMU {:?} is listed twice", e.name));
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
}
