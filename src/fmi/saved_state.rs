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
//! a message saying which; so are fields no saved state can have, which
//! only an edit with a recomputed checksum produces (the checksum guards
//! against accidents, not against edits): a state-machine state
//! fmi2GetFMUstate is not allowed in, a parameter out of its range, a
//! target frame the model does not have.
//!
//! The framing ([`Framing`], [`write`], [`read`]) and the payload's
//! [`Reader`] serve every kind of FMU: the hinge FMU's state
//! (`super::hinge::saved_state`) has the same framing with its own magic
//! and payload.

#![forbid(unsafe_code)]

use super::session::Clock;
use super::state_machine::{Function, MachineState};
use super::variables::Settings;
use crate::model::fnv1a;
use crate::sim::Snapshot;

pub const MAGIC: &[u8; 8] = b"HSTATFMU";
/// 6: the step length of the reused step matrix's linearisation (5: the
/// activation and deactivation time parameters, 4: the threads parameter
/// and the projection basis, 3: the reused step matrix's linearisation, 2:
/// coupling ports).
pub const FORMAT_VERSION: u32 = 6;
pub const HEADER: usize = 40;

/// What tells one kind's serialised states from another's.
pub struct Framing {
    pub magic: &'static [u8; 8],
    pub version: u32,
    /// who the wrong-magic message names ("this FMU")
    pub owner: &'static str,
    /// the payload's length when it is fixed
    pub fixed_len: Option<usize>,
}

/// The tissue FMUs' framing.
pub const TISSUE: Framing = Framing {
    magic: MAGIC,
    version: FORMAT_VERSION,
    owner: "this FMU",
    fixed_len: None,
};

/// The framed bytes: header (magic, version, zero, model hash, length,
/// checksum) and payload.
pub fn write(f: &Framing, model_hash: u64, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(f.magic);
    out.extend_from_slice(&f.version.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&model_hash.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    let sum = checksum(&out, payload);
    out.extend_from_slice(&sum.to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// Checks the framing of `bytes` (`model_hash` is the receiving
/// instance's) and parses the payload with `parse`.
pub fn read<T>(
    f: &Framing,
    bytes: &[u8],
    model_hash: u64,
    parse: impl FnOnce(&mut Reader<'_>) -> Result<T, String>,
) -> Result<T, String> {
    if bytes.len() < HEADER {
        return Err(format!(
            "{} bytes are too short for a saved FMU state (the header alone is {HEADER})",
            bytes.len()
        ));
    }
    if &bytes[0..8] != f.magic {
        return Err(format!(
            "the bytes are not a saved state of {} (wrong magic)",
            f.owner
        ));
    }
    let u32_at = |k: usize| u32::from_le_bytes(bytes[k..k + 4].try_into().expect("4 bytes"));
    let u64_at = |k: usize| u64::from_le_bytes(bytes[k..k + 8].try_into().expect("8 bytes"));
    let version = u32_at(8);
    if version != f.version {
        return Err(format!(
            "saved state format version {version} is not supported (this FMU reads version {})",
            f.version
        ));
    }
    let len = u64_at(24);
    let present = bytes.len() - HEADER;
    match f.fixed_len {
        None if len != present as u64 => {
            return Err(format!(
                "saved state is truncated or corrupted: the header announces {len} payload bytes, {present} are present"
            ))
        }
        Some(n) if len != present as u64 || len != n as u64 => {
            return Err(format!(
                "saved state is truncated or corrupted: {present} payload bytes (header: {len}, expected {n})"
            ))
        }
        _ => {}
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
    parse(&mut Reader { p: payload, pos: 0 }).map_err(|e| format!("saved state is invalid: {e}"))
}

fn checksum(header: &[u8], payload: &[u8]) -> u64 {
    let mut all = Vec::with_capacity(header.len() + payload.len());
    all.extend_from_slice(header);
    all.extend_from_slice(payload);
    fnv1a(&all)
}

/// Reads a payload front to back.
pub struct Reader<'a> {
    p: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let b = self.p.get(self.pos..self.pos + n).ok_or("truncated")?;
        self.pos += n;
        Ok(b)
    }

    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }

    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }

    pub fn flag(&mut self) -> Result<bool, String> {
        Ok(self.take(1)?[0] != 0)
    }

    /// A count of at most the payload's length.
    pub fn count(&mut self, what: &str) -> Result<usize, String> {
        let n = self.u64()?;
        usize::try_from(n)
            .ok()
            .filter(|&n| n <= self.p.len())
            .ok_or(format!("impossible {what} count"))
    }

    /// What is left.
    pub fn rest(&mut self) -> &'a [u8] {
        let r = &self.p[self.pos..];
        self.pos = self.p.len();
        r
    }

    /// The state-machine state ([`put_machine`]): one that fmi2GetFMUstate
    /// may be called in, since no other can have been saved (a restored
    /// startAndEnd, stepInProgress or fatal would leave an instance that
    /// not even fmi2Reset can bring back).
    pub fn machine(&mut self) -> Result<MachineState, String> {
        let code = u32::from_le_bytes(self.take(4)?.try_into().expect("4"));
        self.take(4)?;
        let m =
            MachineState::from_code(code).ok_or(format!("unknown state-machine code {code}"))?;
        Function::GetFmuState.check(m).map_err(|_| {
            format!(
                "state-machine state {} cannot have been saved (fmi2GetFMUstate is not allowed there)",
                m.name()
            )
        })?;
        Ok(m)
    }

    /// The experiment's times ([`put_times`]) and the state they go with;
    /// refused unless finite (the stop time where it is defined: FMI review,
    /// session 20, the jaw took a re-sealed state whose stop time was NaN).
    pub fn times(&mut self, machine: MachineState) -> Result<Clock, String> {
        let start_time = self.f64()?;
        let stop = self.f64()?;
        let last_successful_time = self.f64()?;
        let stop_defined = self.flag()?;
        if !(start_time.is_finite()
            && last_successful_time.is_finite()
            && (!stop_defined || stop.is_finite()))
        {
            return Err("the saved clock is not finite".into());
        }
        Ok(Clock {
            machine,
            start_time,
            stop_time: stop_defined.then_some(stop),
            last_successful_time,
        })
    }
}

/// The state-machine state: its code and 4 zero bytes.
pub fn put_machine(p: &mut Vec<u8>, m: MachineState) {
    p.extend_from_slice(&m.code().to_le_bytes());
    p.extend_from_slice(&0u32.to_le_bytes());
}

/// Start, stop (NaN when undefined) and last successful time, then whether
/// the stop time is defined (1 byte).
pub fn put_times(p: &mut Vec<u8>, c: &Clock) {
    for v in [
        c.start_time,
        c.stop_time.unwrap_or(f64::NAN),
        c.last_successful_time,
    ] {
        p.extend_from_slice(&v.to_le_bytes());
    }
    p.push(c.stop_time.is_some() as u8);
}

/// A saved FMU state of a tissue instance.
#[derive(Clone, Debug, PartialEq)]
pub struct SavedState {
    pub model_hash: u64,
    /// the state machine's state and the experiment's times
    pub clock: Clock,
    pub settings: Settings,
    /// per target coordinate, then per frame pose component: set since the
    /// last step / its derivative set
    pub value_set: Vec<bool>,
    pub derivative_set: Vec<bool>,
    /// per frame pose component: (time, value) of the last value set
    pub pose_history: Vec<Option<(f64, f64)>>,
    pub snapshot: Snapshot,
}

impl SavedState {
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Vec::new();
        put_machine(&mut p, self.clock.machine);
        put_times(&mut p, &self.clock);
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
        write(&TISSUE, self.model_hash, &p)
    }

    /// Parses serialised bytes, refusing another model (`model_hash` is the
    /// receiving instance's), another version and corrupted bytes.
    pub fn from_bytes(
        bytes: &[u8],
        model_hash: u64,
        defaults: &Settings,
    ) -> Result<SavedState, String> {
        read(&TISSUE, bytes, model_hash, |r| {
            parse_payload(r, model_hash, defaults)
        })
    }
}

fn parse_payload(
    r: &mut Reader<'_>,
    model_hash: u64,
    defaults: &Settings,
) -> Result<SavedState, String> {
    let machine = r.machine()?;
    let clock = r.times(machine)?;
    let settings = Settings::from_bytes(r.take(Settings::BYTES)?, defaults)?;
    let n = r.count("flag")?;
    let value_set = r.take(n)?.iter().map(|&b| b != 0).collect();
    let derivative_set = r.take(n)?.iter().map(|&b| b != 0).collect();
    let n = r.count("pose")?;
    let mut pose_history = Vec::with_capacity(n);
    for _ in 0..n {
        let set = r.flag()?;
        let (t, v) = (r.f64()?, r.f64()?);
        pose_history.push(set.then_some((t, v)));
    }
    let snapshot = Snapshot::from_bytes(r.rest())?;
    Ok(SavedState {
        model_hash,
        clock,
        settings,
        value_set,
        derivative_set,
        pose_history,
        snapshot,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The payload `p` framed for the tissue FMUs and read with `parse`.
    fn reread<T>(
        p: &[u8],
        parse: impl FnOnce(&mut Reader<'_>) -> Result<T, String>,
    ) -> Result<T, String> {
        read(&TISSUE, &write(&TISSUE, 7, p), 7, parse)
    }

    /// A count larger than the payload is refused by name before anything
    /// is allocated for it (unbounded, a pose count of 2⁶⁰ would reserve
    /// that many entries in `parse_payload`: a capacity overflow).
    #[test]
    fn a_count_larger_than_the_payload_is_refused() {
        let mut p = (1u64 << 60).to_le_bytes().to_vec();
        p.extend_from_slice(&[0; 16]);
        let e = reread(&p, |r| r.count("pose")).unwrap_err();
        assert!(e.contains("impossible pose count"), "{e}");
        // the whole payload is a possible count
        let mut p = 24u64.to_le_bytes().to_vec();
        p.extend_from_slice(&[0; 16]);
        assert_eq!(reread(&p, |r| r.count("pose")), Ok(24));
    }

    /// Every time of the clock must be finite; an undefined stop time is
    /// saved as NaN and is no reason to refuse.
    #[test]
    fn a_saved_clock_with_a_non_finite_start_time_is_refused() {
        let clock = Clock {
            machine: MachineState::StepComplete,
            start_time: 0.0,
            stop_time: None,
            last_successful_time: 0.5,
        };
        let times = |c: &Clock| {
            let mut p = Vec::new();
            put_times(&mut p, c);
            reread(&p, |r| r.times(c.machine))
        };
        assert_eq!(times(&clock), Ok(clock));
        let defined = Clock {
            stop_time: Some(2.0),
            ..clock
        };
        assert_eq!(times(&defined), Ok(defined));
        for start_time in [f64::NAN, f64::INFINITY] {
            let c = Clock {
                start_time,
                ..clock
            };
            let e = times(&c).unwrap_err();
            assert!(e.contains("the saved clock is not finite"), "{e}");
        }
    }

    /// A framing with a fixed payload length refuses any other length,
    /// even when the header announces it and the checksum matches.
    #[test]
    fn a_fixed_length_framing_refuses_another_length() {
        let fixed = Framing {
            magic: b"HSTATTST",
            version: 1,
            owner: "the test",
            fixed_len: Some(16),
        };
        let parse = |r: &mut Reader<'_>| Ok(r.rest().len());
        assert_eq!(read(&fixed, &write(&fixed, 3, &[0; 16]), 3, parse), Ok(16));
        for n in [8, 24] {
            let e = read(&fixed, &write(&fixed, 3, &vec![0; n]), 3, parse).unwrap_err();
            assert!(
                e.contains(&format!("{n} payload bytes (header: {n}, expected 16)")),
                "{e}"
            );
        }
    }
}
