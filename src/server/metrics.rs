//! Counters and gauges served at `/metrics` in the Prometheus text format.

use std::fmt::Write;
use std::sync::atomic::{AtomicU64, Ordering};

use super::AppState;

/// A monotone counter (or, with [`Counter::sub`], a gauge).
#[derive(Debug, Default)]
pub struct Counter(AtomicU64);

impl Counter {
    /// Adds one.
    pub fn inc(&self) {
        self.add(1);
    }
    /// Adds `n`.
    pub fn add(&self, n: u64) {
        self.0.fetch_add(n, Ordering::Relaxed);
    }
    /// Subtracts `n` (gauges only).
    pub fn sub(&self, n: u64) {
        self.0.fetch_sub(n, Ordering::Relaxed);
    }
    /// The value now.
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// Everything the server counts.
#[derive(Debug, Default)]
pub struct Metrics {
    /// HTTP requests answered.
    pub requests: Counter,
    /// Responses with a 4xx status.
    pub client_errors: Counter,
    /// Responses with a 5xx status.
    pub server_errors: Counter,
    /// Sessions created.
    pub sessions_created: Counter,
    /// Frames stepped over all sessions.
    pub frames_stepped: Counter,
    /// Meshes served (HTTP and streams, cache hits included).
    pub meshes: Counter,
    /// WebSocket streams open now (gauge).
    pub streams_open: Counter,
    /// Stream messages sent.
    pub stream_messages: Counter,
    /// Job frames written.
    pub job_frames: Counter,
}

impl Metrics {
    /// The text exposition of every metric.
    pub fn render(&self, state: &AppState) -> String {
        let sessions = state.sessions.all();
        let running = sessions.iter().filter(|s| s.running().is_some()).count();
        let particles: usize = sessions.iter().map(|s| s.status().particles).sum();
        let rows: [(&str, &str, &str, u64); 13] = [
            (
                "toonwater_http_requests_total",
                "counter",
                "HTTP requests answered",
                self.requests.get(),
            ),
            (
                "toonwater_http_client_errors_total",
                "counter",
                "responses with a 4xx status",
                self.client_errors.get(),
            ),
            (
                "toonwater_http_server_errors_total",
                "counter",
                "responses with a 5xx status",
                self.server_errors.get(),
            ),
            (
                "toonwater_sessions_created_total",
                "counter",
                "sessions created",
                self.sessions_created.get(),
            ),
            (
                "toonwater_sessions",
                "gauge",
                "live sessions",
                sessions.len() as u64,
            ),
            (
                "toonwater_sessions_running",
                "gauge",
                "sessions running continuously",
                running as u64,
            ),
            (
                "toonwater_particles",
                "gauge",
                "particles over all live sessions",
                particles as u64,
            ),
            (
                "toonwater_frames_stepped_total",
                "counter",
                "frames stepped over all sessions",
                self.frames_stepped.get(),
            ),
            (
                "toonwater_meshes_total",
                "counter",
                "meshes served",
                self.meshes.get(),
            ),
            (
                "toonwater_streams_open",
                "gauge",
                "WebSocket streams open",
                self.streams_open.get(),
            ),
            (
                "toonwater_stream_messages_total",
                "counter",
                "stream messages sent",
                self.stream_messages.get(),
            ),
            (
                "toonwater_output_cache_bytes",
                "gauge",
                "bytes of cached meshes and frames over all sessions",
                state.outputs.bytes() as u64,
            ),
            (
                "toonwater_job_frames_total",
                "counter",
                "job frames written",
                self.job_frames.get(),
            ),
        ];
        let mut out = String::new();
        for (name, kind, help, value) in rows {
            let _ = writeln!(
                out,
                "# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {value}"
            );
        }
        out
    }
}
