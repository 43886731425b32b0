//! The FMU state of a hinge instance: everything that changes (state,
//! time, inputs, parameters, the experiment, the state-machine state).
//! Serialised with the tissue's framing (`crate::fmi::saved_state`) and its
//! own magic:
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `HSTATHNG` |
//! | 4 | format version ([`HINGE_FORMAT_VERSION`]) |
//! | 4 | zero |
//! | 8 | model hash (the hinge file) |
//! | 8 | payload length |
//! | 8 | checksum: FNV-1a 64 of the 32 bytes above and the payload |
//! | n | payload (fixed length: state-machine code, parameters, t, q, q̇, steps, force, moment, the experiment's times) |

#![forbid(unsafe_code)]

use super::variables::{HingeParam, HingeSettings};
use crate::fmi::saved_state::{put_machine, put_times, read, write, Framing};
use crate::fmi::session::Clock;
use crate::fmi::variables::Value;
use crate::hinge::HingeState;

pub const HINGE_FORMAT_VERSION: u32 = 1;
pub const HINGE_MAGIC: &[u8; 8] = b"HSTATHNG";

const PAYLOAD: usize = 4 + 4 + 8 * HingeParam::ALL.len() + 3 * 8 + 8 + 6 * 8 + 3 * 8 + 1;

const HINGE: Framing = Framing {
    magic: HINGE_MAGIC,
    version: HINGE_FORMAT_VERSION,
    owner: "this (hinge) FMU",
    fixed_len: Some(PAYLOAD),
};

/// A saved FMU state of a hinge instance.
#[derive(Clone, Debug, PartialEq)]
pub struct HingeSavedState {
    pub model_hash: u64,
    /// the state machine's state and the experiment's times
    pub clock: Clock,
    pub settings: HingeSettings,
    pub state: HingeState,
    pub steps: u64,
    pub force: [f64; 3],
    pub moment: [f64; 3],
}

impl HingeSavedState {
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(PAYLOAD);
        put_machine(&mut p, self.clock.machine);
        self.settings.to_bytes(&mut p);
        for x in [self.state.t, self.state.q, self.state.qd] {
            p.extend_from_slice(&x.to_le_bytes());
        }
        p.extend_from_slice(&self.steps.to_le_bytes());
        for x in self.force.iter().chain(&self.moment) {
            p.extend_from_slice(&x.to_le_bytes());
        }
        put_times(&mut p, &self.clock);
        debug_assert_eq!(p.len(), PAYLOAD);
        write(&HINGE, self.model_hash, &p)
    }

    /// Parses serialised bytes, refusing another model, another version,
    /// corrupted or truncated bytes and invalid values.
    pub fn from_bytes(
        bytes: &[u8],
        model_hash: u64,
        defaults: &HingeSettings,
    ) -> Result<HingeSavedState, String> {
        read(&HINGE, bytes, model_hash, |r| {
            let machine = r.machine()?;
            let mut settings = *defaults;
            for param in HingeParam::ALL {
                let v = Value::from_bits(settings.get(param).ty(), r.u64()?);
                settings.set(param, v, &format!("{param:?}"))?;
            }
            let state = HingeState {
                t: r.f64()?,
                q: r.f64()?,
                qd: r.f64()?,
            };
            let steps = r.u64()?;
            let mut w = [0.0; 6];
            for x in &mut w {
                *x = r.f64()?;
            }
            let clock = r.times(machine)?;
            let finite = [state.t, state.q, state.qd];
            if !finite.iter().chain(&w).all(|x| x.is_finite()) {
                return Err("non-finite values".into());
            }
            Ok(HingeSavedState {
                model_hash,
                clock,
                settings,
                state,
                steps,
                force: [w[0], w[1], w[2]],
                moment: [w[3], w[4], w[5]],
            })
        })
    }
}
