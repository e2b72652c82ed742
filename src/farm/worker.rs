//! The worker: registers itself, then claims a task, runs it while a heartbeat renews its
//! lease, and records the outcome — until told to stop. Crash-only: a worker killed at
//! any point loses nothing but time, since its lease runs out and another worker redoes
//! the task.

use std::future::Future;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use sqlx::Row;

use super::Farm;
use super::exec::{self, JobInput, JobLimits};
use super::queue::{self, Claimed};

/// How a worker runs.
#[derive(Clone, Debug)]
pub struct WorkerOptions {
    /// Its name in `GET /v1/workers` and in each attempt's record (unique per worker).
    pub name: String,
    /// Lease per claim, seconds; renewed every third of it.
    pub lease_s: f64,
    /// Wait between claims when the queue is empty.
    pub poll: Duration,
}

impl WorkerOptions {
    /// A worker named after this host and process.
    pub fn named_after_host(lease_s: f64) -> WorkerOptions {
        WorkerOptions {
            name: format!("{}-{}", host(), std::process::id()),
            lease_s,
            poll: Duration::from_millis(100),
        }
    }
}

/// This machine's host name (for the workers list).
pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_owned())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "localhost".into())
}

/// Runs tasks until `stop` resolves; the task in hand is finished first.
pub async fn run(
    farm: Farm,
    opts: WorkerOptions,
    stop: impl Future<Output = ()> + Send + 'static,
) -> Result<(), sqlx::Error> {
    sqlx::query(
        "INSERT INTO workers (id, host, pid) VALUES ($1, $2, $3) \
         ON CONFLICT (id) DO UPDATE SET host = $2, pid = $3, started_at = now(), \
             heartbeat_at = now(), stopped = false, current_task = NULL",
    )
    .bind(&opts.name)
    .bind(host())
    .bind(std::process::id() as i32)
    .execute(&farm.pool)
    .await?;
    tracing::info!(worker = %opts.name, "worker started");
    let stopping = Arc::new(AtomicBool::new(false));
    {
        let stopping = stopping.clone();
        tokio::spawn(async move {
            stop.await;
            stopping.store(true, Ordering::Relaxed);
        });
    }
    // Live workers are those that beat within two leases.
    let live_s = opts.lease_s * 2.0;
    let mut last_beat = Instant::now();
    let mut last_reap: Option<Instant> = None;
    let mut jobs = JobCache::default();
    while !stopping.load(Ordering::Relaxed) {
        // Expired last attempts are rare: looking for them once a second is enough.
        if last_reap.is_none_or(|t| t.elapsed() > Duration::from_secs(1)) {
            queue::reap(&farm.pool).await?;
            last_reap = Some(Instant::now());
        }
        match queue::claim(&farm.pool, &opts.name, opts.lease_s, live_s).await? {
            Some(task) => work(&farm, &opts, &task, &mut jobs).await?,
            None => {
                if last_beat.elapsed() > Duration::from_secs(1) {
                    sqlx::query("UPDATE workers SET heartbeat_at = now() WHERE id = $1")
                        .bind(&opts.name)
                        .execute(&farm.pool)
                        .await?;
                    last_beat = Instant::now();
                }
                tokio::time::sleep(opts.poll).await;
            }
        }
    }
    sqlx::query("UPDATE workers SET stopped = true, current_task = NULL WHERE id = $1")
        .bind(&opts.name)
        .execute(&farm.pool)
        .await?;
    tracing::info!(worker = %opts.name, "worker stopped");
    Ok(())
}

/// Runs one claimed task to its recorded outcome.
async fn work(
    farm: &Farm,
    opts: &WorkerOptions,
    task: &Claimed,
    jobs: &mut JobCache,
) -> Result<(), sqlx::Error> {
    let started = Instant::now();
    let job = match jobs.get(farm, &task.job).await {
        Ok(job) => job,
        Err(e) => {
            return queue::fail(&farm.pool, &opts.name, task, &e).await;
        }
    };
    tracing::info!(worker = %opts.name, job = %task.job, kind = task.kind.name(),
        first = task.first, last = task.last, attempt = task.attempt, "task claimed");
    let lost = Arc::new(AtomicBool::new(false));
    let beat = {
        let (pool, name, task, lost) = (
            farm.pool.clone(),
            opts.name.clone(),
            task.clone(),
            lost.clone(),
        );
        let (lease_s, every) = (opts.lease_s, Duration::from_secs_f64(opts.lease_s / 3.0));
        tokio::spawn(async move {
            loop {
                tokio::time::sleep(every).await;
                match queue::heartbeat(&pool, &name, &task, lease_s).await {
                    Ok(true) => {}
                    Ok(false) => {
                        lost.store(true, Ordering::Relaxed);
                        return;
                    }
                    // The database is away: keep working; the lease decides.
                    Err(e) => tracing::warn!(error = %e, "heartbeat failed"),
                }
            }
        })
    };
    let outcome = exec::run(&farm.store, &job, task, lost.clone()).await;
    beat.abort();
    let busy_s = started.elapsed().as_secs_f64();
    match outcome {
        Ok(bytes) => {
            let held = queue::complete(&farm.pool, &opts.name, task, bytes, busy_s).await?;
            tracing::info!(worker = %opts.name, job = %task.job, kind = task.kind.name(),
                first = task.first, held, seconds = busy_s, "task done");
        }
        Err(_) if lost.load(Ordering::Relaxed) => {
            tracing::warn!(worker = %opts.name, task = task.id, "lease lost: task dropped");
        }
        Err(e) => {
            tracing::warn!(worker = %opts.name, task = task.id, error = %e, "task failed");
            queue::fail(&farm.pool, &opts.name, task, &e).await?;
        }
    }
    Ok(())
}

/// The specs of the last few jobs this worker ran: a spec never changes once stored, and
/// a worker takes many tasks of one job in a row.
#[derive(Default)]
struct JobCache(Vec<JobInput>);

impl JobCache {
    const KEEP: usize = 8;

    async fn get(&mut self, farm: &Farm, id: &str) -> Result<JobInput, String> {
        if let Some(job) = self.0.iter().find(|j| j.id == id) {
            return Ok(job.clone());
        }
        let job = job_input(farm, id).await?;
        if self.0.len() == Self::KEEP {
            self.0.remove(0);
        }
        self.0.push(job.clone());
        Ok(job)
    }
}

async fn job_input(farm: &Farm, id: &str) -> Result<JobInput, String> {
    let row = sqlx::query("SELECT spec, limits FROM jobs WHERE id = $1")
        .bind(id)
        .fetch_one(&farm.pool)
        .await
        .map_err(|e| format!("cannot read job `{id}`: {e}"))?;
    let spec: serde_json::Value = row.get(0);
    let limits: serde_json::Value = row.get(1);
    Ok(JobInput {
        id: id.to_owned(),
        spec: serde_json::from_value(spec).map_err(|e| format!("job `{id}`'s spec: {e}"))?,
        limits: serde_json::from_value::<JobLimits>(limits)
            .map_err(|e| format!("job `{id}`'s limits: {e}"))?,
    })
}
