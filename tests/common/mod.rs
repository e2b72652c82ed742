//! A real server on 127.0.0.1:0 for the integration tests, stopped by the test that
//! started it.

#![allow(dead_code)]

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

pub mod farm;

use serde_json::Value;
use toonwater::server::{self, Config, ServerLimits};

/// A running server.
pub struct TestServer {
    pub addr: SocketAddr,
    pub base: String,
    pub data_dir: PathBuf,
    pub client: reqwest::Client,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    handle: Option<tokio::task::JoinHandle<std::io::Result<()>>>,
}

static NEXT: AtomicUsize = AtomicUsize::new(0);

/// A fresh, empty data directory for one test.
pub fn data_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "toonwater-test-{}-{name}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

impl TestServer {
    /// Starts a server with default limits changed by `limits`.
    pub async fn start(name: &str, limits: impl FnOnce(&mut ServerLimits)) -> TestServer {
        Self::start_in(data_dir(name), limits).await
    }

    /// Starts a server on an existing data directory.
    pub async fn start_in(data_dir: PathBuf, limits: impl FnOnce(&mut ServerLimits)) -> TestServer {
        Self::start_config(data_dir, |c| limits(&mut c.limits)).await
    }

    /// Starts a server on an existing data directory with the default configuration
    /// changed by `change` (tokens, quotas, retention…).
    pub async fn start_config(data_dir: PathBuf, change: impl FnOnce(&mut Config)) -> TestServer {
        let mut config = Config {
            data_dir: data_dir.clone(),
            ..Config::default()
        };
        change(&mut config);
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let handle = tokio::spawn(server::run(
            listener,
            async move {
                let _ = rx.await;
            },
            config,
        ));
        TestServer {
            addr,
            base: format!("http://{addr}"),
            data_dir,
            client: reqwest::Client::new(),
            stop: Some(tx),
            handle: Some(handle),
        }
    }

    /// Asks the server to shut down and waits until it has.
    pub async fn stop(mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(h) = self.handle.take() {
            tokio::time::timeout(Duration::from_secs(30), h)
                .await
                .expect("server stops within 30 s")
                .unwrap()
                .unwrap();
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client.get(self.url(path)).send().await.unwrap()
    }

    pub async fn delete(&self, path: &str) -> reqwest::Response {
        self.client.delete(self.url(path)).send().await.unwrap()
    }

    pub async fn post_json(&self, path: &str, body: Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .json(&body)
            .send()
            .await
            .unwrap()
    }

    /// Creates a session from `body`, asserting 201; returns its id.
    pub async fn create(&self, body: Value) -> String {
        let res = self.post_json("/v1/sessions", body).await;
        assert_eq!(res.status(), 201, "{}", res.text().await.unwrap());
        let v: Value = res.json().await.unwrap();
        v["id"].as_str().unwrap().to_string()
    }

    /// Creates a job from `spec`, asserting 202; returns its id.
    pub async fn create_job(&self, spec: Value) -> String {
        let res = self.post_json("/v1/jobs", spec).await;
        assert_eq!(res.status(), 202, "{}", res.text().await.unwrap());
        let v: Value = res.json().await.unwrap();
        v["id"].as_str().unwrap().to_string()
    }
}

/// A small scene: a pool about 2,000 particles strong, quick to step.
pub fn small_scene() -> Value {
    serde_json::json!({
        "domain": { "min": [0, 0, 0], "max": [0.2, 0.2, 0.2] },
        "fluid": { "particle_spacing": 0.01, "kernel_ratio": 1.7, "stiffness": 20 },
        "solver": { "frame_dt": 0.01, "cfl": 0.4, "max_substeps": 64 },
        "blocks": [{ "min": [0, 0, 0], "max": [0.2, 0.2, 0.05] }]
    })
}

/// Asserts the API error shape; returns (code, field, limit).
pub async fn error_of(
    res: reqwest::Response,
    status: u16,
) -> (String, Option<String>, Option<String>) {
    assert_eq!(res.status().as_u16(), status, "status");
    assert_eq!(
        res.headers()["content-type"].to_str().unwrap(),
        "application/json"
    );
    let v: Value = res.json().await.unwrap();
    let e = &v["error"];
    assert!(e["message"].as_str().is_some_and(|m| !m.is_empty()), "{v}");
    let s = |k: &str| e[k].as_str().map(str::to_string);
    (s("code").unwrap(), s("field"), s("limit"))
}
