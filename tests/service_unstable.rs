//! A simulation that goes unstable says so everywhere with one message: the session's
//! status, its WebSocket stream (a text message, then close 1011), a step (409) and a job
//! (failed, with the message as its error).

mod common;

use common::TestServer;
use futures_util::StreamExt;
use serde_json::{Value, json};
use std::time::Duration;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::protocol::frame::coding::CloseCode;

/// The sloshing tank of issue 18 at 1 cm spacing (2,200 particles) with the paper's exact
/// solver (no artificial viscosity, no density diffusion) and water's viscosity: its energy
/// rises from the first frames and the simulation stops with `unstable` within 0.1 s.
fn unstable_slosh() -> Value {
    json!({
        "domain": { "min": [0, 0, 0], "max": [0.4, 0.05, 0.2] },
        "fluid": { "rest_density": 1000.0, "particle_spacing": 0.01, "kernel_ratio": 2.0,
                   "viscosity": 0.001, "stiffness": 200.0, "clamp_pressure": true,
                   "artificial_viscosity": 0.0, "density_diffusion": 0.0 },
        "solver": { "method": "muller2003", "frame_dt": 0.01 },
        "blocks": [{ "min": [0, 0, 0], "max": [0.4, 0.05, 0.1] },
                   { "min": [0, 0, 0.1], "max": [0.2, 0.05, 0.115] }]
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unstable_session_says_so_in_status_stream_step_and_job() {
    let srv = TestServer::start("unstable", |_| {}).await;
    let id = srv.create(json!({ "scene": unstable_slosh() })).await;
    let (mut ws, _) = tokio_tungstenite::connect_async(format!(
        "ws://{}/v1/sessions/{id}/stream?kind=particles&every=1",
        srv.addr
    ))
    .await
    .unwrap();
    srv.post_json(&format!("/v1/sessions/{id}/run"), json!({ "mode": "fast" }))
        .await;

    let (mut binaries, mut failure) = (0, None);
    let close = loop {
        let msg = tokio::time::timeout(Duration::from_secs(120), ws.next())
            .await
            .expect("a message within 120 s")
            .expect("the stream ends with a close frame")
            .unwrap();
        match msg {
            Message::Binary(_) => binaries += 1,
            Message::Text(t) => {
                let v: Value = serde_json::from_str(&t).unwrap();
                failure = Some(v["failure"].as_str().unwrap().to_string());
            }
            Message::Close(c) => break c.unwrap(),
            _ => {}
        }
    };
    assert_eq!(close.code, CloseCode::Error);
    assert!(binaries > 0, "frames were streamed before the failure");
    let failure = failure.expect("a failure message before the close");
    assert!(
        failure.starts_with("unstable at frame") && failure.contains("energy rose"),
        "{failure}"
    );
    assert!(failure.contains("fluid.artificial_viscosity"), "{failure}");

    // The run loop pauses once the failed step returns, just after the stream hears of it.
    let mut status = Value::Null;
    for _ in 0..200 {
        status = srv
            .get(&format!("/v1/sessions/{id}"))
            .await
            .json()
            .await
            .unwrap();
        if status["running"].is_null() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(
        status["failure"].as_str(),
        Some(failure.as_str()),
        "{status}"
    );
    assert!(
        status["running"].is_null(),
        "a failed session stops running: {status}"
    );
    let res = srv
        .post_json(&format!("/v1/sessions/{id}/step"), json!({ "frames": 1 }))
        .await;
    assert_eq!(res.status(), 409);
    let body: Value = res.json().await.unwrap();
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .contains(&failure),
        "{body}"
    );

    // A job of the same scene fails with the same message (the state is deterministic).
    let res = srv
        .post_json(
            "/v1/jobs",
            json!({ "scene": unstable_slosh(), "frames": 30, "every": 10, "outputs": ["glb"] }),
        )
        .await;
    assert_eq!(res.status(), 202, "{}", res.text().await.unwrap());
    let job: Value = res.json().await.unwrap();
    let job_id = job["id"].as_str().unwrap().to_string();
    let mut record = Value::Null;
    for _ in 0..2400 {
        record = srv
            .get(&format!("/v1/jobs/{job_id}"))
            .await
            .json()
            .await
            .unwrap();
        if record["state"] != "queued" && record["state"] != "running" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(record["state"], "failed", "{record}");
    assert_eq!(record["error"].as_str(), Some(failure.as_str()), "{record}");
    srv.stop().await;
}
