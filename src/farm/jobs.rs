//! The API node's side of distributed jobs: submission (with `Idempotency-Key`), status
//! with every task's state, attempts and worker, cancel and delete, resume (finished
//! tasks are kept), and downloads streamed from the store.

use serde::Serialize;
use sha2::{Digest, Sha256};
use sqlx::Row;

use super::exec::JobLimits;
use super::plan::{self, Kind, frame_files, written_frames};
use super::{Farm, db};
use crate::server::config::ServerLimits;
use crate::server::error::ApiError;
use crate::server::ids;
use crate::server::jobs::{JobRecord, JobSpec, JobState, check, too_many_jobs};
use crate::server::owner::Owner;
use crate::server::quota::{Quotas, exceeded};

/// How the API node plans jobs.
#[derive(Clone, Copy, Debug)]
pub struct Planning {
    /// Frames per simulation segment (a checkpoint ends each).
    pub segment_frames: u64,
    /// Attempts per task before its job fails.
    pub max_attempts: u32,
}

/// One task as the job status shows it.
#[derive(Debug, Serialize)]
pub struct TaskView {
    /// Task id.
    pub id: i64,
    /// `segment`, `render` or `archive`.
    pub kind: String,
    /// First frame it covers.
    pub first_frame: i64,
    /// Last frame it covers.
    pub last_frame: i64,
    /// `waiting`, `ready`, `running`, `done`, `failed` or `cancelled`.
    pub state: String,
    /// Attempts so far.
    pub attempts: i32,
    /// The worker of the latest attempt.
    pub worker: Option<String>,
    /// Workers whose attempt failed or whose lease ran out.
    pub failed_workers: Vec<String>,
    /// The last failure.
    pub last_error: Option<String>,
    /// Seconds the latest attempt took (or has taken so far).
    pub seconds: Option<f64>,
}

/// Task counts by kind.
#[derive(Debug, Default, Serialize)]
pub struct Progress {
    /// Segments done / planned.
    pub segments_done: u64,
    /// Segments planned.
    pub segments_total: u64,
    /// Frames drawn / to draw.
    pub renders_done: u64,
    /// Frames to draw.
    pub renders_total: u64,
    /// Tasks running now.
    pub running: u64,
    /// Attempts that failed or expired so far.
    pub failed_attempts: u64,
}

/// A distributed job's status: the record every backend answers, plus its tasks.
#[derive(Debug, Serialize)]
pub struct FarmRecord {
    /// The record, as the embedded backend's.
    #[serde(flatten)]
    pub record: JobRecord,
    /// Task counts.
    pub progress: Progress,
    /// Every task, in plan order (only in `GET /v1/jobs/{id}`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tasks: Option<Vec<TaskView>>,
}

/// What `POST /v1/jobs` did.
pub enum Submitted {
    /// A new job.
    Created(FarmRecord),
    /// The job an earlier request with the same key and body made.
    Replayed(FarmRecord),
}

/// The longest `Idempotency-Key` accepted, bytes.
pub const MAX_IDEMPOTENCY_KEY: usize = 255;

impl Farm {
    /// Checks and plans `spec` and stores it with its tasks, in one transaction. With an
    /// idempotency `key`, a second request with the same key and the same spec gets the
    /// first job back; with another spec, 409.
    pub async fn submit(
        &self,
        spec: JobSpec,
        key: Option<String>,
        owner: &Owner,
        limits: &ServerLimits,
        quotas: &Quotas,
        planning: Planning,
    ) -> Result<Submitted, ApiError> {
        if let Some(k) = &key
            && (k.is_empty() || k.len() > MAX_IDEMPOTENCY_KEY || !k.is_ascii())
        {
            return Err(ApiError::field(
                "Idempotency-Key",
                format!("must be 1 to {MAX_IDEMPOTENCY_KEY} ASCII characters"),
            ));
        }
        let body = serde_json::to_vec(&spec).map_err(|e| ApiError::Internal(e.to_string()))?;
        let digest: String = Sha256::digest(&body)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        if let Some(k) = &key
            && let Some(found) = self.replay(owner, k, &digest).await?
        {
            return Ok(Submitted::Replayed(found));
        }
        let spec2 = spec.clone();
        let limits2 = limits.clone();
        let (scene, prefix) = tokio::task::spawn_blocking(move || check(&spec2, &limits2))
            .await
            .map_err(|e| ApiError::Internal(e.to_string()))??;
        // Probe samples live in the simulation across a whole run; segments on different
        // workers would each hold only their own frames'. Refused rather than dropped.
        if !scene.probes.is_empty() {
            return Err(ApiError::field(
                format!("{prefix}.probes"),
                "the distributed mode does not collect probes.csv yet; run a job with probes on \
                 a server without --database-url",
            ));
        }
        self.admit(owner, limits, quotas).await?;
        let id = ids::random_id('j')?;
        let job_limits = JobLimits {
            max_particles: limits.max_particles,
            max_grid_cells: limits.max_grid_cells,
            max_image_pixels: limits.max_image_pixels,
        };
        let tasks = plan::plan(&spec, planning.segment_frames);
        let mut tx = self.pool.begin().await.map_err(db)?;
        let inserted = sqlx::query(
            "INSERT INTO jobs (id, owner, spec, limits, state, frames_total, segment_frames, \
                 idempotency_key, body_sha256) \
             VALUES ($1, $2, $3, $4, 'queued', $5, $6, $7, $8) \
             ON CONFLICT (owner, idempotency_key) DO NOTHING",
        )
        .bind(&id)
        .bind(owner.name())
        .bind(serde_json::to_value(&spec).map_err(|e| ApiError::Internal(e.to_string()))?)
        .bind(serde_json::to_value(job_limits).map_err(|e| ApiError::Internal(e.to_string()))?)
        .bind(spec.frames as i64)
        .bind(planning.segment_frames as i64)
        .bind(&key)
        .bind(&digest)
        .execute(&mut *tx)
        .await
        .map_err(db)?
        .rows_affected();
        if inserted == 0 {
            // Another request with this key won the race.
            tx.rollback().await.map_err(db)?;
            let k = key.as_deref().unwrap_or_default();
            return match self.replay(owner, k, &digest).await? {
                Some(found) => Ok(Submitted::Replayed(found)),
                None => Err(ApiError::Conflict(format!(
                    "Idempotency-Key `{k}`: a job with this key is being made; try again"
                ))),
            };
        }
        let kinds: Vec<&str> = tasks.iter().map(|t| t.kind.name()).collect();
        let ranks: Vec<i32> = tasks.iter().map(|t| t.kind.rank()).collect();
        let seqs: Vec<i64> = tasks.iter().map(|t| t.seq).collect();
        let firsts: Vec<i64> = tasks.iter().map(|t| t.first).collect();
        let lasts: Vec<i64> = tasks.iter().map(|t| t.last).collect();
        let states: Vec<&str> = tasks
            .iter()
            .map(|t| if t.ready { "ready" } else { "waiting" })
            .collect();
        sqlx::query(
            "INSERT INTO tasks (job_id, kind, rank, seq, first_frame, last_frame, state, \
                 max_attempts) \
             SELECT $1, k, r, s, f, l, st, $8 FROM UNNEST($2::text[], $3::int[], \
                 $4::bigint[], $5::bigint[], $6::bigint[], $7::text[]) AS u(k, r, s, f, l, st)",
        )
        .bind(&id)
        .bind(&kinds)
        .bind(&ranks)
        .bind(&seqs)
        .bind(&firsts)
        .bind(&lasts)
        .bind(&states)
        .bind(planning.max_attempts as i32)
        .execute(&mut *tx)
        .await
        .map_err(db)?;
        tx.commit().await.map_err(db)?;
        Ok(Submitted::Created(self.record(&id, owner, false).await?))
    }

    /// The job an earlier request with `key` made, if its spec digest is `digest`; 409
    /// if it is another spec.
    async fn replay(
        &self,
        owner: &Owner,
        key: &str,
        digest: &str,
    ) -> Result<Option<FarmRecord>, ApiError> {
        let row = sqlx::query(
            "SELECT id, body_sha256 FROM jobs WHERE owner = $1 AND idempotency_key = $2",
        )
        .bind(owner.name())
        .bind(key)
        .fetch_optional(&self.pool)
        .await
        .map_err(db)?;
        let Some(row) = row else { return Ok(None) };
        let (id, found): (String, String) = (row.get(0), row.get(1));
        if found != digest {
            return Err(ApiError::Conflict(format!(
                "Idempotency-Key `{key}` was used for job `{id}` with another body; use a new \
                 key for a new job"
            )));
        }
        Ok(Some(self.record(&id, owner, false).await?))
    }

    /// 429 unless one more active job fits `max_active_jobs` and the owner's quotas.
    async fn admit(
        &self,
        owner: &Owner,
        limits: &ServerLimits,
        quotas: &Quotas,
    ) -> Result<(), ApiError> {
        let row = sqlx::query(
            "SELECT count(*) FILTER (WHERE state IN ('queued', 'running')), \
                    count(*) FILTER (WHERE state IN ('queued', 'running') AND owner = $1), \
                    (SELECT coalesce(sum(t.bytes), 0)::bigint FROM tasks t JOIN jobs o \
                       ON o.id = t.job_id WHERE o.owner = $1) \
             FROM jobs",
        )
        .bind(owner.name())
        .fetch_one(&self.pool)
        .await
        .map_err(db)?;
        let (active, mine, bytes): (i64, i64, i64) = (row.get(0), row.get(1), row.get(2));
        if active as usize >= limits.max_active_jobs {
            return Err(too_many_jobs(active as usize, limits));
        }
        if !owner.quotas_apply() {
            return Ok(());
        }
        if mine as usize >= quotas.owner_max_active_jobs {
            return Err(exceeded(
                crate::server::config::Limit::OwnerMaxActiveJobs,
                mine as u64,
                1,
                quotas.owner_max_active_jobs as u64,
                "queued or running jobs",
            ));
        }
        if bytes as u64 >= quotas.owner_max_stored_bytes {
            return Err(crate::server::jobs::stored_full(bytes as u64, quotas));
        }
        Ok(())
    }

    /// The status of job `id` if `owner` sees it (404 otherwise); with `tasks`, every
    /// task too.
    pub async fn record(
        &self,
        id: &str,
        owner: &Owner,
        tasks: bool,
    ) -> Result<FarmRecord, ApiError> {
        let row = sqlx::query(
            "SELECT id, owner, spec, state, error, frames_total, \
                    extract(epoch FROM created_at)::float8, \
                    extract(epoch FROM now() - (SELECT min(started_at) FROM tasks \
                        WHERE job_id = jobs.id))::float8 \
             FROM jobs WHERE id = $1",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await
        .map_err(db)?
        .filter(|r| owner.sees(r.get::<&str, _>(1)))
        .ok_or_else(|| ApiError::NotFound(format!("no job `{id}`")))?;
        let spec: JobSpec = serde_json::from_value(row.get(2))
            .map_err(|e| ApiError::Internal(format!("job `{id}`'s spec: {e}")))?;
        let state = match row.get::<&str, _>(3) {
            "queued" => JobState::Queued,
            "running" => JobState::Running,
            "done" => JobState::Done,
            "failed" => JobState::Failed,
            "cancelled" => JobState::Cancelled,
            other => return Err(ApiError::Internal(format!("job state `{other}`"))),
        };
        let elapsed: Option<f64> = row.get(7);
        let views = self.tasks(id).await?;
        let mut progress = Progress::default();
        let mut frames_done = 0;
        let mut drawn = std::collections::HashSet::new();
        let mut bytes = 0u64;
        let mut archive = false;
        for t in &views {
            let done = t.state == "done";
            progress.running += u64::from(t.state == "running");
            match Kind::parse(&t.kind) {
                Some(Kind::Segment) => {
                    progress.segments_total += 1;
                    if done {
                        progress.segments_done += 1;
                        frames_done = frames_done.max(t.last_frame as u64);
                    }
                }
                Some(Kind::Render) => {
                    progress.renders_total += 1;
                    if done {
                        progress.renders_done += 1;
                        drawn.insert(t.first_frame as u64);
                    }
                }
                Some(Kind::Archive) => archive = done,
                _ => {}
            }
        }
        progress.failed_attempts = self.failed_attempts(id).await?;
        for t in sqlx::query("SELECT bytes FROM tasks WHERE job_id = $1")
            .bind(id)
            .fetch_all(&self.pool)
            .await
            .map_err(db)?
        {
            bytes += t.get::<i64, _>(0) as u64;
        }
        let files = written_frames(&spec)
            .filter(|f| drawn.contains(f))
            .flat_map(|f| frame_files(&spec, f))
            .collect();
        let total = progress.segments_total + progress.renders_total;
        let finished = progress.segments_done + progress.renders_done;
        let eta_s = match (state, elapsed) {
            (JobState::Running, Some(e)) if finished > 0 => {
                Some(e / finished as f64 * total.saturating_sub(finished) as f64)
            }
            _ => None,
        };
        let record = JobRecord {
            id: row.get(0),
            owner: row.get(1),
            state,
            frames_done,
            frames_total: row.get::<i64, _>(5) as u64,
            eta_s,
            files,
            archive,
            error: row.get(4),
            created_unix_s: row.get::<f64, _>(6) as u64,
            resumes: 0,
            bytes,
            spec,
        };
        Ok(FarmRecord {
            record,
            progress,
            tasks: tasks.then_some(views),
        })
    }

    async fn failed_attempts(&self, id: &str) -> Result<u64, ApiError> {
        let n: i64 = sqlx::query_scalar(
            "SELECT count(*) FROM attempts a JOIN tasks t ON t.id = a.task_id \
             WHERE t.job_id = $1 AND a.outcome IN ('failed', 'expired')",
        )
        .bind(id)
        .fetch_one(&self.pool)
        .await
        .map_err(db)?;
        Ok(n as u64)
    }

    async fn tasks(&self, id: &str) -> Result<Vec<TaskView>, ApiError> {
        let rows = sqlx::query(
            "SELECT id, kind, first_frame, last_frame, state, attempts, worker, failed_workers, \
                    last_error, extract(epoch FROM coalesce(finished_at, now()) - started_at)::float8 \
             FROM tasks WHERE job_id = $1 ORDER BY rank, seq",
        )
        .bind(id)
        .fetch_all(&self.pool)
        .await
        .map_err(db)?;
        Ok(rows
            .into_iter()
            .map(|r| TaskView {
                id: r.get(0),
                kind: r.get(1),
                first_frame: r.get(2),
                last_frame: r.get(3),
                state: r.get(4),
                attempts: r.get(5),
                worker: r.get(6),
                failed_workers: r.get(7),
                last_error: r.get(8),
                seconds: r.get(9),
            })
            .collect())
    }

    /// Every job `owner` sees, oldest first (without task lists).
    pub async fn list(&self, owner: &Owner) -> Result<Vec<FarmRecord>, ApiError> {
        let ids: Vec<(String, String)> = sqlx::query_as("SELECT id, owner FROM jobs ORDER BY seq")
            .fetch_all(&self.pool)
            .await
            .map_err(db)?;
        let mut out = Vec::new();
        for (id, job_owner) in ids {
            if owner.sees(&job_owner) {
                out.push(self.record(&id, owner, false).await?);
            }
        }
        Ok(out)
    }

    /// Cancels an active job (its tasks stop at their next heartbeat; returns its
    /// record) or deletes a finished one with its objects (returns `None`).
    pub async fn remove(&self, id: &str, owner: &Owner) -> Result<Option<FarmRecord>, ApiError> {
        let record = self.record(id, owner, false).await?;
        if matches!(record.record.state, JobState::Queued | JobState::Running) {
            let mut tx = self.pool.begin().await.map_err(db)?;
            sqlx::query(
                "UPDATE jobs SET state = 'cancelled', finished_at = now() \
                 WHERE id = $1 AND state IN ('queued', 'running')",
            )
            .bind(id)
            .execute(&mut *tx)
            .await
            .map_err(db)?;
            sqlx::query(
                "UPDATE tasks SET state = 'cancelled', lease_until = NULL \
                 WHERE job_id = $1 AND state IN ('waiting', 'ready', 'running')",
            )
            .bind(id)
            .execute(&mut *tx)
            .await
            .map_err(db)?;
            tx.commit().await.map_err(db)?;
            return Ok(Some(self.record(id, owner, false).await?));
        }
        // The row goes first: once it is gone nobody can see the job, and objects left
        // by a failure below are only garbage.
        sqlx::query("DELETE FROM jobs WHERE id = $1")
            .bind(id)
            .execute(&self.pool)
            .await
            .map_err(db)?;
        if let Err(e) = self.store.delete_prefix(&format!("jobs/{id}/")).await {
            tracing::warn!(job = %id, error = %e, "cannot delete the job's objects");
        }
        Ok(None)
    }

    /// Queues a failed or cancelled job again: tasks that finished stay done, the rest
    /// get `max_attempts` more attempts (attempt numbers go on, so the history stays).
    /// 409 for a job in another state.
    pub async fn resume(
        &self,
        id: &str,
        owner: &Owner,
        max_attempts: u32,
    ) -> Result<FarmRecord, ApiError> {
        let record = self.record(id, owner, false).await?;
        if !matches!(record.record.state, JobState::Failed | JobState::Cancelled) {
            return Err(ApiError::Conflict(format!(
                "job `{id}` is {}; only a failed or cancelled job can be resumed",
                record.record.state.name()
            )));
        }
        let mut tx = self.pool.begin().await.map_err(db)?;
        sqlx::query(
            "UPDATE jobs SET state = 'queued', error = NULL, finished_at = NULL WHERE id = $1",
        )
        .bind(id)
        .execute(&mut *tx)
        .await
        .map_err(db)?;
        // Ready: the first segment, a segment after a done one, a render whose segment is
        // done, the archive when all else is done. Everything else waits.
        sqlx::query(
            "UPDATE tasks t SET max_attempts = t.attempts + $2, failed_workers = '{}', \
                 last_error = NULL, \
                 worker = NULL, state = CASE \
                   WHEN t.kind = 'segment' AND (t.seq = 0 OR EXISTS (SELECT 1 FROM tasks p \
                        WHERE p.job_id = t.job_id AND p.kind = 'segment' AND p.seq = t.seq - 1 \
                          AND p.state = 'done')) THEN 'ready' \
                   WHEN t.kind = 'render' AND EXISTS (SELECT 1 FROM tasks p \
                        WHERE p.job_id = t.job_id AND p.kind = 'segment' AND p.state = 'done' \
                          AND t.first_frame BETWEEN p.first_frame AND p.last_frame) THEN 'ready' \
                   WHEN t.kind = 'archive' AND NOT EXISTS (SELECT 1 FROM tasks o \
                        WHERE o.job_id = t.job_id AND o.kind <> 'archive' AND o.state <> 'done') \
                        THEN 'ready' \
                   ELSE 'waiting' END \
             WHERE t.job_id = $1 AND t.state <> 'done'",
        )
        .bind(id)
        .bind(max_attempts as i32)
        .execute(&mut *tx)
        .await
        .map_err(db)?;
        tx.commit().await.map_err(db)?;
        self.record(id, owner, false).await
    }

    /// The store key of a listed file of job `id` (`archive.tar` once done), or 404/409.
    pub async fn file_key(&self, id: &str, name: &str, owner: &Owner) -> Result<String, ApiError> {
        let r = self.record(id, owner, false).await?.record;
        if name == "archive.tar" {
            if !r.archive {
                return Err(ApiError::Conflict(format!(
                    "job `{id}` is {}; the archive exists once it is done",
                    r.state.name()
                )));
            }
        } else if !r.files.iter().any(|f| f == name) {
            return Err(ApiError::NotFound(format!(
                "job `{id}` has no file `{name}`"
            )));
        }
        Ok(plan::file_key(id, name))
    }
}
