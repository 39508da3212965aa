//! Slow and idle clients against the real `wetclutch serve`: 2 000 connections that send half
//! a request head and then nothing. Within the header timeout each is closed (the oldest by the
//! connection limit, to admit newer ones; the rest by the timeout), while a probe that opens a
//! fresh connection every 20 ms and asks `/healthz` is answered within 100 ms all along; at the
//! end the server holds no more descriptors than before.
//!
//! Its own test binary, so no other test's sweeps compete for the two cores while the latency
//! is measured.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

const HALF_OPEN: usize = 2_000;
const MAX_CONNECTIONS: usize = 1_024;
const HEADER_TIMEOUT: Duration = Duration::from_secs(2);
const LATENCY_BOUND: Duration = Duration::from_millis(100);

struct Server {
    child: Child,
    addr: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start_server(db_url: &str) -> Server {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(["serve", "--listen", "127.0.0.1:0", "--database", db_url])
        .args(["--workers", "0"])
        .args(["--header-timeout-s", &HEADER_TIMEOUT.as_secs().to_string()])
        .args(["--max-connections", &MAX_CONNECTIONS.to_string()])
        .env("WETCLUTCH_LOG", "warn,wetclutch::server=info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn wetclutch serve");
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(rest) = line.split("listening addr=").nth(1) {
                let _ = tx.send(rest.split_whitespace().next().unwrap_or("").to_string());
            }
        }
    });
    let addr = rx
        .recv_timeout(Duration::from_secs(30))
        .expect("server announced its address");
    Server { child, addr }
}

/// The test process holds one descriptor per client connection: raise its limit to the hard
/// limit, and fail clearly if that is not enough.
fn raise_own_fd_limit(needed: u64) {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit and setrlimit only read and write the struct passed.
    unsafe {
        assert_eq!(libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim), 0);
        lim.rlim_cur = lim.rlim_max;
        assert_eq!(libc::setrlimit(libc::RLIMIT_NOFILE, &lim), 0);
    }
    assert!(
        lim.rlim_cur >= needed,
        "this test needs {needed} file descriptors; the hard limit is {}",
        lim.rlim_cur
    );
}

/// One `GET /healthz` on a fresh connection: the time to the complete answer.
async fn probe(addr: &str) -> Duration {
    let start = Instant::now();
    let mut s = TcpStream::connect(addr).await.expect("probe connects");
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: wetclutch\r\nConnection: close\r\n\r\n")
        .await
        .unwrap();
    let mut answer = Vec::new();
    s.read_to_end(&mut answer).await.expect("probe answer");
    let text = String::from_utf8_lossy(&answer);
    assert!(text.starts_with("HTTP/1.1 200"), "{text}");
    start.elapsed()
}

fn open_fds(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .map(|d| d.count())
        .unwrap_or(0)
}

async fn metric(addr: &str, series: &str) -> u64 {
    let mut s = TcpStream::connect(addr).await.unwrap();
    s.write_all(b"GET /metrics HTTP/1.1\r\nHost: wetclutch\r\nConnection: close\r\n\r\n")
        .await
        .unwrap();
    let mut answer = String::new();
    s.read_to_string(&mut answer).await.unwrap();
    answer
        .lines()
        .find_map(|l| l.strip_prefix(series)?.trim().parse().ok())
        .unwrap_or_else(|| panic!("no {series} in {answer}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn half_open_connections_are_closed_in_time_while_others_are_served() {
    raise_own_fd_limit(HALF_OPEN as u64 + 256);
    let dir = tempfile::tempdir().unwrap();
    let server = start_server(&format!(
        "sqlite://{}",
        dir.path().join("slow.db").display()
    ));
    let addr = server.addr.clone();
    let pid = server.child.id();
    probe(&addr).await;
    let fds_before = open_fds(pid);

    // The probe runs all along, from before the flood until every half-open one is closed.
    let (done_tx, mut done_rx) = tokio::sync::watch::channel(false);
    let prober = tokio::spawn({
        let addr = addr.clone();
        async move {
            let mut latencies = vec![];
            while !*done_rx.borrow() {
                latencies.push(probe(&addr).await);
                tokio::select! {
                    _ = tokio::time::sleep(Duration::from_millis(20)) => {}
                    _ = done_rx.changed() => {}
                }
            }
            latencies
        }
    });

    let mut closers = tokio::task::JoinSet::new();
    let flood_start = Instant::now();
    for _ in 0..HALF_OPEN {
        let mut s = TcpStream::connect(&addr).await.expect("half-open connects");
        s.write_all(b"GET /healthz HTTP/1.1\r\nHost: wetclutch\r\n")
            .await
            .unwrap();
        let opened = Instant::now();
        closers.spawn(async move {
            let mut buf = [0u8; 256];
            // The server never answers a half head: the read ends with EOF or a reset.
            let n = s.read(&mut buf).await.unwrap_or(0);
            (n, opened, Instant::now())
        });
    }
    let flood = flood_start.elapsed();
    let mut lifetimes = vec![];
    let deadline = Instant::now() + HEADER_TIMEOUT + Duration::from_secs(5);
    while let Some(joined) = tokio::time::timeout_at(deadline.into(), closers.join_next())
        .await
        .expect("every half-open connection closed")
    {
        let (n, opened, closed) = joined.unwrap();
        assert_eq!(n, 0, "a half request got an answer");
        lifetimes.push(closed - opened);
    }
    let all_closed = flood_start.elapsed();
    let _ = done_tx.send(true);
    let latencies = prober.await.unwrap();

    let slowest = lifetimes.iter().max().copied().unwrap();
    let timed_out = lifetimes
        .iter()
        .filter(|l| **l >= HEADER_TIMEOUT.mul_f64(0.9))
        .count();
    let worst = latencies.iter().max().copied().unwrap();
    let mut sorted = latencies.clone();
    sorted.sort();
    eprintln!(
        "{HALF_OPEN} half-open connections opened in {flood:.2?}, all closed {all_closed:.2?} after \
         the first; longest lived {slowest:.2?}; {timed_out} lived to the header timeout; \
         {} probes, median {:.1?}, worst {worst:.1?}",
        latencies.len(),
        sorted[sorted.len() / 2],
    );
    assert_eq!(lifetimes.len(), HALF_OPEN);
    assert!(
        slowest <= HEADER_TIMEOUT + Duration::from_secs(1),
        "a half-open connection lived {slowest:?}, the header timeout is {HEADER_TIMEOUT:?}"
    );
    assert!(
        worst < LATENCY_BOUND,
        "a request took {worst:?} while the half-open connections were held"
    );
    assert!(latencies.len() >= 20, "{} probes", latencies.len());

    // Closed by the limits, and the server said which: the oldest to make room (there are
    // more half-open connections than the limit), the rest by the timeout.
    let by_timeout = metric(
        &addr,
        "wetclutch_http_connections_closed_total{reason=\"header_timeout\"}",
    )
    .await;
    let evicted = metric(
        &addr,
        "wetclutch_http_connections_closed_total{reason=\"evicted\"}",
    )
    .await;
    eprintln!("closed by the header timeout: {by_timeout}, evicted: {evicted}");
    assert_eq!(by_timeout + evicted, HALF_OPEN as u64);
    assert!(evicted >= (HALF_OPEN - MAX_CONNECTIONS) as u64);
    assert!(by_timeout > 0 && timed_out > 0);
    assert!(
        open_fds(pid) <= fds_before + 2,
        "the server released the descriptors: {} open, {fds_before} before",
        open_fds(pid)
    );
}
