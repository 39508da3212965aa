//! Scaling out on PostgreSQL (issue 13): what a job costs beyond the engine on each backend,
//! sweeps per second with 1, 2 and 4 worker processes, and a direct optimisation on 1 and 2
//! worker processes (a benchmark: run it with a release binary for numbers worth quoting).
//!
//! Every run starts from a fresh database (a new SQLite file, or a new database on one
//! throwaway PostgreSQL server from `wetclutch-pgtest`), an API node `serve --workers 0` and
//! submits all its jobs over HTTP first; then it starts the `wetclutch worker --workers 1`
//! processes and waits until every job has succeeded. Times come from the job rows:
//! `started_at` is written by the claim, `finished_at` by the verdict (before its results, in
//! the same transaction), both with 1 ms resolution. The configurations of a part take turns,
//! round after round, each round with its in-process measurement, so that a change in the
//! machine's load (it is shared) falls on all of them alike; each run also reports the cores
//! that its processes and everything else on the machine kept busy.
//!
//! 1. **Claim-to-finish overhead** of a one-point sweep (a coarse grid of 41 radial nodes,
//!    8 strips, 4 revolutions, as in `idle_streams`; 1000 rpm, no rubbing), so that the job is
//!    mostly the queue's work: 200 jobs per run, one worker. The engine time is measured in this process on the stored request of
//!    the same job (`wetclutch_engine::sweep` alone, and the whole executor with parsing and
//!    the report). Reported per job: the row span `finished_at - started_at` (claim to verdict)
//!    and the cycle, the run's first claim to last verdict over the number of jobs (so it also
//!    counts the commits, the results written and the next claim); overhead is each less the
//!    engine time. Within a run the mean over its jobs (the timestamps are whole
//!    milliseconds), across runs the median, min and max.
//! 2. **Sweeps per second** on PostgreSQL, the reference design at its own resolution at 10
//!    speeds (about 50 CPU-ms a sweep: the engine dominates), with 1, 2 and 4 worker processes: jobs over the run's first claim to last verdict. Beside it the CPU the
//!    workers, the PostgreSQL server and the whole machine used in the run (from `/proc`), and
//!    the ceiling of this machine: its cores over the CPU time of one sweep in this process.
//! 3. **A direct optimisation**, population 64 × 50 generations (joint, seed 1, the reference
//!    design), with 1 and 2 worker processes, against the same request run in this process.
//!    Its batches are fanned out as evaluation parts of 16 designs (PostgreSQL's default), so
//!    both worker processes evaluate them; the optimisation itself holds no worker while it
//!    waits for its parts.
//!
//! ```sh
//! cargo build --release --bin wetclutch
//! WETCLUTCH_BIN=target/release/wetclutch cargo bench --bench scale_out
//! SCALE_OUT_PARTS=3 WETCLUTCH_BIN=target/release/wetclutch cargo bench --bench scale_out  # part 3 alone
//! ```
//!
//! The throwaway server runs without fsync or synchronous commit, and SQLite in WAL mode
//! syncs only at checkpoints: neither waits for the disk at a commit.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use wetclutch::jobs::optimization::OptimizationExecutor;
use wetclutch::jobs::sweep::SweepExecutor;
use wetclutch::jobs::{JobExecutor, JobRun, Progress};
use wetclutch::schema::{JobRequest, SweepJobRequest, SweepPlan};
use wetclutch::store::Store;
use wetclutch_pgtest::PgServer;

/// One-point sweeps per run of part 1, and its runs per backend.
const ONE_POINT_JOBS: usize = 200;
const ONE_POINT_RUNS: usize = 5;
/// In-process repetitions of the one-point engine time.
const ONE_POINT_ENGINE_REPS: usize = 300;
/// Sweeps per run of part 2, and its runs per number of workers.
const SWEEPS: usize = 200;
const SWEEP_RUNS: usize = 3;
/// In-process repetitions of the sweep of part 2.
const SWEEP_ENGINE_REPS: usize = 20;
/// Runs of the optimisation per number of workers, and in this process.
const OPTIMISATION_RUNS: usize = 3;
/// Longest a run may take before the bench gives up.
const RUN_TIMEOUT: Duration = Duration::from_secs(300);

fn one_point_sweep() -> Value {
    json!({"design": {"model": {"radial_nodes": 41, "strips": 8, "revolutions": 4}},
           "speeds_rpm": [1000.0]})
}

/// The reference design at its own resolution (201 × 36 × 40): about 50 CPU-ms a sweep, so
/// the engine dominates a job, and the contact-band search included.
fn ten_speed_sweep() -> Value {
    let speeds: Vec<f64> = (1..=10).map(|k| 500.0 * k as f64).collect();
    json!({"speeds_rpm": speeds})
}

fn direct_optimisation() -> Value {
    json!({"strategy": "joint", "mode": "direct", "population": 64, "generations": 50, "seed": 1})
}

fn main() {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime")
        .block_on(scale_out());
}

async fn scale_out() {
    let bin = std::env::var("WETCLUTCH_BIN")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_wetclutch").to_string());
    let started = Instant::now();
    let load_before = load_average();
    let pg = PgServer::start().expect("a throwaway PostgreSQL (issue 13: initdb and postgres)");
    let dir = tempfile::tempdir().expect("tempdir");
    let bench = Bench {
        bin: PathBuf::from(&bin),
        dir: dir.path().to_path_buf(),
        pg: &pg,
        postmaster: postmaster_pid(&pg),
        client: reqwest::Client::builder()
            .timeout(Duration::from_secs(30))
            .build()
            .unwrap(),
        runs: std::cell::Cell::new(0),
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "scale_out: {bin}, {cores} cores, {}, load average before: {load_before}",
        pg.version()
    );

    // `SCALE_OUT_PARTS=3` runs part 3 alone (any of the digits 1, 2, 3; default all).
    let parts = std::env::var("SCALE_OUT_PARTS").unwrap_or_else(|_| "123".into());
    let mut table = Table::default();
    if parts.contains('1') {
        one_point_overhead(&bench, &mut table).await;
    }
    if parts.contains('2') {
        sweeps_per_second(&bench, cores, &mut table).await;
    }
    if parts.contains('3') {
        optimisation_on_workers(&bench, &mut table).await;
    }

    println!(
        "\nscale_out summary ({} s in all; load average before: {load_before}; after: {})",
        started.elapsed().as_secs(),
        load_average()
    );
    table.print();
}

/// Part 1: the one-point sweep on both backends, one worker. The backends take turns, and
/// each round measures the engine in this process too, so that a change in the machine's load
/// falls on all three alike.
async fn one_point_overhead(bench: &Bench<'_>, table: &mut Table) {
    table.section(&format!(
        "1. one-point sweep (41 × 8 × 4 grid, 1000 rpm), {ONE_POINT_JOBS} jobs per run, 1 worker"
    ));
    let backends = [Backend::Sqlite, Backend::Postgres];
    let mut request = None;
    let (mut engine, mut executor) = (vec![], vec![]);
    let mut span: [Vec<f64>; 2] = Default::default();
    let mut cycle: [Vec<f64>; 2] = Default::default();
    let mut rate: [Vec<f64>; 2] = Default::default();
    let mut overhead_span: [Vec<f64>; 2] = Default::default();
    let mut overhead_cycle: [Vec<f64>; 2] = Default::default();
    for run in 0..ONE_POINT_RUNS {
        let mut measured = vec![];
        for backend in backends {
            let r = bench
                .run_queue(backend, "/v1/sweeps", &one_point_sweep(), ONE_POINT_JOBS, 1)
                .await;
            println!(
                "{} run {}/{ONE_POINT_RUNS}: {ONE_POINT_JOBS} jobs in {:.3} s (first claim to last verdict) = {:.0} jobs/s, \
                 row span mean {:.2} ms; wall {:.2} s with the worker's start; cores busy: {}",
                backend.name(), run + 1, r.span_s, ONE_POINT_JOBS as f64 / r.span_s,
                mean(&r.row_spans_ms), r.wall_s, r.cpu
            );
            request.get_or_insert_with(|| r.requests[0].clone());
            measured.push(r);
        }
        let times = one_point_in_process(request.as_deref().expect("a stored request"));
        println!(
            "in process, round {}/{ONE_POINT_RUNS}: engine {:.3} ms, executor {:.3} ms (medians of {ONE_POINT_ENGINE_REPS})",
            run + 1, times.engine_ms, times.executor_ms
        );
        engine.push(times.engine_ms);
        executor.push(times.executor_ms);
        for (b, r) in measured.iter().enumerate() {
            let mean_span = mean(&r.row_spans_ms);
            let per_job = 1e3 * r.span_s / ONE_POINT_JOBS as f64;
            span[b].push(mean_span);
            cycle[b].push(per_job);
            rate[b].push(ONE_POINT_JOBS as f64 / r.span_s);
            overhead_span[b].push(mean_span - times.engine_ms);
            overhead_cycle[b].push(per_job - times.engine_ms);
        }
    }
    table.row("engine alone, in process [ms]", &engine, "");
    table.row(
        "executor (parse, engine, report), in process [ms]",
        &executor,
        "",
    );
    for (b, backend) in backends.iter().enumerate() {
        let name = backend.name();
        table.row(
            &format!("{name}: row span finished − started [ms]"),
            &span[b],
            "",
        );
        table.row(
            &format!("{name}:   overhead, span − engine [ms]"),
            &overhead_span[b],
            "",
        );
        table.row(
            &format!("{name}: cycle per job, span of run / jobs [ms]"),
            &cycle[b],
            "",
        );
        table.row(
            &format!("{name}:   overhead, cycle − engine [ms]"),
            &overhead_cycle[b],
            "",
        );
        table.row(
            &format!("{name}: throughput, 1 worker [jobs/s]"),
            &rate[b],
            "",
        );
    }
}

/// Part 2: sweeps per second on PostgreSQL with 1, 2 and 4 worker processes, taking turns,
/// and the sweep in this process after each round.
async fn sweeps_per_second(bench: &Bench<'_>, cores: usize, table: &mut Table) {
    table.section(&format!(
        "2. sweeps/s on PostgreSQL: reference design at 500…5000 rpm (10 speeds), {SWEEPS} sweeps per run"
    ));
    let counts = [1, 2, 4];
    let mut request = None;
    let mut rates: [Vec<f64>; 3] = Default::default();
    let mut busy: [Vec<Busy>; 3] = Default::default();
    let (mut local_rate, mut ceiling, mut cpu_per_sweep) = (vec![], vec![], vec![]);
    for run in 0..SWEEP_RUNS {
        for (c, &workers) in counts.iter().enumerate() {
            let r = bench
                .run_queue(
                    Backend::Postgres,
                    "/v1/sweeps",
                    &ten_speed_sweep(),
                    SWEEPS,
                    workers,
                )
                .await;
            let rate = SWEEPS as f64 / r.span_s;
            println!(
                "postgres, {workers} worker(s), run {}/{SWEEP_RUNS}: {SWEEPS} sweeps in {:.2} s = {rate:.2} sweeps/s; \
                 cores busy: {}",
                run + 1, r.span_s, r.cpu
            );
            request.get_or_insert_with(|| r.requests[0].clone());
            rates[c].push(rate);
            busy[c].push(r.cpu);
        }
        let (wall_ms, cpu_ms) = sweep_in_process(request.as_deref().expect("a stored request"));
        println!(
            "in process, round {}/{SWEEP_RUNS}: {wall_ms:.1} ms a sweep, {cpu_ms:.1} CPU-ms (medians of {SWEEP_ENGINE_REPS})",
            run + 1
        );
        local_rate.push(1e3 / wall_ms);
        cpu_per_sweep.push(cpu_ms);
        ceiling.push(cores as f64 * 1e3 / cpu_ms);
    }
    for (c, workers) in counts.iter().enumerate() {
        let median_of = |f: fn(&Busy) -> f64| median(&busy[c].iter().map(f).collect::<Vec<_>>());
        let note = format!(
            "cores busy (medians): workers {:.2}, postgres {:.2}, others {:.2}",
            median_of(|b| b.workers),
            median_of(|b| b.postgres),
            median_of(|b| b.others)
        );
        table.row(
            &format!("{workers} worker process(es) [sweeps/s]"),
            &rates[c],
            &note,
        );
    }
    table.row(
        "one sweep at a time, in process [sweeps/s]",
        &local_rate,
        "",
    );
    table.row("CPU time of one sweep, in process [ms]", &cpu_per_sweep, "");
    table.row(
        &format!("ceiling: {cores} cores / CPU time of a sweep [sweeps/s]"),
        &ceiling,
        "",
    );
}

/// Part 3: the direct optimisation on 1 and 2 worker processes (its batches fanned out as
/// evaluation parts, PostgreSQL's default) and in this process, taking turns.
async fn optimisation_on_workers(bench: &Bench<'_>, table: &mut Table) {
    table.section(
        "3. direct optimisation, joint, population 64 × 50 generations, seed 1, on PostgreSQL",
    );
    let counts = [1, 2];
    let mut request = None;
    let mut evaluations = 0;
    let mut spans: [Vec<f64>; 2] = Default::default();
    let mut worker_cores: [Vec<f64>; 2] = Default::default();
    let (mut local, mut local_cores) = (vec![], vec![]);
    for run in 0..OPTIMISATION_RUNS {
        for (c, &workers) in counts.iter().enumerate() {
            let r = bench
                .run_queue(
                    Backend::Postgres,
                    "/v1/optimizations",
                    &direct_optimisation(),
                    1,
                    workers,
                )
                .await;
            evaluations = r.true_evaluations.expect("an optimisation's summary");
            let span_s = r.row_spans_ms[0] / 1e3;
            println!(
                "postgres, {workers} worker(s), run {}/{OPTIMISATION_RUNS}: {span_s:.2} s claim to verdict, \
                 {evaluations} true-model evaluations; cores busy: {}",
                run + 1, r.cpu
            );
            request.get_or_insert_with(|| r.requests[0].clone());
            spans[c].push(span_s);
            worker_cores[c].push(r.cpu.workers);
        }
        let (wall_s, cores) =
            optimisation_in_process(request.as_deref().expect("a stored request"));
        println!(
            "in process, run {}/{OPTIMISATION_RUNS}: {wall_s:.2} s, {cores:.2} cores busy (this process)",
            run + 1
        );
        local.push(wall_s);
        local_cores.push(cores);
    }
    for (c, workers) in counts.iter().enumerate() {
        table.row(
            &format!("{workers} worker process(es), claim to verdict [s]"),
            &spans[c],
            &format!(
                "workers' cores busy (median) {:.2}",
                median(&worker_cores[c])
            ),
        );
    }
    table.row(
        "executor in process [s]",
        &local,
        &format!(
            "cores busy (median) {:.2}; {evaluations} true-model evaluations",
            median(&local_cores)
        ),
    );
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Backend {
    Sqlite,
    Postgres,
}

impl Backend {
    fn name(self) -> &'static str {
        match self {
            Backend::Sqlite => "sqlite",
            Backend::Postgres => "postgres",
        }
    }
}

struct Bench<'a> {
    bin: PathBuf,
    dir: PathBuf,
    pg: &'a PgServer,
    postmaster: u32,
    client: reqwest::Client,
    /// Runs started so far: names each run's database and logs.
    runs: std::cell::Cell<usize>,
}

/// What one run of a queue measured.
struct QueueRun {
    /// The stored requests, in submission order.
    requests: Vec<String>,
    /// `finished_at - started_at` of each job [ms].
    row_spans_ms: Vec<f64>,
    /// The first `started_at` to the last `finished_at` [s].
    span_s: f64,
    /// From starting the workers until every job had succeeded [s].
    wall_s: f64,
    cpu: Busy,
    /// Of an optimisation.
    true_evaluations: Option<usize>,
}

/// Cores busy during a run's wall time, by whom (`others`: the machine less the run's
/// processes and this one, i.e. whatever else runs on the machine).
#[derive(Debug, Clone)]
struct Busy {
    workers: f64,
    per_worker: Vec<f64>,
    postgres: f64,
    api: f64,
    others: f64,
    machine: f64,
}

impl std::fmt::Display for Busy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let each: Vec<String> = self.per_worker.iter().map(|c| format!("{c:.2}")).collect();
        write!(
            f,
            "workers {:.2} ({}), postgres {:.2}, API node {:.2}, others {:.2}, machine {:.2}",
            self.workers,
            each.join(" + "),
            self.postgres,
            self.api,
            self.others,
            self.machine
        )
    }
}

struct EngineTimes {
    engine_ms: f64,
    executor_ms: f64,
}

impl Bench<'_> {
    /// A new, empty database on `backend`, for a new run.
    fn fresh_database(&self, backend: Backend) -> String {
        let n = self.runs.get() + 1;
        self.runs.set(n);
        match backend {
            Backend::Sqlite => format!(
                "sqlite://{}",
                self.dir.join(format!("run-{n}.db")).display()
            ),
            Backend::Postgres => self.pg.create_database().expect("a database").url,
        }
    }

    /// Submits `count` copies of `body` to `path` through a fresh API node, then runs them with
    /// `workers` worker processes until all have succeeded.
    async fn run_queue(
        &self,
        backend: Backend,
        path: &str,
        body: &Value,
        count: usize,
        workers: usize,
    ) -> QueueRun {
        let url = self.fresh_database(backend);
        let (api, base) = Node::api(self, &url);
        // The API node has migrated the database by the time it listens.
        let store = Store::open(&url, 2).await.expect("open the bench's store");
        let mut ids = Vec::with_capacity(count);
        for _ in 0..count {
            let resp = self
                .client
                .post(format!("{base}{path}"))
                .json(body)
                .send()
                .await
                .expect("submit");
            let status = resp.status();
            let v: Value = resp.json().await.expect("a JSON answer");
            assert_eq!(status, 202, "{path}: {v}");
            ids.push(v["id"].as_str().expect("a job id").to_string());
        }
        assert_eq!(store.count_queued().await.unwrap(), count as i64);

        let machine_before = machine_busy_seconds();
        let postgres_before = self.postgres_cpu(backend);
        let api_before = cpu_seconds(api.pid());
        let bench_before = cpu_seconds(std::process::id());
        let start = Instant::now();
        let nodes: Vec<Node> = (0..workers).map(|k| Node::worker(self, &url, k)).collect();
        wait_until_succeeded(&store, count, &nodes).await;
        let wall_s = start.elapsed().as_secs_f64();
        let per_worker: Vec<f64> = nodes
            .iter()
            .map(|n| cpu_seconds(n.pid()) / wall_s)
            .collect();
        let workers_busy: f64 = per_worker.iter().sum();
        let postgres = (self.postgres_cpu(backend) - postgres_before) / wall_s;
        let api_busy = (cpu_seconds(api.pid()) - api_before) / wall_s;
        let bench_busy = (cpu_seconds(std::process::id()) - bench_before) / wall_s;
        let machine = (machine_busy_seconds() - machine_before) / wall_s;
        let cpu = Busy {
            workers: workers_busy,
            per_worker,
            postgres,
            api: api_busy,
            others: machine - workers_busy - postgres - api_busy - bench_busy,
            machine,
        };
        for node in nodes {
            node.stop();
        }

        let mut requests = Vec::with_capacity(count);
        let mut row_spans_ms = Vec::with_capacity(count);
        let (mut first, mut last) = (i64::MAX, i64::MIN);
        for id in &ids {
            let row = store.get_job(id).await.unwrap().expect("the job");
            let started = rfc3339_ms(row.started_at.as_deref().expect("started_at"));
            let finished = rfc3339_ms(row.finished_at.as_deref().expect("finished_at"));
            first = first.min(started);
            last = last.max(finished);
            row_spans_ms.push((finished - started) as f64);
            requests.push(
                store
                    .get_job_request(id)
                    .await
                    .unwrap()
                    .expect("the request"),
            );
        }
        let true_evaluations = match path {
            "/v1/optimizations" => store
                .get_optimization_summary(&ids[0])
                .await
                .unwrap()
                .map(|s| s.true_evaluations),
            _ => None,
        };
        store.close().await;
        api.stop();
        QueueRun {
            requests,
            row_spans_ms,
            span_s: (last - first) as f64 / 1e3,
            wall_s,
            cpu,
            true_evaluations,
        }
    }

    /// CPU seconds of the PostgreSQL server: the postmaster, its live backends, and what its
    /// exited backends used.
    fn postgres_cpu(&self, backend: Backend) -> f64 {
        if backend != Backend::Postgres {
            return 0.0;
        }
        let Some(postmaster) = proc_stat(self.postmaster) else {
            return 0.0;
        };
        let ticks = clock_ticks();
        let own: f64 = (11..=14).map(|f| postmaster.field(f)).sum::<f64>() / ticks;
        let children: f64 = std::fs::read_dir("/proc")
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
            .filter_map(proc_stat)
            .filter(|s| s.field(1) as u32 == self.postmaster)
            .map(|s| (s.field(11) + s.field(12)) / ticks)
            .sum();
        own + children
    }
}

/// Polls the job counts until `count` jobs have succeeded; panics, with the workers' logs, if
/// one failed, a worker exited or the run took too long.
async fn wait_until_succeeded(store: &Store, count: usize, workers: &[Node]) {
    let start = Instant::now();
    loop {
        let states: BTreeMap<String, i64> = store
            .count_jobs_by_state()
            .await
            .unwrap()
            .into_iter()
            .collect();
        let of = |s: &str| states.get(s).copied().unwrap_or(0);
        if of("succeeded") == count as i64 {
            return;
        }
        let trouble = if of("failed") + of("cancelled") > 0 {
            Some(format!("jobs ended without success: {states:?}"))
        } else if workers.iter().any(Node::exited) {
            Some("a worker exited".to_string())
        } else if start.elapsed() > RUN_TIMEOUT {
            Some(format!("not done after {RUN_TIMEOUT:?}: {states:?}"))
        } else {
            None
        };
        if let Some(why) = trouble {
            let logs: Vec<String> = workers.iter().map(Node::log_tail).collect();
            panic!("{why}\nworker logs:\n{}", logs.join("\n---\n"));
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Medians of the one-point sweep's engine call alone and of its whole executor, on its
/// stored request, alternating after a warm-up [ms].
fn one_point_in_process(request: &str) -> EngineTimes {
    let plan = sweep_plan(request);
    let engine = || {
        let t = Instant::now();
        wetclutch_engine::sweep(&plan.design, &plan.speeds_rpm, &()).expect("the sweep");
        t.elapsed().as_secs_f64() * 1e3
    };
    let executor = || executor_ms(&SweepExecutor, request);
    for _ in 0..ONE_POINT_ENGINE_REPS / 10 {
        engine();
        executor();
    }
    let (mut engine_ms, mut executor_ms) = (vec![], vec![]);
    for _ in 0..ONE_POINT_ENGINE_REPS {
        engine_ms.push(engine());
        executor_ms.push(executor());
    }
    EngineTimes {
        engine_ms: median(&engine_ms),
        executor_ms: median(&executor_ms),
    }
}

/// Median wall time and mean CPU time (this process) of the sweep's engine call [ms].
fn sweep_in_process(request: &str) -> (f64, f64) {
    let plan = sweep_plan(request);
    wetclutch_engine::sweep(&plan.design, &plan.speeds_rpm, &()).expect("the sweep");
    let cpu_before = cpu_seconds(std::process::id());
    let mut times = Vec::with_capacity(SWEEP_ENGINE_REPS);
    for _ in 0..SWEEP_ENGINE_REPS {
        let t = Instant::now();
        wetclutch_engine::sweep(&plan.design, &plan.speeds_rpm, &()).expect("the sweep");
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let cpu_ms = 1e3 * (cpu_seconds(std::process::id()) - cpu_before) / SWEEP_ENGINE_REPS as f64;
    (median(&times), cpu_ms)
}

/// Wall time [s] of the optimisation's executor on its stored request, and the cores this
/// process kept busy meanwhile.
fn optimisation_in_process(request: &str) -> (f64, f64) {
    let cpu_before = cpu_seconds(std::process::id());
    let wall_s = executor_ms(
        &OptimizationExecutor {
            evaluation_part_size: None,
        },
        request,
    ) / 1e3;
    (
        wall_s,
        (cpu_seconds(std::process::id()) - cpu_before) / wall_s,
    )
}

fn sweep_plan(request: &str) -> SweepPlan {
    let req: SweepJobRequest = serde_json::from_str(request).expect("a stored sweep request");
    req.prepare().expect("a valid stored request")
}

/// Time of `executor` on a stored request, as a worker runs it but without the database [ms].
fn executor_ms(executor: &dyn JobExecutor, request: &str) -> f64 {
    let t = Instant::now();
    if let Err(e) = executor.execute(&JobRun::fresh("bench", request), &Progress::default()) {
        panic!("the executor failed: {e:?}");
    }
    t.elapsed().as_secs_f64() * 1e3
}

/// A process of the release binary, its log in a file; killed if dropped without [`Node::stop`].
struct Node {
    child: Child,
    log: PathBuf,
}

impl Node {
    /// `serve --workers 0` on a free loopback port; returns it with its base URL.
    fn api(bench: &Bench<'_>, url: &str) -> (Node, String) {
        let node = Node::spawn(
            bench,
            "api",
            &[
                "serve",
                "--listen",
                "127.0.0.1:0",
                "--database",
                url,
                "--workers",
                "0",
            ],
        );
        let start = Instant::now();
        loop {
            let log = std::fs::read_to_string(&node.log).unwrap_or_default();
            if let Some(rest) = log.split("listening addr=").nth(1) {
                let addr = rest.split_whitespace().next().unwrap_or("").to_string();
                return (node, format!("http://{addr}"));
            }
            assert!(
                start.elapsed() < Duration::from_secs(30) && !node.exited(),
                "the API node did not start:\n{}",
                node.log_tail()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// `worker --workers 1`.
    fn worker(bench: &Bench<'_>, url: &str, k: usize) -> Node {
        Node::spawn(
            bench,
            &format!("worker-{k}"),
            &["worker", "--database", url, "--workers", "1"],
        )
    }

    fn spawn(bench: &Bench<'_>, name: &str, args: &[&str]) -> Node {
        let log = bench
            .dir
            .join(format!("run-{}-{name}.log", bench.runs.get()));
        let file = File::create(&log).expect("a log file");
        let child = Command::new(&bench.bin)
            .args(args)
            .env("WETCLUTCH_LOG", "warn,wetclutch::server=info")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(file)
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {}: {e}", bench.bin.display()));
        Node { child, log }
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn exited(&self) -> bool {
        proc_stat(self.pid()).is_none_or(|s| s.state == 'Z')
    }

    fn log_tail(&self) -> String {
        let log = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = log.lines().collect();
        lines[lines.len().saturating_sub(20)..].join("\n")
    }

    /// SIGTERM (the graceful shutdown), then SIGKILL if it has not exited within a minute.
    fn stop(mut self) {
        // SAFETY: kill has no memory-safety preconditions; the pid is our unreaped child.
        unsafe { libc::kill(self.pid() as libc::pid_t, libc::SIGTERM) };
        let asked = Instant::now();
        while asked.elapsed() < Duration::from_secs(60) {
            if !matches!(self.child.try_wait(), Ok(None)) {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The fields of `/proc/<pid>/stat` after the command name (field 0 is the state).
struct ProcStat {
    state: char,
    fields: Vec<String>,
}

impl ProcStat {
    /// Field `i` after the command name as a number (1: ppid, 11–14: utime, stime, cutime,
    /// cstime in clock ticks).
    fn field(&self, i: usize) -> f64 {
        self.fields[i].parse().unwrap_or(0.0)
    }
}

fn proc_stat(pid: u32) -> Option<ProcStat> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = stat.get(stat.rfind(')')? + 2..)?;
    let fields: Vec<String> = rest.split_whitespace().map(str::to_string).collect();
    Some(ProcStat {
        state: fields.first()?.chars().next()?,
        fields,
    })
}

fn clock_ticks() -> f64 {
    // SAFETY: sysconf has no preconditions.
    unsafe { libc::sysconf(libc::_SC_CLK_TCK) as f64 }
}

/// User plus system CPU time of `pid` (all its threads), in seconds.
fn cpu_seconds(pid: u32) -> f64 {
    proc_stat(pid).map_or(0.0, |s| (s.field(11) + s.field(12)) / clock_ticks())
}

/// CPU seconds the whole machine has been busy (every core, every process) since boot.
fn machine_busy_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/stat").expect("/proc/stat");
    let cpu: Vec<f64> = stat
        .lines()
        .next()
        .expect("the cpu line")
        .split_whitespace()
        .skip(1)
        .map(|v| v.parse().unwrap_or(0.0))
        .collect();
    // user nice system idle iowait irq softirq steal …: busy is all but idle and iowait.
    let busy: f64 = cpu.iter().take(8).sum::<f64>() - cpu[3] - cpu[4];
    busy / clock_ticks()
}

/// The postmaster's pid, from the first line of its `postmaster.pid`.
fn postmaster_pid(pg: &PgServer) -> u32 {
    let path: &Path = &pg.dir().join("data").join("postmaster.pid");
    std::fs::read_to_string(path)
        .ok()
        .and_then(|s| s.lines().next()?.trim().parse().ok())
        .unwrap_or_else(|| panic!("no pid in {}", path.display()))
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

/// Milliseconds since the Unix epoch of an RFC 3339 UTC timestamp as the store writes them,
/// `2026-12-16T15:01:26.123Z`.
fn rfc3339_ms(s: &str) -> i64 {
    parse_rfc3339_ms(s).unwrap_or_else(|| panic!("not an RFC 3339 UTC timestamp: {s:?}"))
}

fn parse_rfc3339_ms(s: &str) -> Option<i64> {
    let (date, time) = s.strip_suffix('Z')?.split_once('T')?;
    let ymd: Vec<i64> = date
        .split('-')
        .map(str::parse)
        .collect::<Result<_, _>>()
        .ok()?;
    let hms: Vec<f64> = time
        .split(':')
        .map(str::parse)
        .collect::<Result<_, _>>()
        .ok()?;
    let ([y, m, d], [h, min, sec]) = (ymd[..].try_into().ok()?, hms[..].try_into().ok()?);
    let day_ms = 1e3 * (3600.0 * h + 60.0 * min + sec);
    Some(days_from_civil(y, m, d) * 86_400_000 + day_ms.round() as i64)
}

/// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's `days_from_civil`).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The summary: per row the median, min and max of its runs.
#[derive(Default)]
struct Table {
    lines: Vec<String>,
}

impl Table {
    fn section(&mut self, title: &str) {
        self.lines.push(title.to_string());
    }

    fn row(&mut self, name: &str, values: &[f64], note: &str) {
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        let spread = if values.len() > 1 {
            format!("{:>9} {:>9} {:>4}", num(lo), num(hi), values.len())
        } else {
            format!("{:>9} {:>9} {:>4}", "", "", 1)
        };
        self.lines.push(format!(
            "  {name:<52} {:>9} {spread}  {note}",
            num(median(values))
        ));
    }

    fn print(&self) {
        println!(
            "  {:<52} {:>9} {:>9} {:>9} {:>4}",
            "", "median", "min", "max", "runs"
        );
        for line in &self.lines {
            println!("{}", line.trim_end());
        }
    }
}

/// Three significant digits, at least two decimals below 10.
fn num(v: f64) -> String {
    match v.abs() {
        a if a >= 100.0 => format!("{v:.0}"),
        a if a >= 10.0 => format!("{v:.1}"),
        _ => format!("{v:.2}"),
    }
}
