//! Running a step's independent pieces of work on threads of their own
//! ([`crate::assembly::StepParams::threads`]).
//!
//! [`run`] starts one scoped thread per job and does its own work on the
//! calling thread meanwhile; after it, the calling thread runs any job no
//! thread has taken yet (one whose thread could not be started, or has
//! not started). Nothing is shared between the jobs: each owns what it
//! writes, so the results do not depend on who runs it. A job's panic is
//! raised again on the calling thread once every job has ended.

#![forbid(unsafe_code)]

use std::sync::Mutex;

/// Runs `own` on the calling thread and every job of `jobs` on a scoped
/// thread of its own (see the module doc).
pub fn run<J: FnOnce() + Send>(jobs: Vec<J>, own: impl FnOnce()) {
    // each job in a slot, so that a thread that fails to start leaves it
    let slots: Vec<Mutex<Option<J>>> = jobs.into_iter().map(|j| Mutex::new(Some(j))).collect();
    std::thread::scope(|scope| {
        let running: Vec<_> = slots
            .iter()
            .filter_map(|slot| {
                std::thread::Builder::new()
                    .name("hydrostat-step".into())
                    .spawn_scoped(scope, || take_and_run(slot))
                    .ok()
            })
            .collect();
        own();
        slots.iter().for_each(take_and_run);
        for handle in running {
            if let Err(panic) = handle.join() {
                std::panic::resume_unwind(panic);
            }
        }
    });
}

/// Runs the job in `slot` unless another thread took it.
fn take_and_run<J: FnOnce()>(slot: &Mutex<Option<J>>) {
    let job = slot.lock().unwrap_or_else(|e| e.into_inner()).take();
    if let Some(job) = job {
        job();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_job_runs_once_and_a_panic_reaches_the_caller() {
        let mut out = [0u32; 4];
        let (first, rest) = out.split_first_mut().unwrap();
        let jobs: Vec<_> = rest.iter_mut().map(|v| move || *v += 1).collect();
        run(jobs, || *first += 1);
        assert_eq!(out, [1; 4]);
        let caught = std::panic::catch_unwind(|| run(vec![|| panic!("job failed")], || ()));
        assert!(caught.is_err());
    }
}
