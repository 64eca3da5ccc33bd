//! Objects a C caller holds as opaque pointers, kept in a table behind tokens: the pointer a
//! caller gets is `(generation << 32) | (slot + 1)`, never an address. Every call looks its
//! token up, so a closed object, one closed twice, or a value the table never gave out is
//! refused (`None`) instead of touching freed memory; a slot's next object gets another
//! generation, so an old token never reaches it. Each object has its own lock: calls on one
//! object from several threads take turns, calls on different objects run at once. The
//! table's own lock is held only to look up, insert or remove.

use std::sync::{Arc, Mutex, MutexGuard};

struct Slot<T> {
    generation: u32,
    object: Option<Arc<Mutex<T>>>,
}

/// The table; `const`-constructible, for a `static`.
pub struct Table<T> {
    slots: Mutex<Vec<Slot<T>>>,
}

impl<T> Default for Table<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> Table<T> {
    pub const fn new() -> Self {
        Self {
            slots: Mutex::new(Vec::new()),
        }
    }

    fn slots(&self) -> MutexGuard<'_, Vec<Slot<T>>> {
        // Each change under the lock is one assignment: a panic elsewhere cannot leave it
        // half-written, so a poisoned lock is taken as it is.
        self.slots.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Keeps `object` and returns its token (never 0).
    pub fn insert(&self, object: T) -> usize {
        let mut slots = self.slots();
        let object = Some(Arc::new(Mutex::new(object)));
        let index = match slots.iter().position(|s| s.object.is_none()) {
            Some(i) => {
                slots[i].object = object;
                i
            }
            None => {
                slots.push(Slot {
                    generation: 1,
                    object,
                });
                slots.len() - 1
            }
        };
        token(index, slots[index].generation)
    }

    /// The object behind `token`, if it is open.
    pub fn get(&self, token: usize) -> Option<Arc<Mutex<T>>> {
        let (index, generation) = decode(token)?;
        let slots = self.slots();
        let slot = slots.get(index)?;
        (slot.generation == generation)
            .then(|| slot.object.clone())
            .flatten()
    }

    /// Takes the object behind `token` out of the table (later lookups of it fail).
    pub fn remove(&self, token: usize) -> Option<Arc<Mutex<T>>> {
        let (index, generation) = decode(token)?;
        let mut slots = self.slots();
        let slot = slots.get_mut(index)?;
        if slot.generation != generation {
            return None;
        }
        let object = slot.object.take()?;
        slot.generation = slot.generation.wrapping_add(1).max(1);
        Some(object)
    }
}

/// Locks an object, taking a poisoned lock as it is (the object's methods check its state).
pub fn lock<T>(object: &Mutex<T>) -> MutexGuard<'_, T> {
    object.lock().unwrap_or_else(|p| p.into_inner())
}

fn token(index: usize, generation: u32) -> usize {
    (((generation as u64) << 32) | (index as u64 + 1)) as usize
}

fn decode(token: usize) -> Option<(usize, u32)> {
    let bits = token as u64;
    let index = (bits & 0xffff_ffff) as usize;
    Some((index.checked_sub(1)?, (bits >> 32) as u32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_removed_token_is_refused_and_never_reaches_the_next_object() {
        let t = Table::new();
        let a = t.insert("a");
        assert_eq!(*lock(&t.get(a).unwrap()), "a");
        assert!(t.remove(a).is_some());
        assert!(t.get(a).is_none() && t.remove(a).is_none());
        let b = t.insert("b");
        assert_ne!(a, b, "the slot is reused under another generation");
        assert!(t.get(a).is_none());
        assert_eq!(*lock(&t.get(b).unwrap()), "b");
        for foreign in [0usize, 1, 0x1234_5678, usize::MAX] {
            assert!(t.get(foreign).is_none(), "{foreign:#x}");
        }
    }
}
