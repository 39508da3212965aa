//! A small, bounded load benchmark: sweeps per second with the default design, and the latency
//! of `GET /v1/jobs/{id}` under 32 concurrent clients, against 127.0.0.1 only.
//!
//! `cargo bench --bench service_load`; set `WETCLUTCH_BENCH_URL` to target a server you started
//! (e.g. `target/release/wetclutch serve`), `WETCLUTCH_BENCH_SECONDS` for the latency phase.
//! Without it the bench starts its own server in this process, on a temporary database.

use std::time::{Duration, Instant};

use serde_json::{json, Value};

use wetclutch::server::{Application, ServeConfig};

fn main() {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("runtime")
        .block_on(load_sweeps_per_second_and_job_latency());
}

async fn load_sweeps_per_second_and_job_latency() {
    let dir = tempfile::tempdir().expect("tempdir");
    let base = match std::env::var("WETCLUTCH_BENCH_URL") {
        Ok(url) => {
            assert!(
                url.starts_with("http://127.0.0.1:") || url.starts_with("http://localhost:"),
                "loopback only"
            );
            url
        }
        Err(_) => {
            let db = format!("sqlite://{}", dir.path().join("bench.db").display());
            let app = Application::build(&ServeConfig::new(db, "127.0.0.1:0"))
                .await
                .expect("server");
            let base = format!("http://{}", app.local_addr());
            tokio::spawn(app.run_until(std::future::pending()));
            base
        }
    };
    let seconds: u64 = std::env::var("WETCLUTCH_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10)
        .min(120);
    let client = reqwest::Client::builder()
        .pool_max_idle_per_host(64)
        .timeout(Duration::from_secs(30))
        .build()
        .unwrap();

    // Phase 1: throughput of default sweeps (60 points each).
    let n_sweeps = 20;
    let start = Instant::now();
    let mut ids = vec![];
    for i in 0..n_sweeps {
        let body = json!({"design": {"operation": {"supply_flow_l_min": 1.5 + 1e-3 * i as f64}}});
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
    loop {
        let mut done = 0;
        for id in &ids {
            let v: Value = client
                .get(format!("{base}/v1/jobs/{id}"))
                .send()
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            if v["state"] == "succeeded" {
                done += 1;
            } else {
                assert!(v["state"] != "failed", "{v}");
            }
        }
        if done == ids.len() {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(600));
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    let elapsed = start.elapsed().as_secs_f64();
    println!(
        "sweeps: {n_sweeps} default sweeps (60 points) in {elapsed:.2} s = {:.2} sweeps/s on {} cores",
        n_sweeps as f64 / elapsed,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );

    // Phase 2: GET /v1/jobs/{id} latency, 32 clients, bounded in time and count.
    let clients = 32;
    let max_per_client = 200_000;
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let mut tasks = vec![];
    for c in 0..clients {
        let client = client.clone();
        let url = format!("{base}/v1/jobs/{}", ids[c % ids.len()]);
        tasks.push(tokio::spawn(async move {
            let mut lat = Vec::with_capacity(4096);
            let mut errors = 0u64;
            while Instant::now() < deadline && lat.len() < max_per_client {
                let t = Instant::now();
                match client.get(&url).send().await {
                    Ok(r) if r.status() == 200 => {
                        let _ = r.bytes().await;
                        lat.push(t.elapsed().as_secs_f64() * 1e3);
                    }
                    _ => errors += 1,
                }
            }
            (lat, errors)
        }));
    }
    let mut all = vec![];
    let mut errors = 0;
    for t in tasks {
        let (l, e) = t.await.unwrap();
        all.extend(l);
        errors += e;
    }
    all.sort_by(f64::total_cmp);
    let pct = |p: f64| all[((all.len() as f64 - 1.0) * p).round() as usize];
    println!(
        "GET /v1/jobs/{{id}}: {clients} clients, {seconds} s: {} requests ({:.0}/s), {errors} errors, p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        all.len(),
        all.len() as f64 / seconds as f64,
        pct(0.5),
        pct(0.99),
        all[all.len() - 1]
    );
    assert_eq!(errors, 0);
}
