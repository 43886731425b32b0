//! The tissue instance's FMU state: what `fmi2GetFMUstate` saves (the
//! simulation's snapshot, the parameters, the input bookkeeping and the
//! session clock), restores and (de)serialises.

#![forbid(unsafe_code)]

use super::Instance;
use crate::fmi::saved_state::SavedState;
use crate::fmi::session::{FmiError, FmiResult};
use crate::fmi::types::Status;

impl Instance {
    pub fn save(&self) -> SavedState {
        SavedState {
            model_hash: self.def.model.hash,
            clock: self.session.clock(),
            settings: self.settings.clone(),
            value_set: self.value_set.clone(),
            derivative_set: self.derivative_set.clone(),
            pose_history: self.pose_history.clone(),
            snapshot: self.sim.snapshot(),
        }
    }

    pub fn restore(&mut self, s: &SavedState) -> FmiResult<Status> {
        if s.model_hash != self.def.model.hash {
            return Err(FmiError::rejected("the FMU state belongs to another model"));
        }
        if s.value_set.len() != self.value_set.len()
            || s.derivative_set.len() != self.derivative_set.len()
            || s.pose_history.len() != self.pose_history.len()
        {
            return Err(FmiError::rejected(
                "the FMU state does not fit this model (target counts differ)",
            ));
        }
        // what can be refused is checked before anything changes
        s.settings
            .target_frame_index(self.def.model.frames.len())
            .map_err(FmiError::rejected)?;
        self.sim.restore(&s.snapshot).map_err(FmiError::rejected)?;
        s.settings
            .apply(&mut self.sim)
            .map_err(|e| FmiError::failed(format!("restoring the parameters failed: {e}")))?;
        self.settings = s.settings.clone();
        self.value_set.clone_from(&s.value_set);
        self.derivative_set.clone_from(&s.derivative_set);
        self.pose_history.clone_from(&s.pose_history);
        self.session.restore(&s.clock, self.sim.state.time);
        Ok(Status::Ok)
    }

    pub fn deserialize(&self, bytes: &[u8]) -> FmiResult<SavedState> {
        let s = SavedState::from_bytes(bytes, self.def.model.hash, &self.defaults)
            .map_err(FmiError::rejected)?;
        let snap = &s.snapshot;
        let model = &self.def.model;
        let fits = snap.state.q.len() == model.rest.len()
            && snap.state.u.len() == model.rest.len()
            && snap.state.activation.len() == model.n_exciters()
            && snap.excitation.len() == model.n_exciters()
            && snap.targets.len() == self.def.variables.n_points
            && snap.target_velocities.len() == self.def.variables.n_points
            && s.value_set.len() == self.value_set.len()
            && s.pose_history.len() == self.pose_history.len()
            && snap.state.frames.len() == model.frames.len();
        if !fits {
            return Err(FmiError::rejected(
                "the saved state's sizes do not fit this model",
            ));
        }
        s.settings
            .target_frame_index(model.frames.len())
            .map_err(|e| FmiError::rejected(format!("saved parameter: {e}")))?;
        if let Some(field) = snap.invalid_field() {
            return Err(FmiError::rejected(format!(
                "the saved state is not finite (or not valid) in its {field}"
            )));
        }
        Ok(s)
    }
}
