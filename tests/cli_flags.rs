//! The flags `wetclutch serve` and `wetclutch worker` share (the database, its pool, the
//! evaluation parts, the leases and retries) are declared once, in `DatabaseArgs` and
//! `JobArgs`: both commands get the same defaults, ranges and environment variables, and the
//! programmatic defaults (`ServeConfig::new`, `WorkerNodeConfig::new`) are clap's own.
//!
//! Every parse reads the `WETCLUTCH_*` environment, and one test sets it: each test holds
//! [`ENV`] while it parses, so that no test sees another's variables.

use std::sync::{Mutex, MutexGuard};

use clap::Parser;
use wetclutch::server::worker_node::WorkerNodeConfig;
use wetclutch::server::{DatabaseArgs, JobArgs, ServeConfig};

/// The two subcommands as the binary declares them (`src/main.rs`).
#[derive(Debug, Parser)]
#[command(name = "wetclutch")]
enum Cli {
    Serve(ServeConfig),
    Worker(WorkerNodeConfig),
}

static ENV: Mutex<()> = Mutex::new(());

fn env_lock() -> MutexGuard<'static, ()> {
    ENV.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn serve(args: &[&str]) -> Result<ServeConfig, clap::Error> {
    let argv = ["wetclutch", "serve"].iter().chain(args);
    match Cli::try_parse_from(argv)? {
        Cli::Serve(cfg) => Ok(cfg),
        other => panic!("{other:?}"),
    }
}

fn worker(args: &[&str]) -> Result<WorkerNodeConfig, clap::Error> {
    let argv = ["wetclutch", "worker"].iter().chain(args);
    match Cli::try_parse_from(argv)? {
        Cli::Worker(cfg) => Ok(cfg),
        other => panic!("{other:?}"),
    }
}

/// The shared flags of both commands.
fn shared(args: &[&str]) -> [(DatabaseArgs, JobArgs, usize); 2] {
    let s = serve(args).unwrap_or_else(|e| panic!("serve {args:?}: {e}"));
    let w = worker(args).unwrap_or_else(|e| panic!("worker {args:?}: {e}"));
    [(s.store, s.jobs, s.workers), (w.store, w.jobs, w.workers)]
}

#[test]
fn serve_and_worker_default_alike_on_every_shared_flag() {
    let _env = env_lock();
    let [serve_flags, worker_flags] = shared(&[]);
    assert_eq!(serve_flags, worker_flags);
    // The values the README documents.
    let (store, jobs, workers) = serve_flags;
    assert_eq!(
        store,
        DatabaseArgs {
            database: "sqlite://wetclutch.db".into(),
            db_pool_size: 10,
            db_statement_timeout_ms: 30_000,
            evaluation_part_size: None,
        }
    );
    assert_eq!(
        jobs,
        JobArgs {
            shutdown_grace_s: 30,
            lease_s: 30,
            retry_backoff_s: 1.0,
        }
    );
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    assert_eq!(workers, cores);
}

#[test]
fn the_programmatic_defaults_are_the_command_lines() {
    let _env = env_lock();
    let parsed = serve(&["--database", "sqlite://x.db", "--listen", "127.0.0.1:0"]).unwrap();
    assert_eq!(ServeConfig::new("sqlite://x.db", "127.0.0.1:0"), parsed);
    let parsed = worker(&["--database", "sqlite://x.db"]).unwrap();
    assert_eq!(WorkerNodeConfig::new("sqlite://x.db"), parsed);
}

#[test]
fn shared_ranges_hold_for_both_commands() {
    let _env = env_lock();
    let refused = [
        ["--db-pool-size", "1"],
        ["--db-pool-size", "1001"],
        ["--db-statement-timeout-ms", "0"],
        ["--db-statement-timeout-ms", "3600001"],
        ["--evaluation-part-size", "100001"],
        ["--retry-backoff-s", "60.5"],
        ["--retry-backoff-s", "NaN"],
        ["--retry-backoff-s", "inf"],
        ["--lease-s", "1.5"],
        ["--shutdown-grace-s", "soon"],
    ];
    for args in refused {
        let s = serve(&args).expect_err("serve refuses it");
        let w = worker(&args).expect_err("worker refuses it");
        assert_eq!(
            s.kind(),
            clap::error::ErrorKind::ValueValidation,
            "{args:?}"
        );
        assert_eq!(w.kind(), s.kind(), "{args:?}");
    }
    let [(store, jobs, _), worker_flags] = shared(&[
        "--db-pool-size",
        "1000",
        "--db-statement-timeout-ms",
        "3600000",
        "--evaluation-part-size",
        "0",
        "--retry-backoff-s",
        "60",
        "--lease-s",
        "7",
        "--shutdown-grace-s",
        "0",
    ]);
    assert_eq!(
        (store.db_pool_size, store.db_statement_timeout_ms),
        (1000, 3_600_000)
    );
    assert_eq!(store.evaluation_part_size, Some(0));
    assert_eq!(
        (jobs.retry_backoff_s, jobs.lease_s, jobs.shutdown_grace_s),
        (60.0, 7, 0)
    );
    assert_eq!((worker_flags.0, worker_flags.1), (store, jobs));
}

#[test]
fn only_an_api_node_may_run_without_workers() {
    let _env = env_lock();
    assert_eq!(serve(&["--workers", "0"]).unwrap().workers, 0);
    let e = worker(&["--workers", "0"]).expect_err("a worker node needs a worker");
    assert!(
        e.to_string()
            .contains("is not a number of workers between 1 and 1024"),
        "{e}"
    );
    assert_eq!(worker(&["--workers", "1024"]).unwrap().workers, 1024);
    assert!(worker(&["--workers", "1025"]).is_err());
}

#[test]
fn shared_flags_come_from_the_environment_for_both_commands() {
    let _env = env_lock();
    let vars = [
        ("WETCLUTCH_DATABASE", "postgres://u@127.0.0.1:1/db"),
        ("WETCLUTCH_DB_POOL_SIZE", "7"),
        ("WETCLUTCH_DB_STATEMENT_TIMEOUT_MS", "1500"),
        ("WETCLUTCH_EVALUATION_PART_SIZE", "4"),
        ("WETCLUTCH_WORKERS", "3"),
        ("WETCLUTCH_SHUTDOWN_GRACE_S", "2"),
        ("WETCLUTCH_LEASE_S", "9"),
        ("WETCLUTCH_RETRY_BACKOFF_S", "0.5"),
    ];
    for (name, value) in vars {
        std::env::set_var(name, value);
    }
    let from_env = std::panic::catch_unwind(|| {
        let both = shared(&[]);
        // A flag beats its environment variable.
        let flagged = shared(&["--lease-s", "11"]);
        // The ranges hold for the environment too.
        std::env::set_var("WETCLUTCH_DB_POOL_SIZE", "1");
        let refused = (serve(&[]).is_err(), worker(&[]).is_err());
        (both, flagged, refused)
    });
    for (name, _) in vars {
        std::env::remove_var(name);
    }
    let (both, flagged, refused) = from_env.expect("the environment parses");
    let expected = (
        DatabaseArgs {
            database: "postgres://u@127.0.0.1:1/db".into(),
            db_pool_size: 7,
            db_statement_timeout_ms: 1500,
            evaluation_part_size: Some(4),
        },
        JobArgs {
            shutdown_grace_s: 2,
            lease_s: 9,
            retry_backoff_s: 0.5,
        },
        3,
    );
    assert_eq!(both, [expected.clone(), expected]);
    assert_eq!((flagged[0].1.lease_s, flagged[1].1.lease_s), (11, 11));
    assert_eq!(refused, (true, true));
}
