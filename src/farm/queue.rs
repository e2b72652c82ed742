//! The task queue on PostgreSQL: claim under a lease (`FOR UPDATE SKIP LOCKED`), renew it
//! by heartbeat, complete (unblocking what waits), fail (retry elsewhere, or fail the job
//! after `max_attempts`).
//!
//! A lease that runs out while its task is running means the worker died or stalled:
//! the task is claimable again and the attempt counts. Every state change of a task is
//! fenced by its attempt number, so a stalled worker that wakes up after its lease was
//! taken changes nothing (its outputs, written create-if-absent, are the same bytes).

use sqlx::{PgPool, Postgres, Row, Transaction};

use super::plan::Kind;

/// A claimed task.
#[derive(Clone, Debug)]
pub struct Claimed {
    /// Task id.
    pub id: i64,
    /// Its job.
    pub job: String,
    /// What it does.
    pub kind: Kind,
    /// Segment index or frame.
    pub seq: i64,
    /// First frame it covers.
    pub first: u64,
    /// Last frame it covers.
    pub last: u64,
    /// This attempt's number (1 = first); fences every later change.
    pub attempt: i32,
}

/// Marks running tasks whose lease ran out after their last allowed attempt as failed,
/// and fails their jobs. Returns how many it failed.
pub async fn reap(pool: &PgPool) -> Result<u64, sqlx::Error> {
    let mut tx = pool.begin().await?;
    let dead = sqlx::query(
        "UPDATE tasks SET state = 'failed', finished_at = now(), \
             last_error = 'the worker stopped answering (lease expired) on its last allowed attempt' \
         WHERE state = 'running' AND lease_until < now() AND attempts >= max_attempts \
         RETURNING job_id, id, attempts",
    )
    .fetch_all(&mut *tx)
    .await?;
    for row in &dead {
        let (job, id, attempts): (String, i64, i32) = (row.get(0), row.get(1), row.get(2));
        close_attempt(&mut tx, id, attempts, "expired", None).await?;
        fail_job(
            &mut tx,
            &job,
            &format!("task {id} failed {attempts} times; last: the worker stopped answering"),
        )
        .await?;
    }
    tx.commit().await?;
    Ok(dead.len() as u64)
}

/// Claims the next task for `worker` under a lease of `lease_s` seconds, or `None` when
/// nothing is ready. A worker that failed a task is given it again only when no other
/// live worker (heartbeat within `live_s`) could take it.
pub async fn claim(
    pool: &PgPool,
    worker: &str,
    lease_s: f64,
    live_s: f64,
) -> Result<Option<Claimed>, sqlx::Error> {
    // One statement (one round trip): pick, lease, record the attempt (closing one whose
    // lease ran out), mark the job running and the worker busy.
    let row = sqlx::query(
        "WITH next AS ( \
             SELECT t.id FROM tasks t JOIN jobs j ON j.id = t.job_id \
             WHERE (t.state = 'ready' OR (t.state = 'running' AND t.lease_until < now() \
                    AND t.attempts < t.max_attempts)) \
               AND j.state IN ('queued', 'running') \
               AND (NOT ($1 = ANY (t.failed_workers)) OR NOT EXISTS ( \
                    SELECT 1 FROM workers w WHERE w.id <> $1 AND NOT w.stopped \
                      AND w.heartbeat_at > now() - make_interval(secs => $3) \
                      AND NOT (w.id = ANY (t.failed_workers)))) \
             ORDER BY t.rank, j.seq, t.seq \
             LIMIT 1 FOR UPDATE OF t SKIP LOCKED), \
         claimed AS ( \
             UPDATE tasks t SET state = 'running', worker = $1, attempts = t.attempts + 1, \
                 failed_workers = CASE WHEN t.state = 'running' \
                     THEN array_append(t.failed_workers, t.worker) ELSE t.failed_workers END, \
                 lease_until = now() + make_interval(secs => $2), started_at = now() \
             FROM next WHERE t.id = next.id \
             RETURNING t.id, t.job_id, t.kind, t.seq, t.first_frame, t.last_frame, t.attempts), \
         expired AS ( \
             UPDATE attempts a SET outcome = 'expired', finished_at = now() FROM claimed c \
             WHERE a.task_id = c.id AND a.outcome = 'running'), \
         attempt AS ( \
             INSERT INTO attempts (task_id, attempt, worker) \
             SELECT id, attempts, $1 FROM claimed), \
         job AS ( \
             UPDATE jobs j SET state = 'running' FROM claimed c \
             WHERE j.id = c.job_id AND j.state = 'queued'), \
         busy AS ( \
             UPDATE workers w SET current_task = c.id, heartbeat_at = now() FROM claimed c \
             WHERE w.id = $1) \
         SELECT id, job_id, kind, seq, first_frame, last_frame, attempts FROM claimed",
    )
    .bind(worker)
    .bind(lease_s)
    .bind(live_s)
    .fetch_optional(pool)
    .await?;
    let Some(row) = row else {
        return Ok(None);
    };
    let kind: String = row.get(2);
    Ok(Some(Claimed {
        id: row.get(0),
        job: row.get(1),
        kind: Kind::parse(&kind)
            .ok_or_else(|| sqlx::Error::Protocol(format!("unknown task kind `{kind}`")))?,
        seq: row.get(3),
        first: row.get::<i64, _>(4) as u64,
        last: row.get::<i64, _>(5) as u64,
        attempt: row.get(6),
    }))
}

/// Renews the lease of `task` (and the worker's heartbeat). Returns false when the task is
/// no longer this attempt's (its lease was taken, or its job was cancelled or failed): the
/// worker stops working on it.
pub async fn heartbeat(
    pool: &PgPool,
    worker: &str,
    task: &Claimed,
    lease_s: f64,
) -> Result<bool, sqlx::Error> {
    sqlx::query("UPDATE workers SET heartbeat_at = now() WHERE id = $1")
        .bind(worker)
        .execute(pool)
        .await?;
    let held = sqlx::query(
        "UPDATE tasks SET lease_until = now() + make_interval(secs => $4) \
         WHERE id = $1 AND attempts = $2 AND worker = $3 AND state = 'running' \
           AND EXISTS (SELECT 1 FROM jobs j WHERE j.id = tasks.job_id AND j.state = 'running')",
    )
    .bind(task.id)
    .bind(task.attempt)
    .bind(worker)
    .bind(lease_s)
    .execute(pool)
    .await?
    .rows_affected();
    Ok(held == 1)
}

/// Records `task` done (writing `bytes` to the store) and unblocks what waited on it:
/// after a segment, its renders and the next segment; after the last render or segment,
/// the archive; after the archive, the job. Returns false if the attempt no longer held
/// the task (nothing changes then).
pub async fn complete(
    pool: &PgPool,
    worker: &str,
    task: &Claimed,
    bytes: u64,
    busy_s: f64,
) -> Result<bool, sqlx::Error> {
    let mut tx = pool.begin().await?;
    // The job row is locked first: completions of one job are serialised, so the one that
    // finishes its last render sees every other one done (the next statement's snapshot
    // is taken after the lock).
    let done = sqlx::query(
        "WITH job AS (SELECT id FROM jobs WHERE id = $5 FOR UPDATE), \
         done AS ( \
             UPDATE tasks SET state = 'done', finished_at = now(), bytes = $4, \
                 lease_until = NULL \
             WHERE id = $1 AND attempts = $2 AND worker = $3 AND state = 'running' \
               AND EXISTS (SELECT 1 FROM job) \
             RETURNING id), \
         closed AS ( \
             UPDATE attempts SET outcome = 'done', finished_at = now() \
             WHERE task_id = $1 AND attempt = $2 AND EXISTS (SELECT 1 FROM done)), \
         idle AS ( \
             UPDATE workers SET current_task = NULL, tasks_done = tasks_done + 1, \
                 busy_s = busy_s + $6, heartbeat_at = now() \
             WHERE id = $3 AND EXISTS (SELECT 1 FROM done)) \
         SELECT count(*) FROM done",
    )
    .bind(task.id)
    .bind(task.attempt)
    .bind(worker)
    .bind(bytes as i64)
    .bind(&task.job)
    .bind(busy_s)
    .fetch_one(&mut *tx)
    .await?
    .get::<i64, _>(0);
    if done == 0 {
        tx.rollback().await?;
        return Ok(false);
    }
    // What waited on it: after a segment, its renders and the next segment; after the
    // last segment or render, the archive; after the archive, the job.
    sqlx::query(
        "WITH unblocked AS ( \
             UPDATE tasks SET state = 'ready' WHERE job_id = $1 AND state = 'waiting' \
               AND $5 = 'segment' \
               AND ((kind = 'render' AND seq BETWEEN $2 AND $3) \
                    OR (kind = 'segment' AND seq = $4)) \
             RETURNING id), \
         archive AS ( \
             UPDATE tasks SET state = 'ready' WHERE job_id = $1 AND kind = 'archive' \
               AND state = 'waiting' AND $5 IN ('segment', 'render') \
               AND NOT EXISTS (SELECT 1 FROM tasks o \
                 WHERE o.job_id = $1 AND o.kind IN ('segment', 'render') AND o.state <> 'done')), \
         finished AS ( \
             UPDATE jobs SET state = 'done', finished_at = now() \
             WHERE id = $1 AND state = 'running' AND $5 = 'archive') \
         SELECT count(*) FROM unblocked",
    )
    .bind(&task.job)
    .bind(task.first as i64)
    .bind(task.last as i64)
    .bind(task.seq + 1)
    .bind(task.kind.name())
    .execute(&mut *tx)
    .await?;
    tx.commit().await?;
    Ok(true)
}

/// Records that this attempt of `task` failed with `error`: the task goes back to the
/// queue (not to this worker while others are alive) or, after `max_attempts`, fails its
/// job with that error.
pub async fn fail(
    pool: &PgPool,
    worker: &str,
    task: &Claimed,
    error: &str,
) -> Result<(), sqlx::Error> {
    let mut tx = pool.begin().await?;
    let row = sqlx::query(
        "UPDATE tasks SET last_error = $4, lease_until = NULL, \
             failed_workers = array_append(failed_workers, $3), \
             state = CASE WHEN attempts >= max_attempts THEN 'failed' ELSE 'ready' END, \
             finished_at = CASE WHEN attempts >= max_attempts THEN now() END \
         WHERE id = $1 AND attempts = $2 AND worker = $3 AND state = 'running' \
         RETURNING state, attempts",
    )
    .bind(task.id)
    .bind(task.attempt)
    .bind(worker)
    .bind(error)
    .fetch_optional(&mut *tx)
    .await?;
    if let Some(row) = row {
        close_attempt(&mut tx, task.id, task.attempt, "failed", Some(error)).await?;
        let (state, attempts): (String, i32) = (row.get(0), row.get(1));
        if state == "failed" {
            fail_job(
                &mut tx,
                &task.job,
                &format!(
                    "{} task {} failed {attempts} times; last error: {error}",
                    task.kind.name(),
                    task.id
                ),
            )
            .await?;
        }
    }
    sqlx::query("UPDATE workers SET current_task = NULL WHERE id = $1")
        .bind(worker)
        .execute(&mut *tx)
        .await?;
    tx.commit().await
}

async fn close_attempt(
    tx: &mut Transaction<'_, Postgres>,
    task: i64,
    attempt: i32,
    outcome: &str,
    error: Option<&str>,
) -> Result<(), sqlx::Error> {
    sqlx::query(
        "UPDATE attempts SET outcome = $3, error = $4, finished_at = now() \
         WHERE task_id = $1 AND attempt = $2",
    )
    .bind(task)
    .bind(attempt)
    .bind(outcome)
    .bind(error)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

/// Fails a job with `error` and cancels its tasks that have not run.
async fn fail_job(
    tx: &mut Transaction<'_, Postgres>,
    job: &str,
    error: &str,
) -> Result<(), sqlx::Error> {
    sqlx::query(
        "UPDATE jobs SET state = 'failed', error = $2, finished_at = now() \
         WHERE id = $1 AND state IN ('queued', 'running')",
    )
    .bind(job)
    .bind(error)
    .execute(&mut **tx)
    .await?;
    sqlx::query(
        "UPDATE tasks SET state = 'cancelled', lease_until = NULL \
         WHERE job_id = $1 AND state IN ('waiting', 'ready', 'running')",
    )
    .bind(job)
    .execute(&mut **tx)
    .await?;
    Ok(())
}
