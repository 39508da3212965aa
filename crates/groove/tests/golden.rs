//! The in-process evaluator reproduces the pipeline as it was before the evaluation seam, byte
//! for byte. The fixtures are the serialised results of `optimize` on the requests of
//! `common`, captured at commit 9e923dc (before `crates/groove` asked an evaluator for its
//! true-model batches), and recaptured since only where the physics changed on purpose; see
//! `fixtures/README.md`. `RECAPTURE_FIXTURES=1 cargo test -p wetclutch-groove --test golden`
//! rewrites them.

mod common;

use wetclutch_groove::{optimize, OptimizationRequest};

fn assert_matches_fixture(request: &OptimizationRequest, fixture: &str) {
    let path = format!("{}/tests/fixtures/{fixture}", env!("CARGO_MANIFEST_DIR"));
    let expected = std::fs::read_to_string(&path).expect("fixture is readable");
    let result = optimize(request, &()).expect("run completes");
    let actual = serde_json::to_string(&result).expect("result serialises");
    if std::env::var_os("RECAPTURE_FIXTURES").is_some() {
        std::fs::write(&path, &actual).expect("fixture is writable");
        return;
    }
    if actual != expected {
        let at = actual
            .bytes()
            .zip(expected.bytes())
            .position(|(a, b)| a != b)
            .unwrap_or(actual.len().min(expected.len()));
        let window = |s: &str| s[at.saturating_sub(120)..(at + 120).min(s.len())].to_string();
        panic!(
            "{fixture}: the result differs from the one captured before the seam at byte {at}\nnow:    …{}…\nbefore: …{}…",
            window(&actual),
            window(&expected)
        );
    }
}

#[test]
fn a_sequential_surrogate_run_is_byte_identical_to_the_pre_seam_pipeline() {
    assert_matches_fixture(&common::surrogate_sequential(), "surrogate-sequential.json");
}

#[test]
fn a_direct_run_is_byte_identical_to_the_pre_seam_pipeline() {
    assert_matches_fixture(&common::direct_joint(), "direct-joint.json");
}
