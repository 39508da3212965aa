//! A distributed run as the service drives it (issue 13): the run is executed from the start,
//! suspends at the first batch without a stored result, the batch goes through JSON to a
//! "worker" that evaluates it in parts (in reverse order, on one or two threads, each part
//! through JSON again), the assembled result is stored as JSON, and the run is executed again.
//! The finished result must be byte-identical to the in-process run's, in both modes. Stored
//! results that do not belong to the run are errors, and cancellation wins over suspension.

mod common;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::OnceLock;

use wetclutch_groove::{
    evaluate_part, optimize, resume, BatchPart, BatchResult, BatchStep, ContentHash,
    EvaluationBatch, GrooveSource, OptimizationRequest, OptimizationResult, PipelineError,
    PipelineObserver, Report, RunOutcome, Suspension,
};

/// Designs per part: a surrogate run's 40 samples become 14 parts.
const PART_LEN: usize = 3;

/// What the service would persist of a distributed run: each batch and its result, as JSON.
#[derive(Default, Clone)]
struct Stored {
    batches: BTreeMap<usize, String>,
    results: BTreeMap<usize, String>,
}

impl Stored {
    /// The results parsed back, as a replay loads them before it resumes a run.
    fn loaded(&self) -> BTreeMap<usize, BatchResult> {
        self.results
            .iter()
            .map(|(&k, json)| (k, serde_json::from_str(json).expect("stored result parses")))
            .collect()
    }
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// A worker's share: the batch as stored, cut into parts evaluated last part first, on one
/// thread for even ordinals and two for odd ones, each part serialised and parsed back.
fn work(request: &OptimizationRequest, batch_json: &str) -> String {
    let batch: EvaluationBatch = serde_json::from_str(batch_json).expect("stored batch parses");
    let threads = 1 + batch.id.ordinal % 2;
    let parts: Vec<BatchPart> = batch
        .part_ranges(PART_LEN)
        .into_iter()
        .rev()
        .map(|range| {
            let part = pool(threads)
                .install(|| evaluate_part(request, &batch, range, &()))
                .expect("the part evaluates");
            let json = serde_json::to_string(&part).expect("part serialises");
            serde_json::from_str(&json).expect("part parses")
        })
        .collect();
    let result = BatchResult::assemble(&batch, parts).expect("the parts cover the batch");
    let json = serde_json::to_string(&result).expect("result serialises");
    let parsed: BatchResult = serde_json::from_str(&json).expect("result parses");
    assert_eq!(
        parsed, result,
        "{}: a number changed through JSON",
        batch.id
    );
    assert_eq!(serde_json::to_string(&parsed).unwrap(), json);
    json
}

/// A distributed run to its end: the result, every suspension in order, and what was stored.
fn distributed(request: &OptimizationRequest) -> (OptimizationResult, Vec<Suspension>, Stored) {
    let mut stored = Stored::default();
    let mut suspensions: Vec<Suspension> = Vec::new();
    loop {
        match resume(request, &stored.loaded(), &()).expect("the run goes on") {
            RunOutcome::Finished(result) => return (*result, suspensions, stored),
            RunOutcome::Suspended(s) => {
                let ordinal = s.batch.id.ordinal;
                assert_eq!(ordinal, suspensions.len(), "one new batch per execution");
                let batch_json = serde_json::to_string(&s.batch).expect("batch serialises");
                stored.results.insert(ordinal, work(request, &batch_json));
                stored.batches.insert(ordinal, batch_json);
                suspensions.push(*s);
            }
        }
    }
}

/// The suspensions tell the service the truth: ordinals in order, the base design first,
/// progress spans that move forward, and evaluation counts that add up to the result's.
fn check_suspensions(result: &OptimizationResult, suspensions: &[Suspension]) {
    assert_eq!(suspensions[0].batch.id.step, BatchStep::Base);
    assert_eq!(suspensions[0].batch.designs, vec![GrooveSource::Base]);
    let mut counted = 0;
    let mut progress = 0.0;
    for s in suspensions {
        assert_eq!(s.evaluations_done, counted, "{}", s.batch.id);
        assert!(!s.batch.is_empty());
        assert!(s.progress_from <= s.progress_to && s.progress_to <= 1.0);
        assert!(
            s.progress_from >= progress,
            "{}: progress went back",
            s.batch.id
        );
        progress = s.progress_from;
        counted += s.batch.counted_evaluations();
    }
    assert_eq!(counted, result.true_evaluations);
    let last = suspensions.last().unwrap();
    assert_eq!(last.batch.id.step, BatchStep::Comparison);
    assert!(last.batch.curves);
}

fn json(result: &OptimizationResult) -> String {
    serde_json::to_string(result).expect("result serialises")
}

/// The direct run, distributed once for the tests of this file that need its stored batches.
fn direct() -> &'static (OptimizationResult, Vec<Suspension>, Stored) {
    static RUN: OnceLock<(OptimizationResult, Vec<Suspension>, Stored)> = OnceLock::new();
    RUN.get_or_init(|| distributed(&common::direct_joint()))
}

#[test]
fn a_distributed_surrogate_run_is_byte_identical_to_the_in_process_run() {
    let request = common::surrogate_sequential();
    let (result, suspensions, _) = distributed(&request);
    check_suspensions(&result, &suspensions);
    let steps: Vec<(&str, BatchStep)> = suspensions
        .iter()
        .map(|s| (s.batch.id.stage.as_str(), s.batch.id.step))
        .collect();
    for stage in ["structure", "profile"] {
        for step in [
            BatchStep::Samples,
            BatchStep::Verification,
            BatchStep::Scalarised,
        ] {
            assert!(
                steps.contains(&(stage, step)),
                "{stage} {step:?}: {steps:?}"
            );
        }
    }
    assert_eq!(json(&result), json(&optimize(&request, &()).unwrap()));
}

#[test]
fn a_distributed_direct_run_is_byte_identical_to_the_in_process_run() {
    let request = common::direct_joint();
    let (result, suspensions, _) = direct();
    check_suspensions(result, suspensions);
    let generations: Vec<usize> = suspensions
        .iter()
        .filter_map(|s| match s.batch.id.step {
            BatchStep::Generation { generation } => Some(generation),
            _ => None,
        })
        .collect();
    assert_eq!(generations, (1..=request.generations).collect::<Vec<_>>());
    let reference = suspensions
        .iter()
        .find(|s| s.batch.id.step == BatchStep::Reference)
        .expect("direct mode evaluates its hypervolume reference");
    assert_eq!(reference.batch.counted_evaluations(), 0);
    assert_eq!(json(result), json(&optimize(&request, &()).unwrap()));
}

#[test]
fn a_replay_with_every_result_stored_needs_no_evaluation() {
    let (result, _, stored) = direct();
    let outcome = resume(&common::direct_joint(), &stored.loaded(), &()).unwrap();
    match outcome {
        RunOutcome::Finished(again) => assert_eq!(json(&again), json(result)),
        RunOutcome::Suspended(s) => panic!("suspended at {} with every result stored", s.batch.id),
    }
}

fn assert_mismatch(outcome: Result<RunOutcome, PipelineError>, ordinal: usize) {
    match outcome {
        Err(PipelineError::BatchMismatch { batch, reason }) => {
            assert!(
                batch.starts_with(&format!("batch {ordinal} ")),
                "{batch}: {reason}"
            )
        }
        Err(e) => panic!("another error: {e}"),
        Ok(RunOutcome::Finished(_)) => panic!("a tampered replay finished"),
        Ok(RunOutcome::Suspended(s)) => panic!("a tampered replay suspended at {}", s.batch.id),
    }
}

#[test]
fn a_stored_result_with_another_content_hash_is_an_error_not_an_answer() {
    let request = common::direct_joint();
    let (_, suspensions, stored) = direct();
    let k = suspensions
        .iter()
        .position(|s| s.batch.id.step == BatchStep::Generation { generation: 2 })
        .unwrap();
    let mut results = stored.loaded();
    let tampered = results.get_mut(&k).unwrap();
    tampered.id.content_hash = ContentHash(tampered.id.content_hash.0 ^ 1);
    assert_mismatch(resume(&request, &results, &()), k);
    // A result with a design missing is no answer either.
    let mut results = stored.loaded();
    results.get_mut(&k).unwrap().items.pop();
    assert_mismatch(resume(&request, &results, &()), k);
}

#[test]
fn a_stored_result_of_another_run_is_an_error() {
    // Another seed asks for other designs from the first generation on: the stored results
    // of this run's batches do not answer them.
    let (_, suspensions, stored) = direct();
    let other = OptimizationRequest {
        seed: 6,
        ..common::direct_joint()
    };
    let first_generation = suspensions
        .iter()
        .position(|s| s.batch.id.step == BatchStep::Generation { generation: 1 })
        .unwrap();
    assert_mismatch(resume(&other, &stored.loaded(), &()), first_generation);
}

#[test]
fn a_worker_refuses_a_batch_whose_content_does_not_match_its_identity() {
    let request = common::direct_joint();
    let (_, suspensions, stored) = direct();
    let k = suspensions
        .iter()
        .position(|s| matches!(s.batch.id.step, BatchStep::Generation { .. }))
        .unwrap();
    let mut batch: EvaluationBatch = serde_json::from_str(&stored.batches[&k]).unwrap();
    assert!(evaluate_part(&request, &batch, 0..1, &()).is_ok());
    match evaluate_part(&request, &batch, 0..batch.len() + 1, &()) {
        Err(PipelineError::Invalid { field, .. }) => assert_eq!(field, "range"),
        other => panic!("{other:?}"),
    }
    match &mut batch.designs[0] {
        GrooveSource::Variables(v) => v.0[1] += 0.01,
        other => panic!("a generation evaluates groove vectors, not {other:?}"),
    }
    match evaluate_part(&request, &batch, 0..1, &()) {
        Err(PipelineError::BatchMismatch { reason, .. }) => {
            assert!(reason.contains("content hashes to"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
}

/// Cancels once `after` batches were answered in a replay (each answered batch reports its
/// end), or from the start with `after` 0.
struct CancelAfterBatches {
    answered: AtomicUsize,
    after: usize,
    cancel: AtomicBool,
}

impl CancelAfterBatches {
    fn new(after: usize) -> Self {
        Self {
            answered: AtomicUsize::new(0),
            after,
            cancel: AtomicBool::new(after == 0),
        }
    }
}

impl PipelineObserver for CancelAfterBatches {
    fn progress(&self, _: f64, report: &Report<'_>) {
        if report.message.ends_with("evaluated earlier")
            && self.answered.fetch_add(1, Ordering::Relaxed) + 1 >= self.after
        {
            self.cancel.store(true, Ordering::Relaxed);
        }
    }
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

#[test]
fn a_cancelled_run_stops_cancelled_in_the_replay_and_in_its_pending_batch() {
    let request = common::direct_joint();
    let (_, suspensions, stored) = direct();
    // The run as the service finds it while the workers evaluate its fifth batch.
    let pending = 4;
    let mut results = stored.loaded();
    results.retain(|&k, _| k < pending);
    match resume(&request, &results, &()).unwrap() {
        RunOutcome::Suspended(s) => assert_eq!(s.batch, suspensions[pending].batch),
        RunOutcome::Finished(_) => panic!("finished without its last batches"),
    }
    // Cancelled while suspended: the next execution stops cancelled, not suspended, whether
    // the cancellation is seen before the first batch or in the middle of the replay.
    for after in [0, 2] {
        let observer = CancelAfterBatches::new(after);
        assert_eq!(
            resume(&request, &results, &observer),
            Err(PipelineError::Cancelled),
            "cancelled after {after} batches"
        );
    }
    // The worker evaluating the pending batch stops too.
    let observer = CancelAfterBatches::new(0);
    let batch = &suspensions[pending].batch;
    assert_eq!(
        evaluate_part(&request, batch, 0..batch.len(), &observer),
        Err(PipelineError::Cancelled)
    );
}
