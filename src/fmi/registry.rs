//! The live instances and FMU states of the process, by handle.
//!
//! `ffi` hands the master an `fmi2Component` or `fmi2FMUstate` that is the
//! handle of an entry here, not an address, and looks every pointer it is
//! given up here before it uses it: a pointer that was never one of this
//! library's, or was freed (a second `fmi2FreeInstance` or
//! `fmi2FreeFMUstate`, a call through a copy of a freed pointer), is
//! refused, and nothing is read through it. (A magic number in the
//! pointed-to memory, checked before, told the same only by reading freed
//! memory.) Handles count up and are never given out twice: addresses
//! would be, since the allocator hands a freed one to the next entry
//! (measured: a state freed and the next one made had the same address
//! every time, so a second free through a stale copy freed the new state;
//! found by review).
//!
//! The entries are reference counted: a call holds its instance (or state)
//! while it runs, so a concurrent free, which only unregisters it, never
//! frees memory in use. An FMU state belongs to the instance that made or
//! last wrote it: `fmi2FreeInstance` releases the states its master has
//! not freed.
//!
//! The lock is held only to look up, add or remove an entry (a map of a
//! few entries): calls on different instances still run in parallel.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard};

/// Instances `I` and states `S` by handle.
pub struct Registry<I, S> {
    instances: BTreeMap<usize, Arc<I>>,
    /// each state with its owner's handle
    states: BTreeMap<usize, (usize, Arc<S>)>,
    /// the last handle given out
    last: usize,
}

/// Handles step by this much (any step works; 16 keeps them looking like
/// aligned pointers in a master's debugger).
const HANDLE_STEP: usize = 16;

/// Where this copy of the library starts its handles: a random multiple of
/// [`HANDLE_STEP`] in [2^32, 2^62) (on 64-bit targets), drawn once per
/// registry from the process's random hash keys. Every FMU carries its own
/// copy of this library, with its own registry, so handles that start at
/// a fixed value collide between FMUs loaded into one process (FMI review,
/// session 20: the tentacle's and the tongue's first instances were both
/// 0x10, and the tongue's state, given to the tentacle's
/// `fmi2SetFMUstate`, restored one of the tentacle's own); from random
/// starts, two copies' handles meet with a chance of about 2⁻⁵⁸ per handle
/// given out.
fn first_handle() -> usize {
    use std::hash::BuildHasher;
    let random = std::collections::hash_map::RandomState::new().hash_one(HANDLE_STEP) as usize;
    let floor = 1usize << (usize::BITS / 2);
    ((random & (usize::MAX >> 2)) | floor) & !(HANDLE_STEP - 1)
}

impl<I, S> Default for Registry<I, S> {
    fn default() -> Self {
        Self::new()
    }
}

impl<I, S> Registry<I, S> {
    pub const fn new() -> Self {
        Registry {
            instances: BTreeMap::new(),
            states: BTreeMap::new(),
            last: 0,
        }
    }

    /// A handle never given out before (never 0): the first at
    /// [`first_handle`], then counting up.
    fn handle(&mut self) -> usize {
        self.last = if self.last == 0 {
            first_handle()
        } else {
            self.last
                .checked_add(HANDLE_STEP)
                .expect("the handle range given out")
        };
        self.last
    }

    /// Registers an instance; returns its handle.
    pub fn add_instance(&mut self, instance: I) -> usize {
        let key = self.handle();
        self.instances.insert(key, Arc::new(instance));
        key
    }

    /// The live instance at `key`.
    pub fn instance(&self, key: usize) -> Option<Arc<I>> {
        self.instances.get(&key).cloned()
    }

    /// Unregisters the instance at `key` and the states it owns; returns
    /// them (to be dropped outside the lock), or `None` if it is not live.
    pub fn remove_instance(&mut self, key: usize) -> Option<(Arc<I>, Vec<Arc<S>>)> {
        let instance = self.instances.remove(&key)?;
        let owned: Vec<usize> = (self.states.iter())
            .filter(|(_, (owner, _))| *owner == key)
            .map(|(&k, _)| k)
            .collect();
        let states = (owned.iter())
            .filter_map(|k| self.states.remove(k))
            .map(|(_, s)| s)
            .collect();
        Some((instance, states))
    }

    /// Registers a state of the instance `owner`; returns its handle.
    pub fn add_state(&mut self, owner: usize, state: S) -> usize {
        let key = self.handle();
        self.states.insert(key, (owner, Arc::new(state)));
        key
    }

    /// The live state at `key` (of any instance).
    pub fn state(&self, key: usize) -> Option<Arc<S>> {
        self.states.get(&key).map(|(_, s)| s.clone())
    }

    /// The live state at `key`, now owned by the instance `owner` (which is
    /// about to write it).
    pub fn adopt_state(&mut self, key: usize, owner: usize) -> Option<Arc<S>> {
        let (o, s) = self.states.get_mut(&key)?;
        *o = owner;
        Some(s.clone())
    }

    /// Unregisters the state at `key`; `None` if it is not live.
    pub fn remove_state(&mut self, key: usize) -> Option<Arc<S>> {
        self.states.remove(&key).map(|(_, s)| s)
    }

    /// The numbers of live instances and states (for the tests).
    #[cfg(test)]
    fn counts(&self) -> (usize, usize) {
        (self.instances.len(), self.states.len())
    }
}

/// `m` locked; a poisoned lock is taken over (the registry's maps stay
/// consistent: nothing between their changes can panic).
pub fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| {
        m.clear_poison();
        poisoned.into_inner()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn freed_entries_are_not_found_again() {
        let mut r: Registry<&str, u32> = Registry::new();
        let a = r.add_instance("a");
        let s = r.add_state(a, 7);
        assert_ne!(a, 0);
        assert_eq!(r.instance(a).as_deref(), Some(&"a"));
        assert_ne!(s, a);
        assert_eq!(r.state(s).as_deref(), Some(&7));
        assert_eq!(r.remove_state(s).as_deref(), Some(&7));
        // a second free, and a use after it, find nothing
        assert!(r.remove_state(s).is_none());
        assert!(r.state(s).is_none());
        // the next state gets a new handle: the stale one stays dead
        let next = r.add_state(a, 8);
        assert_ne!(next, s);
        assert!(r.remove_state(s).is_none());
        assert_eq!(r.state(next).as_deref(), Some(&8));
        assert!(r.remove_instance(a).is_some());
        assert!(r.state(next).is_none(), "released with its instance");
        assert!(r.remove_instance(a).is_none());
        assert!(r.instance(a).is_none());
        assert_eq!(r.counts(), (0, 0));
    }

    /// Two registries (as in two FMUs' copies of the library) start their
    /// handles apart, at aligned values far from small integers.
    #[test]
    fn registries_start_their_handles_apart() {
        let (mut r1, mut r2): (Registry<&str, u32>, Registry<&str, u32>) =
            (Registry::new(), Registry::new());
        let (a, b) = (r1.add_instance("a"), r2.add_instance("b"));
        assert_ne!(a, b);
        for h in [a, b] {
            assert_eq!(h % HANDLE_STEP, 0);
            assert!(h >= 1 << (usize::BITS / 2), "{h:#x}");
        }
        assert!(r2.instance(a).is_none() && r1.instance(b).is_none());
        assert_eq!(r1.add_state(a, 1), a + HANDLE_STEP);
    }

    #[test]
    fn freeing_an_instance_releases_only_its_own_states() {
        let mut r: Registry<&str, u32> = Registry::new();
        let (a, b) = (r.add_instance("a"), r.add_instance("b"));
        let (sa1, sa2, sb) = (r.add_state(a, 1), r.add_state(a, 2), r.add_state(b, 3));
        let (_, released) = r.remove_instance(a).unwrap();
        let mut values: Vec<u32> = released.iter().map(|s| **s).collect();
        values.sort();
        assert_eq!(values, [1, 2]);
        assert!(r.state(sa1).is_none() && r.state(sa2).is_none());
        assert_eq!(r.state(sb).as_deref(), Some(&3));
        assert_eq!(r.counts(), (1, 1));
        // a state written by another instance goes with that one
        let sb2 = r.add_state(b, 4);
        let c = r.add_instance("c");
        assert!(r.adopt_state(sb2, c).is_some());
        let (_, released) = r.remove_instance(c).unwrap();
        assert_eq!(released.iter().map(|s| **s).collect::<Vec<_>>(), [4]);
        assert_eq!(r.state(sb).as_deref(), Some(&3));
    }

    #[test]
    fn an_entry_in_use_outlives_its_removal() {
        let mut r: Registry<String, u32> = Registry::new();
        let a = r.add_instance("in use".to_string());
        let held = r.instance(a).unwrap();
        drop(r.remove_instance(a));
        // the call that held it still reads valid memory
        assert_eq!(held.as_str(), "in use");
        assert!(r.instance(a).is_none());
    }
}
