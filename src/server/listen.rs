//! The accept loop: HTTP/1.1 connections (with upgrades, for the WebSocket stream) under
//! `max_connections`, each with a header-read timeout that also closes idle keep-alive
//! and slow-loris connections. Past the cap a connection gets a 503 with `Retry-After` and
//! is closed at once, so file descriptors go back to the server as fast as they come.
//! hyper's own answers to unparseable requests get the error shape from
//! `ShapedParseErrors` (in `parse_errors`).

use std::future::Future;
use std::pin::pin;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::body::Body;
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::io::AsyncWriteExt;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Semaphore, watch};
use tower::ServiceExt;

use super::config::ServerLimits;
use super::parse_errors::{MAX_HEAD_BYTES, ShapedParseErrors};

/// What a connection past the cap reads before it is closed.
const REFUSAL: &[u8] = b"HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\n\
retry-after: 1\r\nconnection: close\r\ncontent-length: 110\r\n\r\n\
{\"error\":{\"code\":\"limit_exceeded\",\"limit\":\"max_connections\",\"message\":\"too many open connections; try again\"}}";

/// Serves `app` on `listener` until `shutdown` resolves; then stops accepting, asks every
/// connection to finish its request in flight and close, and waits for them until
/// `drain` has passed (whichever comes first).
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: &ServerLimits,
    shutdown: impl Future<Output = ()>,
    drain: Duration,
) {
    let max = limits.max_connections.max(1);
    let cap = Arc::new(Semaphore::new(max));
    let header_timeout = limits.header_read_timeout();
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut shutdown = pin!(shutdown);
    loop {
        let tcp = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((tcp, _)) => tcp,
                Err(e) => {
                    // Out of file descriptors or a connection reset before accept: wait a
                    // little rather than spin.
                    tracing::warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            _ = &mut shutdown => break,
        };
        let Ok(permit) = cap.clone().try_acquire_owned() else {
            tokio::spawn(refuse(tcp));
            continue;
        };
        let svc = TowerToHyperService::new(
            app.clone()
                .map_request(|req: hyper::Request<Incoming>| req.map(Body::new)),
        );
        let mut stop = stop_rx.clone();
        tokio::spawn(async move {
            let _permit = permit;
            let _ = tcp.set_nodelay(true);
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder
                .timer(TokioTimer::new())
                .header_read_timeout(header_timeout)
                .max_header_size(MAX_HEAD_BYTES);
            let conn = builder
                .serve_connection(TokioIo::new(ShapedParseErrors::new(tcp)), svc)
                .with_upgrades();
            let mut conn = pin!(conn);
            tokio::select! {
                _ = conn.as_mut() => return,
                _ = stop.wait_for(|s| *s) => conn.as_mut().graceful_shutdown(),
            }
            let _ = conn.await;
        });
    }
    drop(listener);
    stop_tx.send_replace(true);
    // Every connection task holds a permit: all are back once all have closed.
    let _ = tokio::time::timeout(drain, cap.acquire_many(max as u32)).await;
}

/// Answers a connection past the cap with a 503 and closes it.
async fn refuse(mut tcp: TcpStream) {
    let _ = tokio::time::timeout(Duration::from_secs(1), tcp.write_all(REFUSAL)).await;
}
