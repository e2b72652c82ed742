//! Probes against a real server: a session's samples as JSON and CSV, the errors of a
//! bad request, a probe-less session, a bad probe in a scene, and a job's `probes.csv`.

mod common;

use common::{TestServer, error_of, small_scene};
use serde_json::{Value, json};
use std::time::Duration;

/// The small pool with a height probe in its middle and a pressure sensor on its floor.
fn probed_scene() -> Value {
    let mut scene = small_scene();
    scene["probes"] = json!([
        { "kind": "height", "name": "H", "position": [0.1, 0.1] },
        { "kind": "pressure", "name": "P", "position": [0.1, 0.1, 0.0], "normal": [0, 0, 1] }
    ]);
    scene
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_serves_its_probe_samples_as_json_and_csv() {
    let srv = TestServer::start("probes", |_| {}).await;
    let id = srv.create(json!({ "scene": probed_scene() })).await;
    let at = format!("/v1/sessions/{id}/probes");
    let res = srv
        .post_json(&format!("/v1/sessions/{id}/step"), json!({ "frames": 3 }))
        .await;
    assert_eq!(res.status(), 200);

    let res = srv.get(&at).await;
    assert_eq!(res.headers()["content-type"], "application/json");
    let v: Value = res.json().await.unwrap();
    assert_eq!(
        v["probes"][0],
        json!({ "name": "H", "kind": "height", "unit": "m" })
    );
    assert_eq!(v["probes"][1]["unit"], "Pa");
    assert_eq!(v["time"].as_array().unwrap().len(), 3, "{v}");
    let first = v["values"][0].as_array().unwrap();
    // The pool is 5 cm deep; its floor sensor is wet, so it has a value (the soft
    // `muller2003` pool's pressure is the solver's business, tested in the engine).
    assert!((first[0].as_f64().unwrap() - 0.05).abs() < 0.002, "{v}");
    assert!(first[1].as_f64().is_some_and(f64::is_finite), "{v}");

    for res in [
        srv.get(&format!("{at}?format=csv")).await,
        srv.client
            .get(srv.url(&at))
            .header("accept", "text/csv")
            .send()
            .await
            .unwrap(),
    ] {
        assert_eq!(res.status(), 200);
        assert_eq!(res.headers()["content-type"], "text/csv");
        let text = res.text().await.unwrap();
        assert!(text.starts_with("time_s,H_m,P_Pa\n"), "{text}");
        assert_eq!(text.lines().count(), 4, "{text}");
    }

    let (code, field, _) = error_of(srv.get(&format!("{at}?format=xml")).await, 422).await;
    assert_eq!(
        (code.as_str(), field.as_deref()),
        ("invalid_field", Some("format"))
    );
    let res = srv
        .client
        .get(srv.url(&at))
        .header("accept", "image/png")
        .send()
        .await
        .unwrap();
    assert_eq!(error_of(res, 406).await.0, "not_acceptable");

    let plain = srv.create(json!({ "scene": small_scene() })).await;
    let res = srv.get(&format!("/v1/sessions/{plain}/probes")).await;
    assert_eq!(error_of(res, 404).await.0, "not_found");
    let res = srv.get("/v1/sessions/snope/probes").await;
    assert_eq!(error_of(res, 404).await.0, "not_found");

    let mut bad = probed_scene();
    bad["probes"][1]["position"] = json!([0.1, 0.5, 0.0]);
    let res = srv.post_json("/v1/sessions", json!({ "scene": bad })).await;
    let (code, field, _) = error_of(res, 422).await;
    assert_eq!(code, "invalid_field");
    assert_eq!(field.as_deref(), Some("scene.probes[1].position"));
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_writes_its_probe_samples_to_probes_csv() {
    let srv = TestServer::start("probejob", |_| {}).await;
    let res = srv
        .post_json(
            "/v1/jobs",
            json!({ "scene": probed_scene(), "frames": 4, "every": 2, "outputs": ["glb"] }),
        )
        .await;
    assert_eq!(res.status(), 202);
    let id = res.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let mut last = Value::Null;
    for _ in 0..1200 {
        last = srv
            .get(&format!("/v1/jobs/{id}"))
            .await
            .json()
            .await
            .unwrap();
        if last["state"] != "queued" && last["state"] != "running" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(last["state"], "done", "{last}");
    let files: Vec<&str> = last["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert_eq!(files.last(), Some(&"probes.csv"), "{files:?}");
    let res = srv.get(&format!("/v1/jobs/{id}/files/probes.csv")).await;
    assert_eq!(res.headers()["content-type"], "text/csv");
    let text = res.text().await.unwrap();
    assert!(text.starts_with("time_s,H_m,P_Pa\n"), "{text}");
    assert_eq!(text.lines().count(), 5, "a row per frame: {text}");
    srv.stop().await;
}
