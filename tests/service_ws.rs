//! The WebSocket stream against a real server: meshes as the session runs, the message
//! header, close frames, and a client that never reads.

mod common;

use common::{TestServer, small_scene};
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use std::time::Duration;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::protocol::frame::coding::CloseCode;

fn ws_url(srv: &TestServer, path: &str) -> String {
    format!("ws://{}{path}", srv.addr)
}

/// Parses a stream message header: (kind, frame, payload).
fn split(msg: &[u8]) -> (u8, u64, &[u8]) {
    assert_eq!(&msg[0..4], b"TWS1");
    let frame = u64::from_le_bytes(msg[8..16].try_into().unwrap());
    let len = u32::from_le_bytes(msg[24..28].try_into().unwrap()) as usize;
    assert_eq!(msg.len(), 32 + len);
    (msg[4], frame, &msg[32..])
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stream_twenty_meshes_then_close_on_delete() {
    let srv = TestServer::start("ws", |_| {}).await;
    let id = srv.create(json!({ "scene": small_scene() })).await;
    let (mut ws, _) = tokio_tungstenite::connect_async(ws_url(
        &srv,
        &format!("/v1/sessions/{id}/stream?kind=mesh&every=1"),
    ))
    .await
    .unwrap();
    srv.post_json(&format!("/v1/sessions/{id}/run"), json!({ "mode": "fast" }))
        .await;
    let mut frames = Vec::new();
    while frames.len() < 20 {
        let msg = tokio::time::timeout(Duration::from_secs(60), ws.next())
            .await
            .expect("a mesh within 60 s")
            .unwrap()
            .unwrap();
        let Message::Binary(bytes) = msg else {
            continue;
        };
        let (kind, frame, payload) = split(&bytes);
        assert_eq!(kind, 2);
        gltf::Gltf::from_slice(payload).expect("each mesh parses");
        frames.push(frame);
    }
    assert!(
        frames.windows(2).all(|w| w[0] < w[1]),
        "frames only move on: {frames:?}"
    );
    // Deleting the session closes the stream with 1001 (going away).
    let res = srv.delete(&format!("/v1/sessions/{id}")).await;
    assert_eq!(res.status(), 204);
    let close = loop {
        match tokio::time::timeout(Duration::from_secs(30), ws.next())
            .await
            .unwrap()
        {
            Some(Ok(Message::Close(c))) => break c,
            Some(Ok(_)) => continue,
            other => panic!("expected a close frame, got {other:?}"),
        }
    };
    assert_eq!(close.unwrap().code, CloseCode::Away);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn particles_stream_every_k_frames_and_client_close() {
    let srv = TestServer::start("ws-particles", |_| {}).await;
    let id = srv.create(json!({ "scene": small_scene() })).await;
    let (mut ws, _) = tokio_tungstenite::connect_async(ws_url(
        &srv,
        &format!("/v1/sessions/{id}/stream?kind=particles&every=5"),
    ))
    .await
    .unwrap();
    srv.post_json(&format!("/v1/sessions/{id}/run"), json!({ "mode": "fast" }))
        .await;
    let mut frames = Vec::new();
    while frames.len() < 4 {
        let Some(Ok(Message::Binary(bytes))) = ws.next().await else {
            continue;
        };
        let (kind, frame, payload) = split(&bytes);
        assert_eq!(kind, 1);
        assert_eq!(&payload[0..4], b"TWP1");
        frames.push(frame);
    }
    assert!(frames.windows(2).all(|w| w[1] >= w[0] + 5), "{frames:?}");
    ws.send(Message::Close(None)).await.unwrap();
    // The server answers the close and ends the stream.
    let mut closed = false;
    while let Ok(Some(msg)) = tokio::time::timeout(Duration::from_secs(30), ws.next()).await {
        match msg {
            Ok(Message::Close(_)) | Err(_) => {
                closed = true;
                break;
            }
            _ => {}
        }
    }
    assert!(closed);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_stream_queries_are_refused_before_the_upgrade() {
    let srv = TestServer::start("ws-bad", |l| l.max_streams = 1).await;
    let id = srv.create(json!({ "scene": small_scene() })).await;
    for query in [
        "kind=video",
        "every=0",
        "cell_size=-1",
        "bogus=1",
        "kind=frame&width=1",
    ] {
        let err = tokio_tungstenite::connect_async(ws_url(
            &srv,
            &format!("/v1/sessions/{id}/stream?{query}"),
        ))
        .await
        .unwrap_err();
        let tokio_tungstenite::tungstenite::Error::Http(res) = err else {
            panic!("{err}")
        };
        assert_eq!(res.status(), 422, "{query}");
    }
    let err = tokio_tungstenite::connect_async(ws_url(&srv, "/v1/sessions/s999/stream"))
        .await
        .unwrap_err();
    let tokio_tungstenite::tungstenite::Error::Http(res) = err else {
        panic!("{err}")
    };
    assert_eq!(res.status(), 404);
    // One stream is the limit here.
    let (_first, _) =
        tokio_tungstenite::connect_async(ws_url(&srv, &format!("/v1/sessions/{id}/stream")))
            .await
            .unwrap();
    let err = tokio_tungstenite::connect_async(ws_url(&srv, &format!("/v1/sessions/{id}/stream")))
        .await
        .unwrap_err();
    let tokio_tungstenite::tungstenite::Error::Http(res) = err else {
        panic!("{err}")
    };
    assert_eq!(res.status(), 429);
    srv.stop().await;
}

/// A reader that never reads: the session keeps stepping at its pace, and the server sends
/// only what the socket buffers take (it never queues frames for the client).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_never_reads_neither_slows_the_session_nor_queues() {
    let srv = TestServer::start("ws-slow", |_| {}).await;
    let id = srv.create(json!({ "preset": "drop" })).await;
    // Each particles message is ≈470 kB; the reader's socket fills after a few.
    let (ws, _) = tokio_tungstenite::connect_async(ws_url(
        &srv,
        &format!("/v1/sessions/{id}/stream?kind=particles"),
    ))
    .await
    .unwrap();
    srv.post_json(&format!("/v1/sessions/{id}/run"), json!({ "mode": "fast" }))
        .await;
    let target = 150;
    let mut frame = 0;
    while frame < target {
        tokio::time::sleep(Duration::from_millis(200)).await;
        let s: Value = srv
            .get(&format!("/v1/sessions/{id}"))
            .await
            .json()
            .await
            .unwrap();
        frame = s["frame"].as_u64().unwrap();
    }
    let metrics = srv.get("/metrics").await.text().await.unwrap();
    let sent: u64 = metrics
        .lines()
        .find_map(|l| l.strip_prefix("toonwater_stream_messages_total "))
        .unwrap()
        .parse()
        .unwrap();
    assert!(sent >= 1, "the stream started");
    // 150 frames stepped; the socket buffers hold a few dozen messages at most.
    assert!(
        sent < 64,
        "{sent} messages sent to a reader that reads nothing"
    );
    drop(ws);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frame_stream_sends_pngs() {
    let srv = TestServer::start("ws-frames", |_| {}).await;
    let id = srv.create(json!({ "scene": small_scene() })).await;
    let url = ws_url(
        &srv,
        &format!("/v1/sessions/{id}/stream?kind=frame&width=64&height=48"),
    );
    let (mut ws, _) = tokio_tungstenite::connect_async(url).await.unwrap();
    srv.post_json(&format!("/v1/sessions/{id}/run"), json!({ "mode": "fast" }))
        .await;
    let mut got = 0;
    while got < 3 {
        let Some(Ok(Message::Binary(bytes))) = ws.next().await else {
            continue;
        };
        let (kind, _, payload) = split(&bytes);
        assert_eq!(kind, 3);
        let img = image::load_from_memory(payload).expect("stream frame decodes");
        assert_eq!((img.width(), img.height()), (64, 48));
        got += 1;
    }
    srv.stop().await;
}
