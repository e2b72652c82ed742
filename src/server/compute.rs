//! The bounded CPU pool: every step, mesh and frame runs here, on `spawn_blocking`, at most
//! `compute_slots` at once, so the async runtime always has threads free to answer status
//! requests while sessions compute.

use std::sync::Arc;
use tokio::sync::Semaphore;

use super::error::ApiError;

/// A counting gate in front of `spawn_blocking`.
#[derive(Clone, Debug)]
pub struct Compute {
    slots: Arc<Semaphore>,
}

impl Compute {
    /// A pool that runs at most `slots` tasks at once.
    pub fn new(slots: usize) -> Self {
        Self {
            slots: Arc::new(Semaphore::new(slots.max(1))),
        }
    }

    /// Runs `f` on a blocking thread once a slot is free. Waiters are served in order
    /// (tokio's semaphore is fair), so no session starves another.
    pub async fn run<T, F>(&self, f: F) -> Result<T, ApiError>
    where
        F: FnOnce() -> Result<T, ApiError> + Send + 'static,
        T: Send + 'static,
    {
        let permit = self
            .slots
            .clone()
            .acquire_owned()
            .await
            .map_err(|_| ApiError::Internal("the compute pool is closed".into()))?;
        tokio::task::spawn_blocking(move || {
            let _permit = permit;
            f()
        })
        .await
        .map_err(|e| ApiError::Internal(format!("a compute task failed: {e}")))?
    }
}
