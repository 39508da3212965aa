//! What idle event streams cost the server: a benchmark (run it with a release binary for
//! numbers worth quoting).
//!
//! Starts `wetclutch serve --workers 0` (so the jobs stay queued and the streams idle), queues
//! ten sweeps, opens `WETCLUTCH_STREAMS` (default 1000) streams on them, and reports the
//! server's CPU use (from `/proc/<pid>/stat`, the median of five windows of
//! `WETCLUTCH_BENCH_SECONDS` / 5 each) and resident memory, without and with the streams.
//!
//! ```sh
//! cargo build --release -p wetclutch
//! WETCLUTCH_BIN=target/release/wetclutch cargo bench --bench idle_streams
//! ```

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

use futures::StreamExt;
use serde_json::{json, Value};

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// User plus system CPU time of `pid`, in seconds.
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("stat");
    // Fields after the parenthesised command name; utime and stime are the 14th and 15th.
    let rest = &stat[stat.rfind(')').expect("comm") + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // SAFETY: sysconf has no preconditions.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / ticks
}

fn rss_mb(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("status");
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .expect("VmRSS");
    kb / 1024.0
}

/// Median share of one core over five windows making up `total`.
async fn cpu_share(pid: u32, total: Duration) -> f64 {
    let window = total / 5;
    let mut shares = vec![];
    for _ in 0..5 {
        let before = cpu_seconds(pid);
        tokio::time::sleep(window).await;
        shares.push((cpu_seconds(pid) - before) / window.as_secs_f64());
    }
    shares.sort_by(f64::total_cmp);
    shares[2]
}

fn main() {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime")
        .block_on(idle_event_streams_cost());
}

async fn idle_event_streams_cost() {
    let bin = std::env::var("WETCLUTCH_BIN")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_wetclutch").to_string());
    let streams: usize = env_or("WETCLUTCH_STREAMS", 1000);
    let seconds: u64 = env_or("WETCLUTCH_BENCH_SECONDS", 10);
    let dir = tempfile::tempdir().unwrap();
    let db = format!("sqlite://{}", dir.path().join("streams.db").display());
    let mut child = Command::new(&bin)
        .args(["serve", "--listen", "127.0.0.1:0", "--database", &db])
        .args(["--workers", "0"])
        .env("WETCLUTCH_LOG", "warn,wetclutch::server=info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn the server");
    let pid = child.id();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(rest) = line.split("listening addr=").nth(1) {
                let _ = tx.send(rest.split_whitespace().next().unwrap_or("").to_string());
            }
        }
    });
    let base = format!(
        "http://{}",
        rx.recv_timeout(Duration::from_secs(30)).expect("address")
    );
    let client = reqwest::Client::new();
    let mut ids = vec![];
    for i in 0..10 {
        let body = json!({"design": {"model": {"radial_nodes": 41, "strips": 8, "revolutions": 4}},
                          "speeds_rpm": [1000.0 + i as f64]});
        let v: Value = client
            .post(format!("{base}/v1/sweeps"))
            .json(&body)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        ids.push(v["id"].as_str().unwrap().to_string());
    }
    let window = Duration::from_secs(seconds);
    let idle_cpu = cpu_share(pid, window).await;
    let idle_rss = rss_mb(pid);

    let (first_tx, mut first_rx) = tokio::sync::mpsc::channel(streams);
    let mut held = vec![];
    for k in 0..streams {
        let url = format!("{base}/v1/jobs/{}/events", ids[k % ids.len()]);
        let client = client.clone();
        let first_tx = first_tx.clone();
        held.push(tokio::spawn(async move {
            let resp = client.get(url).send().await.expect("stream");
            let mut body = resp.bytes_stream();
            let _ = body.next().await;
            let _ = first_tx.send(()).await;
            while body.next().await.is_some() {}
        }));
    }
    for _ in 0..streams {
        first_rx.recv().await.expect("first event");
    }
    tokio::time::sleep(Duration::from_secs(2)).await;
    let streams_cpu = cpu_share(pid, window).await;
    let streams_rss = rss_mb(pid);
    println!(
        "{bin}: {streams} idle event streams on {} queued jobs: CPU {:.1} % of a core \
         (median of 5 windows of {:.1} s; {:.1} % without streams), RSS {:.0} MB \
         ({:.0} MB without streams)",
        ids.len(),
        100.0 * streams_cpu,
        window.as_secs_f64() / 5.0,
        100.0 * idle_cpu,
        streams_rss,
        idle_rss
    );
    for h in held {
        h.abort();
    }
    let _ = child.kill();
    let _ = child.wait();
}
