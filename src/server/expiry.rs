//! Idle sessions expire: a session that no request of its owner has named (see
//! `Sessions::get`) and no stream has watched for `session_ttl_s` is deleted, so clients
//! that vanish (a closed tab, a crashed script) do not hold memory and CPU for ever.

use std::time::Duration;

use super::AppState;
use super::owner::Owner;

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
        for s in state.sessions.all() {
            // A watched session is in use whether or not requests name it.
            if s.watched() {
                s.touch();
            } else if s.idle_for() >= ttl && state.remove_session(&s.id, &Owner::local()).is_ok() {
                tracing::info!(session = %s.id, ttl_s = ttl.as_secs(), "idle session expired");
            }
        }
    }
}
