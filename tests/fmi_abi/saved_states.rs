//! FMU states: a discarded step keeps the last good state, saved states
//! and their serialised bytes replay bit for bit (in the instance and in a
//! new one), corrupted or foreign bytes are refused, and so are states and
//! instances already freed.

use crate::master::*;
use std::ffi::c_char;
use std::ptr::null_mut;

#[test]
fn discarded_step_keeps_the_last_good_state_and_a_saved_state_recovers() {
    let f = Fmu::initialised(&tentacle());
    f.run(0.0, 5, 0.01, false);
    let saved = f.get_state();
    let good = f.discarded_step(0.05);
    assert!(
        f.last_message().contains("fmi2LastSuccessfulTime"),
        "{}",
        f.last_message()
    );
    let mut t = 0.0;
    f.ok(unsafe { (api().get_real_status)(f.c, 2, &mut t) });
    assert!((t - 0.06).abs() < 1e-12, "{t}");
    assert_eq!(
        f.reals(&f.output_vrs()),
        good,
        "outputs changed by the discarded step"
    );
    assert_eq!(f.do_step(0.06, 0.01), ERROR); // stepFailed
    f.ok(unsafe { (api().set_fmu_state)(f.c, saved) });
    assert!(f.do_step(0.05, 0.01) <= WARNING, "{:?}", f.messages());
    f.free_state(saved);
}

/// `matrix_reuse` (value reference 15): with N > 1 the saved state holds
/// the reused matrix's linearisation, which a restored instance (this one,
/// after running on, or a new one) reassembles.
fn replay_is_bit_identical(res: &Resources, matrix_reuse: i32) {
    let f = Fmu::initialised(res);
    f.ok(f.set_int(&[15], &[matrix_reuse]));
    f.run(0.0, 10, 0.01, true);
    let s = f.get_state();
    let bytes = f.serialize(s);
    let a = f.run(0.1, 10, 0.01, true);
    // restore the state object
    f.ok(unsafe { (api().set_fmu_state)(f.c, s) });
    let b = f.run(0.1, 10, 0.01, true);
    assert_eq!(a, b, "replay from fmi2SetFMUstate differs");
    // from the serialised bytes, in this instance and in a fresh one
    let (st, s2) = f.deserialize(&bytes);
    f.ok(st);
    f.ok(unsafe { (api().set_fmu_state)(f.c, s2) });
    let c = f.run(0.1, 10, 0.01, true);
    assert_eq!(a, c, "replay from deserialised bytes differs");
    let g = Fmu::new(res);
    let (st, s3) = g.deserialize(&bytes);
    g.ok(st);
    g.ok(unsafe { (api().set_fmu_state)(g.c, s3) });
    // serialising the restored state gives the same bytes
    let s4 = g.get_state();
    assert!(g.serialize(s4) == bytes, "re-serialised bytes differ");
    let d = g.run(0.1, 10, 0.01, true);
    assert_eq!(a, d, "replay in a new instance differs");
    f.free_state(s);
    f.free_state(s2);
    g.free_state(s3);
    g.free_state(s4);
    // GetFMUstate into an existing state overwrites it in place: the same
    // handle, now holding the later state (t = 0.22 s, not 0.2 s: a replay
    // from 0.22 s is refused by an instance at 0.2 s)
    let mut s5 = f.get_state();
    let p = s5;
    f.run(0.2, 2, 0.01, true);
    f.ok(unsafe { (api().get_fmu_state)(f.c, &mut s5) });
    assert_eq!(p, s5);
    let after = f.run(0.22, 3, 0.01, true);
    f.ok(unsafe { (api().set_fmu_state)(f.c, s5) });
    assert_eq!(
        f.run(0.22, 3, 0.01, true),
        after,
        "replay from the overwritten state"
    );
    // and fmi2DeSerializeFMUstate into an existing state, likewise: s5
    // becomes the state at 0.1 s
    let st = unsafe {
        (api().de_serialize_fmu_state)(f.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s5)
    };
    f.ok(st);
    assert_eq!(p, s5);
    f.ok(unsafe { (api().set_fmu_state)(f.c, s5) });
    assert_eq!(
        f.run(0.1, 10, 0.01, true),
        a,
        "replay from the state deserialised in place"
    );
    f.free_state(s5);
}

#[test]
fn serialisation_round_trip_replays_bit_identically() {
    replay_is_bit_identical(&tentacle(), 1);
}

#[test]
fn serialisation_round_trip_replays_bit_identically_per_fibre() {
    replay_is_bit_identical(&fibres(), 1);
}

/// Saved with the matrix one step old (steps 1, 4, 7, 10 assemble one);
/// the parameter takes effect (the lagged matrix changes the run's
/// outputs), so this is not the fresh-matrix case again.
#[test]
fn serialisation_round_trip_replays_bit_identically_with_a_reused_matrix() {
    for res in &[tentacle(), fibres()] {
        replay_is_bit_identical(res, 3);
        let run = |matrix_reuse: i32| {
            let f = Fmu::initialised(res);
            f.ok(f.set_int(&[15], &[matrix_reuse]));
            f.run(0.0, 10, 0.01, true)
        };
        assert_ne!(run(1), run(3), "matrix_reuse = 3 ran as 1");
    }
}

#[test]
fn corrupted_and_foreign_state_bytes_are_refused() {
    let f = Fmu::initialised(&tentacle());
    f.run(0.0, 3, 0.01, false);
    let s = f.get_state();
    let bytes = f.serialize(s);
    f.free_state(s);
    let refused = |b: &[u8], why: &str| {
        let (st, p) = f.deserialize(b);
        assert_eq!(st, ERROR, "{why}: accepted");
        assert!(p.is_null());
        assert!(
            f.last_message().contains(why),
            "{why}: {}",
            f.last_message()
        );
    };
    let mut b = bytes.clone();
    b[bytes.len() / 2] ^= 0x10;
    refused(&b, "checksum");
    refused(&bytes[..bytes.len() - 8], "truncated");
    refused(&bytes[..20], "too short");
    let mut b = bytes.clone();
    b[0] = b'X';
    refused(&b, "wrong magic");
    let mut b = bytes.clone();
    b[8] = 99;
    refused(&b, "format version 99");
    // another model's state
    let g = Fmu::initialised(&fibres());
    let gs = g.get_state();
    let other = g.serialize(gs);
    g.free_state(gs);
    refused(&other, "another model");
    // the good bytes still work
    let (st, p) = f.deserialize(&bytes);
    f.ok(st);
    f.free_state(p);
}

/// Regression (FMI review, session 18): a state freed twice through a
/// copied pointer was refused only because its magic number was read
/// from freed memory; and (review of the fix, session 19) with pointers
/// that were addresses, the next state made got the freed one's address
/// every time, so the stale copy's second free freed the new state.
/// Handles are never given out twice.
#[test]
fn freed_states_and_instances_are_refused() {
    let a = api();
    let res = tentacle();
    let f = Fmu::initialised(&res);
    unsafe {
        // a state freed, then used and freed again through a copy, with a
        // new state made in between
        let s = f.get_state();
        let mut copy = s;
        f.free_state(s);
        let next = f.get_state();
        assert_ne!(next, copy);
        assert_eq!((a.set_fmu_state)(f.c, copy), ERROR);
        assert!(f.last_message().contains("freed"), "{}", f.last_message());
        let mut size = 0usize;
        assert_eq!((a.serialized_fmu_state_size)(f.c, copy, &mut size), ERROR);
        assert_eq!((a.free_fmu_state)(f.c, &mut copy), ERROR);
        assert!(!copy.is_null(), "a refused free leaves the pointer");
        // the new state is untouched, and so is the instance
        f.ok((a.set_fmu_state)(f.c, next));
        assert!(f.do_step(0.0, 0.01) <= WARNING);
        f.ok((a.set_fmu_state)(f.c, next));

        // an instance freed with a state its master kept: both go
        let g = Fmu::initialised(&res);
        let orphan = g.get_state();
        // a state of f that g writes goes with g
        let mut adopted = f.get_state();
        f.ok((a.get_fmu_state)(g.c, &mut adopted));
        let freed = g.c;
        drop(g);
        assert_eq!((a.do_step)(freed, 0.0, 0.01, 1), ERROR);
        let mut st = null_mut();
        assert_eq!((a.get_fmu_state)(freed, &mut st), ERROR);
        (a.free_instance)(freed); // a second free: nothing happens
        for gone in [orphan, adopted] {
            assert_eq!((a.set_fmu_state)(f.c, gone), ERROR);
            assert!(f.last_message().contains("freed"), "{}", f.last_message());
        }
        // a new instance does not take the freed one's handle
        let h = Fmu::initialised(&res);
        assert_ne!(h.c, freed);
        assert_eq!((a.do_step)(freed, 0.0, 0.01, 1), ERROR);

        // the first instance is untouched by all of this (back at t = 0,
        // where `next` was taken)
        f.free_state(next);
        assert!(f.do_step(0.0, 0.01) <= WARNING);
    }
}
