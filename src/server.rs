//! `wetclutch serve`: the HTTP API and a worker pool on one database (SQLite, or PostgreSQL
//! shared with other nodes), with the rescuer of expired leases, the cleaner when finished jobs
//! are retained for a while only, and graceful shutdown (stop claiming, let running jobs finish
//! within the grace period, release the rest). [`worker_node`]: `wetclutch worker`, a node that
//! runs jobs and serves no HTTP; the flags the two commands share are declared once, in
//! [`DatabaseArgs`] and [`JobArgs`]. [`connections`]: the accept loop with its header timeout
//! and connection limit.

mod connections;
pub mod worker_node;

use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use tokio::sync::watch;

use crate::api::auth::tokens::read_tokens_file;
use crate::api::auth::{is_public_listen, ApiTokens};
use crate::api::limits::Limits;
use crate::api::{self, AppState, HttpConfig};
use crate::jobs::maintenance::{cleaner, rescuer};
use crate::jobs::worker::{WorkerConfig, WorkerPool};
use crate::jobs::Executors;
use crate::store::queue::RetryBackoff;
use crate::store::{redacted_url, Store, StoreOptions};
use connections::ConnectionLimits;

/// File descriptors kept for everything but client connections: the database and its log and
/// shared-memory files for each pooled connection, the listener, logs.
const RESERVED_FDS: usize = 64;

fn default_workers() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The database a node shares with every other node, and this node's use of it: flags of both
/// `wetclutch serve` and `wetclutch worker` (flattened into each), declared once here. The
/// evaluation parts are jobs in that database, which any node's workers claim.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct DatabaseArgs {
    /// Database URL: `sqlite://path.db` (the file is created if missing) or
    /// `postgres://user:password@host:port/database` (the database must exist; several nodes
    /// may share it).
    #[arg(
        long,
        env = "WETCLUTCH_DATABASE",
        default_value = "sqlite://wetclutch.db"
    )]
    pub database: String,
    /// PostgreSQL: connections this node keeps to the database (for reads and writes).
    #[arg(long, env = "WETCLUTCH_DB_POOL_SIZE", default_value_t = 10, value_parser = clap::value_parser!(u32).range(2..=1000))]
    pub db_pool_size: u32,
    /// PostgreSQL: milliseconds a statement may run before the server cancels it.
    #[arg(long, env = "WETCLUTCH_DB_STATEMENT_TIMEOUT_MS", default_value_t = 30_000, value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    pub db_statement_timeout_ms: u64,
    /// Fan each optimisation's batches of true-model evaluations out as parts of at most this
    /// many designs, which any worker on any node claims; 0 evaluates them in the worker
    /// that runs the optimisation. Default: 16 on PostgreSQL, 0 on SQLite.
    #[arg(long, env = "WETCLUTCH_EVALUATION_PART_SIZE", value_parser = clap::value_parser!(u64).range(0..=100_000))]
    pub evaluation_part_size: Option<u64>,
}

impl DatabaseArgs {
    /// Opens the database (running migrations) with `read_connections` for SQLite's readers.
    async fn open(&self, read_connections: u32) -> anyhow::Result<Store> {
        Store::open_with(
            &self.database,
            &StoreOptions {
                read_connections,
                pool_size: self.db_pool_size,
                statement_timeout: Duration::from_millis(self.db_statement_timeout_ms),
            },
        )
        .await
        .with_context(|| format!("opening {}", redacted_url(&self.database)))
    }

    /// The executors of every job kind, with the evaluation part size resolved for `store`.
    fn executors(&self, store: &Store) -> Executors {
        Executors::standard(store.evaluation_part_size(self.evaluation_part_size))
    }
}

/// How a node's workers hold their jobs and give them back: flags of both `wetclutch serve`
/// and `wetclutch worker` (flattened into each), declared once here.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct JobArgs {
    /// Seconds running jobs may take to finish at shutdown before they are released.
    #[arg(long, env = "WETCLUTCH_SHUTDOWN_GRACE_S", default_value_t = 30)]
    pub shutdown_grace_s: u64,
    /// Seconds a job's lease lasts without a heartbeat (a crashed worker's job is retried after this).
    #[arg(long, env = "WETCLUTCH_LEASE_S", default_value_t = 30)]
    pub lease_s: u64,
    /// Seconds a job waits before its first retry (after a transient failure or an expired
    /// lease); each further retry waits twice as long, at most a minute. 0: retry at once.
    #[arg(long, env = "WETCLUTCH_RETRY_BACKOFF_S", default_value_t = 1.0, value_parser = parse_backoff_s)]
    pub retry_backoff_s: f64,
}

impl JobArgs {
    /// The retry backoff of `--retry-backoff-s`: `seconds` first, doubling, at most a minute.
    pub fn retry_backoff(&self) -> RetryBackoff {
        let first = Duration::from_secs_f64(self.retry_backoff_s);
        RetryBackoff {
            first,
            max: RetryBackoff::default().max.max(first),
        }
    }

    /// The rescuer of a node: it looks for expired leases a few times per lease.
    fn rescuer(&self) -> rescuer::RescuerConfig {
        rescuer::RescuerConfig {
            interval: Duration::from_secs(self.lease_s.clamp(1, 5)),
            backoff: self.retry_backoff(),
            ..rescuer::RescuerConfig::default()
        }
    }

    /// The configuration of a pool of `workers` job workers.
    fn workers(&self, workers: usize) -> WorkerConfig {
        WorkerConfig {
            workers,
            lease: Duration::from_secs(self.lease_s.max(1)),
            shutdown_grace: Duration::from_secs(self.shutdown_grace_s),
            retry_backoff: self.retry_backoff(),
            ..WorkerConfig::default()
        }
    }
}

/// Configuration of `wetclutch serve`; every flag is also a `WETCLUTCH_*` environment variable.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct ServeConfig {
    /// Address to listen on.
    #[arg(long, env = "WETCLUTCH_LISTEN", default_value = "127.0.0.1:8080")]
    pub listen: String,
    #[command(flatten)]
    pub store: DatabaseArgs,
    /// Number of job workers (default: number of cores; 0: serve the API only).
    #[arg(long, env = "WETCLUTCH_WORKERS", default_value_t = default_workers())]
    pub workers: usize,
    #[command(flatten)]
    pub jobs: JobArgs,
    /// Attempts per job before it is marked failed.
    #[arg(long, env = "WETCLUTCH_MAX_ATTEMPTS", default_value_t = 3, value_parser = clap::value_parser!(i64).range(1..=100))]
    pub max_attempts: i64,
    /// Allowed CORS origins, comma-separated (default: none, no CORS headers).
    #[arg(long, env = "WETCLUTCH_CORS_ORIGINS", value_delimiter = ',')]
    pub cors_origins: Vec<String>,
    /// Seconds before a request without a response is answered 408.
    #[arg(long, env = "WETCLUTCH_REQUEST_TIMEOUT_S", default_value_t = 30)]
    pub request_timeout_s: u64,
    /// Bearer token required on every /v1 route, with every scope and no name (repeatable; the
    /// environment variable takes a comma-separated list). Without tokens the service only
    /// binds loopback addresses.
    #[arg(
        long = "api-token",
        env = "WETCLUTCH_API_TOKENS",
        value_delimiter = ',',
        hide_env_values = true
    )]
    pub api_tokens: Vec<String>,
    /// File of named tokens with scopes, one `NAME SCOPES SHA256` a line (`wetclutch token new`
    /// prints them): scopes a comma-separated subset of read, submit, admin; the token's SHA-256
    /// in lower-case hex. `#` starts a comment. A malformed line stops the server at start.
    #[arg(long, env = "WETCLUTCH_API_TOKENS_FILE")]
    pub api_tokens_file: Option<PathBuf>,
    /// Allow binding a non-loopback address without API tokens (anyone who can reach it may use it).
    #[arg(long, env = "WETCLUTCH_INSECURE_PUBLIC")]
    pub insecure_public: bool,
    /// Queued jobs at which new submissions are answered 429 with Retry-After.
    #[arg(long, env = "WETCLUTCH_MAX_QUEUED", default_value_t = 1000, value_parser = clap::value_parser!(i64).range(1..))]
    pub max_queued: i64,
    /// Queued jobs of one named token at which its submissions are answered 429 with
    /// Retry-After, while other tokens still submit (default: --max-queued).
    #[arg(long, env = "WETCLUTCH_MAX_QUEUED_PER_TOKEN", value_parser = clap::value_parser!(i64).range(1..))]
    pub max_queued_per_token: Option<i64>,
    /// Seconds one POST /v1/evaluate may compute before it is answered 504.
    #[arg(long, env = "WETCLUTCH_EVALUATE_TIMEOUT_S", default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub evaluate_timeout_s: u64,
    /// Delete finished jobs and their results this many days after they finished (default: keep forever).
    #[arg(long, env = "WETCLUTCH_RETAIN_DAYS", value_parser = clap::value_parser!(u32).range(1..))]
    pub retain_days: Option<u32>,
    /// Seconds a connection may take to send a complete request head (after opening, or between
    /// keep-alive requests) before it is closed.
    #[arg(long, env = "WETCLUTCH_HEADER_TIMEOUT_S", default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub header_timeout_s: u64,
    /// Open connections at most; at the limit the longest-idle one is closed to admit a new one
    /// (lowered to fit the file-descriptor limit).
    #[arg(long, env = "WETCLUTCH_MAX_CONNECTIONS", default_value_t = 4096, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_connections: u64,
}

/// A finite, non-negative number of seconds of at most a minute.
fn parse_backoff_s(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=60.0).contains(&v) => Ok(v),
        _ => Err(format!("{s:?} is not a number of seconds between 0 and 60")),
    }
}

impl ServeConfig {
    /// The retry backoff of `--retry-backoff-s`.
    pub fn retry_backoff(&self) -> RetryBackoff {
        self.jobs.retry_backoff()
    }

    /// The declared defaults with the given database and listen address (used by tests and
    /// tools).
    pub fn new(database: impl Into<String>, listen: impl Into<String>) -> Self {
        let defaults: Self = declared_defaults();
        Self {
            listen: listen.into(),
            store: DatabaseArgs {
                database: database.into(),
                ..defaults.store
            },
            ..defaults
        }
    }
}

/// The flags of `T` as clap declares their defaults: `T` parsed from an empty command line
/// with the environment ignored, so that no default is copied by hand.
fn declared_defaults<T: clap::Args + clap::FromArgMatches>() -> T {
    let command = T::augment_args(clap::Command::new("wetclutch")).mut_args(|arg| arg.env(None));
    let matches = command
        .try_get_matches_from(["wetclutch"])
        .expect("every flag of a node's configuration has a default");
    T::from_arg_matches(&matches).expect("the matches are those of the same arguments")
}

/// A bound, ready-to-run service.
pub struct Application {
    listener: tokio::net::TcpListener,
    router: axum::Router,
    limits: ConnectionLimits,
    pool: WorkerPool,
    store: Store,
    shutdown: watch::Sender<bool>,
    addr: SocketAddr,
}

impl Application {
    /// Opens the database (running migrations), reaps leases left by a crash, starts the
    /// workers and binds the listener.
    pub async fn build(cfg: &ServeConfig) -> anyhow::Result<Application> {
        let named = match &cfg.api_tokens_file {
            Some(path) => read_tokens_file(path)?,
            None => vec![],
        };
        let tokens = ApiTokens::new(&cfg.api_tokens, named);
        if !tokens.is_enabled() && !cfg.insecure_public && is_public_listen(&cfg.listen) {
            anyhow::bail!(
                "refusing to listen on {} without API tokens: anyone who can reach it could use the service. \
                 Give --api-token (or WETCLUTCH_API_TOKENS) or --api-tokens-file, listen on 127.0.0.1, or pass --insecure-public",
                cfg.listen
            );
        }
        let store = cfg.store.open(8).await?;
        let rescue = cfg.jobs.rescuer();
        let rescued = rescuer::run_once(&store, &rescue).await?;
        if rescued > 0 {
            tracing::info!(
                rescued,
                "requeued jobs whose lease expired before this start"
            );
        }
        let pool = WorkerPool::start(
            store.clone(),
            cfg.store.executors(&store),
            cfg.jobs.workers(cfg.workers),
        );
        let (shutdown, shutdown_rx) = watch::channel(false);
        rescuer::spawn(store.clone(), rescue, pool.notifier(), shutdown.subscribe());
        let state = AppState {
            store: store.clone(),
            notify: pool.notifier(),
            shutdown: shutdown_rx,
            max_attempts: cfg.max_attempts,
            events_poll: Duration::from_millis(200),
            limits: Limits {
                max_queued_per_token: cfg.max_queued_per_token.unwrap_or(cfg.max_queued),
                ..Limits::new(
                    cfg.max_queued,
                    Duration::from_secs(cfg.evaluate_timeout_s.max(1)),
                    default_workers(),
                )
            },
        };
        if let Some(days) = cfg.retain_days {
            cleaner::spawn(
                store.clone(),
                cleaner::CleanerConfig::retaining(days),
                shutdown.subscribe(),
            );
        }
        let http = HttpConfig {
            cors_origins: cfg
                .cors_origins
                .iter()
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
                .collect(),
            request_timeout: Duration::from_secs(cfg.request_timeout_s.max(1)),
            tokens,
        };
        let router = api::router(state, &http);
        let listener = tokio::net::TcpListener::bind(&cfg.listen)
            .await
            .with_context(|| format!("binding {}", cfg.listen))?;
        let addr = listener.local_addr()?;
        let limits = ConnectionLimits {
            header_timeout: Duration::from_secs(cfg.header_timeout_s.max(1)),
            max_connections: fitting_connections(
                usize::try_from(cfg.max_connections).unwrap_or(usize::MAX),
            ),
        };
        Ok(Application {
            listener,
            router,
            limits,
            pool,
            store,
            shutdown,
            addr,
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    pub fn store(&self) -> Store {
        self.store.clone()
    }

    /// Serves until `signal` completes, then shuts down gracefully.
    pub async fn run_until(
        self,
        signal: impl Future<Output = ()> + Send + 'static,
    ) -> anyhow::Result<()> {
        let Application {
            listener,
            router,
            limits,
            pool,
            store,
            shutdown,
            addr,
        } = self;
        tracing::info!(
            %addr,
            header_timeout_s = limits.header_timeout.as_secs(),
            max_connections = limits.max_connections,
            "listening"
        );
        connections::serve(listener, router, limits, async move {
            signal.await;
            tracing::info!("shutting down: no new jobs; running jobs get the grace period");
            let _ = shutdown.send(true);
        })
        .await;
        pool.shutdown().await;
        store.close().await;
        Ok(())
    }
}

/// `wanted` connections, or fewer if the process's file-descriptor limit (raised to its hard
/// limit first, as far as allowed) cannot hold them besides [`RESERVED_FDS`]: a connection
/// limit above the descriptor limit would let clients exhaust the descriptors after all.
fn fitting_connections(wanted: usize) -> usize {
    let Some(fds) = raise_fd_limit() else {
        return wanted;
    };
    let fitting = fds.saturating_sub(RESERVED_FDS).max(1);
    if wanted > fitting {
        tracing::warn!(
            wanted,
            fitting,
            fd_limit = fds,
            "--max-connections lowered to fit the file-descriptor limit (raise `ulimit -n`)"
        );
        fitting
    } else {
        wanted
    }
}

/// Raises the soft limit on open files to the hard limit; returns the soft limit in force.
#[cfg(unix)]
fn raise_fd_limit() -> Option<usize> {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit and setrlimit only read and write the struct passed.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) != 0 {
            return None;
        }
        if lim.rlim_cur < lim.rlim_max {
            let raised = libc::rlimit {
                rlim_cur: lim.rlim_max,
                rlim_max: lim.rlim_max,
            };
            if libc::setrlimit(libc::RLIMIT_NOFILE, &raised) == 0 {
                lim = raised;
            }
        }
    }
    usize::try_from(lim.rlim_cur).ok()
}

#[cfg(not(unix))]
fn raise_fd_limit() -> Option<usize> {
    None
}

/// Completes on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}
