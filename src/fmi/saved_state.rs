//! FMU states (`fmi2GetFMUstate`) and their serialised form.
//!
//! An FMU state holds everything that changes during a run: the
//! simulation snapshot (positions, velocities, activations, time, targets
//! and their velocities, excitations, last step summary), the parameter
//! values, which inputs were set since the last step, the experiment's
//! start and stop times, the last successful time and the state-machine
//! state it was taken in (restoring a state taken in stepComplete brings an
//! instance in error or stepFailed back to stepComplete, as the standard
//! intends).
//!
//! Serialised form (little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `HSTATFMU` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 4 | zero |
//! | 8 | model hash (the model file and exciter mode) |
//! | 8 | payload length |
//! | 8 | checksum: FNV-1a 64 of the 32 bytes above and the payload |
//! | n | payload |
//!
//! Bytes with another magic, another format version, a wrong checksum or
//! length (corrupted or truncated) or another model's hash are refused with
//! a message saying which.

#![forbid(unsafe_code)]

use super::state_machine::MachineState;
use super::variables::Settings;
use crate::model::fnv1a;
use crate::sim::Snapshot;

pub const MAGIC: &[u8; 8] = b"HSTATFMU";
pub const FORMAT_VERSION: u32 = 2;
const HEADER: usize = 40;

/// A saved FMU state.
#[derive(Clone, Debug, PartialEq)]
pub struct SavedState {
    pub model_hash: u64,
    pub machine: MachineState,
    pub settings: Settings,
    /// per target coordinate, then per frame pose component: set since the
    /// last step / its derivative set
    pub value_set: Vec<bool>,
    pub derivative_set: Vec<bool>,
    /// per frame pose component: (time, value) of the last value set
    pub pose_history: Vec<Option<(f64, f64)>>,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub last_successful_time: f64,
    pub snapshot: Snapshot,
}

impl SavedState {
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Vec::new();
        p.extend_from_slice(&self.machine.code().to_le_bytes());
        p.extend_from_slice(&0u32.to_le_bytes());
        for v in [
            self.start_time,
            self.stop_time.unwrap_or(f64::NAN),
            self.last_successful_time,
        ] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        p.push(self.stop_time.is_some() as u8);
        self.settings.to_bytes(&mut p);
        p.extend_from_slice(&(self.value_set.len() as u64).to_le_bytes());
        p.extend(self.value_set.iter().map(|&b| b as u8));
        p.extend(self.derivative_set.iter().map(|&b| b as u8));
        p.extend_from_slice(&(self.pose_history.len() as u64).to_le_bytes());
        for h in &self.pose_history {
            p.push(h.is_some() as u8);
            let (t, v) = h.unwrap_or((0.0, 0.0));
            p.extend_from_slice(&t.to_le_bytes());
            p.extend_from_slice(&v.to_le_bytes());
        }
        p.extend_from_slice(&self.snapshot.to_bytes());

        let mut out = Vec::with_capacity(HEADER + p.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&self.model_hash.to_le_bytes());
        out.extend_from_slice(&(p.len() as u64).to_le_bytes());
        let sum = checksum(&out, &p);
        out.extend_from_slice(&sum.to_le_bytes());
        out.extend_from_slice(&p);
        out
    }

    /// Parses serialised bytes, refusing another model (`model_hash` is the
    /// receiving instance's), another version and corrupted bytes.
    pub fn from_bytes(
        bytes: &[u8],
        model_hash: u64,
        defaults: &Settings,
    ) -> Result<SavedState, String> {
        if bytes.len() < HEADER {
            return Err(format!(
                "{} bytes are too short for a saved FMU state (the header alone is {HEADER})",
                bytes.len()
            ));
        }
        if &bytes[0..8] != MAGIC {
            return Err("the bytes are not a saved state of this FMU (wrong magic)".into());
        }
        let u32_at = |k: usize| u32::from_le_bytes(bytes[k..k + 4].try_into().expect("4 bytes"));
        let u64_at = |k: usize| u64::from_le_bytes(bytes[k..k + 8].try_into().expect("8 bytes"));
        let version = u32_at(8);
        if version != FORMAT_VERSION {
            return Err(format!(
                "saved state format version {version} is not supported (this FMU reads version {FORMAT_VERSION})"
            ));
        }
        let len = u64_at(24);
        if len != (bytes.len() - HEADER) as u64 {
            return Err(format!(
                "saved state is truncated or corrupted: the header announces {len} payload bytes, {} are present",
                bytes.len() - HEADER
            ));
        }
        let payload = &bytes[HEADER..];
        if checksum(&bytes[..32], payload) != u64_at(32) {
            return Err("saved state is corrupted (checksum mismatch)".into());
        }
        let hash = u64_at(16);
        if hash != model_hash {
            return Err(format!(
                "saved state belongs to another model (model hash {hash:016x}, this FMU's model is {model_hash:016x})"
            ));
        }
        parse_payload(payload, model_hash, defaults)
            .map_err(|e| format!("saved state is invalid: {e}"))
    }
}

fn checksum(header: &[u8], payload: &[u8]) -> u64 {
    let mut all = Vec::with_capacity(header.len() + payload.len());
    all.extend_from_slice(header);
    all.extend_from_slice(payload);
    fnv1a(&all)
}

fn parse_payload(p: &[u8], model_hash: u64, defaults: &Settings) -> Result<SavedState, String> {
    let mut pos = 0usize;
    let mut take = |n: usize| -> Result<&[u8], String> {
        let b = p.get(pos..pos + n).ok_or("truncated")?;
        pos += n;
        Ok(b)
    };
    let machine_code = u32::from_le_bytes(take(4)?.try_into().expect("4"));
    let machine = MachineState::from_code(machine_code)
        .ok_or(format!("unknown state-machine code {machine_code}"))?;
    take(4)?;
    let f = |b: &[u8]| f64::from_le_bytes(b.try_into().expect("8"));
    let start_time = f(take(8)?);
    let stop = f(take(8)?);
    let last_successful_time = f(take(8)?);
    let stop_defined = take(1)?[0] != 0;
    let settings = Settings::from_bytes(take(Settings::BYTES)?, defaults)?;
    let n = u64::from_le_bytes(take(8)?.try_into().expect("8"));
    let n = usize::try_from(n)
        .ok()
        .filter(|&n| n <= p.len())
        .ok_or("impossible flag count")?;
    let value_set = take(n)?.iter().map(|&b| b != 0).collect();
    let derivative_set = take(n)?.iter().map(|&b| b != 0).collect();
    let n = u64::from_le_bytes(take(8)?.try_into().expect("8"));
    let n = usize::try_from(n)
        .ok()
        .filter(|&n| n <= p.len())
        .ok_or("impossible pose count")?;
    let mut pose_history = Vec::with_capacity(n);
    for _ in 0..n {
        let set = take(1)?[0] != 0;
        let (t, v) = (f(take(8)?), f(take(8)?));
        pose_history.push(set.then_some((t, v)));
    }
    let snapshot = Snapshot::from_bytes(&p[pos..])?;
    Ok(SavedState {
        model_hash,
        machine,
        settings,
        value_set,
        derivative_set,
        pose_history,
        start_time,
        stop_time: stop_defined.then_some(stop),
        last_successful_time,
        snapshot,
    })
}
