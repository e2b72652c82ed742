//! Job retention: finished jobs (done, failed, cancelled, interrupted, corrupt) are
//! removed once older than `--job-max-age-s`, and the oldest first while all jobs together
//! keep more than `--job-max-bytes`. Swept at start, after every job ends, and every
//! [`SWEEP_EVERY`].

use std::time::{Duration, SystemTime};

use super::AppState;

/// Default [`Retention::job_max_age_s`]: 7 days, seconds.
pub const DEFAULT_JOB_MAX_AGE_S: u64 = 7 * 24 * 3600;
/// Default [`Retention::job_max_bytes`]: 20 GiB, bytes.
pub const DEFAULT_JOB_MAX_BYTES: u64 = 20 << 30;
/// How often a running server sweeps even when no job ends.
pub const SWEEP_EVERY: Duration = Duration::from_secs(600);

/// How long and how much finished jobs are kept.
#[derive(Clone, Debug, clap::Args)]
pub struct Retention {
    /// Finished jobs are removed this long after their creation, seconds; 0 keeps them.
    #[arg(long, env = "TOONWATER_JOB_MAX_AGE_S", default_value_t = DEFAULT_JOB_MAX_AGE_S)]
    pub job_max_age_s: u64,
    /// Most bytes all jobs' files may take; past it the oldest finished jobs are removed.
    /// 0: no bound.
    #[arg(long, env = "TOONWATER_JOB_MAX_BYTES", default_value_t = DEFAULT_JOB_MAX_BYTES)]
    pub job_max_bytes: u64,
}

impl Default for Retention {
    fn default() -> Self {
        Retention {
            job_max_age_s: DEFAULT_JOB_MAX_AGE_S,
            job_max_bytes: DEFAULT_JOB_MAX_BYTES,
        }
    }
}

/// Removes what the retention rules say to off the async threads (it deletes files).
pub async fn sweep(state: &AppState) {
    let state = state.clone();
    let _ = tokio::task::spawn_blocking(move || sweep_blocking(&state)).await;
}

/// Removes what the retention rules say to; logs each removal. Blocking.
pub fn sweep_blocking(state: &AppState) {
    let now = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let r = &state.config.retention;
    for id in state.jobs.sweep(now, r.job_max_age_s, r.job_max_bytes) {
        tracing::info!(job = %id, "retention: removed");
    }
}

/// Sweeps every [`SWEEP_EVERY`] until the server shuts down.
pub async fn periodically(state: AppState) {
    let mut shutdown = state.shutdown.clone();
    while !*shutdown.borrow_and_update() {
        tokio::select! {
            _ = tokio::time::sleep(SWEEP_EVERY) => sweep(&state).await,
            changed = shutdown.changed() => if changed.is_err() { return },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_retention_flags_default_to_what_default_gives() {
        crate::server::config::assert_flags_default_to_default::<Retention>();
    }
}
