//! The live instances and FMU states of the process, by address.
//!
//! `ffi` hands the master an `fmi2Component` or `fmi2FMUstate` that is the
//! address of an entry here, and looks every pointer it is given up here
//! before it uses it: a pointer that was never one of this library's, or
//! was freed (a second `fmi2FreeInstance` or `fmi2FreeFMUstate`, a call
//! through a copy of a freed pointer), is refused without being read
//! through. (A magic number in the pointed-to memory, checked before, told
//! the same only by reading freed memory.) An address is unique while its
//! entry lives; once freed, the allocator may give it to a new entry, and
//! a stale copy then names that one.
//!
//! The entries are reference counted: a call holds its instance (or state)
//! while it runs, so a concurrent free, which only unregisters it, never
//! frees memory in use. An FMU state belongs to the instance that made it:
//! `fmi2FreeInstance` releases the states its master has not freed.
//!
//! The lock is held only to look up, add or remove an entry (a map of a
//! few entries): calls on different instances still run in parallel.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard};

/// Instances `I` and states `S` by address.
pub struct Registry<I, S> {
    instances: BTreeMap<usize, Arc<I>>,
    /// each state with its owner's address
    states: BTreeMap<usize, (usize, Arc<S>)>,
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
        }
    }

    /// Registers an instance; returns its address (never 0).
    pub fn add_instance(&mut self, instance: I) -> usize {
        let entry = Arc::new(instance);
        let key = Arc::as_ptr(&entry) as usize;
        self.instances.insert(key, entry);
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

    /// Registers a state of the instance `owner`; returns its address.
    pub fn add_state(&mut self, owner: usize, state: S) -> usize {
        let entry = Arc::new(state);
        let key = Arc::as_ptr(&entry) as usize;
        self.states.insert(key, (owner, entry));
        key
    }

    /// The live state at `key` (of any instance).
    pub fn state(&self, key: usize) -> Option<Arc<S>> {
        self.states.get(&key).map(|(_, s)| s.clone())
    }

    /// Unregisters the state at `key`; `None` if it is not live.
    pub fn remove_state(&mut self, key: usize) -> Option<Arc<S>> {
        self.states.remove(&key).map(|(_, s)| s)
    }

    /// The numbers of live instances and states.
    pub fn counts(&self) -> (usize, usize) {
        (self.instances.len(), self.states.len())
    }
}

/// `m` locked; a poisoned lock is taken over (the maps stay consistent:
/// every change to them is a single insert or remove).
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
        assert_eq!(r.state(s).as_deref(), Some(&7));
        assert_eq!(r.remove_state(s).as_deref(), Some(&7));
        // a second free, and a use after it, find nothing
        assert!(r.remove_state(s).is_none());
        assert!(r.state(s).is_none());
        assert!(r.remove_instance(a).is_some());
        assert!(r.remove_instance(a).is_none());
        assert!(r.instance(a).is_none());
        assert_eq!(r.counts(), (0, 0));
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
