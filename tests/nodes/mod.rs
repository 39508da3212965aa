//! What the tests that run the built binary as real nodes share: free loopback ports, the
//! child processes with their logs, and the test database read with pgtest's own client.
//! Each such test file includes it with `mod nodes;`; not every file uses every item.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use wetclutch_pgtest::{PgServer, Row, TestDatabase};

/// A loopback port nobody listens on now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("free port")
}

/// `n` distinct free loopback ports.
pub fn free_ports(n: usize) -> Vec<u16> {
    let mut ports: Vec<u16> = vec![];
    while ports.len() < n {
        let p = free_port();
        if !ports.contains(&p) {
            ports.push(p);
        }
    }
    ports
}

/// `serve --workers 0`: an API node only, on `database` at `port`. Its rescuer uses the same
/// lease and backoff as the workers.
pub fn api_node_args(database: &str, port: u16, lease_s: &str) -> Vec<String> {
    let listen = format!("127.0.0.1:{port}");
    [
        "serve",
        "--listen",
        &listen,
        "--database",
        database,
        "--workers",
        "0",
        "--lease-s",
        lease_s,
        "--retry-backoff-s",
        "0",
        "--db-statement-timeout-ms",
        "10000",
    ]
    .map(String::from)
    .to_vec()
}

/// `wetclutch worker` with one job at a time and a small pool (one job needs few connections).
pub fn worker_node_args(database: &str, lease_s: &str) -> Vec<String> {
    [
        "worker",
        "--database",
        database,
        "--workers",
        "1",
        "--lease-s",
        lease_s,
        "--retry-backoff-s",
        "0",
        "--shutdown-grace-s",
        "1",
        "--db-pool-size",
        "4",
        "--db-statement-timeout-ms",
        "10000",
    ]
    .map(String::from)
    .to_vec()
}

/// The process id in a worker's owner name (`<pid>:<process>:<index>`).
pub fn pid_of(worker: &str) -> u32 {
    worker
        .split(':')
        .next()
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("owner {worker:?} does not start with a pid"))
}

/// Column `i` of a row that must not be NULL.
pub fn text(row: &Row, i: usize) -> &str {
    row[i]
        .as_deref()
        .unwrap_or_else(|| panic!("column {i} is NULL in {row:?}"))
}

/// The test's database on a throwaway server, read with pgtest's own wire client (every
/// value comes back as text).
pub struct Database<'s> {
    pub server: &'s PgServer,
    pub db: TestDatabase,
}

impl Database<'_> {
    pub fn url(&self) -> &str {
        &self.db.url
    }

    /// The rows of `sql` (the client is synchronous: the runtime's thread is handed over to
    /// other tasks meanwhile, which needs the multi-threaded runtime).
    pub async fn rows(&self, sql: String) -> Vec<Row> {
        tokio::task::block_in_place(|| {
            self.server
                .query(&self.db.name, &sql)
                .unwrap_or_else(|e| panic!("{sql}: {e}"))
        })
    }
}

/// Waits until `expected` jobs have succeeded; fails at once if any failed or was cancelled.
pub async fn wait_all_succeeded(db: &Database<'_>, expected: usize, deadline: Instant) {
    loop {
        let counts: BTreeMap<String, usize> = db
            .rows("SELECT state, COUNT(*) FROM jobs GROUP BY state".into())
            .await
            .iter()
            .map(|r| (text(r, 0).to_string(), text(r, 1).parse().expect("count")))
            .collect();
        if counts.contains_key("failed") || counts.contains_key("cancelled") {
            let lost = db
                .rows(
                    "SELECT id, state, error FROM jobs WHERE state IN ('failed', 'cancelled')"
                        .into(),
                )
                .await;
            panic!("jobs did not succeed: {lost:?}");
        }
        if counts.get("succeeded") == Some(&expected) {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "not every job succeeded in time: {counts:?}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// No two attempts of a job overlap in time, so no job ran on two workers at once. Every
/// attempt must have ended. Timestamps are RFC 3339 UTC text of one fixed width (as on
/// SQLite), so their text order is their time order; two ended attempts overlap exactly when
/// each started before the other finished.
pub async fn assert_no_overlapping_attempts(db: &Database<'_>) {
    let overlapping = db
        .rows(
            "SELECT a.job_id, a.worker, a.started_at, a.finished_at, b.worker, b.started_at, b.finished_at \
             FROM job_attempts a JOIN job_attempts b ON a.job_id = b.job_id AND a.attempt < b.attempt \
             WHERE a.started_at < b.finished_at AND b.started_at < a.finished_at"
                .into(),
        )
        .await;
    assert!(
        overlapping.is_empty(),
        "jobs ran on two workers at once: {overlapping:?}"
    );
}

/// The test's child processes by name, each logging to a file of its own. Dropping it (as a
/// failing test unwinds, too) SIGKILLs every one still running and, after a failure, prints
/// the end of every log, the killed processes' included.
pub struct Processes {
    dir: tempfile::TempDir,
    running: BTreeMap<String, Child>,
    logs: Vec<PathBuf>,
}

impl Processes {
    pub fn new() -> Processes {
        Processes {
            dir: tempfile::tempdir().expect("tempdir"),
            running: BTreeMap::new(),
            logs: vec![],
        }
    }

    /// Starts `wetclutch <args>` as `name`; returns its pid.
    pub fn start(&mut self, name: &str, args: &[String], log_level: &str) -> u32 {
        assert!(!self.running.contains_key(name), "{name} already runs");
        let path = self
            .dir
            .path()
            .join(format!("{}-{name}.log", self.logs.len()));
        let log = std::fs::File::create(&path).expect("log file");
        let mut command = Command::new(env!("CARGO_BIN_EXE_wetclutch"));
        command
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log);
        // Only the flags given here count: no setting of the environment leaks in.
        for (var, _) in std::env::vars().filter(|(v, _)| v.starts_with("WETCLUTCH_")) {
            command.env_remove(var);
        }
        command.env("WETCLUTCH_LOG", log_level);
        // SAFETY: the closure runs in the child between fork and exec and only calls prctl,
        // which is async-signal-safe. It makes the child die with this test's thread, so an
        // interrupted test leaves no node running.
        unsafe {
            command.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                Ok(())
            });
        }
        let child = command
            .spawn()
            .unwrap_or_else(|e| panic!("start {name}: {e}"));
        let pid = child.id();
        self.running.insert(name.to_string(), child);
        self.logs.push(path);
        pid
    }

    pub fn pid(&self, name: &str) -> u32 {
        self.running[name].id()
    }

    pub fn names(&self) -> Vec<String> {
        self.running.keys().cloned().collect()
    }

    pub fn signal(&self, name: &str, signal: libc::c_int) {
        let pid = libc::pid_t::try_from(self.pid(name)).expect("pid");
        // SAFETY: kill(2) has no memory-safety preconditions; `pid` is a child not yet reaped,
        // so it names no other process.
        let rc = unsafe { libc::kill(pid, signal) };
        assert_eq!(
            rc,
            0,
            "signal {signal} to {name}: {}",
            std::io::Error::last_os_error()
        );
    }

    /// SIGKILLs `name` and reaps it.
    pub fn kill(&mut self, name: &str) {
        let mut child = self.running.remove(name).expect("a running process");
        child.kill().expect("SIGKILL"); // std's kill() is SIGKILL on Unix.
        child.wait().expect("reap");
    }

    /// The exit status of `name` if it has stopped by itself.
    pub fn exited(&mut self, name: &str) -> Option<ExitStatus> {
        let child = self.running.get_mut(name).expect("a started process");
        child.try_wait().expect("try_wait")
    }

    /// Fails, naming it, if any process has stopped by itself.
    pub fn assert_all_running(&mut self) {
        for name in self.names() {
            if let Some(status) = self.exited(&name) {
                panic!("{name} exited by itself ({status})");
            }
        }
    }

    /// SIGTERMs every process and waits, until `deadline`, for each to exit cleanly.
    pub async fn stop_all(&mut self, deadline: Instant) {
        let names = self.names();
        for name in &names {
            self.signal(name, libc::SIGTERM);
        }
        for name in &names {
            let status = loop {
                if let Some(status) = self.exited(name) {
                    break status;
                }
                assert!(Instant::now() < deadline, "{name} did not stop on SIGTERM");
                tokio::time::sleep(Duration::from_millis(50)).await;
            };
            assert!(status.success(), "{name} exited with {status} on SIGTERM");
            self.running.remove(name);
        }
    }
}

impl Drop for Processes {
    fn drop(&mut self) {
        for child in self.running.values_mut() {
            let _ = child.kill();
            let _ = child.wait();
        }
        if std::thread::panicking() {
            for path in &self.logs {
                let log = std::fs::read_to_string(path).unwrap_or_default();
                let lines: Vec<&str> = log.lines().collect();
                let tail = lines[lines.len().saturating_sub(40)..].join("\n");
                eprintln!("--- {}:\n{tail}", path.display());
            }
        }
    }
}

/// Waits until `base` answers `/healthz`; fails at once, with its log, if `name` exits.
pub async fn wait_healthy(
    client: &reqwest::Client,
    base: &str,
    name: &str,
    processes: &mut Processes,
    deadline: Instant,
) {
    loop {
        if let Ok(r) = client.get(format!("{base}/healthz")).send().await {
            if r.status().is_success() {
                return;
            }
        }
        if let Some(status) = processes.exited(name) {
            panic!("{name} exited at start-up ({status})");
        }
        assert!(Instant::now() < deadline, "{name} did not come up");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}
