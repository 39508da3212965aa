//! Writes whose outcome is known: the rule for statements that return rows, the kinds of write
//! failure (counted for `/metrics`), and the write probe behind `/readyz`.
//!
//! **The rule.** In autocommit mode SQLite commits a statement when it finishes it, and in WAL
//! mode the commit is where a full disk shows up (the changed pages are appended to the log
//! then). sqlx's `fetch_one`/`fetch_optional` return the first row of `INSERT/UPDATE …
//! RETURNING` and reset the statement without finishing it, dropping the commit's error (sqlx
//! issue #2099): the caller sees a row that was never stored. So a writing statement that
//! returns rows is always read to its end (the shared statements' `fetch_all`,
//! `fetch_at_most_one` and `fetch_exactly_one` read every row, [`super::statements`]), and a
//! write of several statements runs in a transaction whose `commit` is awaited and checked, on
//! a [`super::connection::WriteConn`].
//!
//! **Failed transactions.** When a COMMIT fails for lack of space, SQLite has already rolled
//! the transaction back, so the ROLLBACK sqlx issues when the transaction is dropped fails too,
//! and sqlx's count of open transactions on that connection stays one too high: its next
//! "transaction" begins with a SAVEPOINT instead of BEGIN. On a connection in that state,
//! writes were seen (`tests/api/store_faults.rs`) to report success and be visible to the
//! writer, yet never reach any other connection. A connection whose transaction failed is
//! therefore closed, never reused.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use super::{StoreError, StoreResult};

/// Why the database refused a write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WriteFailureKind {
    /// The disk (or the memory the database needs) is exhausted: `SQLITE_FULL`,
    /// `SQLITE_NOMEM`; PostgreSQL's `disk_full`, `out_of_memory`.
    Full,
    /// The operating system failed a read or write: `SQLITE_IOERR_*`, or sqlx's I/O error.
    Io,
    /// Another connection holds the lock past the busy timeout, or the single writer
    /// connection stayed taken past the pool's acquire timeout.
    Busy,
    /// The database server cannot be reached or is going away: the connection is refused or
    /// cut (sqlx's I/O errors of a network kind), or PostgreSQL is shutting down, restarting
    /// after a crash or not yet accepting connections (SQLSTATE 57P01–57P03, class 08).
    Unreachable,
}

impl WriteFailureKind {
    pub const ALL: [WriteFailureKind; 4] = [
        WriteFailureKind::Full,
        WriteFailureKind::Io,
        WriteFailureKind::Busy,
        WriteFailureKind::Unreachable,
    ];

    /// The kind of a store error, or `None` for errors that are not the database refusing
    /// writes (a constraint, corrupt data, a closed pool at shutdown).
    pub fn of(e: &StoreError) -> Option<WriteFailureKind> {
        match e {
            StoreError::Sqlx(sqlx::Error::PoolTimedOut) => Some(WriteFailureKind::Busy),
            StoreError::Sqlx(sqlx::Error::Io(e)) if is_network(e) => {
                Some(WriteFailureKind::Unreachable)
            }
            StoreError::Sqlx(sqlx::Error::Io(_)) => Some(WriteFailureKind::Io),
            StoreError::Sqlx(sqlx::Error::Database(db))
                if db
                    .try_downcast_ref::<sqlx::postgres::PgDatabaseError>()
                    .is_some() =>
            {
                db.code().and_then(|c| Self::of_sqlstate(&c))
            }
            StoreError::Sqlx(sqlx::Error::Database(db)) => {
                // SQLite: extended result codes carry the primary code in their low byte.
                let primary = db
                    .code()
                    .and_then(|c| c.parse::<i32>().ok())
                    .map(|c| c & 0xff)?;
                match primary {
                    // SQLITE_BUSY, SQLITE_LOCKED
                    5 | 6 => Some(WriteFailureKind::Busy),
                    // SQLITE_NOMEM, SQLITE_FULL
                    7 | 13 => Some(WriteFailureKind::Full),
                    // SQLITE_IOERR
                    10 => Some(WriteFailureKind::Io),
                    _ => None,
                }
            }
            _ => None,
        }
    }

    /// The kind of a PostgreSQL error by its SQLSTATE (Appendix A of PostgreSQL's manual).
    fn of_sqlstate(code: &str) -> Option<WriteFailureKind> {
        match code {
            // disk_full, out_of_memory, insufficient_resources
            "53100" | "53200" | "53000" => Some(WriteFailureKind::Full),
            // too_many_connections, query_canceled (the statement timeout), lock_not_available,
            // serialization_failure, deadlock_detected
            "53300" | "57014" | "55P03" | "40001" | "40P01" => Some(WriteFailureKind::Busy),
            "58030" => Some(WriteFailureKind::Io),
            // admin_shutdown, crash_shutdown, cannot_connect_now (starting up or recovering),
            // and the connection exceptions (08xxx)
            "57P01" | "57P02" | "57P03" => Some(WriteFailureKind::Unreachable),
            c if c.starts_with("08") => Some(WriteFailureKind::Unreachable),
            _ => None,
        }
    }

    /// The label of the kind in metrics.
    pub fn as_str(self) -> &'static str {
        match self {
            WriteFailureKind::Full => "full",
            WriteFailureKind::Io => "io",
            WriteFailureKind::Busy => "busy",
            WriteFailureKind::Unreachable => "unreachable",
        }
    }

    /// What an operator or client is told, without SQLite's internals.
    pub fn describe(self) -> &'static str {
        match self {
            WriteFailureKind::Full => "the disk is full",
            WriteFailureKind::Io => "the disk reports I/O errors",
            WriteFailureKind::Busy => "it is locked by another connection",
            WriteFailureKind::Unreachable => "the database server cannot be reached",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// An I/O error of the connection to a database server rather than of a disk: the server
/// refused, reset or closed the connection, or a reply ended early.
fn is_network(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::*;
    matches!(
        e.kind(),
        ConnectionRefused
            | ConnectionReset
            | ConnectionAborted
            | NotConnected
            | BrokenPipe
            | UnexpectedEof
            | TimedOut
            | AddrNotAvailable
    )
}

/// Whether a successful write changed the database. Committing a write that changed nothing
/// (a claim with an empty queue) needs no space, so it proves nothing about the disk.
pub trait WriteOutcome {
    fn changed(&self) -> bool;
}

impl WriteOutcome for bool {
    fn changed(&self) -> bool {
        *self
    }
}

impl WriteOutcome for u64 {
    fn changed(&self) -> bool {
        *self > 0
    }
}

impl<T> WriteOutcome for Option<T> {
    fn changed(&self) -> bool {
        self.is_some()
    }
}

/// Taking a connection changes nothing (its failure is a busy database).
impl<DB: sqlx::Database> WriteOutcome for sqlx::pool::PoolConnection<DB> {
    fn changed(&self) -> bool {
        false
    }
}

/// Can the database take a write now?
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Writability {
    Writable,
    /// `kind` is `None` for an error of no known kind; `detail` is for the log.
    Refused {
        kind: Option<WriteFailureKind>,
        detail: String,
    },
}

impl Writability {
    /// The reason a client is given, without SQLite's internals.
    pub fn reason(&self) -> Option<String> {
        match self {
            Writability::Writable => None,
            Writability::Refused { kind: Some(k), .. } => {
                Some(format!("the database cannot take writes: {}", k.describe()))
            }
            Writability::Refused { kind: None, .. } => {
                Some("the database cannot take writes".to_string())
            }
        }
    }
}

/// How long a probe's answer is reused: readiness checks and scrapes may come often, and each
/// probe is a (tiny) write through the single writer.
pub const PROBE_REUSE: Duration = Duration::from_secs(1);
/// Longest a probe may wait for the writer before the database counts as busy.
pub const PROBE_TIMEOUT: Duration = Duration::from_secs(2);
/// Space the database's filesystem must have free again before a write refused for lack of
/// space counts as overcome without a write having succeeded since: enough for several
/// submissions and sweep results (tens of kB each in write-ahead log frames).
pub const RECOVERED_FREE_BYTES: u64 = 256 * 1024;

/// Per-store write bookkeeping: failures by kind, the standing refusal, the last probe.
///
/// The probe alone cannot tell that the disk is full: a transaction that failed for lack of
/// space leaves the log's file grown by the frames it managed to write, and a write as small as
/// the probe's fits there. So a write refused for lack of space stands until a write that
/// changed the database commits, or until the filesystem has [`RECOVERED_FREE_BYTES`] free.
/// An I/O or lock refusal stands until the probe succeeds.
#[derive(Debug)]
pub struct WriteHealth {
    failures: [AtomicU64; 4],
    refusal: Mutex<Option<(WriteFailureKind, String)>>,
    last_probe: tokio::sync::Mutex<Option<(Instant, Writability)>>,
    /// The directory of the database file, whose filesystem's free space is checked.
    dir: Option<PathBuf>,
}

impl WriteHealth {
    pub fn new(dir: Option<PathBuf>) -> Self {
        Self {
            failures: Default::default(),
            refusal: Mutex::new(None),
            last_probe: tokio::sync::Mutex::new(None),
            dir,
        }
    }

    /// Counts a failed write of the service (not of the probe) if it is of a known kind, and
    /// remembers it as the standing refusal.
    fn record_failure(&self, e: &StoreError) {
        if let Some(kind) = WriteFailureKind::of(e) {
            self.failures[kind.index()].fetch_add(1, Ordering::Relaxed);
            if let Ok(mut r) = self.refusal.lock() {
                *r = Some((kind, e.to_string()));
            }
        }
    }

    /// Awaits the writer's connection for a write of the service, noting a failure to get it
    /// (a writer that stays taken is a busy database, a pool that gives no connection an
    /// unreachable one).
    pub(super) async fn observe<C: WriteOutcome>(
        &self,
        taking: impl std::future::Future<Output = Result<C, sqlx::Error>>,
    ) -> StoreResult<C> {
        let taken = taking.await.map_err(StoreError::from);
        self.note(&taken);
        taken
    }

    /// Notes the outcome of a write of the service.
    pub fn note<T: WriteOutcome>(&self, outcome: &StoreResult<T>) {
        match outcome {
            Ok(v) if v.changed() => self.record_change(),
            Ok(_) => {}
            Err(e) => self.record_failure(e),
        }
    }

    /// A write that changed the database committed: the database takes writes.
    fn record_change(&self) {
        if let Ok(mut r) = self.refusal.lock() {
            *r = None;
        }
    }

    /// Failed writes of `kind` since the store was opened.
    pub fn failures(&self, kind: WriteFailureKind) -> u64 {
        self.failures[kind.index()].load(Ordering::Relaxed)
    }

    /// The standing refusal if the probe's answer does not overcome it.
    fn standing_refusal(&self) -> Option<Writability> {
        let mut refusal = self.refusal.lock().ok()?;
        let (kind, detail) = refusal.clone()?;
        let space_back = || {
            self.dir
                .as_deref()
                .and_then(available_bytes)
                .is_none_or(|free| free >= RECOVERED_FREE_BYTES)
        };
        if kind == WriteFailureKind::Full && !space_back() {
            return Some(Writability::Refused {
                kind: Some(kind),
                detail,
            });
        }
        *refusal = None;
        None
    }

    /// The answer of `probe` (a recent one is reused; concurrent callers wait for one probe),
    /// then the standing refusal, if the probe succeeded and does not overcome it.
    pub async fn writability<F>(&self, probe: F) -> Writability
    where
        F: std::future::Future<Output = Writability>,
    {
        let probed = {
            let mut last = self.last_probe.lock().await;
            match last.as_ref() {
                Some((at, answer)) if at.elapsed() < PROBE_REUSE => answer.clone(),
                _ => {
                    let answer = probe.await;
                    *last = Some((Instant::now(), answer.clone()));
                    answer
                }
            }
        };
        match probed {
            Writability::Writable => self.standing_refusal().unwrap_or(Writability::Writable),
            refused => refused,
        }
    }
}

/// Bytes an unprivileged writer may still use on the filesystem holding `dir`.
#[cfg(unix)]
fn available_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let path = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut s = std::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: `path` is NUL-terminated and `s` is valid for a write of one `statvfs`, which
    // the call fills completely when it returns 0.
    let s = unsafe {
        if libc::statvfs(path.as_ptr(), s.as_mut_ptr()) != 0 {
            return None;
        }
        s.assume_init()
    };
    Some((s.f_bavail as u64).saturating_mul(s.f_frsize as u64))
}

#[cfg(not(unix))]
fn available_bytes(_: &Path) -> Option<u64> {
    None
}
