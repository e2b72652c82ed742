//! Issue 13's resource attacks as regression tests, each named after its reproduction:
//! a WebSocket ping flood, outputs past the byte limits, the output cache's global bound,
//! uncancellable steps and the HTTP limits. The ones that measure the server process's
//! memory (VmRSS from /proc) or take long are `#[ignore]`d heavy tests that CI names.

mod common;

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use common::{TestServer, error_of};
use serde_json::json;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpSocket, TcpStream};

/// Upgrades a raw TCP connection (receive buffer `rcvbuf` bytes) to a stream of `path`.
async fn raw_ws(addr: SocketAddr, path: &str, rcvbuf: u32) -> TcpStream {
    let sock = TcpSocket::new_v4().unwrap();
    sock.set_recv_buffer_size(rcvbuf).unwrap();
    let mut s = sock.connect(addr).await.unwrap();
    let req = format!(
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
    );
    s.write_all(req.as_bytes()).await.unwrap();
    // Read the 101 response byte by byte so no frame after it is consumed.
    let mut head = Vec::new();
    while !head.ends_with(b"\r\n\r\n") {
        head.push(s.read_u8().await.unwrap());
    }
    assert!(
        head.starts_with(b"HTTP/1.1 101"),
        "{}",
        String::from_utf8_lossy(&head)
    );
    s
}

/// A masked client frame: `opcode` with FIN set, `payload` masked.
fn frame(opcode: u8, payload: &[u8]) -> Vec<u8> {
    let mask = [0x37, 0xfa, 0x21, 0x3d];
    let mut out = vec![0x80 | opcode];
    match payload.len() {
        n if n < 126 => out.push(0x80 | n as u8),
        n if n < 65536 => {
            out.push(0x80 | 126);
            out.extend_from_slice(&(n as u16).to_be_bytes());
        }
        n => {
            out.push(0x80 | 127);
            out.extend_from_slice(&(n as u64).to_be_bytes());
        }
    }
    out.extend_from_slice(&mask);
    out.extend(payload.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
    out
}

/// Reads server frames until a close frame or EOF; returns the close code, if one came.
async fn close_code_of(s: &mut TcpStream) -> Option<u16> {
    let mut buf = Vec::new();
    let _ = tokio::time::timeout(Duration::from_secs(20), s.read_to_end(&mut buf)).await;
    let mut at = 0;
    while at + 2 <= buf.len() {
        let opcode = buf[at] & 0x0f;
        let mut len = (buf[at + 1] & 0x7f) as usize;
        at += 2;
        if len == 126 {
            len = u16::from_be_bytes([buf[at], buf[at + 1]]) as usize;
            at += 2;
        } else if len == 127 {
            len = u64::from_be_bytes(buf[at..at + 8].try_into().unwrap()) as usize;
            at += 8;
        }
        if opcode == 0x8 && len >= 2 && at + 2 <= buf.len() {
            return Some(u16::from_be_bytes([buf[at], buf[at + 1]]));
        }
        at += len;
    }
    None
}

async fn stream_session(srv: &TestServer) -> String {
    srv.create(json!({ "preset": "drop" })).await
}

/// Issue 13, "WebSocket ping flood": a client that sends pings and never reads is closed
/// with 1008 once past its message budget, instead of having every pong buffered.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ws_ping_flood_is_closed_with_1008() {
    let srv = TestServer::start("ping-flood", |_| {}).await;
    let id = stream_session(&srv).await;
    let path = format!("/v1/sessions/{id}/stream?kind=particles&every=1000");
    let mut s = raw_ws(srv.addr, &path, 4096).await;
    let pings: Vec<u8> = (0..400).flat_map(|_| frame(0x9, &[0u8; 125])).collect();
    // The server may close mid-flood: a write error then is the point, not a failure.
    let _ = s.write_all(&pings).await;
    assert_eq!(close_code_of(&mut s).await, Some(1008));
    srv.stop().await;
}

/// Issue 13, "a client-initiated WebSocket close gets no close frame back".
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ws_client_close_gets_a_close_frame_back() {
    let srv = TestServer::start("ws-close", |_| {}).await;
    let id = stream_session(&srv).await;
    let path = format!("/v1/sessions/{id}/stream?kind=particles&every=1000");
    let mut s = raw_ws(srv.addr, &path, 1 << 16).await;
    let mut payload = 1000u16.to_be_bytes().to_vec();
    payload.extend_from_slice(b"done");
    s.write_all(&frame(0x8, &payload)).await.unwrap();
    assert_eq!(close_code_of(&mut s).await, Some(1000));
    srv.stop().await;
}

/// Issue 13, "protocol errors close with 1000 bye": an unmasked frame is 1002, text that
/// is not UTF-8 is 1007, a message past the 64 KiB limit is 1009.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ws_protocol_errors_close_with_1002_1007_1009() {
    let srv = TestServer::start("ws-codes", |_| {}).await;
    let id = stream_session(&srv).await;
    let path = format!("/v1/sessions/{id}/stream?kind=particles&every=1000");
    let unmasked = vec![0x82, 0x02, 1, 2];
    let bad_text = frame(0x1, &[0xff, 0xfe, 0xfd]);
    let too_big = frame(0x2, &vec![0u8; 70_000]);
    for (bytes, code) in [(unmasked, 1002), (bad_text, 1007), (too_big, 1009)] {
        let mut s = raw_ws(srv.addr, &path, 1 << 16).await;
        let _ = s.write_all(&bytes).await;
        assert_eq!(close_code_of(&mut s).await, Some(code));
    }
    srv.stop().await;
}

/// A `toonwater serve` process on 127.0.0.1:0, killed when dropped.
struct Process {
    child: Child,
    base: String,
    addr: SocketAddr,
}

impl Process {
    fn start(args: &[&str]) -> Process {
        let dir = common::data_dir("process");
        let mut child = Command::new(env!("CARGO_BIN_EXE_toonwater"))
            .args(["serve", "--addr", "127.0.0.1:0"])
            .args(args)
            .env("TOONWATER_DATA_DIR", dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the binary runs");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let addr: SocketAddr = line
            .trim()
            .rsplit("http://")
            .next()
            .unwrap()
            .parse()
            .unwrap();
        Process {
            child,
            base: format!("http://{addr}"),
            addr,
        }
    }

    /// The process's resident set, bytes (VmRSS of /proc/PID/status).
    fn rss(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        let kb: u64 = status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap();
        kb * 1024
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

async fn create_in(base: &str, body: serde_json::Value) -> String {
    let res = reqwest::Client::new()
        .post(format!("{base}/v1/sessions"))
        .json(&body)
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 201);
    let v: serde_json::Value = res.json().await.unwrap();
    v["id"].as_str().unwrap().to_string()
}

/// Issue 13, "WebSocket ping flood" (heavy): eight connections flood pings for 30 s and
/// never read, reconnecting whenever they are dropped. The server's RSS must stay within
/// 64 MB of where it started (main's figures: docs/service.md, "Resource bounds").
#[ignore = "heavy: 30 s of ping flood against a server process"]
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn ws_ping_flood_keeps_server_rss_bounded() {
    let server = Process::start(&[]);
    let id = create_in(&server.base, json!({ "preset": "drop" })).await;
    let path = format!("/v1/sessions/{id}/stream?kind=particles&every=1000");
    let start = server.rss();
    let until = tokio::time::Instant::now() + Duration::from_secs(30);
    let mut floods = Vec::new();
    for _ in 0..8 {
        let (addr, path) = (server.addr, path.clone());
        floods.push(tokio::spawn(async move {
            let pings: Vec<u8> = (0..32).flat_map(|_| frame(0x9, &[0u8; 125])).collect();
            let mut connections = 0u32;
            while tokio::time::Instant::now() < until {
                let mut s = raw_ws(addr, &path, 4096).await;
                connections += 1;
                while tokio::time::Instant::now() < until {
                    let w = tokio::time::timeout(Duration::from_secs(1), s.write_all(&pings));
                    if !matches!(w.await, Ok(Ok(()))) {
                        break;
                    }
                }
            }
            connections
        }));
    }
    let mut peak = start;
    while tokio::time::Instant::now() < until {
        tokio::time::sleep(Duration::from_millis(500)).await;
        peak = peak.max(server.rss());
    }
    let mut connections = 0;
    for f in floods {
        connections += f.await.unwrap();
    }
    let mb = |b: u64| b as f64 / 1e6;
    println!(
        "ping flood: 8 clients, {connections} connections in 30 s; VmRSS {:.1} MB -> peak {:.1} MB",
        mb(start),
        mb(peak)
    );
    assert!(
        peak < start + 64_000_000,
        "VmRSS grew from {:.1} MB to {:.1} MB",
        mb(start),
        mb(peak)
    );
}

/// The server's `/metrics` value of `name`.
async fn metric(srv: &TestServer, name: &str) -> u64 {
    let text = srv.get("/metrics").await.text().await.unwrap();
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("{name} ")))
        .unwrap_or_else(|| panic!("no {name} in /metrics"))
        .parse()
        .unwrap()
}

/// Issue 13, "output cache without a global bound": the drop preset's mesh at the finest
/// cell size of the reproduction (a 208 MB body on main) is refused before it is computed,
/// naming `cell_size`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn output_cache_finest_mesh_is_refused_naming_cell_size() {
    let srv = TestServer::start("mesh-bytes", |_| {}).await;
    let id = srv.create(json!({ "preset": "drop" })).await;
    let res = srv
        .post_json(&format!("/v1/sessions/{id}/step"), json!({ "frames": 30 }))
        .await;
    assert_eq!(res.status(), 200);
    let res = srv
        .get(&format!(
            "/v1/sessions/{id}/mesh.glb?cell_size=0.0008&kernel_radius=0.0128"
        ))
        .await;
    let (code, field, limit) = error_of(res, 422).await;
    assert_eq!(code, "limit_exceeded");
    assert_eq!(field.as_deref(), Some("cell_size"));
    assert_eq!(limit.as_deref(), Some("max_output_bytes"));
    // The default mesh is well under the limit.
    let res = srv.get(&format!("/v1/sessions/{id}/mesh.glb")).await;
    assert_eq!(res.status(), 200);
    srv.stop().await;
}

/// A frame whose image buffer is past `max_output_bytes` is refused naming `width`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn output_cache_frame_past_max_output_bytes_is_refused_naming_width() {
    let srv = TestServer::start("frame-bytes", |l| l.max_output_bytes = 1_000_000).await;
    let id = srv.create(json!({ "scene": common::small_scene() })).await;
    let res = srv
        .get(&format!(
            "/v1/sessions/{id}/frame.png?width=1024&height=1024"
        ))
        .await;
    let (_, field, limit) = error_of(res, 422).await;
    assert_eq!(field.as_deref(), Some("width"));
    assert_eq!(limit.as_deref(), Some("max_output_bytes"));
    let res = srv.get(&format!("/v1/sessions/{id}/frame.png")).await;
    assert_eq!(res.status(), 200);
    srv.stop().await;
}

/// Issue 13, "output cache without a global bound": meshes of many sessions stay under
/// `max_cache_bytes` together, and a session's meshes go when it steps.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn output_cache_holds_at_most_max_cache_bytes_over_all_sessions() {
    let budget = 400_000u64;
    let srv = TestServer::start("cache-bytes", |l| l.max_cache_bytes = budget as usize).await;
    let mut ids = Vec::new();
    for _ in 0..4 {
        ids.push(srv.create(json!({ "scene": common::small_scene() })).await);
    }
    let mut largest = 0;
    for id in &ids {
        for cell in ["0.004", "0.005", "0.006"] {
            let res = srv
                .get(&format!("/v1/sessions/{id}/mesh.glb?cell_size={cell}"))
                .await;
            assert_eq!(res.status(), 200);
            largest = largest.max(res.bytes().await.unwrap().len() as u64);
            let held = metric(&srv, "toonwater_output_cache_bytes").await;
            assert!(held <= budget, "{held} bytes cached, budget {budget}");
        }
    }
    assert!(largest * 3 > budget, "the meshes are large enough to evict");
    assert!(metric(&srv, "toonwater_output_cache_bytes").await > 0);
    // Stepping drops the session's meshes of the old frame; deleting drops the rest.
    let last = ids.last().unwrap();
    let before = metric(&srv, "toonwater_output_cache_bytes").await;
    let res = srv
        .post_json(&format!("/v1/sessions/{last}/step"), json!({ "frames": 1 }))
        .await;
    assert_eq!(res.status(), 200);
    assert!(metric(&srv, "toonwater_output_cache_bytes").await < before);
    for id in &ids {
        let res = srv.delete(&format!("/v1/sessions/{id}")).await;
        assert_eq!(res.status(), 204);
    }
    assert_eq!(metric(&srv, "toonwater_output_cache_bytes").await, 0);
    srv.stop().await;
}

/// A small scene whose one frame takes tens of thousands of substeps (seconds of work).
fn slow_scene() -> serde_json::Value {
    let mut s = common::small_scene();
    s["fluid"]["stiffness"] = json!(450_000);
    s["solver"]["cfl"] = json!(0.01);
    s["solver"]["max_substeps"] = json!(100_000);
    s
}

/// Issue 13, "uncancellable compute": a step that timed out (408) gives its compute slot
/// back at once instead of computing on; the next request gets the slot.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uncancellable_compute_timed_out_step_gives_its_slot_back() {
    let srv = TestServer::start("cancel-timeout", |l| {
        l.request_timeout_s = 1;
        l.compute_slots = 1;
    })
    .await;
    let slow = srv.create(json!({ "scene": slow_scene() })).await;
    let res = srv
        .post_json(&format!("/v1/sessions/{slow}/step"), json!({ "frames": 1 }))
        .await;
    let (_, _, limit) = error_of(res, 408).await;
    assert_eq!(limit.as_deref(), Some("request_timeout_s"));
    // On main the one slot stayed busy for the whole frame and this answered 408 too.
    let quick = srv.create(json!({ "scene": common::small_scene() })).await;
    let res = srv
        .post_json(
            &format!("/v1/sessions/{quick}/step"),
            json!({ "frames": 1 }),
        )
        .await;
    assert_eq!(res.status(), 200, "{}", res.text().await.unwrap());
    // The stopped frame goes on where it stopped: the session is still usable.
    let res = srv.get(&format!("/v1/sessions/{slow}")).await;
    assert_eq!(res.status(), 200);
    srv.stop().await;
}

/// Issue 13, "uncancellable compute": deleting a session stops its step in flight.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uncancellable_compute_deleting_a_session_stops_its_step() {
    let srv = TestServer::start("cancel-delete", |l| l.compute_slots = 1).await;
    let slow = srv.create(json!({ "scene": slow_scene() })).await;
    let step = {
        let (client, url) = (
            srv.client.clone(),
            srv.url(&format!("/v1/sessions/{slow}/step")),
        );
        tokio::spawn(async move {
            client
                .post(url)
                .json(&json!({ "frames": 1 }))
                .send()
                .await
                .unwrap()
        })
    };
    tokio::time::sleep(Duration::from_millis(300)).await;
    let res = srv.delete(&format!("/v1/sessions/{slow}")).await;
    assert_eq!(res.status(), 204);
    let res = tokio::time::timeout(Duration::from_secs(30), step)
        .await
        .expect("the step answers once its session is deleted")
        .unwrap();
    let (code, _, _) = error_of(res, 404).await;
    assert_eq!(code, "not_found");
    let quick = srv.create(json!({ "scene": common::small_scene() })).await;
    let res = srv
        .post_json(
            &format!("/v1/sessions/{quick}/step"),
            json!({ "frames": 1 }),
        )
        .await;
    assert_eq!(res.status(), 200);
    srv.stop().await;
}

/// Issue 13, "uncancellable compute": a scene whose worst-case frame is past
/// `max_step_work` is refused when created, naming `solver.max_substeps`, and a step
/// whose worst case is past it is refused naming `frames`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uncancellable_compute_scene_past_max_step_work_is_refused_up_front() {
    let srv = TestServer::start("step-work", |l| l.max_step_work = 10_000_000).await;
    let res = srv
        .post_json("/v1/sessions", json!({ "scene": slow_scene() }))
        .await;
    let (_, field, limit) = error_of(res, 422).await;
    assert_eq!(field.as_deref(), Some("scene.solver.max_substeps"));
    assert_eq!(limit.as_deref(), Some("max_step_work"));
    let res = srv
        .post_json(
            "/v1/sessions",
            json!({ "preset": "drop", "overrides": { "solver": { "max_substeps": 100_000 } } }),
        )
        .await;
    let (_, field, _) = error_of(res, 422).await;
    assert_eq!(field.as_deref(), Some("overrides.solver.max_substeps"));
    // 2,000 particles × 64 substeps fit; 1,000 frames of them do not.
    let id = srv.create(json!({ "scene": common::small_scene() })).await;
    let res = srv
        .post_json(
            &format!("/v1/sessions/{id}/step"),
            json!({ "frames": 1000 }),
        )
        .await;
    let (_, field, limit) = error_of(res, 422).await;
    assert_eq!(field.as_deref(), Some("frames"));
    assert_eq!(limit.as_deref(), Some("max_step_work"));
    srv.stop().await;
}

/// Issue 13, "SIGTERM did not stop the process within 90 s": with a step deep in a long
/// frame, SIGTERM ends the process within its grace period (1 s here) and a margin.
#[cfg(unix)]
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uncancellable_compute_sigterm_exits_within_the_grace_period() {
    let mut server = Process::start(&["--shutdown-grace-s", "1"]);
    let id = create_in(&server.base, json!({ "scene": slow_scene() })).await;
    let url = format!("{}/v1/sessions/{id}/step", server.base);
    let step = tokio::spawn(async move {
        reqwest::Client::new()
            .post(url)
            .json(&json!({ "frames": 1 }))
            .send()
            .await
    });
    tokio::time::sleep(Duration::from_millis(500)).await;
    let t0 = std::time::Instant::now();
    let killed = Command::new("kill")
        .args(["-TERM", &server.child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = loop {
        if let Some(s) = server.child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "still running 20 s after SIGTERM"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert!(status.success(), "exits 0: {status}");
    let _ = step.await;
}

/// Issue 13, "file descriptors": an idle connection and a slow-loris one (headers never
/// finished) are closed after the header-read timeout.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn file_descriptors_idle_and_slowloris_connections_are_closed() {
    let srv = TestServer::start("idle", |l| l.header_read_timeout_s = 1).await;
    let mut idle = TcpStream::connect(srv.addr).await.unwrap();
    let mut loris = TcpStream::connect(srv.addr).await.unwrap();
    loris
        .write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
        .await
        .unwrap();
    for s in [&mut idle, &mut loris] {
        let mut buf = Vec::new();
        let read = tokio::time::timeout(Duration::from_secs(20), s.read_to_end(&mut buf)).await;
        assert!(read.is_ok(), "the server closed the connection");
    }
    // A keep-alive connection that went idle after a request is closed too.
    let mut kept = TcpStream::connect(srv.addr).await.unwrap();
    kept.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        .await
        .unwrap();
    let mut buf = Vec::new();
    let read = tokio::time::timeout(Duration::from_secs(20), kept.read_to_end(&mut buf)).await;
    assert!(read.is_ok(), "closed after going idle");
    assert!(buf.starts_with(b"HTTP/1.1 200"));
    srv.stop().await;
}

/// Issue 13, "file descriptors": past `max_connections` a connection gets 503 with
/// `Retry-After` at once, and `/healthz` answers again as soon as one closes.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn file_descriptors_connections_past_the_cap_get_503() {
    let srv = TestServer::start("conn-cap", |l| l.max_connections = 4).await;
    let mut held = Vec::new();
    for _ in 0..4 {
        held.push(TcpStream::connect(srv.addr).await.unwrap());
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
    let mut extra = TcpStream::connect(srv.addr).await.unwrap();
    let mut buf = Vec::new();
    tokio::time::timeout(Duration::from_secs(10), extra.read_to_end(&mut buf))
        .await
        .unwrap()
        .unwrap();
    let text = String::from_utf8_lossy(&buf);
    assert!(text.starts_with("HTTP/1.1 503"), "{text}");
    assert!(text.contains("retry-after: 1"), "{text}");
    let body = text.split("\r\n\r\n").nth(1).unwrap();
    let v: serde_json::Value = serde_json::from_str(body).unwrap();
    assert_eq!(v["error"]["limit"], "max_connections");
    held.clear();
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(srv.get("/healthz").await.status(), 200);
    srv.stop().await;
}

/// Issue 13, "no backpressure": with the compute queue full, frame requests are refused
/// with 503 and `Retry-After` in the error shape instead of waiting into 408s.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_backpressure_full_compute_queue_answers_503_with_retry_after() {
    let srv = TestServer::start("queue", |l| {
        l.compute_slots = 1;
        l.max_compute_queue = 2;
    })
    .await;
    let id = srv.create(json!({ "preset": "drop" })).await;
    let mut tasks = Vec::new();
    for i in 0..24 {
        let (client, url) = (
            srv.client.clone(),
            srv.url(&format!(
                "/v1/sessions/{id}/frame.png?width={}&height=1024",
                1024 + i
            )),
        );
        tasks.push(tokio::spawn(async move {
            client.get(url).send().await.unwrap()
        }));
    }
    let (mut ok, mut refused) = (0, 0);
    for t in tasks {
        let res = t.await.unwrap();
        match res.status().as_u16() {
            200 => ok += 1,
            503 => {
                assert_eq!(res.headers()["retry-after"], "1");
                let (code, _, limit) = error_of(res, 503).await;
                assert_eq!(code, "limit_exceeded");
                assert_eq!(limit.as_deref(), Some("max_compute_queue"));
                refused += 1;
            }
            other => panic!("status {other}"),
        }
    }
    assert!(ok >= 1 && refused >= 1, "{ok} answered, {refused} refused");
    srv.stop().await;
}

/// Issue 13, "gzip stalls everything" (heavy): 50 parallel `mesh.glb` requests with
/// `Accept-Encoding: gzip` while `/healthz` is probed; its median stays under 50 ms and
/// its slowest probe under 3 s (main's figures: docs/service.md, "Resource bounds").
#[ignore = "heavy: 50 large meshes against a server process"]
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn gzip_of_large_meshes_does_not_stall_healthz() {
    let server = Process::start(&[]);
    let id = create_in(&server.base, json!({ "preset": "drop" })).await;
    let client = reqwest::Client::new();
    let res = client
        .post(format!("{}/v1/sessions/{id}/step", server.base))
        .json(&json!({ "frames": 30 }))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    let mut meshes = Vec::new();
    for _ in 0..50 {
        let (client, url) = (
            client.clone(),
            format!("{}/v1/sessions/{id}/mesh.glb?cell_size=0.002", server.base),
        );
        meshes.push(tokio::spawn(async move {
            let res = client
                .get(url)
                .header("accept-encoding", "gzip")
                .send()
                .await
                .unwrap();
            let status = res.status().as_u16();
            let _ = res.bytes().await;
            status
        }));
    }
    let mut lat = Vec::new();
    while meshes.iter().any(|m| !m.is_finished()) {
        let t0 = std::time::Instant::now();
        let res = client
            .get(format!("{}/healthz", server.base))
            .send()
            .await
            .unwrap();
        assert_eq!(res.status(), 200);
        lat.push(t0.elapsed().as_secs_f64() * 1000.0);
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let mut statuses = Vec::new();
    for m in meshes {
        statuses.push(m.await.unwrap());
    }
    lat.sort_by(f64::total_cmp);
    let p50 = lat[lat.len() / 2];
    println!(
        "gzip: 50 meshes, /healthz p50 {p50:.1} ms, max {:.0} ms over {} probes; {} × 200",
        lat.last().unwrap(),
        lat.len(),
        statuses.iter().filter(|&&s| s == 200).count()
    );
    assert!(
        statuses.iter().all(|&s| s == 200 || s == 503),
        "{statuses:?}"
    );
    assert!(p50 < 50.0, "/healthz p50 {p50:.1} ms");
    let max = *lat.last().unwrap();
    assert!(max < 3000.0, "/healthz max {max:.0} ms");
}

/// Issue 13, "output cache without a global bound" (heavy): three paused `drop` sessions
/// at frame 30, each asked for meshes at the finest cell sizes the limits allow (on main
/// they held every mesh: docs/service.md). The server's RSS stays under 1.5 GB.
#[ignore = "heavy: dozens of large meshes against a server process"]
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn output_cache_three_paused_sessions_keep_server_rss_bounded() {
    let server = Process::start(&[]);
    let client = reqwest::Client::new();
    let start = server.rss();
    let mut peak = start;
    let mut served = 0;
    for _ in 0..3 {
        let id = create_in(&server.base, json!({ "preset": "drop" })).await;
        let res = client
            .post(format!("{}/v1/sessions/{id}/step", server.base))
            .json(&json!({ "frames": 30 }))
            .send()
            .await
            .unwrap();
        assert_eq!(res.status(), 200);
        for cell in [
            0.0008, 0.0009, 0.0011, 0.0013, 0.0015, 0.0017, 0.002, 0.0025,
        ] {
            let url = format!(
                "{}/v1/sessions/{id}/mesh.glb?cell_size={cell}&kernel_radius={}",
                server.base,
                16.0 * cell
            );
            let res = client.get(url).send().await.unwrap();
            let status = res.status().as_u16();
            assert!(status == 200 || status == 422, "{status}");
            served += (status == 200) as u32;
            let _ = res.bytes().await;
            peak = peak.max(server.rss());
        }
    }
    let idle = server.rss();
    let mb = |b: u64| b as f64 / 1e6;
    println!(
        "output cache: {served} meshes served; VmRSS {:.1} MB -> peak {:.1} MB, idle {:.1} MB",
        mb(start),
        mb(peak),
        mb(idle)
    );
    assert!(served >= 3, "some meshes fit the limit");
    assert!(peak < 1_500_000_000, "peak VmRSS {:.1} MB", mb(peak));
}

/// Issue 13, "the browser viewer never deletes its sessions": a session nobody names for
/// `session_ttl_s` expires (the listing does not count as naming it).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_sessions_expire_after_the_session_ttl() {
    let srv = TestServer::start("ttl", |l| l.session_ttl_s = 1).await;
    let id = srv.create(json!({ "scene": common::small_scene() })).await;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(30);
    loop {
        let v: serde_json::Value = srv.get("/v1/sessions").await.json().await.unwrap();
        if v["sessions"].as_array().unwrap().is_empty() {
            break;
        }
        assert!(tokio::time::Instant::now() < deadline, "{id} never expired");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    assert_eq!(srv.get(&format!("/v1/sessions/{id}")).await.status(), 404);
    srv.stop().await;
}

/// Issue 13, "uncancellable compute" (heavy): a step deep in a long frame of the `drop`
/// preset (≈15k particles) answers within 100 ms of its session's DELETE.
#[ignore = "heavy: a timing bound"]
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uncancellable_compute_a_deleted_step_stops_within_100_ms() {
    let srv = TestServer::start("cancel-latency", |_| {}).await;
    let overrides = json!({
        "fluid": { "stiffness": 450_000 },
        "solver": { "cfl": 0.01, "max_substeps": 60_000 }
    });
    let id = srv
        .create(json!({ "preset": "drop", "overrides": overrides }))
        .await;
    let step = spawn_step(&srv, &id, 1);
    tokio::time::sleep(Duration::from_secs(2)).await;
    let t0 = std::time::Instant::now();
    let res = srv.delete(&format!("/v1/sessions/{id}")).await;
    assert_eq!(res.status(), 204);
    let (answered, status) = step.await.unwrap();
    assert_eq!(status, 404);
    let took = answered.duration_since(t0);
    println!(
        "a deleted step answered {:.1} ms after the DELETE",
        took.as_secs_f64() * 1e3
    );
    assert!(took < Duration::from_millis(100), "{took:?}");
    srv.stop().await;
}

/// Issue 13, "cancellation that works" (heavy): on a 400k-particle dam break, where one
/// substep alone takes well over 100 ms on two cores, a step whose session is deleted
/// mid-frame answers within 100 ms of the DELETE, and a step that timed out (408) gives
/// its one compute slot back at once: the next step of another session is served.
#[ignore = "heavy: a timing bound on a 400k-particle session (release, ≈30 s)"]
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uncancellable_compute_a_large_substep_stops_within_100_ms() {
    let srv = TestServer::start_config(common::data_dir("cancel-large"), |c| {
        c.limits.max_particles = 500_000;
        c.limits.compute_slots = 1;
        c.limits.request_timeout_s = 3;
        // The steps below ask for more work than the default bound lets a step do.
        c.limits.max_step_work = u64::MAX;
        c.quotas.owner_max_particles = 1_000_000;
        c.quotas.owner_cpu_rate = 0.0;
    })
    .await;
    let quick = srv.create(json!({ "scene": common::small_scene() })).await;
    let big = json!({ "preset": "scaled_dam_break:400000" });

    // Deleted mid-frame.
    // 100 frames: well past the 1.5 s wait and the 3 s timeout however fast the step is
    // (5 frames once took over 3 s; the faster muller2003 step now takes about 1 s).
    let id = srv.create(big.clone()).await;
    let step = spawn_step(&srv, &id, 100);
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let t0 = std::time::Instant::now();
    let res = srv.delete(&format!("/v1/sessions/{id}")).await;
    assert_eq!(res.status(), 204);
    let (answered, status) = step.await.unwrap();
    assert_eq!(status, 404);
    let deleted = answered.duration_since(t0);

    // Timed out mid-frame: the slot is free for the next step at once.
    let id = srv.create(big).await;
    let res = srv
        .post_json(&format!("/v1/sessions/{id}/step"), json!({ "frames": 100 }))
        .await;
    let (_, _, limit) = error_of(res, 408).await;
    assert_eq!(limit.as_deref(), Some("request_timeout_s"));
    let t0 = std::time::Instant::now();
    let res = srv
        .post_json(
            &format!("/v1/sessions/{quick}/step"),
            json!({ "frames": 1 }),
        )
        .await;
    assert_eq!(res.status(), 200, "{}", res.text().await.unwrap());
    let next = t0.elapsed();
    println!(
        "400k particles: a deleted step answered {:.1} ms after the DELETE; after a 408 \
         the next step (one small frame included) answered in {:.1} ms",
        deleted.as_secs_f64() * 1e3,
        next.as_secs_f64() * 1e3
    );
    assert!(deleted < Duration::from_millis(100), "{deleted:?}");
    assert!(next < Duration::from_millis(500), "{next:?}");
    srv.stop().await;
}

/// Posts `step {"frames": frames}` to session `id` in a task that answers when the step
/// was answered and with which status.
fn spawn_step(
    srv: &TestServer,
    id: &str,
    frames: u64,
) -> tokio::task::JoinHandle<(std::time::Instant, u16)> {
    let (client, url) = (
        srv.client.clone(),
        srv.url(&format!("/v1/sessions/{id}/step")),
    );
    tokio::spawn(async move {
        let res = client
            .post(url)
            .json(&json!({ "frames": frames }))
            .send()
            .await;
        (std::time::Instant::now(), res.unwrap().status().as_u16())
    })
}
