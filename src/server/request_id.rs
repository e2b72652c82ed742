//! One id per request: answered in the `x-request-id` header and in every error body, and
//! carried by the request's tracing span, so a client's report of a 500 finds its log line.
//!
//! The id is a 64-bit hash of a per-process counter under a per-process random key: unique
//! within a run, and not guessable or comparable across runs. It lives in a task-local for
//! the length of the request, so an error turned into a response anywhere below can quote it.

use std::hash::{BuildHasher, RandomState};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use axum::extract::Request;
use axum::http::{HeaderName, HeaderValue};
use axum::middleware::Next;
use axum::response::Response;
use tracing::Instrument;

/// The response header that carries the id.
pub const HEADER: HeaderName = HeaderName::from_static("x-request-id");

tokio::task_local! {
    static CURRENT: RequestId;
}

/// A request's id, shown as 16 hex digits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RequestId(u64);

impl std::fmt::Display for RequestId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:016x}", self.0)
    }
}

impl RequestId {
    /// A fresh id.
    pub fn next() -> Self {
        static KEY: OnceLock<RandomState> = OnceLock::new();
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        RequestId(KEY.get_or_init(RandomState::new).hash_one(n))
    }

    /// The id of the request being served, if this runs inside one.
    pub fn current() -> Option<Self> {
        CURRENT.try_with(|id| *id).ok()
    }
}

/// Middleware: gives the request an id, serves it inside that id's scope and span, and
/// answers the id in [`HEADER`].
pub async fn middleware(req: Request, next: Next) -> Response {
    let id = RequestId::next();
    let span = tracing::info_span!("request", id = %id);
    let mut res = CURRENT.scope(id, next.run(req).instrument(span)).await;
    if let Ok(value) = HeaderValue::from_str(&id.to_string()) {
        res.headers_mut().insert(HEADER, value);
    }
    res
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_differ_and_read_as_sixteen_hex_digits() {
        let (a, b) = (RequestId::next(), RequestId::next());
        assert_ne!(a, b);
        let text = a.to_string();
        assert_eq!(text.len(), 16);
        assert!(text.chars().all(|c| c.is_ascii_hexdigit()), "{text}");
        assert_eq!(RequestId::current(), None);
    }
}
