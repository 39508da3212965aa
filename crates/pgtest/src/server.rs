//! One throwaway server: a temporary directory, `initdb` into it, `postgres` on a free
//! loopback port, and on drop (a panicking test's unwinding included) a fast shutdown and
//! the directory removed. The server is tuned for tests, not for keeping data: no fsync, no
//! synchronous commit, no full-page writes, no Unix socket.

use std::fs::File;
use std::io::Read;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::account::Account;
use crate::binaries;
use crate::client::{simple_query, Row};
use crate::error::{failed, PgError};
use crate::stale;

/// The superuser `initdb` creates, and the user of every URL.
pub const SUPERUSER: &str = "postgres";
/// Prefix of the temporary directories: `<prefix><pid>-<n>`.
pub const DIR_PREFIX: &str = "wetclutch-pgtest-";
/// How long a starting server may take to accept connections.
const START_TIMEOUT: Duration = Duration::from_secs(60);
/// How long a fast shutdown may take before the server is killed.
const STOP_TIMEOUT: Duration = Duration::from_secs(20);
/// Ports tried when the free port found is taken before the server binds it.
const PORT_ATTEMPTS: usize = 5;

static NEXT_DIR: AtomicUsize = AtomicUsize::new(0);
static NEXT_DATABASE: AtomicUsize = AtomicUsize::new(0);

/// A running throwaway server.
#[derive(Debug)]
pub struct PgServer {
    dir: PathBuf,
    port: u16,
    account: Account,
    version: String,
    /// The directory of the binaries, for restarts.
    bin: PathBuf,
    /// Whether a commit waits for its write-ahead log to reach the operating system
    /// ([`Self::start_durable`]).
    durable: bool,
    /// `None` once stopped.
    postgres: Mutex<Option<Child>>,
}

/// A database of its own for one test.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TestDatabase {
    pub name: String,
    /// `postgres://postgres@127.0.0.1:<port>/<name>`.
    pub url: String,
}

/// Whether `CI=true`: then missing binaries are an error, never a skip.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true")
}

impl PgServer {
    /// Finds the binaries, initialises a cluster in a new temporary directory and starts it.
    /// Missing binaries give [`PgError::Unavailable`] (or [`PgError::Failed`] under
    /// `CI=true`).
    pub fn start() -> Result<PgServer, PgError> {
        match binaries::find() {
            Some(bin) => Self::start_with(&bin),
            None => Err(missing_binaries(in_ci())),
        }
    }

    /// [`Self::start`], but a commit is acknowledged only once its write-ahead log is written
    /// (`synchronous_commit=on`), so that a SIGKILLed postmaster ([`Self::kill`]) loses no
    /// acknowledged commit. `fsync` stays off: the operating system does not crash in a test,
    /// and what the server wrote survives in its page cache.
    pub fn start_durable() -> Result<PgServer, PgError> {
        match binaries::find() {
            Some(bin) => Self::start_in(&bin, true),
            None => Err(missing_binaries(in_ci())),
        }
    }

    /// [`Self::start`] with the directory of the binaries given.
    pub fn start_with(bin: &Path) -> Result<PgServer, PgError> {
        Self::start_in(bin, false)
    }

    fn start_in(bin: &Path, durable: bool) -> Result<PgServer, PgError> {
        let account = Account::for_server()?;
        stale::reap(&std::env::temp_dir());
        let dir = make_dir(&account)?;
        let mut server = PgServer {
            dir,
            port: 0,
            account,
            version: String::new(),
            bin: bin.to_path_buf(),
            durable,
            postgres: Mutex::new(None),
        };
        // From here on, dropping `server` removes the directory (and stops a started server).
        server.version = server.initdb(bin)?;
        let mut attempt = 0;
        loop {
            attempt += 1;
            server.port = free_port()?;
            match server.launch() {
                Ok(()) => return Ok(server),
                Err(Launch::PortTaken) if attempt < PORT_ATTEMPTS => {}
                Err(Launch::PortTaken) => {
                    return Err(PgError::Failed(format!(
                        "every free port found was taken before postgres bound it ({PORT_ATTEMPTS} tries)"
                    )))
                }
                Err(Launch::Lingering) => {
                    return Err(PgError::Failed(
                        "a new cluster's shared memory was reported in use by another server".into(),
                    ))
                }
                Err(Launch::Failed(e)) => return Err(e),
            }
        }
    }

    /// The URL of the `postgres` database.
    pub fn url(&self) -> String {
        self.url_for("postgres")
    }

    /// The URL of `database` on this server.
    pub fn url_for(&self, database: &str) -> String {
        format!("postgres://{SUPERUSER}@127.0.0.1:{}/{database}", self.port)
    }

    pub fn port(&self) -> u16 {
        self.port
    }

    /// The temporary directory (the cluster is its `data`, the server's log its `log`).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// `postgres --version` of the binaries, e.g. `postgres (PostgreSQL) 15.14 (…)`.
    pub fn version(&self) -> &str {
        &self.version
    }

    /// The account the server runs as.
    pub fn account(&self) -> &Account {
        &self.account
    }

    /// A new, empty database with a name of its own.
    pub fn create_database(&self) -> Result<TestDatabase, PgError> {
        let name = format!(
            "test_{}_{}",
            std::process::id(),
            NEXT_DATABASE.fetch_add(1, Ordering::Relaxed)
        );
        self.query("postgres", &format!("CREATE DATABASE {name}"))?;
        Ok(TestDatabase {
            url: self.url_for(&name),
            name,
        })
    }

    /// Runs `sql` in `database` as the superuser (the simple query protocol) and returns the
    /// rows its statements give, every value as text.
    pub fn query(&self, database: &str, sql: &str) -> Result<Vec<Row>, PgError> {
        simple_query(self.port, SUPERUSER, database, sql)
    }

    /// Stops the server (a fast shutdown: clients are disconnected) and removes the
    /// directory. Dropping the server does this; calling it twice does nothing the second
    /// time.
    pub fn stop(&self) {
        let mut postgres = self.postgres.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(mut child) = postgres.take() {
            shut_down(&mut child);
        }
        // Whatever is left (the directory may be gone already).
        let _ = std::fs::remove_dir_all(&self.dir);
    }

    /// SIGKILLs the postmaster, as a crash or an OOM killer would, and reaps it; the cluster
    /// stays, for [`Self::restart`]. Its backends notice their postmaster's death and exit by
    /// themselves, and the restart recovers from the write-ahead log. Does nothing if the
    /// server is not running.
    pub fn kill(&self) {
        let mut postgres = self.postgres.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(mut child) = postgres.take() {
            let _ = child.kill(); // SIGKILL on Unix.
            let _ = child.wait();
        }
    }

    /// A fast shutdown (SIGINT: clients are disconnected, open transactions rolled back), as
    /// `pg_ctl stop -m fast` does; the cluster stays, for [`Self::restart`].
    pub fn shut_down_fast(&self) {
        let mut postgres = self.postgres.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(mut child) = postgres.take() {
            shut_down(&mut child);
        }
    }

    /// Starts the stopped or killed server again on the same port and cluster, and waits until
    /// it answers a query. After a SIGKILL the old backends may hold the shared memory for a
    /// moment (`pre-existing shared memory block is still in use`): the start is retried until
    /// they are gone, within the start timeout.
    pub fn restart(&self) -> Result<(), PgError> {
        let started = Instant::now();
        loop {
            match self.launch() {
                Ok(()) => return Ok(()),
                Err(Launch::Lingering) | Err(Launch::PortTaken)
                    if started.elapsed() < START_TIMEOUT =>
                {
                    std::thread::sleep(Duration::from_millis(100));
                }
                Err(Launch::Lingering) | Err(Launch::PortTaken) => {
                    return Err(PgError::Failed(format!(
                        "the killed server's processes still held port {} or its shared memory {START_TIMEOUT:?} later",
                        self.port
                    )))
                }
                Err(Launch::Failed(e)) => return Err(e),
            }
        }
    }

    fn log_path(&self) -> PathBuf {
        self.dir.join("log")
    }

    fn data_path(&self) -> PathBuf {
        self.dir.join("data")
    }

    fn initdb(&self, bin: &Path) -> Result<String, PgError> {
        let output = self
            .account
            .command(&bin.join("initdb"), &self.dir)
            .arg("--pgdata")
            .arg(self.data_path())
            .args(["--username", SUPERUSER, "--auth", "trust"])
            .args(["--encoding", "UTF8", "--locale", "C", "--no-sync"])
            .output()
            .map_err(|e| failed("running initdb", e))?;
        if !output.status.success() {
            return Err(PgError::Failed(format!(
                "initdb failed ({}) as {}:\n{}{}",
                output.status,
                self.account.name,
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            )));
        }
        let version = self
            .account
            .command(&bin.join("postgres"), &self.dir)
            .arg("--version")
            .output()
            .map_err(|e| failed("running postgres --version", e))?;
        Ok(String::from_utf8_lossy(&version.stdout).trim().to_string())
    }

    /// Starts `postgres` on `self.port` and waits until it answers a query. The log is
    /// appended to, so a restarted server's log keeps what came before; a failure is read
    /// from what this start wrote.
    fn launch(&self) -> Result<(), Launch> {
        let bin = &self.bin;
        let from = std::fs::metadata(self.log_path()).map_or(0, |m| m.len());
        let log = File::options()
            .create(true)
            .append(true)
            .open(self.log_path())
            .map_err(|e| Launch::Failed(failed("creating the log", e)))?;
        let log_err = log
            .try_clone()
            .map_err(|e| Launch::Failed(failed("opening the log", e)))?;
        let child = self
            .account
            .command(&bin.join("postgres"), &self.dir)
            .arg("-D")
            .arg(self.data_path())
            .args(["-p", &self.port.to_string()])
            .args(["-c", "listen_addresses=127.0.0.1"])
            .args(["-c", "unix_socket_directories="])
            // Test processes run many tests at once, each with its own pools.
            .args(["-c", "max_connections=400"])
            .args(["-c", "fsync=off"])
            .args([
                "-c",
                if self.durable {
                    "synchronous_commit=on"
                } else {
                    "synchronous_commit=off"
                },
            ])
            .args(["-c", "full_page_writes=off"])
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(log_err)
            .spawn()
            .map_err(|e| Launch::Failed(failed("starting postgres", e)))?;
        *self.postgres.lock().unwrap_or_else(|p| p.into_inner()) = Some(child);
        let started = Instant::now();
        loop {
            if let Some(status) = self.exited() {
                let log = self.log_tail(from);
                return Err(
                    if log.contains("could not bind") || log.contains("already in use") {
                        Launch::PortTaken
                    } else if log.contains("shared memory block is still in use") {
                        Launch::Lingering
                    } else {
                        Launch::Failed(PgError::Failed(format!(
                            "postgres exited ({status}) before accepting connections:\n{log}"
                        )))
                    },
                );
            }
            match self.query("postgres", "SELECT 1") {
                Ok(_) => return Ok(()),
                Err(e) if started.elapsed() > START_TIMEOUT => {
                    return Err(Launch::Failed(PgError::Failed(format!(
                        "postgres did not accept connections within {START_TIMEOUT:?} ({e}):\n{}",
                        self.log_tail(from)
                    ))))
                }
                Err(_) => std::thread::sleep(Duration::from_millis(50)),
            }
        }
    }

    /// The exit status of a server that stopped by itself (taking it out of `self`).
    fn exited(&self) -> Option<std::process::ExitStatus> {
        let mut postgres = self.postgres.lock().unwrap_or_else(|p| p.into_inner());
        let status = postgres.as_mut()?.try_wait().ok()??;
        *postgres = None;
        Some(status)
    }

    /// The last lines the log got after its first `from` bytes.
    fn log_tail(&self, from: u64) -> String {
        use std::io::{Seek, SeekFrom};
        let mut text = String::new();
        let _ = File::open(self.log_path()).and_then(|mut f| {
            f.seek(SeekFrom::Start(from))?;
            f.read_to_string(&mut text)
        });
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(20)..].join("\n")
    }
}

impl Drop for PgServer {
    fn drop(&mut self) {
        self.stop();
    }
}

enum Launch {
    PortTaken,
    /// A killed server's backends still hold its shared memory.
    Lingering,
    Failed(PgError),
}

/// The error of a machine without server binaries: a skip, or under CI a failure.
fn missing_binaries(ci: bool) -> PgError {
    let why = format!(
        "no PostgreSQL server binaries (initdb and postgres) on PATH or under {}/<version>/bin; install the server package (Debian: apt-get install postgresql)",
        binaries::VERSIONS_ROOT
    );
    if ci {
        PgError::Failed(format!("CI=true requires PostgreSQL: {why}"))
    } else {
        PgError::Unavailable(why)
    }
}

/// A new directory `<tmp>/wetclutch-pgtest-<pid>-<n>`, mode 0700, given to the account.
fn make_dir(account: &Account) -> Result<PathBuf, PgError> {
    use std::os::unix::fs::DirBuilderExt;
    let tmp = std::env::temp_dir();
    loop {
        let n = NEXT_DIR.fetch_add(1, Ordering::Relaxed);
        let dir = tmp.join(format!("{DIR_PREFIX}{}-{n}", std::process::id()));
        match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
            Ok(()) => {
                account.own(&dir)?;
                return Ok(dir);
            }
            // Left by an earlier process with this pid that could not clean up.
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(failed(&format!("creating {}", dir.display()), e)),
        }
    }
}

/// A loopback port nobody listens on now (the OS's choice for port 0).
fn free_port() -> Result<u16, PgError> {
    TcpListener::bind(("127.0.0.1", 0))
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| failed("finding a free loopback port", e))
}

/// SIGINT (PostgreSQL's fast shutdown), then SIGKILL after [`STOP_TIMEOUT`]; reaps the child.
fn shut_down(child: &mut Child) {
    let pid = child.id() as libc::pid_t;
    // SAFETY: kill has no memory-safety preconditions; `pid` is our own child, not yet reaped.
    unsafe { libc::kill(pid, libc::SIGINT) };
    let asked = Instant::now();
    while asked.elapsed() < STOP_TIMEOUT {
        if !matches!(child.try_wait(), Ok(None)) {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_binaries_are_a_skip_outside_ci_and_a_failure_in_ci() {
        assert!(matches!(missing_binaries(false), PgError::Unavailable(_)));
        match missing_binaries(true) {
            PgError::Failed(why) => assert!(why.starts_with("CI=true requires PostgreSQL")),
            other => panic!("{other:?}"),
        }
    }
}
