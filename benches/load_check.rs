//! Load check (not a test: it measures, it does not assert):
//! `cargo run --release --example load_check -- [--sessions 8] [--seconds 10] [--mode realtime|fast]`
//!
//! Starts a server in-process on 127.0.0.1:0, creates N sessions of about 11,000 particles
//! (the `drop` preset with a shallower pool), runs them all, and for `--seconds` measures
//! the latency of `GET /v1/sessions/{id}` (sequential requests, 10 ms apart) and the rate
//! at which one WebSocket client receives that session's meshes. Prints the figures.

use std::time::{Duration, Instant};

use futures_util::StreamExt;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;
use toonwater::server::{self, Config};

fn arg(name: &str, default: &str) -> String {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
        .unwrap_or_else(|| default.to_string())
}

#[tokio::main]
async fn main() {
    let sessions: usize = arg("--sessions", "8").parse().expect("--sessions N");
    let seconds: f64 = arg("--seconds", "10").parse().expect("--seconds S");
    let mode = arg("--mode", "realtime");
    let data_dir = std::env::temp_dir().join(format!("toonwater-load-{}", std::process::id()));
    let config = Config {
        data_dir: data_dir.clone(),
        ..Config::default()
    };
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(server::run(
        listener,
        async move {
            let _ = stopped.await;
        },
        config,
    ));
    let base = format!("http://{addr}");
    let client = reqwest::Client::new();

    let mut ids = Vec::new();
    let mut particles = 0;
    for _ in 0..sessions {
        let body = json!({ "preset": "drop", "overrides": {
            "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.5, 0.5, 0.072] }] } });
        let s: Value = client
            .post(format!("{base}/v1/sessions"))
            .json(&body)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        particles = s["particles"].as_u64().unwrap();
        ids.push(s["id"].as_str().unwrap().to_string());
    }
    for id in &ids {
        client
            .post(format!("{base}/v1/sessions/{id}/run"))
            .json(&json!({ "mode": mode }))
            .send()
            .await
            .unwrap();
    }
    println!(
        "{sessions} sessions of {particles} particles running ({mode}) on {} cores",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );

    // One WebSocket client on the first session, counting meshes.
    let url = format!("ws://{addr}/v1/sessions/{}/stream?kind=mesh", ids[0]);
    let (mut ws, _) = tokio_tungstenite::connect_async(url).await.unwrap();
    let window = Duration::from_secs_f64(seconds);
    let reader = tokio::spawn(async move {
        let start = Instant::now();
        let (mut meshes, mut bytes) = (0u64, 0usize);
        while start.elapsed() < window {
            match tokio::time::timeout(window.saturating_sub(start.elapsed()), ws.next()).await {
                Ok(Some(Ok(Message::Binary(b)))) => {
                    meshes += 1;
                    bytes += b.len();
                }
                Ok(Some(Ok(_))) => {}
                _ => break,
            }
        }
        (meshes, bytes, start.elapsed().as_secs_f64())
    });

    let mut latencies = Vec::new();
    let start = Instant::now();
    let frame0: Value = client
        .get(format!("{base}/v1/sessions/{}", ids[1 % ids.len()]))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    while start.elapsed() < window {
        for id in &ids {
            let t = Instant::now();
            let res = client
                .get(format!("{base}/v1/sessions/{id}"))
                .send()
                .await
                .unwrap();
            let _ = res.bytes().await.unwrap();
            latencies.push(t.elapsed().as_secs_f64() * 1e3);
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
    let frame1: Value = client
        .get(format!("{base}/v1/sessions/{}", ids[1 % ids.len()]))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let (meshes, bytes, secs) = reader.await.unwrap();
    latencies.sort_by(f64::total_cmp);
    let pct = |p: f64| latencies[((latencies.len() as f64 - 1.0) * p).round() as usize];
    let stepped = frame1["frame"].as_u64().unwrap() - frame0["frame"].as_u64().unwrap();
    println!(
        "GET /v1/sessions/{{id}}: {} requests, p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        latencies.len(),
        pct(0.5),
        pct(0.99),
        pct(1.0)
    );
    println!(
        "one session stepped {:.1} frames/s",
        stepped as f64 / start.elapsed().as_secs_f64()
    );
    println!(
        "WebSocket meshes: {meshes} in {secs:.1} s = {:.1} meshes/s ({:.0} kB each)",
        meshes as f64 / secs,
        bytes as f64 / meshes.max(1) as f64 / 1e3
    );

    let _ = stop.send(());
    server.await.unwrap().unwrap();
    let _ = std::fs::remove_dir_all(data_dir);
}
