//! The same request gives bit-identical results on one and on two threads.

mod common;

use common::*;
use wetclutch_calibrate::calibrate;

#[test]
fn one_and_two_threads_give_bit_identical_results() {
    // Every other speed of the 60-point curves keeps the test short; the code paths are the
    // same (global start, two local fits, uncertainty, curves).
    let speeds: Vec<f64> = speeds().into_iter().step_by(2).collect();
    let request = two_plate_request_at(3, &speeds);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| calibrate(&request, &()).expect("calibrates"))
    };
    let one = run(1);
    let two = run(2);
    // serde_json writes the shortest representation that reads back to the same bits, so
    // equal strings mean equal bits in every float.
    let json = |r| serde_json::to_string(r).expect("serialisable");
    assert_eq!(json(&one), json(&two));
    assert_eq!(one, two);
    assert!(one.convergence.converged);
}
