//! A lock-free single-slot exchange between two threads: a triple buffer. The writer fills its
//! own slot and publishes it; the reader takes the newest published slot. Neither side ever
//! waits for the other or allocates: the three slots are made once, and ownership of them moves
//! by one atomic swap. The real-time controller uses two of them, states from the 1 kHz loop to
//! the MPC worker and plans back.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;

/// Set in the shared index when the slot it names holds a value the reader has not taken yet.
const FRESH: u8 = 0b100;
const INDEX: u8 = 0b011;

/// The three slots and the index of the one in the middle (neither side's).
struct Slots<T> {
    slots: [UnsafeCell<T>; 3],
    middle: AtomicU8,
}

// SAFETY: each slot is reached by exactly one side at a time: the writer through its own
// index, the reader through its own, and the middle one by neither. A side gets a slot only
// by swapping its index into `middle` (AcqRel), which publishes the writes it made to the slot
// it gives up and acquires those made to the slot it receives.
unsafe impl<T: Send> Sync for Slots<T> {}

/// The writing side of an exchange.
pub struct Publisher<T> {
    shared: Arc<Slots<T>>,
    index: u8,
}

/// The reading side of an exchange.
pub struct Subscriber<T> {
    shared: Arc<Slots<T>>,
    index: u8,
}

/// A new exchange whose three slots start as copies of `initial`.
pub fn exchange<T: Clone + Send>(initial: T) -> (Publisher<T>, Subscriber<T>) {
    let shared = Arc::new(Slots {
        slots: [
            UnsafeCell::new(initial.clone()),
            UnsafeCell::new(initial.clone()),
            UnsafeCell::new(initial),
        ],
        middle: AtomicU8::new(1),
    });
    (
        Publisher {
            shared: shared.clone(),
            index: 0,
        },
        Subscriber { shared, index: 2 },
    )
}

impl<T> Publisher<T> {
    /// The writer's slot, to fill before [`Publisher::publish`]. It holds an older value (the
    /// one given back by the last exchange): overwrite every field that matters.
    pub fn slot(&mut self) -> &mut T {
        // SAFETY: `index` names the writer's own slot (see `Slots`).
        unsafe { &mut *self.shared.slots[self.index as usize].get() }
    }

    /// Makes the writer's slot the newest value and takes the middle slot as its next one.
    pub fn publish(&mut self) {
        let old = self
            .shared
            .middle
            .swap(self.index | FRESH, Ordering::AcqRel);
        self.index = old & INDEX;
    }
}

impl<T> Subscriber<T> {
    /// Takes the newest published value if one came since the last call; true if it did.
    /// Either way [`Subscriber::current`] is then the newest value this side has.
    pub fn refresh(&mut self) -> bool {
        if self.shared.middle.load(Ordering::Relaxed) & FRESH == 0 {
            return false;
        }
        let old = self.shared.middle.swap(self.index, Ordering::AcqRel);
        self.index = old & INDEX;
        true
    }

    /// The reader's slot: the newest value taken by [`Subscriber::refresh`] (the initial value
    /// before any).
    pub fn current(&mut self) -> &mut T {
        // SAFETY: `index` names the reader's own slot (see `Slots`).
        unsafe { &mut *self.shared.slots[self.index as usize].get() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reader_sees_the_newest_value_once() {
        let (mut tx, mut rx) = exchange(0u32);
        assert!(!rx.refresh());
        assert_eq!(*rx.current(), 0);
        *tx.slot() = 1;
        tx.publish();
        *tx.slot() = 2;
        tx.publish();
        assert!(rx.refresh());
        assert_eq!(*rx.current(), 2, "the newest, not the first");
        assert!(!rx.refresh(), "nothing new since");
        assert_eq!(*rx.current(), 2);
        *tx.slot() = 3;
        tx.publish();
        assert!(rx.refresh());
        assert_eq!(*rx.current(), 3);
    }

    /// Across threads every value read is one that was written whole (its two halves agree)
    /// and values never go back in time.
    #[test]
    fn values_are_never_torn_or_older_across_threads() {
        const N: u64 = 200_000;
        let (mut tx, mut rx) = exchange([0u64; 16]);
        let writer = std::thread::spawn(move || {
            for k in 1..=N {
                tx.slot().fill(k);
                tx.publish();
            }
        });
        let mut last = 0;
        while last < N {
            if rx.refresh() {
                let v = *rx.current();
                assert!(v.iter().all(|&x| x == v[0]), "torn value {v:?}");
                assert!(v[0] > last, "went back from {last} to {}", v[0]);
                last = v[0];
            }
        }
        writer.join().unwrap();
    }
}
