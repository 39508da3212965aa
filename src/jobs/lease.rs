//! What a worker knows of its lease, and how it waits between failed writes.
//!
//! A worker may only act on a job while the database says the job is leased to it. Its
//! knowledge of that is the expiry of the last claim or heartbeat that was *committed*: when
//! the database cannot take writes (disk full, locked), heartbeats fail, the lease runs out,
//! and once writes work again the reaper gives the job to another worker. So a worker whose
//! heartbeats keep failing stops its run while a third of the lease is still left (the engine
//! stops at its next speed point), and the job is run again later, never twice at once.

use std::sync::atomic::{AtomicI64, Ordering};
use std::time::Duration;

use crate::store::now_ms;

/// The confirmed expiry of a running job's lease.
#[derive(Debug)]
pub struct LeaseClock {
    confirmed_until_ms: AtomicI64,
    lease_ms: i64,
}

impl LeaseClock {
    /// A lease of `lease_ms` confirmed until `until_ms` (Unix milliseconds).
    pub fn new(until_ms: i64, lease_ms: i64) -> Self {
        Self {
            confirmed_until_ms: AtomicI64::new(until_ms),
            lease_ms,
        }
    }

    /// The lease length.
    pub fn lease_ms(&self) -> i64 {
        self.lease_ms
    }

    /// A write extending the lease to `until_ms` was committed.
    pub fn confirm(&self, until_ms: i64) {
        self.confirmed_until_ms
            .fetch_max(until_ms, Ordering::Relaxed);
    }

    /// Milliseconds the lease is still known to be held (negative once it has run out).
    pub fn remaining_ms(&self) -> i64 {
        self.confirmed_until_ms.load(Ordering::Relaxed) - now_ms()
    }

    /// Less than a third of the lease is left: stop the run while it is still ours.
    pub fn must_stop(&self) -> bool {
        self.remaining_ms() < self.lease_ms / 3
    }
}

/// Exponential backoff: `first`, doubling, at most `max`.
#[derive(Debug, Clone)]
pub struct Backoff {
    first: Duration,
    max: Duration,
    next: Duration,
}

impl Backoff {
    pub fn new(first: Duration, max: Duration) -> Self {
        Self {
            first,
            max,
            next: first,
        }
    }

    /// The delay before the next retry; each call doubles the one after.
    pub fn next_delay(&mut self) -> Duration {
        let delay = self.next;
        self.next = (self.next * 2).min(self.max);
        delay
    }

    /// Back to the first delay (the operation succeeded).
    pub fn reset(&mut self) {
        self.next = self.first;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_up_to_its_cap_and_resets() {
        let mut b = Backoff::new(Duration::from_millis(250), Duration::from_secs(1));
        let delays: Vec<u128> = (0..5).map(|_| b.next_delay().as_millis()).collect();
        assert_eq!(delays, [250, 500, 1000, 1000, 1000]);
        b.reset();
        assert_eq!(b.next_delay(), Duration::from_millis(250));
    }

    #[test]
    fn a_lease_must_be_given_up_once_less_than_a_third_is_left() {
        let lease = LeaseClock::new(now_ms() + 30_000, 30_000);
        assert!(!lease.must_stop());
        let lapsing = LeaseClock::new(now_ms() + 9_000, 30_000);
        assert!(lapsing.must_stop());
        lapsing.confirm(now_ms() + 30_000);
        assert!(!lapsing.must_stop(), "a committed heartbeat extends it");
        lapsing.confirm(now_ms() + 1_000);
        assert!(
            !lapsing.must_stop(),
            "an older confirmation never shortens it"
        );
    }
}
