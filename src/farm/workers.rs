//! `GET /v1/workers`: every worker that registered, with its heartbeat age, the task in
//! hand and its rate.

use serde::Serialize;
use sqlx::Row;

use super::{Farm, db};
use crate::server::error::ApiError;

/// One worker as listed.
#[derive(Debug, Serialize)]
pub struct WorkerView {
    /// Its name.
    pub id: String,
    /// Its host.
    pub host: String,
    /// Its process id on that host.
    pub pid: i32,
    /// `live` (beat within the last 10 s), `silent` (no beat since), or `stopped`.
    pub state: &'static str,
    /// Seconds since its last heartbeat.
    pub heartbeat_age_s: f64,
    /// Seconds since it started.
    pub uptime_s: f64,
    /// The task in hand: `{id, job, kind, first_frame, last_frame}`.
    pub current_task: Option<serde_json::Value>,
    /// Tasks it finished.
    pub tasks_done: i64,
    /// Tasks it finished in the last 60 s, per minute.
    pub tasks_per_minute: f64,
    /// Seconds spent on finished tasks.
    pub busy_s: f64,
}

/// Heartbeats older than this, seconds, list a worker as `silent`.
const LIVE_S: f64 = 10.0;

impl Farm {
    /// Every registered worker, most recently started first.
    pub async fn workers(&self) -> Result<Vec<WorkerView>, ApiError> {
        let rows = sqlx::query(
            "SELECT w.id, w.host, w.pid, w.stopped, \
                    extract(epoch FROM now() - w.heartbeat_at)::float8, \
                    extract(epoch FROM now() - w.started_at)::float8, \
                    w.tasks_done, w.busy_s, t.id, t.job_id, t.kind, t.first_frame, t.last_frame, \
                    (SELECT count(*) FROM attempts a WHERE a.worker = w.id AND a.outcome = 'done' \
                       AND a.finished_at > now() - interval '60 seconds') \
             FROM workers w LEFT JOIN tasks t ON t.id = w.current_task AND t.state = 'running' \
             ORDER BY w.started_at DESC",
        )
        .fetch_all(&self.pool)
        .await
        .map_err(db)?;
        Ok(rows
            .into_iter()
            .map(|r| {
                let age: f64 = r.get(4);
                let stopped: bool = r.get(3);
                let task: Option<i64> = r.get(8);
                WorkerView {
                    id: r.get(0),
                    host: r.get(1),
                    pid: r.get(2),
                    state: if stopped {
                        "stopped"
                    } else if age <= LIVE_S {
                        "live"
                    } else {
                        "silent"
                    },
                    heartbeat_age_s: age,
                    uptime_s: r.get(5),
                    current_task: task.map(|id| {
                        serde_json::json!({
                            "id": id,
                            "job": r.get::<String, _>(9),
                            "kind": r.get::<String, _>(10),
                            "first_frame": r.get::<i64, _>(11),
                            "last_frame": r.get::<i64, _>(12),
                        })
                    }),
                    tasks_done: r.get(6),
                    tasks_per_minute: r.get::<i64, _>(13) as f64,
                    busy_s: r.get(7),
                }
            })
            .collect())
    }
}
