//! Cancellation through the observer.

mod common;

use std::sync::atomic::{AtomicUsize, Ordering};

use common::*;
use wetclutch_calibrate::{calibrate, CalibrationError, CalibrationObserver};

/// Cancels once `after` evaluations are done.
struct CancelAfter {
    after: usize,
    done: AtomicUsize,
}

impl CalibrationObserver for CancelAfter {
    fn evaluations_done(&self, evaluations: usize) {
        self.done.fetch_max(evaluations, Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.done.load(Ordering::Relaxed) >= self.after
    }
}

#[test]
fn a_cancelled_calibration_stops_between_evaluations() {
    let request = two_plate_request(1);
    let observer = CancelAfter {
        after: 50,
        done: AtomicUsize::new(0),
    };
    let outcome = calibrate(&request, &observer);
    assert_eq!(outcome, Err(CalibrationError::Cancelled));
    // Each worker thread finishes the point it is on, then stops.
    let threads = rayon::current_num_threads();
    let done = observer.done.load(Ordering::Relaxed);
    assert!((50..50 + threads).contains(&done), "{done} evaluations");
}
