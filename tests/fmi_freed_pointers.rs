//! Pointers the master has already freed, passed again: refused with
//! fmi2Error, never read through (the library looks every pointer up in
//! its registry of live ones, `fmi::registry`).
//!
//! A process of its own with one test in one thread: a freed address may
//! be given to the next instance or state made, and in `fmi_abi`, whose
//! tests run in parallel, another test's could take it.

#[allow(dead_code)]
#[path = "fmi_abi/master.rs"]
mod master;

use master::*;
use std::ptr::null_mut;

/// Regression (FMI review, session 18): a state freed twice through a
/// copied pointer was refused only because its magic number was read
/// from freed memory.
#[test]
fn freed_states_and_instances_are_refused() {
    let a = api();
    let res = tentacle();
    let f = Fmu::initialised(&res);
    unsafe {
        // a state freed, then used and freed again through a copy
        let s = f.get_state();
        let mut copy = s;
        f.free_state(s);
        assert_eq!((a.set_fmu_state)(f.c, copy), ERROR);
        assert!(f.last_message().contains("freed"), "{}", f.last_message());
        let mut size = 0usize;
        assert_eq!((a.serialized_fmu_state_size)(f.c, copy, &mut size), ERROR);
        assert_eq!((a.free_fmu_state)(f.c, &mut copy), ERROR);
        assert!(!copy.is_null(), "a refused free leaves the pointer");
        // the instance is still fine, and so are its other states
        let kept = f.get_state();
        assert!(f.do_step(0.0, 0.01) <= WARNING);
        f.ok((a.set_fmu_state)(f.c, kept));

        // an instance freed with a state its master kept: both go
        let g = Fmu::initialised(&res);
        let orphan = g.get_state();
        let freed = g.c;
        drop(g);
        assert_eq!((a.do_step)(freed, 0.0, 0.01, 1), ERROR);
        let mut st = null_mut();
        assert_eq!((a.get_fmu_state)(freed, &mut st), ERROR);
        (a.free_instance)(freed); // a second free: nothing happens
        assert_eq!((a.set_fmu_state)(f.c, orphan), ERROR);
        assert!(f.last_message().contains("freed"), "{}", f.last_message());

        // the first instance is untouched by all of this (back at t = 0,
        // where `kept` was taken)
        f.free_state(kept);
        assert!(f.do_step(0.0, 0.01) <= WARNING);
    }
}
