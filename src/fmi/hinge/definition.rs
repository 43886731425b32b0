//! A hinge FMU's definition: its configuration, the hinge, the variable
//! table, the GUID that ties the binary to its `modelDescription.xml`, and
//! that `modelDescription.xml`.

#![forbid(unsafe_code)]

use super::variables::{hinge_table, HingeBinding, HingeTable, HINGE_UNITS};
use crate::fmi::config::{HingeConfig, CONFIG_FILE};
use crate::fmi::definition::guid_of_key;
use crate::fmi::model_description::{write_model_description, Identity};
use crate::fmi::variables::Causality;
use crate::hinge::Hinge;
use std::sync::Arc;

/// Version of the hinge variable layout; part of the GUID.
pub const HINGE_LAYOUT_VERSION: u32 = 1;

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
        let variables = hinge_table(&config.name, &hinge)?;
        let guid = guid_of_key(&format!(
            "hydrostat-fmu|hinge layout {HINGE_LAYOUT_VERSION}|{}|{:016x}",
            config.name, hinge.hash
        ));
        Ok(HingeDefinition {
            config,
            hinge: Arc::new(hinge),
            variables,
            guid,
        })
    }

    /// Reads `fmu.json` and the hinge file from a resources folder.
    pub fn load(dir: &std::path::Path) -> Result<HingeDefinition, String> {
        let path = dir.join(CONFIG_FILE);
        let text = crate::fmi::resources::read_resource(&path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let config = HingeConfig::from_json(&text).map_err(|e| {
            format!(
                "{} is not a valid hinge FMU configuration: {e}",
                path.display()
            )
        })?;
        let model_path = dir.join(&config.model);
        let model = crate::fmi::resources::read_resource(&model_path)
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
        write_model_description(
            &Identity {
                name: &self.config.name,
                guid: &self.guid,
                description: &description,
                can_interpolate_inputs: false,
            },
            &HINGE_UNITS,
            &self.variables.variables,
            // load_torque is computed from the current inputs (direct
            // feedthrough); the other outputs are the state after the step
            |v| match v.binding {
                HingeBinding::LoadTorque => self.input_indices(),
                _ => Vec::new(),
            },
            // the outputs start from the rest state q = q' = 0; q_ref
            // depends on amplitude, start, duration (indices 3–5), the
            // drive torque on drive_on … kd (2–7), load_torque on the inputs
            |v| match v.binding {
                HingeBinding::AngleRef => (3..=5).collect(),
                HingeBinding::DriveTorque => (2..=7).collect(),
                HingeBinding::LoadTorque => self.input_indices(),
                _ => Vec::new(),
            },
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
