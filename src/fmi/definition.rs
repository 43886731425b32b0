//! One FMU's definition: its configuration, the built model, the target set
//! and the variable table, and the GUID that ties an FMU's binary to its
//! `modelDescription.xml`.

#![forbid(unsafe_code)]

use super::config::FmuConfig;
use super::variables::VariableTable;
use crate::model::{fnv1a, Model};
use std::sync::Arc;

/// Version of the variable layout and FMU semantics; part of the GUID, so
/// a change of layout gives a new GUID.
/// 3: the parameters matrix_reuse (vr 15) and threads (vr 16).
pub const LAYOUT_VERSION: u32 = 3;

pub struct FmuDefinition {
    pub config: FmuConfig,
    pub model: Arc<Model>,
    /// index into `model.target_sets`
    pub target_set: usize,
    pub variables: VariableTable,
    pub guid: String,
}

impl FmuDefinition {
    /// Parses and builds the model of `config` from JSON text. Errors name
    /// the bad item of the model file.
    pub fn from_json(config: FmuConfig, model_json: &str) -> Result<FmuDefinition, String> {
        config.validate()?;
        let model =
            Model::from_json(model_json, config.exciters.mode()).map_err(|e| e.to_string())?;
        FmuDefinition::new(config, model)
    }

    pub fn new(config: FmuConfig, model: Model) -> Result<FmuDefinition, String> {
        let target_set = model
            .target_sets
            .iter()
            .position(|t| t.name == config.target_set)
            .ok_or_else(|| {
                let names: Vec<_> = model.target_sets.iter().map(|t| t.name.as_str()).collect();
                format!(
                    "model {:?} has no target set {:?} (it has: {})",
                    model.name,
                    config.target_set,
                    names.join(", ")
                )
            })?;
        if model.n_exciters() == 0 {
            return Err(format!("model {:?} has no exciters", model.name));
        }
        let variables = VariableTable::new(&model, target_set)?;
        let guid = guid(&config, &model);
        Ok(FmuDefinition {
            config,
            model: Arc::new(model),
            target_set,
            variables,
            guid,
        })
    }
}

/// `{8-4-4-4-12}` hex digits from two FNV-1a hashes of the layout version,
/// the configuration and the model hash.
pub fn guid(config: &FmuConfig, model: &Model) -> String {
    let key = format!(
        "hydrostat-fmu|layout {LAYOUT_VERSION}|{}|{}|{}|{:016x}",
        config.name,
        config.exciters.name(),
        config.target_set,
        model.hash
    );
    guid_of_key(&key)
}

/// `{8-4-4-4-12}` hex digits from two FNV-1a hashes of `key` (every kind
/// of FMU makes its key of its layout version, configuration and model).
pub fn guid_of_key(key: &str) -> String {
    let a = fnv1a(key.as_bytes());
    let b = fnv1a(format!("{key}|second half").as_bytes());
    let hex = format!("{a:016x}{b:016x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}
