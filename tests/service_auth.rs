//! Issue 13, "Anyone can do anything": tokens, owners, random ids, CORS, `Host`, content
//! types, strict bodies and per-owner quotas, each against a real loopback server. Each
//! test is named after the reproduction it keeps fixed.

mod common;

use common::{TestServer, error_of, small_scene};
use serde_json::{Value, json};
use toonwater::server::Config;

const ALICE: &str = "alice-token-0123456789";
const BOB: &str = "bob-token-0123456789ab";
const OPS: &str = "ops-token-0123456789abc";

/// A token file with alice and bob (users) and ops (admin), written in `dir`.
fn tokens_in(dir: &std::path::Path) -> std::path::PathBuf {
    let path = dir.join("tokens");
    let hash = toonwater::server::auth::digest_hex;
    std::fs::write(
        &path,
        format!(
            "# owner role secret\nalice user sha256:{}\nbob user sha256:{}\nops admin plain:{OPS}\n",
            hash(ALICE),
            hash(BOB)
        ),
    )
    .unwrap();
    path
}

/// A server with the token file, and `change` applied to its configuration.
async fn with_tokens(name: &str, change: impl FnOnce(&mut Config)) -> TestServer {
    let dir = common::data_dir(name);
    let tokens = tokens_in(&dir);
    TestServer::start_config(dir, |c| {
        c.access.tokens = Some(tokens);
        change(c);
    })
    .await
}

/// `method path` with `token`, and a JSON body if given.
async fn call(
    srv: &TestServer,
    method: reqwest::Method,
    path: &str,
    token: Option<&str>,
    body: Option<Value>,
) -> reqwest::Response {
    let mut req = srv.client.request(method, srv.url(path));
    if let Some(t) = token {
        req = req.bearer_auth(t);
    }
    if let Some(b) = body {
        req = req.json(&b);
    }
    req.send().await.unwrap()
}

async fn create_as(srv: &TestServer, token: &str) -> String {
    let res = call(
        srv,
        reqwest::Method::POST,
        "/v1/sessions",
        Some(token),
        Some(json!({ "scene": small_scene() })),
    )
    .await;
    assert_eq!(res.status(), 201, "{}", res.text().await.unwrap());
    let v: Value = res.json().await.unwrap();
    v["id"].as_str().unwrap().to_string()
}

fn ids(v: &Value, key: &str) -> Vec<String> {
    v[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_str().unwrap().to_string())
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_route_without_credentials_answers_401_with_www_authenticate() {
    let srv = with_tokens("no-creds", |_| {}).await;
    use reqwest::Method;
    for (method, path) in [
        (Method::GET, "/v1/sessions"),
        (Method::POST, "/v1/sessions"),
        (Method::GET, "/v1/presets"),
        (Method::GET, "/v1/jobs"),
        (Method::DELETE, "/v1/jobs/j1"),
        (Method::GET, "/metrics"),
        (Method::GET, "/v1/sessions/s1/stream"),
    ] {
        for token in [None, Some("not-a-listed-token")] {
            let res = call(&srv, method.clone(), path, token, None).await;
            let challenge = res.headers()["www-authenticate"]
                .to_str()
                .unwrap()
                .to_string();
            assert!(
                challenge.starts_with("Bearer realm=\"toonwater\""),
                "{challenge}"
            );
            assert_eq!(
                token.is_some(),
                challenge.contains("invalid_token"),
                "{challenge}"
            );
            let (code, _, _) = error_of(res, 401).await;
            assert_eq!(code, "unauthorized", "{method} {path}");
        }
    }
    // Liveness and the viewer page stay open; a valid token passes.
    assert_eq!(srv.get("/healthz").await.status(), 200);
    assert_eq!(srv.get("/").await.status(), 200);
    let res = call(&srv, Method::GET, "/v1/presets", Some(ALICE), None).await;
    assert_eq!(res.status(), 200);
    // `/metrics` is for admins.
    let (code, _, _) = error_of(
        call(&srv, Method::GET, "/metrics", Some(ALICE), None).await,
        403,
    )
    .await;
    assert_eq!(code, "forbidden");
    assert_eq!(
        call(&srv, Method::GET, "/metrics", Some(OPS), None)
            .await
            .status(),
        200
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn anyone_can_no_longer_see_step_or_delete_anyone_elses_work() {
    use reqwest::Method;
    let srv = with_tokens("owners", |_| {}).await;
    let mine = create_as(&srv, ALICE).await;
    let theirs = create_as(&srv, BOB).await;

    // Bob's session does not exist for alice: every route answers 404 (the stream too:
    // a_browser_stream_carries_its_token_as_a_subprotocol).
    for (method, suffix) in [
        (Method::GET, ""),
        (Method::POST, "/step"),
        (Method::POST, "/run"),
        (Method::POST, "/pause"),
        (Method::GET, "/particles"),
        (Method::GET, "/mesh.glb"),
        (Method::GET, "/frame.png"),
        (Method::DELETE, ""),
    ] {
        let path = format!("/v1/sessions/{theirs}{suffix}");
        let res = call(&srv, method.clone(), &path, Some(ALICE), None).await;
        let (code, _, _) = error_of(res, 404).await;
        assert_eq!(code, "not_found", "{method} {path}");
    }
    let list: Value = call(&srv, Method::GET, "/v1/sessions", Some(ALICE), None)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(ids(&list, "sessions"), std::slice::from_ref(&mine));
    let all: Value = call(&srv, Method::GET, "/v1/sessions", Some(OPS), None)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(ids(&all, "sessions"), [mine.clone(), theirs.clone()]);

    // Jobs likewise, and the record names its owner.
    let res = call(
        &srv,
        Method::POST,
        "/v1/jobs",
        Some(BOB),
        Some(json!({ "scene": small_scene(), "frames": 2 })),
    )
    .await;
    assert_eq!(res.status(), 202);
    let job: Value = res.json().await.unwrap();
    assert_eq!(job["owner"], "bob");
    let job = job["id"].as_str().unwrap().to_string();
    for (method, suffix) in [
        (Method::GET, ""),
        (Method::POST, "/resume"),
        (Method::GET, "/archive.tar"),
        (Method::GET, "/files/frame_000001.glb"),
        (Method::DELETE, ""),
    ] {
        let path = format!("/v1/jobs/{job}{suffix}");
        let (code, _, _) = error_of(
            call(&srv, method.clone(), &path, Some(ALICE), None).await,
            404,
        )
        .await;
        assert_eq!(code, "not_found", "{method} {path}");
    }
    let list: Value = call(&srv, Method::GET, "/v1/jobs", Some(ALICE), None)
        .await
        .json()
        .await
        .unwrap();
    assert!(ids(&list, "jobs").is_empty());
    let all: Value = call(&srv, Method::GET, "/v1/jobs", Some(OPS), None)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(ids(&all, "jobs"), std::slice::from_ref(&job));
    // The admin may delete bob's session; bob's own DELETE then finds nothing.
    let path = format!("/v1/sessions/{theirs}");
    assert_eq!(
        call(&srv, Method::DELETE, &path, Some(OPS), None)
            .await
            .status(),
        204
    );
    assert_eq!(
        call(&srv, Method::DELETE, &path, Some(BOB), None)
            .await
            .status(),
        404
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn session_ids_are_not_sequential_and_job_ids_not_the_creation_time() {
    let srv = TestServer::start("ids", |_| {}).await;
    let a = srv.create(json!({ "scene": small_scene() })).await;
    let b = srv.create(json!({ "scene": small_scene() })).await;
    let res = srv
        .post_json("/v1/jobs", json!({ "scene": small_scene(), "frames": 1 }))
        .await;
    let job: Value = res.json().await.unwrap();
    let job = job["id"].as_str().unwrap().to_string();
    for (id, kind) in [(&a, 's'), (&b, 's'), (&job, 'j')] {
        // A kind letter and 24 base32 letters: 120 random bits.
        assert_eq!(id.len(), 25, "{id}");
        assert!(id.starts_with(kind), "{id}");
        assert!(
            id[1..]
                .bytes()
                .all(|c| c.is_ascii_lowercase() || (b'2'..=b'7').contains(&c)),
            "{id}"
        );
    }
    assert_ne!(a, b);
    let common_prefix = a.bytes().zip(b.bytes()).take_while(|(x, y)| x == y).count();
    assert!(
        common_prefix < 8,
        "{a} and {b} share {common_prefix} leading letters"
    );
    // Listing is still oldest first.
    let list: Value = srv.get("/v1/sessions").await.json().await.unwrap();
    assert_eq!(ids(&list, "sessions"), [a, b]);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cors_no_longer_answers_star_a_page_on_any_site_cannot_delete() {
    // Default: no CORS headers at all, and a preflight gets no permission.
    let srv = TestServer::start("cors-off", |_| {}).await;
    let id = srv.create(json!({ "preset": "drop" })).await;
    let res = srv
        .client
        .request(
            reqwest::Method::OPTIONS,
            srv.url(&format!("/v1/sessions/{id}")),
        )
        .header("origin", "https://evil.example")
        .header("access-control-request-method", "DELETE")
        .send()
        .await
        .unwrap();
    assert!(res.headers().get("access-control-allow-origin").is_none());
    assert!(res.headers().get("access-control-allow-methods").is_none());
    let res = srv
        .client
        .get(srv.url("/v1/sessions"))
        .header("origin", "https://evil.example")
        .send()
        .await
        .unwrap();
    assert!(res.headers().get("access-control-allow-origin").is_none());
    srv.stop().await;

    // With an allow-list: that origin only.
    let dir = common::data_dir("cors-on");
    let srv = TestServer::start_config(dir, |c| {
        c.access.cors_origins = vec!["https://app.example.org".into()];
    })
    .await;
    let preflight = |origin: &'static str| {
        srv.client
            .request(reqwest::Method::OPTIONS, srv.url("/v1/sessions"))
            .header("origin", origin)
            .header("access-control-request-method", "POST")
            .header(
                "access-control-request-headers",
                "authorization, content-type",
            )
            .send()
    };
    let ok = preflight("https://app.example.org").await.unwrap();
    assert_eq!(
        ok.headers()["access-control-allow-origin"],
        "https://app.example.org"
    );
    let methods = ok.headers()["access-control-allow-methods"]
        .to_str()
        .unwrap()
        .to_string();
    assert!(
        methods.contains("DELETE") && !methods.contains('*'),
        "{methods}"
    );
    let evil = preflight("https://evil.example").await.unwrap();
    assert!(evil.headers().get("access-control-allow-origin").is_none());
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn any_host_is_no_longer_served() {
    let srv = TestServer::start("host", |_| {}).await;
    // DNS rebinding: a page's own name pointed at 127.0.0.1.
    let res = srv
        .client
        .get(srv.url("/v1/sessions"))
        .header("host", "rebind.evil.example")
        .send()
        .await
        .unwrap();
    let (code, _, _) = error_of(res, 400).await;
    assert_eq!(code, "host_not_allowed");
    for host in ["localhost:8080", "127.0.0.1", "[::1]:80"] {
        let res = srv
            .client
            .get(srv.url("/v1/sessions"))
            .header("host", host)
            .send()
            .await
            .unwrap();
        assert_eq!(res.status(), 200, "{host}");
    }
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn step_no_longer_ignores_content_type_a_text_plain_form_post_is_415() {
    let srv = TestServer::start("ctype", |_| {}).await;
    let id = srv.create(json!({ "preset": "drop" })).await;
    for path in ["step", "run"] {
        for (ctype, body) in [
            ("text/plain", "{\"frames\":1}"),
            ("application/x-www-form-urlencoded", "frames=1"),
            ("text/plain", ""),
        ] {
            let res = srv
                .client
                .post(srv.url(&format!("/v1/sessions/{id}/{path}")))
                .header("content-type", ctype)
                .body(body)
                .send()
                .await
                .unwrap();
            assert_eq!(res.status(), 415, "{path} {ctype}");
            let v: Value = res.json().await.unwrap();
            let message = v["error"]["message"].as_str().unwrap();
            assert!(message.contains(ctype), "{message}");
        }
    }
    let status: Value = srv
        .get(&format!("/v1/sessions/{id}"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(status["frame"], 0, "nothing stepped");
    assert!(status["running"].is_null(), "nothing runs");
    // No body and no type: one frame, as before.
    let res = srv
        .client
        .post(srv.url(&format!("/v1/sessions/{id}/step")))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uppercase_application_json_is_no_longer_415() {
    let srv = TestServer::start("ctype-case", |_| {}).await;
    let res = srv
        .client
        .post(srv.url("/v1/sessions"))
        .header("content-type", "APPLICATION/JSON; Charset=UTF-8")
        .body(r#"{"preset":"drop"}"#)
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 201, "{}", res.text().await.unwrap());
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn trailing_garbage_null_scene_and_null_mode_are_answered_as_the_spec_says() {
    let srv = TestServer::start("strict", |_| {}).await;
    let raw = |path: &'static str, body: &'static str| {
        srv.client
            .post(srv.url(path))
            .header("content-type", "application/json")
            .body(body)
            .send()
    };
    let (code, _, _) = error_of(
        raw("/v1/sessions", r#"{"preset":"drop"} xyz"#)
            .await
            .unwrap(),
        400,
    )
    .await;
    assert_eq!(code, "invalid_json");
    let (code, _, _) = error_of(
        raw("/v1/sessions", r#"{"preset":"drop"}{}"#).await.unwrap(),
        400,
    )
    .await;
    assert_eq!(code, "invalid_json");
    // `scene`, `preset` and `overrides` are not nullable in the spec.
    for (body, field) in [
        (r#"{"preset":"drop","scene":null}"#, "scene"),
        (r#"{"preset":null}"#, "preset"),
        (r#"{"preset":"drop","overrides":null}"#, "overrides"),
    ] {
        let (code, got, _) = error_of(raw("/v1/sessions", body).await.unwrap(), 422).await;
        assert_eq!(
            (code.as_str(), got.as_deref()),
            ("invalid_field", Some(field)),
            "{body}"
        );
    }
    let (code, field, _) = error_of(
        raw("/v1/jobs", r#"{"preset":"drop","frames":1,"camera":null}"#)
            .await
            .unwrap(),
        422,
    )
    .await;
    assert_eq!(
        (code.as_str(), field.as_deref()),
        ("invalid_field", Some("camera"))
    );
    let id = srv.create(json!({ "preset": "drop" })).await;
    let res = srv
        .client
        .post(srv.url(&format!("/v1/sessions/{id}/run")))
        .json(&json!({ "mode": null }))
        .send()
        .await
        .unwrap();
    let (code, field, _) = error_of(res, 422).await;
    assert_eq!(
        (code.as_str(), field.as_deref()),
        ("invalid_field", Some("mode"))
    );
    let res = srv
        .client
        .post(srv.url(&format!("/v1/sessions/{id}/step")))
        .header("content-type", "application/json")
        .body(r#"{"frames":1} trailing"#)
        .send()
        .await
        .unwrap();
    let (code, _, _) = error_of(res, 400).await;
    assert_eq!(code, "invalid_json");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_owner_cannot_take_every_session_particle_and_job() {
    use reqwest::Method;
    let srv = with_tokens("quotas", |c| {
        c.quotas.owner_max_sessions = 2;
        c.quotas.owner_max_active_jobs = 1;
    })
    .await;
    create_as(&srv, ALICE).await;
    create_as(&srv, ALICE).await;
    let res = call(
        &srv,
        Method::POST,
        "/v1/sessions",
        Some(ALICE),
        Some(json!({ "scene": small_scene() })),
    )
    .await;
    let (code, _, limit) = error_of(res, 429).await;
    assert_eq!(
        (code.as_str(), limit.as_deref()),
        ("limit_exceeded", Some("owner_max_sessions"))
    );
    // Bob has his own quota.
    create_as(&srv, BOB).await;

    let long = json!({ "preset": "drop", "frames": 2000 });
    let res = call(
        &srv,
        Method::POST,
        "/v1/jobs",
        Some(ALICE),
        Some(long.clone()),
    )
    .await;
    assert_eq!(res.status(), 202);
    let res = call(
        &srv,
        Method::POST,
        "/v1/jobs",
        Some(ALICE),
        Some(long.clone()),
    )
    .await;
    let (_, _, limit) = error_of(res, 429).await;
    assert_eq!(limit.as_deref(), Some("owner_max_active_jobs"));
    let res = call(&srv, Method::POST, "/v1/jobs", Some(BOB), Some(long)).await;
    assert_eq!(res.status(), 202);
    srv.stop().await;

    // Particles: a quota below one drop scene.
    let srv = with_tokens("quota-particles", |c| c.quotas.owner_max_particles = 1000).await;
    let res = call(
        &srv,
        Method::POST,
        "/v1/sessions",
        Some(ALICE),
        Some(json!({ "preset": "drop" })),
    )
    .await;
    let (_, _, limit) = error_of(res, 429).await;
    assert_eq!(limit.as_deref(), Some("owner_max_particles"));
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_compute_flood_from_one_owner_gets_429_with_retry_after() {
    use reqwest::Method;
    let srv = with_tokens("rate", |c| {
        c.quotas.owner_rate = 0.5;
        c.quotas.owner_burst = 3.0;
    })
    .await;
    let id = create_as(&srv, ALICE).await;
    let path = format!("/v1/sessions/{id}/step");
    let mut statuses = Vec::new();
    let mut retry_after = None;
    for _ in 0..4 {
        let res = call(&srv, Method::POST, &path, Some(ALICE), None).await;
        statuses.push(res.status().as_u16());
        if res.status() == 429 {
            retry_after = res
                .headers()
                .get("retry-after")
                .map(|v| v.to_str().unwrap().to_string());
            let (_, _, limit) = error_of(res, 429).await;
            assert_eq!(limit.as_deref(), Some("owner_rate"));
        }
    }
    // The create took one of the three; two steps pass, then 429.
    assert_eq!(statuses, [200, 200, 429, 429]);
    let wait: u64 = retry_after.expect("Retry-After").parse().unwrap();
    assert!((1..=2).contains(&wait), "{wait}");
    // Status reads are not compute: they still answer; bob's bucket is his own.
    let res = call(
        &srv,
        Method::GET,
        &format!("/v1/sessions/{id}"),
        Some(ALICE),
        None,
    )
    .await;
    assert_eq!(res.status(), 200);
    create_as(&srv, BOB).await;
    srv.stop().await;
}

/// Issue 13, "a CPU rate limit (token bucket)": a few expensive requests are not a flood
/// of requests, so the request-count bucket lets them all in; the compute-seconds bucket
/// is charged with what each one computed and answers 429 `owner_cpu_rate` with
/// `Retry-After` once it is spent, for that owner only.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cpu_rate_one_owner_past_its_compute_seconds_gets_429_with_retry_after() {
    use reqwest::Method;
    let srv = with_tokens("cpu-rate", |c| {
        // A millisecond of compute, refilled at 10 ms per second: the first request that
        // computes spends it.
        c.quotas.owner_cpu_rate = 0.01;
        c.quotas.owner_cpu_burst = 0.001;
    })
    .await;
    let id = create_as(&srv, ALICE).await;
    let path = format!("/v1/sessions/{id}/step");
    let mut refused = None;
    for _ in 0..3 {
        let res = call(&srv, Method::POST, &path, Some(ALICE), None).await;
        if res.status() == 429 {
            refused = Some(res);
            break;
        }
        assert_eq!(res.status(), 200);
    }
    let res = refused.expect("a step past the compute seconds is refused");
    let wait: u64 = res.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(wait >= 1, "{wait}");
    let (_, _, limit) = error_of(res, 429).await;
    assert_eq!(limit.as_deref(), Some("owner_cpu_rate"));
    // Reads that do not compute still answer; bob's bucket is his own.
    let res = call(
        &srv,
        Method::GET,
        &format!("/v1/sessions/{id}"),
        Some(ALICE),
        None,
    )
    .await;
    assert_eq!(res.status(), 200);
    let bob = create_as(&srv, BOB).await;
    assert_ne!(bob, id);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_browser_stream_carries_its_token_as_a_subprotocol() {
    use tokio_tungstenite::tungstenite::client::IntoClientRequest;
    let srv = with_tokens("ws-token", |_| {}).await;
    let id = create_as(&srv, ALICE).await;
    let url = format!("ws://{}/v1/sessions/{id}/stream?kind=particles", srv.addr);
    let offer = |token: &str| {
        let mut req = url.clone().into_client_request().unwrap();
        let value = format!("toonwater, toonwater.bearer.{token}");
        req.headers_mut()
            .insert("sec-websocket-protocol", value.parse().unwrap());
        req
    };
    let (_ws, res) = tokio_tungstenite::connect_async(offer(ALICE))
        .await
        .unwrap();
    assert_eq!(res.headers()["sec-websocket-protocol"], "toonwater");
    // Another owner's token, or none, does not open it.
    for token in [BOB, "not-listed-token"] {
        match tokio_tungstenite::connect_async(offer(token)).await {
            Err(tokio_tungstenite::tungstenite::Error::Http(res)) => {
                assert!(
                    [401, 404].contains(&res.status().as_u16()),
                    "{token}: {}",
                    res.status()
                )
            }
            other => panic!("{token}: {:?}", other.map(|(_, r)| r.status())),
        }
    }
    srv.stop().await;
}
