//! Requests hyper refuses before the router sees them (issue 13, "414, 431 and
//! malformed-request 400s have empty bodies"): over raw TCP, each gets the documented
//! error shape, and the server goes on serving.

mod common;

use common::TestServer;
use serde_json::Value;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// Sends `request` on a fresh connection; returns the status and the parsed JSON body.
async fn raw(srv: &TestServer, request: &[u8]) -> (u16, String, Value) {
    let tcp = TcpStream::connect(srv.addr).await.unwrap();
    let (mut rx, mut tx) = tcp.into_split();
    // The server answers and closes once it has read past a limit: the rest of the
    // request may meet a closed socket, and the answer is read meanwhile.
    let request = request.to_vec();
    let writer = tokio::spawn(async move {
        let _ = tx.write_all(&request).await;
        tx
    });
    let mut out = Vec::new();
    let _ = tokio::time::timeout(std::time::Duration::from_secs(10), rx.read_to_end(&mut out))
        .await
        .expect("the server answers and closes");
    drop(writer.await);
    let text = String::from_utf8_lossy(&out).to_string();
    let (head, body) = text
        .split_once("\r\n\r\n")
        .unwrap_or_else(|| panic!("no response head in {text:?}"));
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    let lower = head.to_ascii_lowercase();
    assert!(lower.contains("content-type: application/json"), "{head}");
    assert!(
        lower.contains(&format!("content-length: {}", body.len())),
        "{head}"
    );
    let v: Value = serde_json::from_str(body).unwrap_or_else(|e| panic!("{e}: {body:?}"));
    assert!(
        v["error"]["message"]
            .as_str()
            .is_some_and(|m| !m.is_empty()),
        "{v}"
    );
    (status, head.to_string(), v)
}

fn code(v: &Value) -> &str {
    v["error"]["code"].as_str().unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uri_414_431_and_malformed_400_have_the_error_shape() {
    let srv = TestServer::start("parse-errors", |_| {}).await;

    // An over-long URI: past the 8 KiB the router takes.
    let uri = format!("/v1/presets?{}", "a".repeat(10_000));
    let req = format!("GET {uri} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    let (status, _, v) = raw(&srv, req.as_bytes()).await;
    assert_eq!((status, code(&v)), (414, "limit_exceeded"), "{v}");

    // A URI past the whole head's 64 KiB: hyper's 431.
    let uri = format!("/v1/presets?{}", "a".repeat(70_000));
    let req = format!("GET {uri} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    let (status, _, v) = raw(&srv, req.as_bytes()).await;
    assert_eq!((status, code(&v)), (431, "limit_exceeded"), "{v}");

    // Over-large headers: 480 KB in 60 headers (hyper alone served them).
    let mut req = String::from("GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n");
    for i in 0..60 {
        req.push_str(&format!("x-filler-{i}: {}\r\n", "b".repeat(8_000)));
    }
    req.push_str("\r\n");
    let (status, _, v) = raw(&srv, req.as_bytes()).await;
    assert_eq!((status, code(&v)), (431, "limit_exceeded"), "{v}");

    // Too many headers is the same limit.
    let mut req = String::from("GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n");
    for i in 0..200 {
        req.push_str(&format!("x-h{i}: 1\r\n"));
    }
    req.push_str("\r\n");
    let (status, _, v) = raw(&srv, req.as_bytes()).await;
    assert_eq!((status, code(&v)), (431, "limit_exceeded"), "{v}");

    // A garbage request line, and a header without a colon.
    for garbage in [
        &b"\x16\x03\x01 hello not http\r\n\r\n"[..],
        b"GET / HTTP/9.9\r\n\r\n",
        b"GET /healthz HTTP/1.1\r\nno colon here\r\n\r\n",
    ] {
        let (status, _, v) = raw(&srv, garbage).await;
        assert_eq!((status, code(&v)), (400, "bad_request"), "{v}");
    }

    // The router's own 4xx are untouched and the server still serves.
    let res = srv.get("/v1/sessions/nope").await;
    assert_eq!(res.status(), 404);
    let v: Value = res.json().await.unwrap();
    assert_eq!(code(&v), "not_found");
    assert_eq!(srv.get("/healthz").await.status(), 200);
    srv.stop().await;
}
