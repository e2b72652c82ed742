//! Sessions beyond one node (issue 15): a session checkpointed to the store comes back
//! under its id when its node restarts, and a new session starts from it on another node;
//! both then step to the same bytes as a session that never stopped. Needs PostgreSQL;
//! ignored otherwise and run by name by `.ci/run`.

mod common;

use common::farm::TestDb;
use common::{TestServer, data_dir, error_of};
use serde_json::{Value, json};

async fn node(db: &TestDb, dir: &std::path::Path, name: &str) -> TestServer {
    let config = db.config(dir);
    let name = name.to_owned();
    TestServer::start_config(data_dir("farm-node"), move |c| {
        c.farm = config;
        c.node_name = Some(name);
    })
    .await
}

async fn step(srv: &TestServer, id: &str, frames: u64) {
    let res = srv
        .post_json(
            &format!("/v1/sessions/{id}/step"),
            json!({ "frames": frames }),
        )
        .await;
    assert_eq!(res.status(), 200, "{}", res.text().await.unwrap());
}

async fn particles(srv: &TestServer, id: &str) -> Vec<u8> {
    let res = srv
        .client
        .get(srv.url(&format!("/v1/sessions/{id}/particles")))
        .header("accept", "application/octet-stream")
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    res.bytes().await.unwrap().to_vec()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL (TOONWATER_TEST_DATABASE_URL); .ci/run starts one"]
async fn a_checkpointed_session_survives_its_node_and_moves_to_another_byte_identical() {
    let db = TestDb::new("sessions").await;
    let dir = data_dir("farm-sessions");
    // The reference: one session that never stops, 8 frames.
    let plain = TestServer::start("farm-sessions-plain", |_| {}).await;
    let reference = plain.create(json!({ "preset": "drop" })).await;
    step(&plain, &reference, 5).await;
    let at5 = particles(&plain, &reference).await;
    step(&plain, &reference, 3).await;
    let at8 = particles(&plain, &reference).await;
    // Without the distributed mode there is nowhere to put a checkpoint.
    let res = plain
        .client
        .post(plain.url(&format!("/v1/sessions/{reference}/checkpoint")))
        .send()
        .await
        .unwrap();
    error_of(res, 409).await;
    plain.stop().await;

    let n1 = node(&db, &dir, "n1").await;
    let id = n1.create(json!({ "preset": "drop" })).await;
    step(&n1, &id, 5).await;
    let res = n1
        .client
        .post(n1.url(&format!("/v1/sessions/{id}/checkpoint")))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 201);
    let saved: Value = res.json().await.unwrap();
    assert_eq!(
        (saved["session"].as_str(), saved["frame"].as_u64()),
        (Some(id.as_str()), Some(5))
    );
    step(&n1, &id, 2).await; // not checkpointed: lost with the node
    n1.stop().await;

    // The same node comes back: the session is there, under its id, at frame 5.
    let n1 = node(&db, &dir, "n1").await;
    let status: Value = n1
        .get(&format!("/v1/sessions/{id}"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(status["frame"], 5, "{status}");
    assert!(particles(&n1, &id).await == at5);
    step(&n1, &id, 3).await;
    assert!(
        particles(&n1, &id).await == at8,
        "restored session steps to the same bytes"
    );

    // Another node starts a new session from it.
    let n2 = node(&db, &dir, "n2").await;
    let res = n2
        .post_json("/v1/sessions", json!({ "checkpoint": id }))
        .await;
    assert_eq!(res.status(), 201, "{}", res.text().await.unwrap());
    let moved: Value = res.json().await.unwrap();
    let moved = moved["id"].as_str().unwrap().to_owned();
    assert_ne!(moved, id);
    step(&n2, &moved, 3).await;
    assert!(
        particles(&n2, &moved).await == at8,
        "moved session steps to the same bytes"
    );
    // A request for `id` that reaches n2 (as when a proxy's hash ring moves it there)
    // adopts it from its latest checkpoint, under its id.
    let adopted: Value = n2
        .get(&format!("/v1/sessions/{id}"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(
        (adopted["id"].as_str(), adopted["frame"].as_u64()),
        (Some(id.as_str()), Some(5))
    );
    step(&n2, &id, 3).await;
    assert!(
        particles(&n2, &id).await == at8,
        "adopted session steps to the same bytes"
    );
    // A session never checkpointed by hand has its first checkpoint from creation.
    let fresh = n1.create(json!({ "preset": "drop" })).await;
    let far: Value = n2
        .get(&format!("/v1/sessions/{fresh}"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(far["frame"], 0, "{far}");
    // Bad input names the field.
    let res = n2
        .post_json("/v1/sessions", json!({ "checkpoint": "snope" }))
        .await;
    let (_, field, _) = error_of(res, 422).await;
    assert_eq!(field.as_deref(), Some("checkpoint"));
    let res = n2
        .post_json(
            "/v1/sessions",
            json!({ "checkpoint": id, "preset": "drop" }),
        )
        .await;
    let (_, field, _) = error_of(res, 422).await;
    assert_eq!(field.as_deref(), Some("checkpoint"));
    // Deleting forgets it: the node's restart does not bring it back.
    assert_eq!(n1.delete(&format!("/v1/sessions/{id}")).await.status(), 204);
    n1.stop().await;
    let n1 = node(&db, &dir, "n1").await;
    assert_eq!(n1.get(&format!("/v1/sessions/{id}")).await.status(), 404);
    // n2 still holds the copy it adopted; its row is gone, so a restart forgets it.
    assert_eq!(n2.get(&format!("/v1/sessions/{id}")).await.status(), 200);
    n1.stop().await;
    n2.stop().await;
    db.drop_db().await;
}
