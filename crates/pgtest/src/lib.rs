//! A throwaway PostgreSQL server for tests (issue 13), so that `cargo test` needs nothing
//! running beforehand.
//!
//! [`PgServer::start`] finds the server binaries ([`binaries`]: `PATH`, else the highest
//! `/usr/lib/postgresql/<version>/bin`), runs `initdb` into a new temporary directory (trust
//! authentication, superuser `postgres`), starts `postgres` on a free loopback port and waits
//! until it answers a query. Dropping the server, including during a panicking test's
//! unwinding, shuts it down and removes the directory. [`shared`] is one server per test
//! process, stopped when the process exits; [`PgServer::create_database`] gives each test a
//! database of its own on it.
//!
//! As root (CI containers, this machine), the server runs as an unprivileged account, since
//! PostgreSQL refuses root ([`account`]). A test process killed outright leaves its server
//! running; the next start in any process reaps it (`stale`).
//!
//! Without binaries, starting gives [`PgError::Unavailable`], and [`shared_or_skip`] prints a
//! loud `SKIPPED` line and lets the test return; under `CI=true` it is an error instead.
//!
//! Readiness checks and statements go through sqlx, the service's own PostgreSQL driver, on a
//! small runtime of their own, so the crate's API stays synchronous ([`client`]).

pub mod account;
pub mod binaries;
pub mod client;
mod error;
mod server;
mod stale;

use std::io::Write;
use std::sync::OnceLock;

pub use client::Row;
pub use error::PgError;
pub use server::{in_ci, PgServer, TestDatabase, DIR_PREFIX, SUPERUSER};

static SHARED: OnceLock<Result<PgServer, PgError>> = OnceLock::new();

/// The server of this test process, started on first use and stopped when the process exits
/// (an `atexit` handler: the test harness exits normally even when tests fail).
pub fn shared() -> Result<&'static PgServer, PgError> {
    SHARED
        .get_or_init(|| {
            let server = PgServer::start();
            if server.is_ok() {
                // SAFETY: `stop_shared` is an `extern "C" fn()` that does not unwind.
                unsafe { libc::atexit(stop_shared) };
            }
            server
        })
        .as_ref()
        .map_err(Clone::clone)
}

extern "C" fn stop_shared() {
    if let Some(Ok(server)) = SHARED.get() {
        // A panic must not unwind into C.
        let _ = std::panic::catch_unwind(|| server.stop());
    }
}

/// The [`shared`] server, or `None` after a `SKIPPED <test>: …` line on the terminal (past
/// the test harness's output capture) when PostgreSQL is unavailable. Panics when it is
/// available but does not start, and under `CI=true` when it is missing.
pub fn shared_or_skip(test: &str) -> Option<&'static PgServer> {
    match shared() {
        Ok(server) => Some(server),
        Err(PgError::Unavailable(why)) => {
            let _ = writeln!(std::io::stderr().lock(), "SKIPPED {test}: {why}");
            None
        }
        Err(e) => panic!("{test}: no throwaway PostgreSQL: {e}"),
    }
}
