//! Idle sessions expire: a session that no request has named and no stream has watched
//! for `session_ttl_s` is deleted, so clients that vanish (a closed tab, a crashed script)
//! do not hold memory and CPU for ever.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Duration;

use tokio::time::Instant;

use super::AppState;
use super::owner::Owner;

/// When each session was last named by a request (sessions not yet seen count from when
/// the sweep first sees them, which is within one period of their creation).
#[derive(Debug, Default)]
pub struct LastSeen(Mutex<HashMap<String, Instant>>);

impl LastSeen {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Instant>> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Notes a request naming session `id` now.
    pub fn touch(&self, id: &str) {
        self.lock().insert(id.to_string(), Instant::now());
    }
}

/// The session id a request path names (`/v1/sessions/{id}` and below), if any.
pub fn session_of(path: &str) -> Option<&str> {
    let rest = path.strip_prefix("/v1/sessions/")?;
    let id = rest.split('/').next()?;
    (!id.is_empty()).then_some(id)
}

/// Notes every request that names a session.
pub async fn middleware(
    axum::extract::State(state): axum::extract::State<AppState>,
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    if let Some(id) = session_of(req.uri().path()) {
        state.last_seen.touch(id);
    }
    next.run(req).await
}

/// Deletes idle sessions every quarter of the TTL (at most every 30 s) until the server
/// shuts down. A TTL of 0 turns expiry off.
pub async fn sweep(state: AppState) {
    let ttl = Duration::from_secs(state.config.limits.session_ttl_s);
    if ttl.is_zero() {
        return;
    }
    let period = (ttl / 4).clamp(Duration::from_millis(100), Duration::from_secs(30));
    let mut shutdown = state.shutdown.clone();
    loop {
        tokio::select! {
            _ = tokio::time::sleep(period) => {}
            _ = shutdown.wait_for(|s| *s) => return,
        }
        let now = Instant::now();
        let live = state.sessions.all();
        let mut seen = state.last_seen.lock();
        seen.retain(|id, _| live.iter().any(|s| s.id == *id));
        for s in live {
            let last = *seen.entry(s.id.clone()).or_insert(now);
            // A watched session is in use whether or not requests name it.
            if s.watched() {
                seen.insert(s.id.clone(), now);
            } else if now.duration_since(last) >= ttl
                && state.sessions.remove(&s.id, &Owner::local()).is_ok()
            {
                state.outputs.forget(&s.id);
                seen.remove(&s.id);
                tracing::info!(session = %s.id, ttl_s = ttl.as_secs(), "idle session expired");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn session_paths_name_their_session() {
        assert_eq!(session_of("/v1/sessions/s12/mesh.glb"), Some("s12"));
        assert_eq!(session_of("/v1/sessions/s3"), Some("s3"));
        assert_eq!(session_of("/v1/sessions"), None);
        assert_eq!(session_of("/v1/sessions/"), None);
        assert_eq!(session_of("/v1/jobs/j1"), None);
    }
}
