//! The contract and the router agree: `api/openapi.yaml` lists exactly the paths the router
//! serves, and each path answers exactly the methods the spec gives it.

mod common;

use std::collections::{BTreeMap, BTreeSet};

use common::TestServer;

const METHODS: [&str; 5] = ["get", "post", "put", "patch", "delete"];

/// Paths and their methods from the spec. The spec's layout is fixed (two-space indents),
/// so a line scan reads it without a YAML parser.
fn spec_paths() -> BTreeMap<String, BTreeSet<String>> {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/api/openapi.yaml")).unwrap();
    let mut out = BTreeMap::new();
    let mut in_paths = false;
    let mut current: Option<String> = None;
    for line in text.lines() {
        if !line.starts_with(' ') {
            in_paths = line == "paths:";
            continue;
        }
        if !in_paths {
            continue;
        }
        if let Some(p) = line.strip_prefix("  /").and_then(|p| p.strip_suffix(':')) {
            let path = format!("/{p}");
            out.insert(path.clone(), BTreeSet::new());
            current = Some(path);
        } else if let Some(m) = line
            .strip_prefix("    ")
            .and_then(|m| m.strip_suffix(':'))
            .filter(|m| METHODS.contains(m))
        {
            out.get_mut(current.as_ref().unwrap())
                .unwrap()
                .insert(m.to_string());
        }
    }
    out
}

#[test]
fn the_spec_and_the_router_list_the_same_paths() {
    let spec: BTreeSet<String> = spec_paths().into_keys().collect();
    let router: BTreeSet<String> = toonwater::server::routes::routes()
        .into_iter()
        .map(|(p, _)| p.to_string())
        .collect();
    assert!(spec.len() >= 15, "{spec:?}");
    assert_eq!(spec, router, "spec paths vs router paths");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_path_answers_exactly_the_methods_the_spec_gives_it() {
    let srv = TestServer::start("openapi", |_| {}).await;
    for (path, methods) in spec_paths() {
        // Unknown ids: a routed request answers 404 `not_found` from its handler, never 405.
        let url = srv.url(&path.replace("{id}", "x0").replace("{name}", "x0"));
        for m in METHODS {
            let method = reqwest::Method::from_bytes(m.to_uppercase().as_bytes()).unwrap();
            let res = srv.client.request(method, &url).send().await.unwrap();
            let status = res.status().as_u16();
            if methods.contains(m) {
                assert_ne!(status, 405, "{m} {path} is in the spec but not routed");
                assert!(status < 500, "{m} {path}: {status}");
            } else {
                assert_eq!(status, 405, "{m} {path} is routed but not in the spec");
            }
        }
    }
    srv.stop().await;
}
