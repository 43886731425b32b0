//! The FMU's C ABI, exercised as a master would: the shared library built
//! by cargo (`target/<profile>/libhydrostat_fmu.so`) is loaded with
//! libloading and driven through its 34 `fmi2…` functions, with the
//! resources of the tentacle model in a temporary folder whose path has
//! spaces (passed as a percent-encoded `file:///` URI).
//!
//! The tests, by what they exercise: `life_cycle` (the exports, a whole
//! run, communication steps, threads, input derivatives), `refusals`
//! (calls in the wrong state, bad value references, non-finite inputs,
//! null pointers, bad instantiation arguments, logging categories,
//! unsupported functions), `saved_states` (a discarded step, FMU states
//! and their serialisation); `master` is the harness they share.

mod life_cycle;
mod master;
mod refusals;
mod saved_states;
