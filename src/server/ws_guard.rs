//! What a WebSocket client may send a stream: a budget of incoming messages, a read
//! deadline, and the RFC 6455 close code a broken frame earns.
//!
//! Every ping a client sends makes the server owe it a pong. The WebSocket layer keeps one
//! pong pending at most, but each read moves the pending one into the write buffer, which
//! grows without bound while the client does not read. So the stream flushes after every
//! ping (dropping a client whose socket stays full, see [`FLUSH_TIMEOUT`]) and closes a
//! client that sends faster than the [`Budget`] allows.

use std::time::Duration;

use axum::extract::ws::close_code;
use tokio::time::Instant;

/// Incoming messages (pings, pongs, data) a client may send in one burst.
pub const BURST: f64 = 64.0;
/// Incoming messages per second a client may send once its burst is spent.
pub const RATE_PER_S: f64 = 8.0;
/// How long an owed pong (or a close reply) may wait in the write buffer: a client whose
/// socket takes nothing for this long is not reading and is dropped.
pub const FLUSH_TIMEOUT: Duration = Duration::from_secs(10);
/// The server pings a client it has heard nothing from for this long.
pub const PING_AFTER: Duration = Duration::from_secs(30);
/// A client silent for this long (no pong to the server's ping either) is dropped.
pub const READ_TIMEOUT: Duration = Duration::from_secs(75);

/// A token bucket of incoming messages.
#[derive(Debug)]
pub struct Budget {
    tokens: f64,
    at: Instant,
}

impl Default for Budget {
    fn default() -> Self {
        Self {
            tokens: BURST,
            at: Instant::now(),
        }
    }
}

impl Budget {
    /// Spends one message; false once the client has sent more than the budget allows.
    pub fn spend(&mut self) -> bool {
        let now = Instant::now();
        let refill = now.duration_since(self.at).as_secs_f64() * RATE_PER_S;
        self.tokens = (self.tokens + refill).min(BURST);
        self.at = now;
        if self.tokens < 1.0 {
            return false;
        }
        self.tokens -= 1.0;
        true
    }
}

/// The close code and reason for a read error, or `None` when the connection is gone and
/// no close frame can be sent: 1002 for a protocol violation, 1007 for text that is not
/// UTF-8, 1009 for a message or frame past the size limit.
pub fn close_for(err: axum::Error) -> Option<(u16, String)> {
    use tungstenite::Error as E;
    let inner = err.into_inner();
    let e = inner.downcast_ref::<E>()?;
    match e {
        E::Protocol(p) => Some((close_code::PROTOCOL, p.to_string())),
        E::Utf8(_) => Some((close_code::INVALID, "text message is not UTF-8".into())),
        E::Capacity(c) => Some((close_code::SIZE, c.to_string())),
        _ => None,
    }
}

/// Whether a send or flush finished within [`FLUSH_TIMEOUT`].
pub async fn flushed(f: impl Future<Output = Result<(), axum::Error>>) -> bool {
    matches!(tokio::time::timeout(FLUSH_TIMEOUT, f).await, Ok(Ok(())))
}

/// One of the server's `max_streams` stream permits, or 429 naming the limit.
pub fn stream_permit(
    state: &super::AppState,
) -> Result<tokio::sync::OwnedSemaphorePermit, super::error::ApiError> {
    let max = state.config.limits.max_streams;
    state.streams.clone().try_acquire_owned().map_err(|_| {
        super::error::ApiError::limit(
            super::config::Limit::MaxStreams,
            None,
            max as u64,
            format!("{max} streams are open, the limit"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_allows_a_burst_then_refuses() {
        let mut b = Budget::default();
        for _ in 0..BURST as usize {
            assert!(b.spend());
        }
        assert!(!b.spend(), "the burst is spent");
    }

    #[test]
    fn protocol_size_and_utf8_errors_map_to_their_close_codes() {
        use tungstenite::error::{CapacityError, Error as E, ProtocolError};
        let code = |e: E| close_for(axum::Error::new(e)).map(|(c, _)| c);
        assert_eq!(
            code(E::Protocol(ProtocolError::UnmaskedFrameFromClient)),
            Some(1002)
        );
        assert_eq!(
            code(E::Capacity(CapacityError::MessageTooLong {
                size: 2,
                max_size: 1
            })),
            Some(1009)
        );
        assert_eq!(code(E::Utf8("bad".into())), Some(1007));
        assert_eq!(code(E::ConnectionClosed), None);
    }
}
