//! One optimisation on many workers, in one process: an optimisation whose batches are fanned
//! out as evaluation parts, claimed by two workers of the pool, gives every artefact
//! byte-identical to the same request evaluated in one worker; its progress moves while it
//! waits for its parts, and cancelling it cancels them. On SQLite and on PostgreSQL. (Across
//! processes, with a worker killed: `tests/scale_out.rs`.)

use std::time::Duration;

use serde_json::{json, Value};

use crate::backends::FreshDatabase;
use crate::helpers::{spawn_app_on, TestApp};

fn direct_run(population: u64, generations: u64) -> Value {
    json!({
        "design": {"model": {"radial_nodes": 61, "strips": 12, "revolutions": 12}},
        "strategy": "joint",
        "mode": "direct",
        "population": population,
        "generations": generations,
        "seed": 11
    })
}

async fn submit(app: &TestApp, body: &Value) -> String {
    let resp = app.post_json("/v1/optimizations", body).await;
    assert_eq!(resp.status(), 202);
    resp.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string()
}

/// Every served artefact of an optimisation, with its id replaced so two runs compare.
async fn artefacts(app: &TestApp, id: &str) -> Vec<(String, String)> {
    let mut out = vec![];
    for what in [
        "",
        "/samples",
        "/sensitivity",
        "/pareto",
        "/history",
        "/comparison",
        "/pareto.csv",
        "/pareto.svg",
        "/comparison.svg",
    ] {
        let path = format!("/v1/optimizations/{id}{what}");
        let resp = app.get(&path).await;
        assert_eq!(resp.status(), 200, "GET {path}");
        out.push((
            what.to_string(),
            resp.text().await.unwrap().replace(id, "ID"),
        ));
    }
    out
}

async fn a_fanned_out_optimisation_is_byte_identical_to_one_evaluated_in_one_worker(
    db: FreshDatabase,
) {
    let body = direct_run(8, 3);
    let in_one = FreshDatabase::sqlite();
    let reference = spawn_app_on(&in_one.url, |c| {
        c.workers = 1;
        c.store.evaluation_part_size = Some(0);
    })
    .await;
    let fanned = spawn_app_on(&db.url, |c| {
        c.workers = 2;
        c.store.evaluation_part_size = Some(3);
    })
    .await;
    let (a, b) = tokio::join!(submit(&reference, &body), submit(&fanned, &body));
    let long = Duration::from_secs(300);
    let done = |v: &Value| crate::helpers::is_terminal(v);
    let (ra, rb) = tokio::join!(
        reference.wait_job(&a, long, done),
        fanned.wait_job(&b, long, done)
    );
    assert_eq!(ra["state"], "succeeded", "{ra}");
    assert_eq!(rb["state"], "succeeded", "{rb}");
    // The run really went through parts: every batch it asked for is stored whole, in parts
    // of at most 3 designs.
    let batches = db.store().await.get_evaluations(&b).await.unwrap();
    assert!(batches.len() >= 4, "{} batches", batches.len());
    for batch in &batches {
        let designs = serde_json::from_str::<Value>(&batch.batch).unwrap()["designs"]
            .as_array()
            .unwrap()
            .len();
        assert_eq!(
            batch.parts.len(),
            designs.div_ceil(3),
            "batch {}",
            batch.ordinal
        );
    }
    let (want, got) = tokio::join!(artefacts(&reference, &a), artefacts(&fanned, &b));
    for ((what, w), (_, g)) in want.iter().zip(&got) {
        assert_eq!(g, w, "artefact {what:?} differs between the runs");
    }
}

async fn cancelling_a_waiting_optimisation_cancels_its_parts(db: FreshDatabase) {
    // One worker and parts of one design: the run waits on many parts at every generation.
    let app = spawn_app_on(&db.url, |c| {
        c.workers = 1;
        c.store.evaluation_part_size = Some(1);
    })
    .await;
    let id = submit(&app, &direct_run(32, 400)).await;
    let waiting = app
        .wait_job(&id, Duration::from_secs(120), |v| {
            v["state"] == "queued"
                && v["progress"]["message"]
                    .as_str()
                    .is_some_and(|m| m.contains("evaluation parts done") && !m.contains(": 0 of"))
                && v["progress"]["fraction"].as_f64() > Some(0.0)
        })
        .await;
    assert_eq!(
        waiting["state"], "queued",
        "a waiting run holds no worker: {waiting}"
    );
    assert!(
        waiting["progress"]["fraction"].as_f64().unwrap() > 0.0,
        "{waiting}"
    );
    let resp = app
        .post_json(&format!("/v1/jobs/{id}/cancel"), &json!({}))
        .await;
    assert!(resp.status().is_success(), "{}", resp.status());
    let start = std::time::Instant::now();
    loop {
        let live = db.live_parts().await;
        if live == 0 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "{live} parts still live after the cancel"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(
        app.get_json(&format!("/v1/jobs/{id}")).await["state"],
        "cancelled"
    );
    // Parts are not jobs a user sees.
    let listed = app.get_json("/v1/jobs?limit=100").await;
    assert_eq!(listed["items"].as_array().unwrap().len(), 1, "{listed}");
}

crate::on_both_backends!(
    a_fanned_out_optimisation_is_byte_identical_to_one_evaluated_in_one_worker,
    cancelling_a_waiting_optimisation_cancels_its_parts,
);

/// The store's side of a fan-out, transition by transition: a suspended optimisation is not
/// claimable until its last part succeeds, its progress moves with each part, and a part that
/// fails for good (by its verdict or by the rescuer) fails the optimisation.
mod store {
    use wetclutch::schema::JobKind;
    use wetclutch::store::fan_out::{EvaluatedPart, FanOut};
    use wetclutch::store::jobs::{
        CancelOutcome, Enqueued, JobError, JobState, NewJob, ProgressDetail, ProgressReport,
    };
    use wetclutch::store::queue::{Beat, Claimed, JobResults, RetryBackoff};
    use wetclutch::store::Store;

    use crate::backends::FreshDatabase;

    const KINDS: [JobKind; 2] = [JobKind::Optimization, JobKind::Evaluation];

    /// A claimed optimisation suspended at batch 0 with `parts` parts; returns it.
    async fn suspended(store: &Store, parts: usize, max_attempts: i64) -> Claimed {
        let job = NewJob {
            kind: JobKind::Optimization,
            request: "{}",
            design_id: None,
            priority: 0,
            max_attempts,
            idempotency_key: None,
            request_id: None,
            submitted_by: None,
        };
        let Enqueued::Created(row) = store.enqueue(&job).await.unwrap() else {
            panic!("not created");
        };
        let parent = store.claim(&KINDS, "w", 60_000).await.unwrap().unwrap();
        assert_eq!(parent.id, row.id);
        let fan_out = FanOut {
            ordinal: 0,
            batch: "{}".into(),
            parts: (0..parts).map(|k| format!("{{\"part\":{k}}}")).collect(),
            progress_from: 0.2,
            progress_to: 0.6,
            message: "generation 1".into(),
            stage: "structure".into(),
        };
        assert!(store.suspend(&parent, &fan_out).await.unwrap());
        parent
    }

    fn part_result(parent: &Claimed, start: i64) -> JobResults {
        JobResults::EvaluationPart(EvaluatedPart {
            parent_id: parent.id.clone(),
            ordinal: 0,
            start,
            part: format!("{{\"start\":{start}}}"),
        })
    }

    async fn the_last_part_makes_its_optimisation_claimable(db: FreshDatabase) {
        let store = db.store().await;
        let parent = suspended(&store, 2, 3).await;
        let row = store.get_job(&parent.id).await.unwrap().unwrap();
        assert_eq!(row.state, JobState::Queued);
        assert_eq!(row.attempt, 0, "a suspension spends no attempt");
        assert_eq!(row.progress, 0.2);
        // As data: the batch's stage, at part 0 of 2.
        let at = |stage: &str, step, of| ProgressDetail {
            stage: Some(stage.into()),
            step: Some(step),
            of: Some(of),
            unit: Some("part".into()),
            hypervolume: None,
        };
        assert_eq!(row.progress_detail, at("structure", 0, 2));
        // The waiting optimisation counts against the queue bound; its parts do not.
        assert_eq!(store.count_queued().await.unwrap(), 1);
        // Parts first (one priority above), and the waiting optimisation is never claimed.
        let a = store.claim(&KINDS, "w1", 60_000).await.unwrap().unwrap();
        let b = store.claim(&KINDS, "w2", 60_000).await.unwrap().unwrap();
        assert_eq!((a.kind, b.kind), (JobKind::Evaluation, JobKind::Evaluation));
        assert!(store.claim(&KINDS, "w3", 60_000).await.unwrap().is_none());
        assert!(store.succeed(&a, &part_result(&parent, 0)).await.unwrap());
        let row = store.get_job(&parent.id).await.unwrap().unwrap();
        assert_eq!(row.progress, 0.4, "half the parts: halfway from 0.2 to 0.6");
        assert!(
            row.progress_message.contains("1 of 2"),
            "{}",
            row.progress_message
        );
        assert_eq!(row.progress_detail, at("structure", 1, 2));
        assert!(store.claim(&KINDS, "w3", 60_000).await.unwrap().is_none());
        assert!(store.succeed(&b, &part_result(&parent, 1)).await.unwrap());
        let resumed = store.claim(&KINDS, "w3", 60_000).await.unwrap().unwrap();
        assert_eq!(resumed.id, parent.id);
        assert_eq!(resumed.attempt, 1);
        // A resumed run keeps the progress its parts reached: a client never sees it go back.
        assert_eq!(resumed.progress, 0.6);
        assert!(!resumed.cancel_requested);
        let row = store.get_job(&parent.id).await.unwrap().unwrap();
        assert_eq!(row.progress, 0.6);
        assert!(
            row.progress_message.contains("2 of 2"),
            "{}",
            row.progress_message
        );
        assert_eq!(row.progress_detail, at("structure", 2, 2));
        let stored = store.get_evaluations(&parent.id).await.unwrap();
        assert_eq!(stored.len(), 1);
        assert_eq!(stored[0].parts, vec!["{\"start\":0}", "{\"start\":1}"]);
        // Parts are not jobs a user sees or that count against the queue bound.
        assert_eq!(store.count_queued().await.unwrap(), 0);
        assert!(store.get_job(&a.id).await.unwrap().is_none());
    }

    async fn a_part_that_fails_for_good_fails_its_optimisation(db: FreshDatabase) {
        let store = db.store().await;
        let parent = suspended(&store, 3, 3).await;
        let failing = store.claim(&KINDS, "w1", 60_000).await.unwrap().unwrap();
        let running = store.claim(&KINDS, "w2", 60_000).await.unwrap().unwrap();
        assert!(store
            .fail(&failing, &JobError::message("the model diverged"))
            .await
            .unwrap());
        let row = store.get_job(&parent.id).await.unwrap().unwrap();
        assert_eq!(row.state, JobState::Failed);
        let error = JobError::from_column(&row.error.unwrap());
        assert!(
            error.message.contains("the model diverged"),
            "{}",
            error.message
        );
        // The queued sibling is cancelled; the running one is told to stop at its heartbeat.
        assert!(store.claim(&KINDS, "w3", 60_000).await.unwrap().is_none());
        assert_eq!(
            store
                .heartbeat(&running, 60_000, &ProgressReport::says(0.5, "x"))
                .await
                .unwrap(),
            Beat::Held { cancel: true }
        );
        assert!(store.cancel_running(&running).await.unwrap());
        assert_eq!(db.live_parts().await, 0);
    }

    /// A cancellation asked while the optimisation runs is not lost when the run reaches a
    /// batch: it ends cancelled there, with no parts enqueued.
    async fn a_cancel_asked_while_it_runs_stops_the_optimisation_at_its_batch(db: FreshDatabase) {
        let store = db.store().await;
        let job = NewJob {
            kind: JobKind::Optimization,
            request: "{}",
            design_id: None,
            priority: 0,
            max_attempts: 3,
            idempotency_key: None,
            request_id: None,
            submitted_by: None,
        };
        let Enqueued::Created(row) = store.enqueue(&job).await.unwrap() else {
            panic!("not created");
        };
        let running = store.claim(&KINDS, "w", 60_000).await.unwrap().unwrap();
        assert!(matches!(
            store.cancel_job(&row.id).await.unwrap(),
            CancelOutcome::Requested(_)
        ));
        let fan_out = FanOut {
            ordinal: 0,
            batch: "{}".into(),
            parts: vec!["{}".into(), "{}".into()],
            progress_from: 0.1,
            progress_to: 0.2,
            message: "samples".into(),
            stage: "structure".into(),
        };
        assert!(store.suspend(&running, &fan_out).await.unwrap());
        let row = store.get_job(&row.id).await.unwrap().unwrap();
        assert_eq!(row.state, JobState::Cancelled);
        assert!(store.claim(&KINDS, "w", 60_000).await.unwrap().is_none());
        assert!(store.get_evaluations(&row.id).await.unwrap().is_empty());
    }

    async fn a_part_whose_worker_keeps_dying_fails_its_optimisation(db: FreshDatabase) {
        let store = db.store().await;
        let parent = suspended(&store, 1, 1).await;
        // Its one attempt's lease is already over, as if the worker died at once.
        store.claim(&KINDS, "gone", -1).await.unwrap().unwrap();
        assert_eq!(store.reap(10, RetryBackoff::NONE).await.unwrap(), 1);
        let row = store.get_job(&parent.id).await.unwrap().unwrap();
        assert_eq!(row.state, JobState::Failed);
        assert!(row.error.unwrap().contains("lease expired"));
        assert!(store.claim(&KINDS, "w", 60_000).await.unwrap().is_none());
    }

    crate::on_both_backends!(
        the_last_part_makes_its_optimisation_claimable,
        a_part_that_fails_for_good_fails_its_optimisation,
        a_part_whose_worker_keeps_dying_fails_its_optimisation,
        a_cancel_asked_while_it_runs_stops_the_optimisation_at_its_batch,
    );
}
