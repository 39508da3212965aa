//! `GET /metrics`: Prometheus text exposition format (version 0.0.4), written by hand because
//! the handful of series here does not justify a metrics framework.
//!
//! Request counts and latencies are labelled by route template (`/v1/jobs/{id}`), never by the
//! raw path, so the number of series stays bounded whatever clients send. Job counts by state
//! and the queue depth are read from the database at scrape time, so they are true across
//! restarts and across several processes on one database. Failed writes are counted by the
//! store, by kind (full, io, busy), and whether the database takes writes is probed at scrape
//! time.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{LazyLock, Mutex};
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::http::{header, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use super::AppState;
use crate::store::{Store, Writability, WriteFailureKind};

/// Upper bounds [s] of the request latency histogram.
const REQUEST_BUCKETS_S: [f64; 12] = [
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0,
];
/// Upper bounds [s] of the job duration histogram (sweeps take 0.1 s to minutes).
const JOB_BUCKETS_S: [f64; 11] = [
    0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 300.0, 1800.0,
];

/// A cumulative histogram with fixed buckets.
#[derive(Debug, Clone)]
struct Histogram {
    bounds: &'static [f64],
    counts: Vec<u64>,
    sum: f64,
    count: u64,
}

impl Histogram {
    fn new(bounds: &'static [f64]) -> Self {
        Self {
            bounds,
            counts: vec![0; bounds.len()],
            sum: 0.0,
            count: 0,
        }
    }

    fn observe(&mut self, v: f64) {
        for (b, c) in self.bounds.iter().zip(self.counts.iter_mut()) {
            if v <= *b {
                *c += 1;
            }
        }
        self.sum += v;
        self.count += 1;
    }

    fn render(&self, out: &mut String, name: &str, labels: &str) {
        let sep = if labels.is_empty() { "" } else { "," };
        for (b, c) in self.bounds.iter().zip(&self.counts) {
            let _ = writeln!(out, "{name}_bucket{{{labels}{sep}le=\"{b}\"}} {c}");
        }
        let _ = writeln!(
            out,
            "{name}_bucket{{{labels}{sep}le=\"+Inf\"}} {}",
            self.count
        );
        let braces = if labels.is_empty() {
            String::new()
        } else {
            format!("{{{labels}}}")
        };
        let _ = writeln!(out, "{name}_sum{braces} {}", self.sum);
        let _ = writeln!(out, "{name}_count{braces} {}", self.count);
    }
}

/// The process-wide series. A global, because the worker pool and the engine observers record
/// into it without a handle threaded through every job.
#[derive(Debug, Default)]
pub struct Metrics {
    /// (method, route, status) → count.
    requests: Mutex<BTreeMap<(String, String, u16), u64>>,
    /// route → latency.
    latency: Mutex<BTreeMap<String, Histogram>>,
    /// (kind, outcome) → duration of a job attempt.
    jobs: Mutex<BTreeMap<(String, String), Histogram>>,
    engine_evaluations: AtomicU64,
    queue_rejections: AtomicU64,
    connections_open: AtomicU64,
    /// By [`ConnectionClose`].
    connections_closed: [AtomicU64; 3],
}

/// Why the server closed a connection by its limits (`crate::server`'s connection handling).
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
    const ALL: [ConnectionClose; 3] = [
        ConnectionClose::HeaderTimeout,
        ConnectionClose::Evicted,
        ConnectionClose::Refused,
    ];

    fn as_str(self) -> &'static str {
        match self {
            ConnectionClose::HeaderTimeout => "header_timeout",
            ConnectionClose::Evicted => "evicted",
            ConnectionClose::Refused => "refused",
        }
    }
}

static METRICS: LazyLock<Metrics> = LazyLock::new(Metrics::default);

/// The process-wide metrics.
pub fn metrics() -> &'static Metrics {
    &METRICS
}

impl Metrics {
    fn record_request(&self, method: &str, route: &str, status: u16, seconds: f64) {
        if let Ok(mut m) = self.requests.lock() {
            *m.entry((method.to_string(), route.to_string(), status))
                .or_default() += 1;
        }
        if let Ok(mut m) = self.latency.lock() {
            m.entry(route.to_string())
                .or_insert_with(|| Histogram::new(&REQUEST_BUCKETS_S))
                .observe(seconds);
        }
    }

    /// One job attempt ended with `outcome` (succeeded, failed, cancelled, retry, released, …).
    pub fn record_job(&self, kind: &str, outcome: &str, seconds: f64) {
        if let Ok(mut m) = self.jobs.lock() {
            m.entry((kind.to_string(), outcome.to_string()))
                .or_insert_with(|| Histogram::new(&JOB_BUCKETS_S))
                .observe(seconds);
        }
    }

    /// The engine evaluated the pack at `n` more speeds (jobs and `/v1/evaluate`).
    pub fn add_engine_evaluations(&self, n: u64) {
        self.engine_evaluations.fetch_add(n, Ordering::Relaxed);
    }

    /// A connection was accepted and is being served.
    pub fn connection_opened(&self) {
        self.connections_open.fetch_add(1, Ordering::Relaxed);
    }

    /// A served connection ended, closed by a limit if `closed` says so.
    pub fn connection_ended(&self, closed: Option<ConnectionClose>) {
        self.connections_open.fetch_sub(1, Ordering::Relaxed);
        if let Some(c) = closed {
            self.connection_closed(c);
        }
    }

    /// The server closed a connection by one of its limits.
    pub fn connection_closed(&self, why: ConnectionClose) {
        self.connections_closed[why as usize].fetch_add(1, Ordering::Relaxed);
    }

    /// A submission was refused because the queue was full.
    pub fn add_queue_rejection(&self) {
        self.queue_rejections.fetch_add(1, Ordering::Relaxed);
    }

    /// The text exposition, with the database-derived job gauges and write health.
    fn render(&self, jobs_by_state: &[(String, i64)], db: &DatabaseWrites) -> String {
        let mut out = String::with_capacity(8192);
        out.push_str("# HELP wetclutch_http_requests_total HTTP requests by method, route template and status.\n");
        out.push_str("# TYPE wetclutch_http_requests_total counter\n");
        if let Ok(m) = self.requests.lock() {
            for ((method, route, status), n) in m.iter() {
                let _ = writeln!(
                    out,
                    "wetclutch_http_requests_total{{method=\"{method}\",route=\"{}\",status=\"{status}\"}} {n}",
                    escape(route)
                );
            }
        }
        out.push_str("# HELP wetclutch_http_request_duration_seconds Time to the response head, by route template.\n");
        out.push_str("# TYPE wetclutch_http_request_duration_seconds histogram\n");
        if let Ok(m) = self.latency.lock() {
            for (route, h) in m.iter() {
                h.render(
                    &mut out,
                    "wetclutch_http_request_duration_seconds",
                    &format!("route=\"{}\"", escape(route)),
                );
            }
        }
        out.push_str("# HELP wetclutch_http_connections Open HTTP connections.\n");
        out.push_str("# TYPE wetclutch_http_connections gauge\n");
        let _ = writeln!(
            out,
            "wetclutch_http_connections {}",
            self.connections_open.load(Ordering::Relaxed)
        );
        out.push_str("# HELP wetclutch_http_connections_closed_total Connections closed by the server's limits: header_timeout (no complete request head within --header-timeout-s), evicted (the longest idle, to make room at --max-connections), refused (at the limit with none idle).\n");
        out.push_str("# TYPE wetclutch_http_connections_closed_total counter\n");
        for why in ConnectionClose::ALL {
            let _ = writeln!(
                out,
                "wetclutch_http_connections_closed_total{{reason=\"{}\"}} {}",
                why.as_str(),
                self.connections_closed[why as usize].load(Ordering::Relaxed)
            );
        }
        out.push_str("# HELP wetclutch_jobs Stored jobs by state.\n");
        out.push_str("# TYPE wetclutch_jobs gauge\n");
        let mut queued = 0;
        for state in ["queued", "running", "succeeded", "failed", "cancelled"] {
            let n = jobs_by_state
                .iter()
                .find(|(s, _)| s == state)
                .map_or(0, |(_, n)| *n);
            if state == "queued" {
                queued = n;
            }
            let _ = writeln!(out, "wetclutch_jobs{{state=\"{state}\"}} {n}");
        }
        out.push_str("# HELP wetclutch_queue_depth Jobs waiting for a worker.\n");
        out.push_str("# TYPE wetclutch_queue_depth gauge\n");
        let _ = writeln!(out, "wetclutch_queue_depth {queued}");
        out.push_str("# HELP wetclutch_queue_rejections_total Submissions answered 429 because the queue was full.\n");
        out.push_str("# TYPE wetclutch_queue_rejections_total counter\n");
        let _ = writeln!(
            out,
            "wetclutch_queue_rejections_total {}",
            self.queue_rejections.load(Ordering::Relaxed)
        );
        out.push_str(
            "# HELP wetclutch_job_duration_seconds Duration of job attempts by kind and outcome.\n",
        );
        out.push_str("# TYPE wetclutch_job_duration_seconds histogram\n");
        if let Ok(m) = self.jobs.lock() {
            for ((kind, outcome), h) in m.iter() {
                h.render(
                    &mut out,
                    "wetclutch_job_duration_seconds",
                    &format!("kind=\"{}\",outcome=\"{}\"", escape(kind), escape(outcome)),
                );
            }
        }
        out.push_str("# HELP wetclutch_db_write_failures_total Writes the database refused, by kind: full (no space), io (I/O error), busy (locked, or the writer taken too long).\n");
        out.push_str("# TYPE wetclutch_db_write_failures_total counter\n");
        for (kind, n) in &db.failures {
            let _ = writeln!(
                out,
                "wetclutch_db_write_failures_total{{kind=\"{kind}\"}} {n}"
            );
        }
        out.push_str("# HELP wetclutch_db_writable 1 if the database took a probe write (at most 1 s old), else 0.\n");
        out.push_str("# TYPE wetclutch_db_writable gauge\n");
        let _ = writeln!(out, "wetclutch_db_writable {}", u8::from(db.writable));
        out.push_str(
            "# HELP wetclutch_engine_evaluations_total Speed points evaluated by the engine.\n",
        );
        out.push_str("# TYPE wetclutch_engine_evaluations_total counter\n");
        let _ = writeln!(
            out,
            "wetclutch_engine_evaluations_total {}",
            self.engine_evaluations.load(Ordering::Relaxed)
        );
        out
    }
}

/// The store's write health at scrape time.
struct DatabaseWrites {
    /// Failed writes by kind label.
    failures: Vec<(&'static str, u64)>,
    writable: bool,
}

impl DatabaseWrites {
    async fn of(store: &Store) -> Self {
        Self {
            failures: WriteFailureKind::ALL
                .iter()
                .map(|k| (k.as_str(), store.write_failures(*k)))
                .collect(),
            writable: store.writability().await == Writability::Writable,
        }
    }
}

/// A label value with `\`, `"` and newlines escaped, as the exposition format requires.
fn escape(v: &str) -> String {
    v.replace('\\', r"\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// Middleware: counts every response by method, route template and status, and observes its
/// latency. Requests that matched no route are labelled `unmatched`.
pub async fn record(req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |m| m.as_str().to_string());
    let method = req.method().as_str().to_string();
    let start = Instant::now();
    let resp = next.run(req).await;
    metrics().record_request(
        &method,
        &route,
        resp.status().as_u16(),
        start.elapsed().as_secs_f64(),
    );
    resp
}

/// `GET /metrics`.
pub async fn serve_metrics(State(state): State<AppState>) -> Response {
    match state.store.count_jobs_by_state().await {
        Ok(by_state) => (
            StatusCode::OK,
            [(
                header::CONTENT_TYPE,
                "text/plain; version=0.0.4; charset=utf-8",
            )],
            metrics().render(&by_state, &DatabaseWrites::of(&state.store).await),
        )
            .into_response(),
        Err(e) => ApiError::from(e).into_response(),
    }
}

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
        let db = DatabaseWrites {
            failures: vec![("full", 3), ("io", 0), ("busy", 1)],
            writable: false,
        };
        let text = m.render(&[("queued".into(), 4), ("succeeded".into(), 9)], &db);
        assert!(text.contains(
            "wetclutch_http_requests_total{method=\"GET\",route=\"/v1/jobs/{id}\",status=\"200\"} 2"
        ));
        assert!(text.contains(
            "wetclutch_http_request_duration_seconds_bucket{route=\"/v1/jobs/{id}\",le=\"0.005\"} 1"
        ));
        assert!(text.contains(
            "wetclutch_http_request_duration_seconds_bucket{route=\"/v1/jobs/{id}\",le=\"+Inf\"} 2"
        ));
        assert!(text.contains("wetclutch_jobs{state=\"queued\"} 4"));
        assert!(text.contains("wetclutch_jobs{state=\"failed\"} 0"));
        assert!(text.contains("wetclutch_queue_depth 4"));
        assert!(text.contains("wetclutch_engine_evaluations_total 7"));
        assert!(text.contains("wetclutch_db_write_failures_total{kind=\"full\"} 3"));
        assert!(text.contains("wetclutch_db_write_failures_total{kind=\"busy\"} 1"));
        assert!(text.contains("wetclutch_db_writable 0"));
        assert!(text.contains("wetclutch_http_connections 1\n"));
        assert!(
            text.contains("wetclutch_http_connections_closed_total{reason=\"header_timeout\"} 1")
        );
        assert!(text.contains("wetclutch_http_connections_closed_total{reason=\"evicted\"} 0"));
        assert!(text.contains("wetclutch_http_connections_closed_total{reason=\"refused\"} 1"));
        assert!(text.contains(
            "wetclutch_job_duration_seconds_count{kind=\"sweep\",outcome=\"succeeded\"} 1"
        ));
    }
}
