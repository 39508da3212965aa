//! The throwaway server against a real PostgreSQL: it starts, answers our client (sqlx) and
//! `psql`, runs as an unprivileged account when the tests run as root, serves independent
//! databases, runs twice at once, and leaves nothing behind after a drop, a panic, a process
//! exit or a killed process. Without server binaries these tests fail: they are the crate's
//! own, and CI installs PostgreSQL.

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use wetclutch_pgtest::client::simple_query;
use wetclutch_pgtest::{binaries, shared, PgError, PgServer, SUPERUSER};

fn start() -> PgServer {
    PgServer::start().expect("PostgreSQL starts (the crate's own tests need its binaries)")
}

fn one(server: &PgServer, database: &str, sql: &str) -> String {
    let rows = server.query(database, sql).expect("the query runs");
    rows[0][0].clone().expect("not null")
}

fn refused(port: u16) -> bool {
    TcpStream::connect(("127.0.0.1", port)).is_err()
}

/// Polls `done` for up to ten seconds.
fn eventually(what: &str, done: impl Fn() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < Duration::from_secs(10), "{what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_server_answers_runs_unprivileged_and_is_gone_after_drop() {
    let server = start();
    let (dir, port) = (server.dir().to_path_buf(), server.port());
    assert_eq!(one(&server, "postgres", "SELECT current_user"), SUPERUSER);
    assert_eq!(one(&server, "postgres", "SHOW fsync"), "off");
    assert_eq!(
        Path::new(&one(&server, "postgres", "SHOW data_directory")),
        dir.join("data")
    );
    assert!(server.version().starts_with("postgres (PostgreSQL) "));
    // The postmaster runs as the account, and that is never root.
    let pid = std::fs::read_to_string(dir.join("data/postmaster.pid")).unwrap();
    let pid = pid.lines().next().unwrap();
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let uid: u32 = status
        .lines()
        .find_map(|l| l.strip_prefix("Uid:"))
        .and_then(|l| l.split_whitespace().next())
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(uid, server.account().uid);
    assert_ne!(uid, 0, "PostgreSQL refuses root");
    drop(server);
    assert!(!dir.exists(), "{} is left behind", dir.display());
    assert!(refused(port), "port {port} still listens");
}

#[test]
fn psql_connects_with_the_url() {
    let server = start();
    // psql beside the server binaries, else on PATH (Debian's /usr/bin/psql wrapper).
    let beside = binaries::find().unwrap().join("psql");
    let psql = if beside.exists() {
        beside
    } else {
        PathBuf::from("psql")
    };
    let output = Command::new(psql)
        .args([&server.url(), "-tAc", "SELECT 40 + 2"])
        .output()
        .expect("psql runs");
    assert!(output.status.success(), "{output:?}");
    assert_eq!(String::from_utf8_lossy(&output.stdout).trim(), "42");
}

#[test]
fn two_servers_run_at_once_and_know_nothing_of_each_other() {
    let (a, b) = (start(), start());
    assert_ne!(a.port(), b.port());
    assert_ne!(a.dir(), b.dir());
    a.query("postgres", "CREATE TABLE only_in_a (x int)")
        .unwrap();
    assert_eq!(
        one(
            &a,
            "postgres",
            "SELECT to_regclass('only_in_a') IS NOT NULL"
        ),
        "t"
    );
    assert_eq!(
        one(&b, "postgres", "SELECT to_regclass('only_in_a') IS NULL"),
        "t"
    );
}

#[test]
fn each_test_database_is_fresh_and_errors_carry_their_sqlstate() {
    let server = shared().expect("the shared server starts");
    let (first, second) = (
        server.create_database().unwrap(),
        server.create_database().unwrap(),
    );
    assert_ne!(first.name, second.name);
    assert_eq!(first.url, server.url_for(&first.name));
    server
        .query(
            &first.name,
            "CREATE TABLE t (x int); INSERT INTO t VALUES (1), (NULL)",
        )
        .unwrap();
    let rows = server
        .query(&first.name, "SELECT x FROM t ORDER BY x")
        .unwrap();
    assert_eq!(rows, vec![vec![Some("1".to_string())], vec![None]]);
    match server.query(&second.name, "SELECT x FROM t") {
        Err(PgError::Server { code, .. }) => assert_eq!(code, "42P01", "undefined_table"),
        other => panic!("{other:?}"),
    }
    match server.query("no_such_database", "SELECT 1") {
        Err(PgError::Server { code, .. }) => assert_eq!(code, "3D000", "invalid_catalog_name"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_panicking_test_leaves_nothing_behind() {
    let (tx, rx) = std::sync::mpsc::channel();
    let outcome = std::thread::spawn(move || {
        let server = start();
        tx.send((server.dir().to_path_buf(), server.port()))
            .unwrap();
        panic!("a test fails while its server runs");
    })
    .join();
    assert!(outcome.is_err());
    let (dir, port) = rx.recv().unwrap();
    assert!(!dir.exists(), "{} is left behind", dir.display());
    assert!(refused(port));
}

/// The `wetclutch-pgtest` binary, started: its URL's port and its directory.
fn spawn_binary() -> (Child, u16, PathBuf) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wetclutch-pgtest"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let url = lines.next().unwrap().unwrap();
    let dir = PathBuf::from(lines.next().unwrap().unwrap());
    let port = url
        .rsplit_once(':')
        .and_then(|(_, rest)| rest.split('/').next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("a port in {url}"));
    (child, port, dir)
}

#[test]
fn the_shared_server_stops_when_its_process_exits() {
    let (mut child, port, dir) = spawn_binary();
    assert_eq!(
        simple_query(port, SUPERUSER, "postgres", "SELECT 1").unwrap(),
        vec![vec![Some("1".to_string())]]
    );
    drop(child.stdin.take());
    assert!(child.wait().unwrap().success());
    assert!(!dir.exists(), "{} is left behind", dir.display());
    assert!(refused(port));
}

#[test]
fn the_server_of_a_killed_process_is_reaped_by_the_next_start() {
    let (mut child, port, dir) = spawn_binary();
    child.kill().unwrap();
    child.wait().unwrap();
    // Orphaned, the server still runs.
    assert!(simple_query(port, SUPERUSER, "postgres", "SELECT 1").is_ok());
    let next = start();
    eventually("the orphan is stopped", || refused(port));
    eventually("its directory is removed", || !dir.exists());
    assert!(next.query("postgres", "SELECT 1").is_ok());
}

fn fake_binaries(dir: &Path, names: &[&str]) {
    std::fs::create_dir_all(dir).unwrap();
    for name in names {
        let file = dir.join(name);
        std::fs::write(&file, "#!/bin/sh\n").unwrap();
        std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}

#[test]
fn binaries_come_from_path_first_then_the_highest_version() {
    let root = std::env::temp_dir().join(format!("pgtest-binaries-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let versions = root.join("lib");
    for v in ["9.6", "13", "15"] {
        fake_binaries(&versions.join(v).join("bin"), &["initdb", "postgres"]);
    }
    // Newer, but incomplete or not a version.
    fake_binaries(&versions.join("17/bin"), &["initdb"]);
    fake_binaries(&versions.join("16beta/bin"), &["initdb", "postgres"]);
    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert_eq!(
        binaries::find_in(Some(empty.as_os_str()), &versions),
        Some(versions.join("15/bin"))
    );
    let on_path = root.join("path");
    fake_binaries(&on_path, &["initdb", "postgres"]);
    let path = std::env::join_paths([&empty, &on_path]).unwrap();
    assert_eq!(binaries::find_in(Some(&path), &versions), Some(on_path));
    assert_eq!(binaries::find_in(None, &empty), None);
    std::fs::remove_dir_all(&root).unwrap();
}

/// The outage controls of the PostgreSQL outage test (tests/pg_outage.rs): a durable server
/// keeps a committed row through a SIGKILLed postmaster and through a fast shutdown, refuses
/// connections while it is down, and comes back on the same port.
#[test]
fn a_durable_server_keeps_its_commits_through_a_kill_and_a_fast_restart() {
    let server = PgServer::start_durable().expect("PostgreSQL starts");
    let port = server.port();
    assert_eq!(one(&server, "postgres", "SHOW synchronous_commit"), "on");
    server
        .query(
            "postgres",
            "CREATE TABLE kept (n integer); INSERT INTO kept VALUES (1)",
        )
        .expect("the table");

    server.kill();
    assert!(refused(port), "a killed server still accepts connections");
    assert!(server.query("postgres", "SELECT 1").is_err());
    server.restart().expect("the killed server restarts");
    assert_eq!(server.port(), port);
    assert_eq!(one(&server, "postgres", "SELECT sum(n) FROM kept"), "1");

    server
        .query("postgres", "INSERT INTO kept VALUES (2)")
        .expect("a write after the restart");
    server.shut_down_fast();
    assert!(refused(port), "a stopped server still accepts connections");
    server.restart().expect("the stopped server restarts");
    assert_eq!(one(&server, "postgres", "SELECT sum(n) FROM kept"), "3");
}
