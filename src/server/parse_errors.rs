//! The request head's limits and errors in the documented error shape. A head longer than
//! [`MAX_HEAD_BYTES`] (hyper's `max_header_size`, set by the accept loop) or with more
//! than 100 headers is 431; a URI longer than [`MAX_URI_BYTES`] is 414 ([`uri_limit`]); a
//! head hyper cannot parse is 400. The 431 and 400 never reach the router: hyper answers
//! them itself, with an empty body and no hook to change it. [`ShapedParseErrors`] wraps a
//! connection's socket and rewrites exactly those automatic responses into
//! `{"error": {"code", "message"}}`: they are the only 400, 414 and 431 heads written with
//! `content-length: 0` (every [`super::error::ApiError`] has a JSON body), so nothing the
//! router answers is touched.

use std::io;
use std::pin::Pin;
use std::task::{Context, Poll, ready};

use axum::extract::Request;
use axum::http::StatusCode;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

use super::error::ApiError;

/// Most bytes of a request head (request line and headers), bytes: 64 KiB, far above what
/// any client of this API sends, and an eighth of what hyper would buffer otherwise.
pub const MAX_HEAD_BYTES: usize = 64 << 10;

/// Most bytes of a request URI (path and query), bytes: 8 KiB, as most servers allow.
pub const MAX_URI_BYTES: usize = 8 << 10;

/// Middleware: a URI longer than [`MAX_URI_BYTES`] is 414 `limit_exceeded`.
pub async fn uri_limit(req: Request, next: Next) -> Response {
    let len = req.uri().path_and_query().map_or(0, |p| p.as_str().len());
    if len > MAX_URI_BYTES {
        return ApiError::Status {
            status: StatusCode::URI_TOO_LONG,
            code: "limit_exceeded",
            message: format!("the request URI is {len} bytes, longer than {MAX_URI_BYTES}"),
        }
        .into_response();
    }
    next.run(req).await
}

/// hyper's automatic responses this rewrites: the status line it writes, the code and the
/// message of the body that replaces its empty one.
const AUTOMATIC: [(&[u8], &str, &str); 3] = [
    (
        b"HTTP/1.1 400 Bad Request\r\n",
        "bad_request",
        "the request is not valid HTTP/1.1 (request line or header malformed)",
    ),
    (
        b"HTTP/1.1 414 URI Too Long\r\n",
        "limit_exceeded",
        "the request URI is longer than 65534 bytes",
    ),
    (
        b"HTTP/1.1 431 Request Header Fields Too Large\r\n",
        "limit_exceeded",
        "the request head (request line and headers) is larger than 65536 bytes or has more \
         than 100 headers",
    ),
];

/// A connection's socket whose writes of hyper's empty 400/414/431 responses become the
/// documented error shape; everything else passes through unchanged.
pub struct ShapedParseErrors<T> {
    inner: T,
    /// A rewritten response not yet written to `inner`, and how much of it has been.
    pending: Vec<u8>,
    written: usize,
}

impl<T> ShapedParseErrors<T> {
    /// Wraps a connection's socket.
    pub fn new(inner: T) -> Self {
        ShapedParseErrors {
            inner,
            pending: Vec::new(),
            written: 0,
        }
    }
}

/// The response that replaces `buf`, when `buf` is one of hyper's automatic empty error
/// responses (head only, `content-length: 0`).
fn shaped(buf: &[u8]) -> Option<Vec<u8>> {
    let (status_line, code, message) = AUTOMATIC.iter().find(|(l, ..)| buf.starts_with(l))?;
    let head_end = buf.windows(4).position(|w| w == b"\r\n\r\n")?;
    if head_end + 4 != buf.len() {
        return None;
    }
    let headers = std::str::from_utf8(&buf[status_line.len()..head_end]).ok()?;
    let mut empty = false;
    let mut kept = String::new();
    for line in headers.split("\r\n").filter(|l| !l.is_empty()) {
        let name = line
            .split(':')
            .next()
            .unwrap_or("")
            .trim()
            .to_ascii_lowercase();
        match name.as_str() {
            "content-length" => empty |= line[name.len() + 1..].trim() == "0",
            "connection" | "content-type" => {}
            _ => {
                kept.push_str(line);
                kept.push_str("\r\n");
            }
        }
    }
    if !empty {
        return None;
    }
    let body = serde_json::json!({ "error": { "code": code, "message": message } }).to_string();
    let mut out = Vec::with_capacity(status_line.len() + kept.len() + body.len() + 96);
    out.extend_from_slice(status_line);
    out.extend_from_slice(kept.as_bytes());
    out.extend_from_slice(
        format!(
            "content-type: application/json\r\nconnection: close\r\ncontent-length: {}\r\n\r\n",
            body.len()
        )
        .as_bytes(),
    );
    out.extend_from_slice(body.as_bytes());
    Some(out)
}

impl<T: AsyncWrite + Unpin> ShapedParseErrors<T> {
    /// Writes what is left of a rewritten response.
    fn poll_pending(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        while self.written < self.pending.len() {
            let n =
                ready!(Pin::new(&mut self.inner).poll_write(cx, &self.pending[self.written..]))?;
            if n == 0 {
                return Poll::Ready(Err(io::ErrorKind::WriteZero.into()));
            }
            self.written += n;
        }
        self.pending.clear();
        self.written = 0;
        Poll::Ready(Ok(()))
    }
}

impl<T: AsyncRead + Unpin> AsyncRead for ShapedParseErrors<T> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_read(cx, buf)
    }
}

impl<T: AsyncWrite + Unpin> AsyncWrite for ShapedParseErrors<T> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let this = &mut *self;
        ready!(this.poll_pending(cx))?;
        match shaped(buf) {
            Some(response) => {
                // Taken whole: the rest goes out on the next write, flush or shutdown.
                this.pending = response;
                if let Poll::Ready(Err(e)) = this.poll_pending(cx) {
                    return Poll::Ready(Err(e));
                }
                Poll::Ready(Ok(buf.len()))
            }
            None => Pin::new(&mut this.inner).poll_write(cx, buf),
        }
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        ready!(self.poll_pending(cx))?;
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        ready!(self.poll_pending(cx))?;
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }

    // Not vectored, so that hyper flattens a response head into one buffer and its
    // automatic responses arrive here whole, in one write.
    fn is_write_vectored(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hypers_empty_431_gets_the_error_shape() {
        let raw = b"HTTP/1.1 431 Request Header Fields Too Large\r\ncontent-length: 0\r\ndate: Fri, 18 Dec 2026 00:00:00 GMT\r\n\r\n";
        let out = String::from_utf8(shaped(raw).expect("rewritten")).unwrap();
        let (head, body) = out.split_once("\r\n\r\n").unwrap();
        assert!(head.starts_with("HTTP/1.1 431 "), "{head}");
        assert!(head.contains("\r\ndate: Fri"), "{head}");
        assert!(
            head.contains(&format!("content-length: {}", body.len())),
            "{head}"
        );
        let v: serde_json::Value = serde_json::from_str(body).unwrap();
        assert_eq!(v["error"]["code"], "limit_exceeded");
    }

    #[test]
    fn the_431_message_quotes_the_head_limit() {
        assert!(AUTOMATIC[2].2.contains(&MAX_HEAD_BYTES.to_string()));
    }

    #[test]
    fn responses_with_a_body_pass_through() {
        let raw = b"HTTP/1.1 400 Bad Request\r\ncontent-length: 2\r\n\r\n{}";
        assert!(shaped(raw).is_none());
        let head_only = b"HTTP/1.1 400 Bad Request\r\ncontent-length: 17\r\n\r\n";
        assert!(shaped(head_only).is_none());
        let ok = b"HTTP/1.1 200 OK\r\ncontent-length: 0\r\n\r\n";
        assert!(shaped(ok).is_none());
    }
}
