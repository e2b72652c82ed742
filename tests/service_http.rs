//! The HTTP API against a real server: the session flow, every limit and every class of
//! bad input with its documented error.

mod common;

use common::{TestServer, error_of, small_scene};
use serde_json::{Value, json};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn session_flow_create_step_particles_mesh_frame_delete() {
    let srv = TestServer::start("flow", |_| {}).await;
    let presets: Value = srv.get("/v1/presets").await.json().await.unwrap();
    let names: Vec<&str> = presets["presets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"dam_break") && names.contains(&"drop"),
        "{names:?}"
    );

    let res = srv
        .post_json("/v1/sessions", json!({ "scene": small_scene() }))
        .await;
    assert_eq!(res.status(), 201);
    let location = res.headers()["location"].to_str().unwrap().to_string();
    let created: Value = res.json().await.unwrap();
    let id = created["id"].as_str().unwrap();
    assert_eq!(location, format!("/v1/sessions/{id}"));
    assert_eq!(created["frame"], 0);
    let n = created["particles"].as_u64().unwrap() as usize;
    assert!(n > 1000, "{created}");

    let stepped: Value = srv
        .post_json(&format!("{location}/step"), json!({ "frames": 3 }))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(stepped["frame"], 3);
    let status: Value = srv.get(&location).await.json().await.unwrap();
    assert_eq!(status["frame"], 3);
    assert!(status["substeps"].as_u64().unwrap() >= 1);

    // Particles as JSON.
    let res = srv.get(&format!("{location}/particles")).await;
    assert_eq!(res.headers()["x-frame"], "3");
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["count"].as_u64().unwrap() as usize, n);
    assert_eq!(p["position"].as_array().unwrap().len(), n);
    let first = p["position"][0].as_array().unwrap();
    assert_eq!(first.len(), 3);

    // The same particles in the binary layout.
    let res = srv
        .client
        .get(srv.url(&format!("{location}/particles")))
        .header("accept", "application/octet-stream")
        .send()
        .await
        .unwrap();
    assert_eq!(res.headers()["content-type"], "application/octet-stream");
    let bin = res.bytes().await.unwrap();
    assert_eq!(&bin[0..4], b"TWP1");
    assert_eq!(
        u32::from_le_bytes(bin[4..8].try_into().unwrap()) as usize,
        n
    );
    assert_eq!(u64::from_le_bytes(bin[8..16].try_into().unwrap()), 3);
    assert_eq!(bin.len(), 16 + 32 * n);
    let f = |o: usize| f32::from_le_bytes(bin[o..o + 4].try_into().unwrap());
    for (k, v) in first.iter().enumerate() {
        assert_eq!(f(16 + 4 * k), v.as_f64().unwrap() as f32);
    }
    let id0 = u32::from_le_bytes(bin[16 + 28..16 + 32].try_into().unwrap());
    assert_eq!(id0 as u64, p["id"][0].as_u64().unwrap());

    // The mesh parses as glTF and has triangles; asking again is a cache hit, same bytes.
    let res = srv
        .get(&format!("{location}/mesh.glb?cell_size=0.005"))
        .await;
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["content-type"], "model/gltf-binary");
    let glb = res.bytes().await.unwrap();
    let gltf = gltf::Gltf::from_slice(&glb).expect("mesh.glb parses");
    let prim = gltf.meshes().next().unwrap().primitives().next().unwrap();
    assert!(prim.indices().unwrap().count() >= 3);
    let again = srv
        .get(&format!("{location}/mesh.glb?cell_size=0.005"))
        .await;
    assert_eq!(again.bytes().await.unwrap(), glb);

    // A cartoon frame decodes at the asked size; the same query again is the same bytes.
    let url = format!("{location}/frame.png?width=64&height=48&camera=front");
    let res = srv.get(&url).await;
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["content-type"], "image/png");
    let png = res.bytes().await.unwrap();
    let img = image::load_from_memory(&png).expect("frame.png decodes");
    assert_eq!((img.width(), img.height()), (64, 48));
    assert_eq!(srv.get(&url).await.bytes().await.unwrap(), png);
    let styled = srv
        .get(&format!(
            "{location}/frame.png?width=64&height=48&camera=front&style=%7B%7D"
        ))
        .await;
    assert_eq!(styled.status(), 200);
    // No camera: the scene's own shot; this scene has none, so the three-quarter view.
    let frame = |location: String, query: &'static str| {
        let srv = &srv;
        async move {
            let url = format!("{location}/frame.png?width=64&height=48{query}");
            srv.get(&url).await.bytes().await.unwrap()
        }
    };
    assert_eq!(
        frame(location.clone(), "").await,
        frame(location.clone(), "&camera=three_quarter").await
    );
    // A scene whose shot is the top view is seen from the top unless a query says otherwise.
    let mut shot = small_scene();
    shot["camera"] = json!({ "view": "top" });
    let res = srv
        .post_json("/v1/sessions", json!({ "scene": shot }))
        .await;
    assert_eq!(res.status(), 201);
    let top = res.headers()["location"].to_str().unwrap().to_string();
    let own = frame(top.clone(), "").await;
    assert_eq!(own, frame(top.clone(), "&camera=top").await);
    assert_ne!(own, frame(top.clone(), "&camera=front").await);
    assert_eq!(srv.delete(&top).await.status(), 204);

    let list: Value = srv.get("/v1/sessions").await.json().await.unwrap();
    assert_eq!(list["sessions"].as_array().unwrap().len(), 1);
    let res = srv.delete(&location).await;
    assert_eq!(res.status(), 204);
    assert_eq!(error_of(srv.get(&location).await, 404).await.0, "not_found");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn presets_with_overrides_and_health() {
    let srv = TestServer::start("presets", |_| {}).await;
    let scene: Value = srv.get("/v1/presets/drop").await.json().await.unwrap();
    assert!(scene["fluid"].is_object());
    let id = srv
        .create(
            json!({ "preset": "drop", "overrides": { "name": "shallow drop", "blocks": [
            { "min": [0, 0, 0], "max": [0.5, 0.5, 0.03] } ] } }),
        )
        .await;
    let s: Value = srv
        .get(&format!("/v1/sessions/{id}"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(s["scene"], "shallow drop");
    let full: Value = srv
        .post_json("/v1/sessions", json!({ "preset": "drop" }))
        .await
        .json()
        .await
        .unwrap();
    assert!(s["particles"].as_u64() < full["particles"].as_u64());
    let h: Value = srv.get("/healthz").await.json().await.unwrap();
    assert_eq!(h["status"], "ok");
    let m = srv.get("/metrics").await;
    assert!(
        m.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/plain")
    );
    let text = m.text().await.unwrap();
    assert!(text.contains("toonwater_sessions 2\n"), "{text}");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_limit_answers_its_documented_error() {
    let srv = TestServer::start("limits", |l| {
        l.max_sessions = 2;
        l.max_particles = 5_000;
        l.max_total_particles = 6_000;
        l.max_frames_per_step = 5;
        l.max_image_pixels = 10_000;
        l.max_body_bytes = 4_096;
    })
    .await;
    // Particles per session: the drop preset has ≈14.6k.
    let res = srv
        .post_json("/v1/sessions", json!({ "preset": "drop" }))
        .await;
    assert_eq!(
        error_of(res, 422).await,
        ("limit_exceeded".into(), None, Some("max_particles".into()))
    );
    // Total particles: two small scenes of ≈2,000... then a third would pass 6,000.
    let a = srv.create(json!({ "scene": small_scene() })).await;
    let _b = srv.create(json!({ "scene": small_scene() })).await;
    let res = srv
        .post_json("/v1/sessions", json!({ "scene": small_scene() }))
        .await;
    let (code, _, limit) = error_of(res, 429).await;
    assert_eq!(code, "limit_exceeded");
    assert!(matches!(
        limit.as_deref(),
        Some("max_sessions") | Some("max_total_particles")
    ));
    // Frames per step.
    let res = srv
        .post_json(&format!("/v1/sessions/{a}/step"), json!({ "frames": 6 }))
        .await;
    assert_eq!(
        error_of(res, 422).await.2.as_deref(),
        Some("max_frames_per_step")
    );
    // Image pixels.
    let res = srv
        .get(&format!("/v1/sessions/{a}/frame.png?width=200&height=100"))
        .await;
    assert_eq!(
        error_of(res, 422).await.2.as_deref(),
        Some("max_image_pixels")
    );
    // Body size.
    let big = json!({ "scene": { "name": "x".repeat(10_000) } });
    let res = srv.post_json("/v1/sessions", big).await;
    assert_eq!(
        error_of(res, 413).await.2.as_deref(),
        Some("max_body_bytes")
    );
    // Frames per job.
    let res = srv
        .post_json(
            "/v1/jobs",
            json!({ "scene": small_scene(), "frames": 1_000_000 }),
        )
        .await;
    assert_eq!(
        error_of(res, 422).await.2.as_deref(),
        Some("max_frames_per_job")
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn total_particles_and_session_count_limits() {
    let srv = TestServer::start("totals", |l| {
        l.max_sessions = 10;
        l.max_total_particles = 5_000;
    })
    .await;
    srv.create(json!({ "scene": small_scene() })).await;
    srv.create(json!({ "scene": small_scene() })).await;
    let res = srv
        .post_json("/v1/sessions", json!({ "scene": small_scene() }))
        .await;
    assert_eq!(
        error_of(res, 429).await.2.as_deref(),
        Some("max_total_particles")
    );
    srv.stop().await;

    let srv = TestServer::start("count", |l| l.max_sessions = 1).await;
    srv.create(json!({ "scene": small_scene() })).await;
    let res = srv
        .post_json("/v1/sessions", json!({ "scene": small_scene() }))
        .await;
    assert_eq!(error_of(res, 429).await.2.as_deref(), Some("max_sessions"));
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_input_is_a_4xx_naming_the_field() {
    let srv = TestServer::start("bad", |_| {}).await;
    let id = srv.create(json!({ "scene": small_scene() })).await;
    let c = &srv.client;
    // Not JSON at all.
    let res = c
        .post(srv.url("/v1/sessions"))
        .header("content-type", "application/json")
        .body("{not json")
        .send()
        .await
        .unwrap();
    assert_eq!(error_of(res, 400).await.0, "invalid_json");
    // Not declared as JSON.
    let res = c
        .post(srv.url("/v1/sessions"))
        .body("{}")
        .send()
        .await
        .unwrap();
    assert_eq!(error_of(res, 415).await.0, "unsupported_media_type");
    // Unknown fields, wrong types, bad values: 422 with the field's path.
    let cases = [
        (json!({ "preset": "drop", "colour": 1 }), "colour"),
        (json!({ "preset": "nope" }), "preset"),
        (json!({}), "preset"),
        (json!({ "preset": "drop", "scene": small_scene() }), "scene"),
        (json!({ "scene": { "domain": 3 } }), "scene.domain"),
        (
            json!({ "preset": "drop", "overrides": { "fluid": { "stiffness": -1 } } }),
            "overrides.fluid.stiffness",
        ),
        (
            json!({ "preset": "drop", "overrides": { "blocks": [{ "min": [0, 0], "max": [1, 1, 1] }] } }),
            "overrides.blocks[0].min",
        ),
    ];
    for (body, field) in cases {
        let res = srv.post_json("/v1/sessions", body.clone()).await;
        let (code, f, _) = error_of(res, 422).await;
        assert_eq!(
            (code.as_str(), f.as_deref()),
            ("invalid_field", Some(field)),
            "{body}"
        );
    }
    let step = format!("/v1/sessions/{id}/step");
    for (body, field) in [
        (json!({ "frames": 0 }), "frames"),
        (json!({ "frames": -2 }), "frames"),
        (json!({ "frames": "two" }), "frames"),
        (json!({ "franes": 2 }), "franes"),
    ] {
        let (_, f, _) = error_of(srv.post_json(&step, body).await, 422).await;
        assert_eq!(f.as_deref(), Some(field));
    }
    let run = format!("/v1/sessions/{id}/run");
    let (_, f, _) = error_of(srv.post_json(&run, json!({ "mode": "warp" })).await, 422).await;
    assert_eq!(f.as_deref(), Some("mode"));
    // Query parameters.
    for (query, field) in [
        ("cell_size=abc", "cell_size"),
        ("cell_size=-1", "cell_size"),
        ("iso_level=2", "iso_level"),
        ("smoothing_iterations=1000", "smoothing_iterations"),
        ("bogus=1", "bogus"),
    ] {
        let res = srv
            .get(&format!("/v1/sessions/{id}/mesh.glb?{query}"))
            .await;
        let (_, f, _) = error_of(res, 422).await;
        assert_eq!(f.as_deref(), Some(field), "{query}");
    }
    for (query, field) in [
        ("width=0", "width"),
        ("camera=moon", "camera"),
        ("width=x", "width"),
    ] {
        let res = srv
            .get(&format!("/v1/sessions/{id}/frame.png?{query}"))
            .await;
        assert_eq!(
            error_of(res, 422).await.1.as_deref(),
            Some(field),
            "{query}"
        );
    }
    // Accept that allows neither particle format.
    let res = c
        .get(srv.url(&format!("/v1/sessions/{id}/particles")))
        .header("accept", "text/csv")
        .send()
        .await
        .unwrap();
    assert_eq!(error_of(res, 406).await.0, "not_acceptable");
    // Unknown ids, routes and methods.
    for path in [
        "/v1/sessions/s999",
        "/v1/sessions/s999/mesh.glb",
        "/v1/jobs/j0",
        "/v1/presets/nope",
        "/v2/nothing",
    ] {
        assert_eq!(
            error_of(srv.get(path).await, 404).await.0,
            "not_found",
            "{path}"
        );
    }
    let res = c.put(srv.url("/v1/sessions")).send().await.unwrap();
    assert_eq!(error_of(res, 405).await.0, "method_not_allowed");
    // Stepping a running session conflicts.
    srv.post_json(&run, json!({ "mode": "fast" })).await;
    let (code, _, _) = error_of(srv.post_json(&step, json!({ "frames": 1 })).await, 409).await;
    assert_eq!(code, "conflict");
    let paused: Value = srv
        .post_json(&format!("/v1/sessions/{id}/pause"), json!({}))
        .await
        .json()
        .await
        .unwrap();
    assert!(paused["running"].is_null());
    // Nothing above was a server error.
    let metrics = srv.get("/metrics").await.text().await.unwrap();
    assert!(
        metrics.contains("toonwater_http_server_errors_total 0\n"),
        "{metrics}"
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn status_answers_while_a_long_step_computes() {
    let srv = TestServer::start("busy", |l| l.compute_slots = 1).await;
    let id = srv.create(json!({ "preset": "drop" })).await;
    let url = srv.url(&format!("/v1/sessions/{id}/step"));
    let client = srv.client.clone();
    let long = tokio::spawn(async move {
        client
            .post(url)
            .json(&json!({ "frames": 40 }))
            .send()
            .await
            .unwrap()
    });
    // While the step holds the only compute slot, status, lists and metrics still answer,
    // and see the frames advance.
    let mut seen = Vec::new();
    while !long.is_finished() {
        let s: Value = srv
            .get(&format!("/v1/sessions/{id}"))
            .await
            .json()
            .await
            .unwrap();
        seen.push(s["frame"].as_u64().unwrap());
        assert_eq!(srv.get("/healthz").await.status(), 200);
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    let res = long.await.unwrap();
    assert_eq!(res.status(), 200);
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
    assert!(
        seen.iter().any(|&f| f > 0 && f < 40),
        "status saw intermediate frames: {seen:?}"
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_step_whose_request_times_out_stops_computing() {
    let srv = TestServer::start("timeout", |l| {
        l.compute_slots = 1;
        l.request_timeout_s = 1;
    })
    .await;
    let id = srv.create(json!({ "preset": "drop" })).await;
    // 1,000 frames of the drop take far longer than the 1 s timeout.
    let res = srv
        .post_json(
            &format!("/v1/sessions/{id}/step"),
            json!({ "frames": 1000 }),
        )
        .await;
    assert_eq!(res.status(), 408);
    let body: Value = res.json().await.unwrap();
    assert_eq!(body["error"]["limit"], "request_timeout_s", "{body}");
    // The step stops at its next frame boundary, so the only compute slot frees at once:
    // the frame counter stops moving and a one-frame step answers promptly.
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    let frame = |s: Value| s["frame"].as_u64().unwrap();
    let f1 = frame(
        srv.get(&format!("/v1/sessions/{id}"))
            .await
            .json()
            .await
            .unwrap(),
    );
    tokio::time::sleep(std::time::Duration::from_millis(500)).await;
    let f2 = frame(
        srv.get(&format!("/v1/sessions/{id}"))
            .await
            .json()
            .await
            .unwrap(),
    );
    assert!(
        f1 > 0 && f1 < 1000,
        "the step made progress, then stopped: {f1}"
    );
    assert_eq!(f1, f2, "nothing steps after the request ended");
    let res = srv
        .post_json(&format!("/v1/sessions/{id}/step"), json!({ "frames": 1 }))
        .await;
    assert_eq!(res.status(), 200);
    assert_eq!(frame(res.json().await.unwrap()), f2 + 1);
    srv.stop().await;
}

/// Issue 12: `mesh.glb?cell_size=0.0001` was refused blaming `kernel_radius`, a parameter
/// the client never passed (its default, twice the particle spacing, is what a tiny cell
/// size makes too many cells wide). The error names `cell_size`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tiny_cell_size_is_refused_naming_cell_size_not_kernel_radius() {
    let srv = TestServer::start("cellsize", |_| {}).await;
    let id = srv.create(json!({ "preset": "dam_break" })).await;
    let res = srv
        .get(&format!("/v1/sessions/{id}/mesh.glb?cell_size=0.0001"))
        .await;
    assert!(res.headers().contains_key("x-request-id"));
    let body: Value = res.json().await.unwrap();
    let e = &body["error"];
    assert_eq!(e["code"], "invalid_field", "{body}");
    assert_eq!(e["field"], "cell_size", "{body}");
    let message = e["message"].as_str().unwrap();
    assert!(!message.contains("kernel_radius"), "{message}");
    assert!(message.contains("0.0001"), "{message}");
    // Given both, the kernel radius is the one too many cells wide.
    let res = srv
        .get(&format!(
            "/v1/sessions/{id}/mesh.glb?cell_size=0.0001&kernel_radius=0.05"
        ))
        .await;
    assert_eq!(error_of(res, 422).await.1.as_deref(), Some("kernel_radius"));
    srv.stop().await;
}

/// A 500 says "internal error" and the request id (also in `x-request-id`), never the
/// server path that failed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_error_hides_its_detail_behind_a_request_id() {
    let srv = TestServer::start("internal", |_| {}).await;
    // Once the server is up (it made `jobs`), jobs can no longer create their directory:
    // `jobs` becomes a file.
    assert_eq!(srv.get("/healthz").await.status(), 200);
    let jobs = srv.data_dir.join("jobs");
    std::fs::remove_dir_all(&jobs).unwrap();
    std::fs::write(&jobs, b"not a directory").unwrap();
    let res = srv
        .post_json("/v1/jobs", json!({ "scene": small_scene(), "frames": 1 }))
        .await;
    assert_eq!(res.status(), 500);
    let header = res.headers()["x-request-id"].to_str().unwrap().to_string();
    let text = res.text().await.unwrap();
    let data_dir = srv.data_dir.to_str().unwrap();
    assert!(!text.contains(data_dir), "{text}");
    assert!(!text.contains("/jobs"), "{text}");
    let body: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(body["error"]["code"], "internal", "{body}");
    assert_eq!(body["error"]["message"], "internal error", "{body}");
    assert_eq!(body["error"]["request_id"], header.as_str(), "{body}");
    assert_eq!(header.len(), 16, "{header}");
    // Each request has its own id.
    let other = srv.get("/healthz").await;
    assert_ne!(other.headers()["x-request-id"].to_str().unwrap(), header);
    srv.stop().await;
}

async fn job_record(srv: &TestServer, url: &str) -> Value {
    srv.get(url).await.json().await.unwrap()
}

/// A job that fails on a server error records "internal error", not the path it could
/// not write: clients read job records.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_failed_job_record_names_no_server_path() {
    let srv = TestServer::start("jobpath", |_| {}).await;
    let res = srv
        .post_json(
            "/v1/jobs",
            json!({ "scene": small_scene(), "frames": 2_000, "outputs": ["glb"] }),
        )
        .await;
    assert_eq!(res.status(), 202);
    let job: Value = res.json().await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    let url = format!("/v1/jobs/{id}");
    let started = std::time::Instant::now();
    while job_record(&srv, &url).await["frames_done"]
        .as_u64()
        .unwrap()
        == 0
    {
        assert!(
            started.elapsed().as_secs() < 60,
            "the job never wrote a frame"
        );
        tokio::time::sleep(std::time::Duration::from_millis(10)).await;
    }
    // The job's directory becomes a file: its next write fails.
    let dir = srv.data_dir.join("jobs").join(&id);
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::write(&dir, b"not a directory").unwrap();
    let last = loop {
        let r = job_record(&srv, &url).await;
        if r["state"] != "running" && r["state"] != "queued" {
            break r;
        }
        assert!(
            started.elapsed().as_secs() < 120,
            "the job never stopped: {r}"
        );
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    };
    // Its record cannot be saved either: the job is corrupt (issue 13), and says so
    // without the path.
    assert_eq!(last["state"], "corrupt", "{last}");
    let error = last["error"].as_str().unwrap();
    assert!(
        !error.contains(srv.data_dir.to_str().unwrap()) && !error.contains(&id),
        "{last}"
    );
    srv.stop().await;
}

/// The bytes the output cache holds, from `/metrics`.
async fn cache_bytes(srv: &TestServer) -> u64 {
    let text = srv.get("/metrics").await.text().await.unwrap();
    text.lines()
        .find_map(|l| l.strip_prefix("toonwater_output_cache_bytes "))
        .expect("the cache gauge in /metrics")
        .parse()
        .unwrap()
}

/// `kernel` picks the surface's kernel on `mesh.glb` and `frame.png`: isotropic and
/// anisotropic meshes of one frame differ and are cached apart (the cache grows by each
/// once; asking again adds nothing and returns the same bytes), leaving it out means
/// anisotropic, and an unknown name is refused naming `kernel`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn kernel_picks_the_surface_and_is_cached_apart() {
    let srv = TestServer::start("kernel", |_| {}).await;
    let id = srv.create(json!({ "scene": small_scene() })).await;
    let res = srv
        .post_json(&format!("/v1/sessions/{id}/step"), json!({ "frames": 3 }))
        .await;
    assert_eq!(res.status(), 200);
    let mesh = |kernel: &str| {
        let url = format!("/v1/sessions/{id}/mesh.glb?cell_size=0.005{kernel}");
        let srv = &srv;
        async move {
            let res = srv.get(&url).await;
            assert_eq!(res.status(), 200, "{url}");
            res.bytes().await.unwrap()
        }
    };
    assert_eq!(cache_bytes(&srv).await, 0);
    let iso = mesh("&kernel=isotropic").await;
    assert_eq!(cache_bytes(&srv).await, iso.len() as u64);
    let aniso = mesh("&kernel=anisotropic").await;
    assert_ne!(iso, aniso, "the kernels give different meshes");
    let both = (iso.len() + aniso.len()) as u64;
    assert_eq!(cache_bytes(&srv).await, both, "each cached on its own");
    assert_eq!(mesh("").await, aniso, "anisotropic by default");
    assert_eq!(mesh("&kernel=isotropic").await, iso);
    assert_eq!(mesh("&kernel=anisotropic").await, aniso);
    assert_eq!(cache_bytes(&srv).await, both, "served from the cache");

    let frame = |kernel: &str| {
        let url = format!("/v1/sessions/{id}/frame.png?width=96&height=64&kernel={kernel}");
        let srv = &srv;
        async move {
            let res = srv.get(&url).await;
            assert_eq!(res.status(), 200, "{url}");
            let png = res.bytes().await.unwrap();
            image::load_from_memory(&png).unwrap().to_rgb8()
        }
    };
    assert_ne!(frame("isotropic").await, frame("anisotropic").await);

    for path in ["mesh.glb", "frame.png"] {
        let res = srv
            .get(&format!("/v1/sessions/{id}/{path}?kernel=gaussian"))
            .await;
        let body: Value = res.json().await.unwrap();
        let e = &body["error"];
        assert_eq!(e["field"], "kernel", "{path}: {body}");
        let message = e["message"].as_str().unwrap();
        assert!(message.contains("`gaussian`"), "{message}");
    }
    let res = srv
        .get(&format!("/v1/sessions/{id}/mesh.glb?kernel=gaussian"))
        .await;
    assert_eq!(error_of(res, 422).await.1.as_deref(), Some("kernel"));
    srv.stop().await;
}
