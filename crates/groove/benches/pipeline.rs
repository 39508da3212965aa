//! `cargo bench -p wetclutch-groove`: wall time of the optimisation pipeline of docs/model.md §7 on
//! the reference design, end to end: the default surrogate run (sequential, 150 samples,
//! population 100, 200 generations, verification of every front design), a direct run
//! (population 64, 50 generations), and the same direct run distributed by replay (issue 13).
//! Each configuration runs `BENCH_RUNS` times (default 1; a run takes minutes on two cores)
//! and the median is printed, with the figures of the knee; `unguarded` and `paper` price the
//! transient-contact guard (the default run without it; the paper's sustained limit of 3585 rpm
//! with and without it). Arguments that do not start with
//! `--` select configurations by name (`cargo bench -p wetclutch-groove -- replay`).
//!
//! The replay configuration drives the run as the service does, in one process: execute the
//! run from the start with the results stored so far; at a suspension, serialise the batch,
//! evaluate it (here on the same machine, all cores), store the result as JSON; repeat until
//! the run finishes. Its time less the in-process run's is the price of distribution with
//! workers of zero latency: the replays of the pipeline, and the JSON.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use wetclutch_groove::{
    evaluate_batch, optimize, resume, BatchResult, EvaluationBatch, LimitRequest, Mode,
    OptimizationRequest, OptimizationResult, RunOutcome, Strategy,
};

fn median(mut d: Vec<Duration>) -> Duration {
    d.sort();
    d[d.len() / 2]
}

fn report(name: &str, request: &OptimizationRequest, runs: usize) {
    let mut times = Vec::new();
    let mut last: Option<OptimizationResult> = None;
    for _ in 0..runs {
        let start = Instant::now();
        let result = optimize(request, &()).expect("the default request is valid");
        times.push(start.elapsed());
        last = Some(result);
    }
    let result = last.expect("at least one run");
    println!(
        "{name}: median {:?} over {runs} run(s), {} true-model evaluations",
        median(times),
        result.true_evaluations
    );
    let rpm = |v: Option<f64>| v.map_or("none".to_string(), |n| format!("{n:.0} rpm"));
    let pct = |v: Option<f64>| v.map_or("–".to_string(), |p| format!("{p:+.1} %"));
    let l = &result.rubbing_limits;
    println!(
        "  outcome {:?}; base seeded {} {}; limits: sustained {} ({:?}), first contact {} ({:?}), transient contact at most {} ({:?})",
        result.outcome,
        result.base_candidate.seeded,
        result.base_candidate.reason.as_deref().unwrap_or(""),
        rpm(l.sustained_rubbing_min_rpm),
        l.sustained_source,
        rpm(l.critical_rubbing_min_rpm),
        l.critical_source,
        rpm(l.transient_contact_max_rpm),
        l.transient_source
    );
    for c in &result.comparison {
        let m = &c.metrics;
        let bands: Vec<String> = m
            .reported()
            .contact_bands
            .iter()
            .map(|b| format!("{:.0}–{:.0}", b.from_rpm, b.to_rpm))
            .collect();
        let change = c.optimum_change_pct.map_or(String::new(), |d| {
            format!(
                "  optimum vs this: T_s {:+.1} %, T_high {:+.1} %, P {:+.1} %, n_c {}, sustained {}",
                d.peak_low_speed_torque,
                d.torque_high,
                d.mean_power_loss,
                pct(d.critical_rubbing_speed),
                pct(d.sustained_rubbing_speed),
            )
        });
        println!(
            "  {:9} T_s {:.3} N·m  T(5000) {:.3} N·m  P {:.0} W  n_c {:>8}  W_t {:>7}  sustained {:>8}  bands {}  feasible {}{change}",
            c.label,
            m.peak_low_speed_torque_nm,
            m.torque_high_nm,
            m.reported().mean_power_loss_w,
            rpm(m.critical_rubbing_rpm()),
            rpm(m.transient_contact_width_rpm),
            rpm(m.sustained_rubbing_rpm),
            bands.join(", "),
            m.feasible,
        );
    }
    for s in &result.stages {
        let quality = s.surrogate.as_ref().map(|q| {
            q.outputs
                .iter()
                .map(|x| {
                    format!(
                        "{} R² {:.3} RMSE {:.4}",
                        x.name, x.quality.cv_r2, x.quality.cv_rmse
                    )
                })
                .collect::<Vec<_>>()
                .join(", ")
        });
        let v = &s.verification;
        println!(
            "  stage {:9} front {:3} of {} verified ({} infeasible, {} dominated, {} invalid), screened out {:5}, surrogate {}",
            s.name,
            s.pareto.len(),
            v.candidates,
            v.infeasible,
            v.dominated,
            v.invalid,
            s.screened_out,
            quality.unwrap_or_else(|| "none".into())
        );
    }
    match &result.knee {
        Some(knee) => println!("  knee variables {:?}", knee.design.variables.0),
        None => println!("  no knee: {:?}", result.hint.as_ref().map(|h| &h.violated)),
    }
}

/// Where a distributed run's time went.
#[derive(Default)]
struct Split {
    /// Executions of the pipeline (replays included), without evaluations.
    pipeline: Duration,
    /// Serialising and parsing batches and results, as the service would.
    json: Duration,
    /// Evaluating the batches.
    evaluation: Duration,
}

/// A distributed run driven to its end: the result, the number of executions, and where the
/// time went.
fn distributed(request: &OptimizationRequest) -> (OptimizationResult, usize, Split) {
    let mut stored: BTreeMap<usize, String> = BTreeMap::new();
    let mut executions = 0;
    let mut split = Split::default();
    loop {
        let start = Instant::now();
        let results: BTreeMap<usize, BatchResult> = stored
            .iter()
            .map(|(&k, json)| (k, serde_json::from_str(json).expect("stored result parses")))
            .collect();
        split.json += start.elapsed();
        let start = Instant::now();
        let outcome = resume(request, &results, &()).expect("the run goes on");
        split.pipeline += start.elapsed();
        executions += 1;
        match outcome {
            RunOutcome::Finished(result) => return (*result, executions, split),
            RunOutcome::Suspended(s) => {
                let start = Instant::now();
                let json = serde_json::to_string(&s.batch).expect("batch serialises");
                let batch: EvaluationBatch = serde_json::from_str(&json).expect("batch parses");
                split.json += start.elapsed();
                let start = Instant::now();
                let result = evaluate_batch(request, &batch).expect("the batch evaluates");
                split.evaluation += start.elapsed();
                let start = Instant::now();
                let json = serde_json::to_string(&result).expect("result serialises");
                split.json += start.elapsed();
                stored.insert(batch.id.ordinal, json);
            }
        }
    }
}

/// The direct run in process and distributed by replay, with the overhead of the replays.
fn report_replay(request: &OptimizationRequest, runs: usize) {
    let (mut local, mut replayed) = (Vec::new(), Vec::new());
    let (mut pipeline, mut json, mut evaluation) = (Vec::new(), Vec::new(), Vec::new());
    let mut executions = 0;
    for _ in 0..runs {
        let start = Instant::now();
        let expected = optimize(request, &()).expect("the request is valid");
        local.push(start.elapsed());
        let start = Instant::now();
        let (result, n, split) = distributed(request);
        replayed.push(start.elapsed());
        pipeline.push(split.pipeline);
        json.push(split.json);
        evaluation.push(split.evaluation);
        executions = n;
        assert_eq!(
            serde_json::to_string(&result).unwrap(),
            serde_json::to_string(&expected).unwrap(),
            "the distributed run must give the in-process result"
        );
    }
    let (local, replayed) = (median(local), median(replayed));
    println!(
        "direct by replay (joint, population 64, 50 generations), medians over {runs} run(s): in process {local:?}; distributed {replayed:?} = {executions} executions of the pipeline {:?} + JSON {:?} + batch evaluations {:?}; overhead {:?} ({:+.1} %)",
        median(pipeline),
        median(json),
        median(evaluation),
        replayed.saturating_sub(local),
        100.0 * (replayed.as_secs_f64() - local.as_secs_f64()) / local.as_secs_f64()
    );
}

fn main() {
    let runs = std::env::var("BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let selected = |name: &str| filters.is_empty() || filters.iter().any(|f| name.contains(f));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("machine: {cores} logical cores");
    if selected("surrogate") {
        report(
            "surrogate (sequential, defaults)",
            &OptimizationRequest::default(),
            runs,
        );
    }
    // The guard's price and what it prevents (docs/model.md §7 v4): the default run without it,
    // and the paper's sustained limit (9.4 % above radial's 3277 rpm) with and without it.
    let unguarded = OptimizationRequest {
        transient_contact_max_rpm: LimitRequest::Off,
        ..OptimizationRequest::default()
    };
    if selected("unguarded") {
        report(
            "unguarded (sequential, defaults, guard off)",
            &unguarded,
            runs,
        );
    }
    let paper = OptimizationRequest {
        sustained_rubbing_min_rpm: LimitRequest::Rpm(3585.0),
        ..OptimizationRequest::default()
    };
    if selected("paper") {
        report("paper (sustained ≥ 3585 rpm, guard on)", &paper, runs);
        report(
            "paper (sustained ≥ 3585 rpm, guard off)",
            &OptimizationRequest {
                transient_contact_max_rpm: LimitRequest::Off,
                ..paper.clone()
            },
            runs,
        );
    }
    let direct = OptimizationRequest {
        strategy: Strategy::Joint,
        mode: Mode::Direct,
        population: 64,
        generations: 50,
        ..OptimizationRequest::default()
    };
    if selected("direct") {
        report(
            "direct (joint, population 64, 50 generations)",
            &direct,
            runs,
        );
    }
    if selected("replay") {
        report_replay(&direct, runs);
    }
}
