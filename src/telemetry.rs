//! Telemetry of the service, apart from HTTP: log set-up (for the binary and for tests) and the
//! process's metrics registry, in the Prometheus text format (prometheus-client).
//!
//! The worker pool, the engine observers, the connection loop and the API record into one
//! process-wide registry, so no handle is threaded through every job. Request series are
//! labelled by route template (`/v1/jobs/{id}`), never by the raw path, so the number of series
//! stays bounded whatever clients send. Job counts by state, the queue depth and the database's
//! writability are read from the store at scrape time (the API's `/metrics` route passes them
//! in), so they are true across restarts and across several processes on one database.

use std::sync::{LazyLock, Once};

use prometheus_client::encoding::{EncodeLabelSet, EncodeLabelValue};
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::Histogram;
use prometheus_client::registry::Registry;
use tracing_subscriber::EnvFilter;

/// How log lines are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// For people.
    Text,
    /// One JSON object per line, for log collectors.
    Json,
}

/// Installs the process's logger on stderr with a tracing `EnvFilter` (`info`,
/// `wetclutch=debug`); an unparsable filter falls back to `info`.
pub fn init_logs(filter: &str, format: LogFormat) {
    let filter = EnvFilter::try_new(filter).unwrap_or_else(|_| EnvFilter::new("info"));
    let logs = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    match format {
        LogFormat::Text => logs
            .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
            .init(),
        // Event fields at the top level; the current span's (request_id, job_id) under `span`.
        LogFormat::Json => logs
            .json()
            .flatten_event(true)
            .with_current_span(true)
            .init(),
    }
}

/// The environment variable that turns on the logs of servers started inside tests.
pub const TEST_LOG: &str = "TEST_LOG";

/// For test servers: when `TEST_LOG` is set (to a filter such as `info` or
/// `wetclutch=debug`), logs go to the test harness's output, so a failing service test shows
/// what the server did (`TEST_LOG=info cargo test --test api failing_test`). Unset, tests stay
/// quiet. Safe to call from every test: the first call installs the logger.
pub fn init_test_logs() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if let Ok(filter) = std::env::var(TEST_LOG) {
            let filter = EnvFilter::try_new(&filter).unwrap_or_else(|_| EnvFilter::new("info"));
            let _ = tracing_subscriber::fmt()
                .with_env_filter(filter)
                .with_test_writer()
                .try_init();
        }
    });
}

/// Upper bounds [s] of the request latency histogram.
const REQUEST_BUCKETS_S: [f64; 12] = [
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0,
];
/// Upper bounds [s] of the job duration histogram (sweeps take 0.1 s to minutes).
const JOB_BUCKETS_S: [f64; 11] = [
    0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 300.0, 1800.0,
];

/// Why the server closed a connection by its limits (`crate::server`'s connection handling).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, EncodeLabelValue)]
#[allow(non_camel_case_types)]
enum CloseReason {
    header_timeout,
    evicted,
    refused,
}

/// Why the server closed a connection by its limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConnectionClose {
    /// No complete request head within the header timeout.
    HeaderTimeout,
    /// The longest-idle connection, closed to make room at the connection limit.
    Evicted,
    /// At the limit with no idle connection to close: the new one is closed at once.
    Refused,
}

impl ConnectionClose {
    fn label(self) -> CloseLabels {
        CloseLabels {
            reason: match self {
                ConnectionClose::HeaderTimeout => CloseReason::header_timeout,
                ConnectionClose::Evicted => CloseReason::evicted,
                ConnectionClose::Refused => CloseReason::refused,
            },
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct RequestLabels {
    method: String,
    route: String,
    status: u16,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct RouteLabels {
    route: String,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct JobLabels {
    kind: String,
    outcome: String,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct CloseLabels {
    reason: CloseReason,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct StateLabels {
    state: &'static str,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct KindLabels {
    kind: &'static str,
}

fn request_histogram() -> Histogram {
    Histogram::new(REQUEST_BUCKETS_S)
}

fn job_histogram() -> Histogram {
    Histogram::new(JOB_BUCKETS_S)
}

/// What the database says at scrape time.
#[derive(Debug, Clone, Default)]
pub struct DatabaseGauges {
    /// Stored jobs by state name.
    pub jobs_by_state: Vec<(String, i64)>,
    /// Failed writes since start, by kind label (full, io, busy).
    pub write_failures: Vec<(&'static str, u64)>,
    /// Whether the database took a probe write.
    pub writable: bool,
}

/// The process's metrics.
pub struct Metrics {
    registry: Registry,
    requests: Family<RequestLabels, Counter>,
    latency: Family<RouteLabels, Histogram, fn() -> Histogram>,
    jobs: Family<JobLabels, Histogram, fn() -> Histogram>,
    engine_evaluations: Counter,
    queue_rejections: Counter,
    connections_open: Gauge,
    connections_closed: Family<CloseLabels, Counter>,
    stored_jobs: Family<StateLabels, Gauge>,
    queue_depth: Gauge,
    write_failures: Family<KindLabels, Counter>,
    writable: Gauge,
}

/// The job states reported by `wetclutch_jobs`, every one present (0 when none).
const JOB_STATES: [&str; 5] = ["queued", "running", "succeeded", "failed", "cancelled"];

impl Default for Metrics {
    fn default() -> Self {
        let mut r = Registry::with_prefix("wetclutch");
        let m = Metrics {
            requests: Family::default(),
            latency: Family::new_with_constructor(request_histogram),
            jobs: Family::new_with_constructor(job_histogram),
            engine_evaluations: Counter::default(),
            queue_rejections: Counter::default(),
            connections_open: Gauge::default(),
            connections_closed: Family::default(),
            stored_jobs: Family::default(),
            queue_depth: Gauge::default(),
            write_failures: Family::default(),
            writable: Gauge::default(),
            registry: Registry::default(),
        };
        r.register(
            "http_requests",
            "HTTP requests by method, route template and status",
            m.requests.clone(),
        );
        r.register(
            "http_request_duration_seconds",
            "Time to the response head, by route template",
            m.latency.clone(),
        );
        r.register(
            "http_connections",
            "Open HTTP connections",
            m.connections_open.clone(),
        );
        r.register(
            "http_connections_closed",
            "Connections closed by the server's limits: header_timeout (no complete request \
             head within --header-timeout-s), evicted (the longest idle, to make room at \
             --max-connections), refused (at the limit with none idle)",
            m.connections_closed.clone(),
        );
        r.register("jobs", "Stored jobs by state", m.stored_jobs.clone());
        r.register(
            "queue_depth",
            "Jobs waiting for a worker",
            m.queue_depth.clone(),
        );
        r.register(
            "queue_rejections",
            "Submissions answered 429 because the queue was full",
            m.queue_rejections.clone(),
        );
        r.register(
            "job_duration_seconds",
            "Duration of job attempts by kind and outcome",
            m.jobs.clone(),
        );
        r.register(
            "db_write_failures",
            "Writes the database refused since start, by kind: full (no space), io (I/O error), \
             busy (locked, or the writer taken too long)",
            m.write_failures.clone(),
        );
        r.register(
            "db_writable",
            "1 if the database took a probe write (at most 1 s old), else 0",
            m.writable.clone(),
        );
        r.register(
            "engine_evaluations",
            "Speed points evaluated by the engine",
            m.engine_evaluations.clone(),
        );
        for why in [
            ConnectionClose::HeaderTimeout,
            ConnectionClose::Evicted,
            ConnectionClose::Refused,
        ] {
            let _ = m.connections_closed.get_or_create(&why.label());
        }
        Metrics { registry: r, ..m }
    }
}

static METRICS: LazyLock<Metrics> = LazyLock::new(Metrics::default);

/// The process-wide metrics.
pub fn metrics() -> &'static Metrics {
    &METRICS
}

impl Metrics {
    /// One response, by method, route template and status, with its latency.
    pub fn record_request(&self, method: &str, route: &str, status: u16, seconds: f64) {
        self.requests
            .get_or_create(&RequestLabels {
                method: method.to_string(),
                route: route.to_string(),
                status,
            })
            .inc();
        self.latency
            .get_or_create(&RouteLabels {
                route: route.to_string(),
            })
            .observe(seconds);
    }

    /// One job attempt ended with `outcome` (succeeded, failed, cancelled, retry, released, …).
    pub fn record_job(&self, kind: &str, outcome: &str, seconds: f64) {
        self.jobs
            .get_or_create(&JobLabels {
                kind: kind.to_string(),
                outcome: outcome.to_string(),
            })
            .observe(seconds);
    }

    /// The engine evaluated the pack at `n` more speeds (jobs and `/v1/evaluate`).
    pub fn add_engine_evaluations(&self, n: u64) {
        self.engine_evaluations.inc_by(n);
    }

    /// A connection was accepted and is being served.
    pub fn connection_opened(&self) {
        self.connections_open.inc();
    }

    /// A served connection ended, closed by a limit if `closed` says so.
    pub fn connection_ended(&self, closed: Option<ConnectionClose>) {
        self.connections_open.dec();
        if let Some(c) = closed {
            self.connection_closed(c);
        }
    }

    /// The server closed a connection by one of its limits.
    pub fn connection_closed(&self, why: ConnectionClose) {
        self.connections_closed.get_or_create(&why.label()).inc();
    }

    /// A submission was refused because the queue was full.
    pub fn add_queue_rejection(&self) {
        self.queue_rejections.inc();
    }

    /// The exposition (Prometheus text format 0.0.4), with the database's gauges as read now.
    pub fn render(&self, db: &DatabaseGauges) -> String {
        for state in JOB_STATES {
            let n = db
                .jobs_by_state
                .iter()
                .find(|(s, _)| s == state)
                .map_or(0, |(_, n)| *n);
            self.stored_jobs
                .get_or_create(&StateLabels { state })
                .set(n);
            if state == "queued" {
                self.queue_depth.set(n);
            }
        }
        // The store counts its failures itself; the counter follows its count.
        for (kind, n) in &db.write_failures {
            let counter = self.write_failures.get_or_create(&KindLabels { kind });
            counter.inc_by(n.saturating_sub(counter.get()));
        }
        self.writable.set(i64::from(db.writable));
        let mut out = String::with_capacity(8192);
        // Writing into a String cannot fail.
        let _ = prometheus_client::encoding::prometheus_text::encode(&mut out, &self.registry);
        out
    }
}

/// The `Content-Type` of [`Metrics::render`].
pub const METRICS_CONTENT_TYPE: &str = prometheus_client::encoding::prometheus_text::CONTENT_TYPE;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exposition_has_cumulative_buckets_and_job_gauges() {
        let m = Metrics::default();
        m.record_request("GET", "/v1/jobs/{id}", 200, 0.003);
        m.record_request("GET", "/v1/jobs/{id}", 200, 0.2);
        m.record_job("sweep", "succeeded", 1.5);
        m.add_engine_evaluations(7);
        m.connection_opened();
        m.connection_opened();
        m.connection_ended(Some(ConnectionClose::HeaderTimeout));
        m.connection_closed(ConnectionClose::Refused);
        let db = DatabaseGauges {
            jobs_by_state: vec![("queued".into(), 4), ("succeeded".into(), 9)],
            write_failures: vec![("full", 3), ("io", 0), ("busy", 1), ("unreachable", 0)],
            writable: false,
        };
        let text = m.render(&db);
        for line in [
            "wetclutch_http_requests_total{method=\"GET\",route=\"/v1/jobs/{id}\",status=\"200\"} 2",
            "wetclutch_http_request_duration_seconds_bucket{route=\"/v1/jobs/{id}\",le=\"0.005\"} 1",
            "wetclutch_http_request_duration_seconds_bucket{route=\"/v1/jobs/{id}\",le=\"+Inf\"} 2",
            "wetclutch_jobs{state=\"queued\"} 4",
            "wetclutch_jobs{state=\"failed\"} 0",
            "wetclutch_queue_depth 4",
            "wetclutch_engine_evaluations_total 7",
            "wetclutch_db_write_failures_total{kind=\"full\"} 3",
            "wetclutch_db_write_failures_total{kind=\"busy\"} 1",
            "wetclutch_db_writable 0",
            "wetclutch_http_connections 1\n",
            "wetclutch_http_connections_closed_total{reason=\"header_timeout\"} 1",
            "wetclutch_http_connections_closed_total{reason=\"evicted\"} 0",
            "wetclutch_http_connections_closed_total{reason=\"refused\"} 1",
            "wetclutch_job_duration_seconds_count{kind=\"sweep\",outcome=\"succeeded\"} 1",
            "# TYPE wetclutch_http_requests_total counter",
            "# TYPE wetclutch_http_request_duration_seconds histogram",
            "# TYPE wetclutch_db_write_failures_total counter",
        ] {
            assert!(text.contains(line), "missing `{line}` in\n{text}");
        }
    }
}
