//! A bounded fuzz target over the router in-process (issue 13, "a fuzz target over scene
//! JSON and query strings"): mutated scene documents, step bodies and job specs, and
//! generated query strings on every output route, sent with `oneshot`. Whatever comes in,
//! the answer is never a 5xx, never a panic, and every 4xx has the documented error shape.
//! The default test runs a few dozen cases; the ignored one runs for
//! `TOONWATER_FUZZ_SECONDS` (default 120) and `.ci/run` names it.

mod common;

use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use axum::Router;
use axum::body::Body;
use axum::http::{Method, Request};
use proptest::prelude::*;
use proptest::test_runner::{Config as RunConfig, TestCaseError, TestRunner};
use serde_json::{Value, json};
use tower::ServiceExt;

/// The codes the spec's Error schema allows.
const CODES: [&str; 16] = [
    "invalid_json",
    "invalid_field",
    "limit_exceeded",
    "not_found",
    "conflict",
    "simulation_failed",
    "unprocessable",
    "unsupported_media_type",
    "not_acceptable",
    "method_not_allowed",
    "bad_request",
    "host_not_allowed",
    "unauthorized",
    "forbidden",
    "not_implemented",
    "internal",
];

/// Answers seen, by status class (index 2: 2xx, 4: 4xx), so a run can show it reached
/// both the handlers and their refusals.
static SEEN: [AtomicUsize; 6] = [const { AtomicUsize::new(0) }; 6];

/// One router for every case (sessions and jobs accumulate under its limits, kept small
/// so that no valid case computes for long), its runtime, and a session to query.
struct Target {
    runtime: tokio::runtime::Runtime,
    app: Router,
    session: String,
}

fn target() -> &'static Target {
    static TARGET: OnceLock<Target> = OnceLock::new();
    TARGET.get_or_init(|| {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        let mut config = toonwater::server::Config {
            data_dir: common::data_dir("fuzz"),
            ..toonwater::server::Config::default()
        };
        let l = &mut config.limits;
        l.max_particles = 20_000;
        l.max_total_particles = 60_000;
        l.max_frames_per_step = 3;
        l.max_frames_per_job = 2;
        l.max_image_pixels = 256 * 256;
        l.max_output_bytes = 4 << 20;
        l.max_grid_cells = 2_000_000;
        l.max_step_work = 20_000_000;
        l.request_timeout_s = 20;
        let (app, session) = runtime.block_on(async {
            // The sender lives as long as the process: the server never shuts down.
            let (tx, rx) = tokio::sync::watch::channel(false);
            std::mem::forget(tx);
            let state = toonwater::server::state(config, rx).unwrap();
            let app = toonwater::server::app(state);
            let (status, body) = send(
                &app,
                Method::POST,
                "/v1/sessions",
                Some(json!({ "scene": common::small_scene() }).to_string()),
            )
            .await;
            assert_eq!(status, 201, "{body:?}");
            let id = body.unwrap()["id"].as_str().unwrap().to_string();
            let (status, _) = send(
                &app,
                Method::POST,
                &format!("/v1/sessions/{id}/step"),
                Some(r#"{"frames":1}"#.into()),
            )
            .await;
            assert_eq!(status, 200);
            (app, id)
        });
        Target {
            runtime,
            app,
            session: session.to_string(),
        }
    })
}

/// Sends one request; returns the status and the JSON body, if it is JSON. Panics (a
/// failed case) on a 5xx or a 4xx without the error shape.
async fn send(
    app: &Router,
    method: Method,
    uri: &str,
    body: Option<String>,
) -> (u16, Option<Value>) {
    let mut req = Request::builder()
        .method(method)
        .uri(uri)
        .header("host", "127.0.0.1");
    if body.is_some() {
        req = req.header("content-type", "application/json");
    }
    let req = req.body(body.map_or_else(Body::empty, Body::from)).unwrap();
    let res = app.clone().oneshot(req).await.unwrap();
    let status = res.status().as_u16();
    SEEN[usize::from(status / 100).min(5)].fetch_add(1, Ordering::Relaxed);
    let json_type = res
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .is_some_and(|t| t.starts_with("application/json"));
    let bytes = axum::body::to_bytes(res.into_body(), 64 << 20)
        .await
        .unwrap();
    assert!(
        status < 500,
        "{uri}: {status} {}",
        String::from_utf8_lossy(&bytes)
    );
    let parsed = if json_type {
        serde_json::from_slice::<Value>(&bytes).ok()
    } else {
        None
    };
    if status >= 400 {
        let v = parsed
            .as_ref()
            .unwrap_or_else(|| panic!("{uri}: {status} without a JSON body"));
        let code = v["error"]["code"].as_str().unwrap_or_default();
        assert!(CODES.contains(&code), "{uri}: {status} {v}");
        assert!(
            v["error"]["message"]
                .as_str()
                .is_some_and(|m| !m.is_empty()),
            "{uri}: {status} {v}"
        );
    }
    (status, parsed)
}

/// Values a mutation puts in a document: each JSON type and the edges of numbers.
fn odd_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        prop_oneof![
            Just(0.0),
            Just(-0.0),
            Just(1e-300),
            Just(1e300),
            Just(-1.0),
            Just(f64::MAX),
            any::<f64>()
        ]
        .prop_map(|f| json!(f)),
        (0u64..4).prop_map(|n| json!(n)),
        "[a-z_]{0,12}".prop_map(Value::from),
        Just(json!([])),
        Just(json!([0, 0, 0])),
        Just(json!([1e9, -1e9, 0.5])),
        Just(json!({})),
        Just(json!({ "shape": "ball", "center": [0.1, 0.1, 0.1], "radius": 0.05 })),
    ]
}

/// One change to a document: where (a seed picking a node), what, and with what.
#[derive(Clone, Debug)]
enum Mutation {
    /// Replace a node with a value.
    Set(u32, Value),
    /// Remove a member of an object or an item of an array.
    Remove(u32),
    /// Add a member (known or unknown name) to an object.
    Add(u32, String, Value),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let names = prop_oneof![
        Just("domain".to_string()),
        Just("fluid".to_string()),
        Just("solver".to_string()),
        Just("blocks".to_string()),
        Just("emitters".to_string()),
        Just("obstacles".to_string()),
        Just("probes".to_string()),
        Just("quality".to_string()),
        Just("max_substeps".to_string()),
        "[a-z_]{1,10}",
    ];
    prop_oneof![
        (any::<u32>(), odd_value()).prop_map(|(at, v)| Mutation::Set(at, v)),
        any::<u32>().prop_map(Mutation::Remove),
        (any::<u32>(), names, odd_value()).prop_map(|(at, k, v)| Mutation::Add(at, k, v)),
    ]
}

/// Every node of `v` in preorder, by index, as a JSON pointer.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    out.push(at.clone());
    match v {
        Value::Object(m) => m
            .iter()
            .for_each(|(k, c)| pointers(c, format!("{at}/{k}"), out)),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, c)| pointers(c, format!("{at}/{i}"), out)),
        _ => {}
    }
}

fn apply(doc: &mut Value, m: &Mutation) {
    let mut all = Vec::new();
    pointers(doc, String::new(), &mut all);
    let pick = |seed: u32| all[seed as usize % all.len()].clone();
    match m {
        Mutation::Set(at, v) => {
            if let Some(node) = doc.pointer_mut(&pick(*at)) {
                *node = v.clone();
            }
        }
        Mutation::Remove(at) => {
            let path = pick(*at);
            let Some((parent, last)) = path.rsplit_once('/') else {
                return;
            };
            match doc.pointer_mut(parent) {
                Some(Value::Object(m)) => {
                    m.remove(last);
                }
                Some(Value::Array(a)) => {
                    if let Ok(i) = last.parse::<usize>()
                        && i < a.len()
                    {
                        a.remove(i);
                    }
                }
                _ => {}
            }
        }
        Mutation::Add(at, k, v) => {
            if let Some(Value::Object(m)) = doc.pointer_mut(&pick(*at)) {
                m.insert(k.clone(), v.clone());
            }
        }
    }
}

/// A request body: a mutated document, sometimes with its text cut or spliced.
#[derive(Clone, Debug)]
struct BodyCase {
    route: u8,
    mutations: Vec<Mutation>,
    cut: Option<(u16, String)>,
}

fn body_case() -> impl Strategy<Value = BodyCase> {
    (
        0u8..4,
        prop::collection::vec(mutation(), 1..5),
        prop::option::weighted(0.2, (any::<u16>(), "[ -~]{0,3}")),
    )
        .prop_map(|(route, mutations, cut)| BodyCase {
            route,
            mutations,
            cut,
        })
}

/// Sends a body case; a session or job it made is deleted again.
async fn run_body(t: &Target, case: &BodyCase) {
    let (path, mut doc) = match case.route {
        0 => (
            "/v1/sessions".to_string(),
            json!({ "scene": common::small_scene() }),
        ),
        1 => (
            "/v1/sessions".to_string(),
            json!({ "preset": "drop", "overrides": { "fluid": { "stiffness": 30 } } }),
        ),
        2 => (
            format!("/v1/sessions/{}/step", t.session),
            json!({ "frames": 1 }),
        ),
        _ => (
            "/v1/jobs".to_string(),
            json!({ "scene": common::small_scene(), "frames": 1, "every": 1 }),
        ),
    };
    for m in &case.mutations {
        apply(&mut doc, m);
    }
    let mut text = doc.to_string();
    if let Some((at, splice)) = &case.cut {
        let mut at = *at as usize % (text.len() + 1);
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        text.truncate(at);
        text.push_str(splice);
    }
    let (status, body) = send(&t.app, Method::POST, &path, Some(text)).await;
    if status == 201 || status == 202 {
        let id = body
            .as_ref()
            .and_then(|b| b["id"].as_str())
            .unwrap_or_default();
        let kind = if case.route == 3 { "jobs" } else { "sessions" };
        send(&t.app, Method::DELETE, &format!("/v1/{kind}/{id}"), None).await;
    }
}

/// A query string on one of the GET routes.
#[derive(Clone, Debug)]
struct QueryCase {
    route: u8,
    pairs: Vec<(String, String)>,
    raw: Option<String>,
}

fn query_case() -> impl Strategy<Value = QueryCase> {
    let key = prop_oneof![
        Just("cell_size"),
        Just("kernel_radius"),
        Just("iso"),
        Just("smoothing"),
        Just("width"),
        Just("height"),
        Just("camera"),
        Just("style"),
        Just("speed"),
        Just("every"),
        Just("kind"),
        Just("frame"),
        Just("format"),
        Just("foo"),
    ]
    .prop_map(str::to_string);
    let value = prop_oneof![
        (0u32..5000).prop_map(|n| n.to_string()),
        any::<f64>().prop_map(|f| f.to_string()),
        Just("0.001".to_string()),
        Just("1e-9".to_string()),
        Just("-1".to_string()),
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("99999999999999999999999".to_string()),
        Just(String::new()),
        Just("front".to_string()),
        Just("%7B%22outline_px%22%3A2%7D".to_string()),
        Just("%7B%22outline_px%22%3A1e9%7D".to_string()),
        Just("%00%ff%zz".to_string()),
        "[a-zA-Z0-9%+._-]{0,16}",
    ];
    (
        0u8..8,
        prop::collection::vec((key, value), 0..5),
        prop::option::weighted(0.2, "[!-~]{0,40}"),
    )
        .prop_map(|(route, pairs, raw)| QueryCase { route, pairs, raw })
}

async fn run_query(t: &Target, case: &QueryCase) {
    let s = &t.session;
    let path = match case.route {
        0 => format!("/v1/sessions/{s}/mesh.glb"),
        1 => format!("/v1/sessions/{s}/frame.png"),
        2 => format!("/v1/sessions/{s}/particles"),
        3 => format!("/v1/sessions/{s}/probes"),
        4 => "/v1/presets/drop".to_string(),
        5 => "/v1/sessions".to_string(),
        6 => "/v1/jobs".to_string(),
        _ => format!("/v1/sessions/{s}"),
    };
    let mut query: Vec<String> = case.pairs.iter().map(|(k, v)| format!("{k}={v}")).collect();
    if let Some(raw) = &case.raw {
        query.push(raw.replace('#', "%23"));
    }
    let uri = format!("{path}?{}", query.join("&"));
    // A query the URI grammar refuses never reaches a router (hyper answers it): skip.
    if uri.parse::<axum::http::Uri>().is_err() {
        return;
    }
    send(&t.app, Method::GET, &uri, None).await;
}

/// Runs `cases` generated cases of both kinds through the target, stopping at `deadline`.
fn fuzz(cases: u32, deadline: Option<Instant>) {
    let t = target();
    let mut runner = TestRunner::new(RunConfig {
        cases,
        failure_persistence: None,
        ..RunConfig::default()
    });
    let (bodies, queries) = (body_case(), query_case());
    let check = |f: &dyn Fn()| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
            .map_err(|_| TestCaseError::fail("a request failed its check (see the panic above)"))
    };
    for i in 0..cases {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            eprintln!("fuzz: {i} cases of each kind before the deadline");
            break;
        }
        let body = bodies.new_tree(&mut runner).unwrap();
        let result = runner.run_one(body, |case| {
            check(&|| t.runtime.block_on(run_body(t, &case)))
        });
        assert!(result.is_ok(), "body case failed (shrunk): {result:?}");
        let query = queries.new_tree(&mut runner).unwrap();
        let result = runner.run_one(query, |case| {
            check(&|| t.runtime.block_on(run_query(t, &case)))
        });
        assert!(result.is_ok(), "query case failed (shrunk): {result:?}");
    }
    report();
}

/// Prints the answers by class and checks the cases reached past validation and were
/// refused too: a target that only ever answers one way tests little.
fn report() {
    let seen: Vec<usize> = SEEN.iter().map(|c| c.load(Ordering::Relaxed)).collect();
    eprintln!("fuzz: answers 2xx {}, 4xx {}", seen[2], seen[4]);
    assert!(seen[2] > 0 && seen[4] > 0, "{seen:?}");
}

#[test]
fn fuzz_scene_json_and_query_strings_never_5xx_and_4xx_have_the_error_shape() {
    fuzz(40, None);
}

#[test]
#[ignore = "heavy: fuzzes for TOONWATER_FUZZ_SECONDS (default 120 s)"]
fn fuzz_scene_json_and_query_strings_for_a_bounded_time() {
    let seconds: u64 = std::env::var("TOONWATER_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(120);
    fuzz(
        u32::MAX,
        Some(Instant::now() + Duration::from_secs(seconds)),
    );
}
