//! The distributed mode's queue on a real PostgreSQL (issue 15): idempotent submission,
//! leases that expire and fence stale attempts, retries away from the worker that failed,
//! `max_attempts`, cancel and resume keeping finished tasks. Ignored without a database:
//! `.ci/run` starts one and runs these by name.

mod common;

use std::time::Duration;

use common::farm::TestDb;
use common::{TestServer, data_dir, error_of};
use serde_json::{Value, json};
use toonwater::farm::Farm;
use toonwater::farm::plan::Kind;
use toonwater::farm::queue;
use toonwater::server::owner::Owner;

async fn submit(farm: &Farm, spec: Value, max_attempts: u32) -> String {
    let spec = serde_json::from_value(spec).unwrap();
    let planning = toonwater::farm::jobs::Planning {
        segment_frames: 10,
        max_attempts,
    };
    match farm
        .submit(
            spec,
            None,
            &Owner::local(),
            &Default::default(),
            &Default::default(),
            planning,
        )
        .await
        .unwrap()
    {
        toonwater::farm::jobs::Submitted::Created(r) => r.record.id,
        toonwater::farm::jobs::Submitted::Replayed(_) => unreachable!("no key given"),
    }
}

async fn register(farm: &Farm, name: &str) {
    sqlx::query("INSERT INTO workers (id, host, pid) VALUES ($1, 'test', 0)")
        .bind(name)
        .execute(&farm.pool)
        .await
        .unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL (TOONWATER_TEST_DATABASE_URL); .ci/run starts one"]
async fn an_idempotency_key_replays_its_job_and_refuses_another_body() {
    let db = TestDb::new("idem").await;
    let dir = data_dir("farm-idem");
    let config = db.config(&dir);
    let srv = TestServer::start_config(dir, |c| c.farm = config).await;
    let post = |key: &'static str, body: Value| {
        let srv = &srv;
        async move {
            srv.client
                .post(srv.url("/v1/jobs"))
                .header("idempotency-key", key)
                .json(&body)
                .send()
                .await
                .unwrap()
        }
    };
    let spec = json!({ "preset": "drop", "frames": 4 });
    let first = post("retry-me", spec.clone()).await;
    assert_eq!(first.status(), 202);
    let first: Value = first.json().await.unwrap();
    let again = post("retry-me", spec.clone()).await;
    assert_eq!(again.status(), 202);
    assert_eq!(again.headers()["idempotent-replayed"], "true");
    let again: Value = again.json().await.unwrap();
    assert_eq!(first["id"], again["id"]);
    let other = post("retry-me", json!({ "preset": "drop", "frames": 5 })).await;
    assert_eq!(other.status(), 409);
    let err: Value = other.json().await.unwrap();
    assert!(
        err["error"]["message"]
            .as_str()
            .unwrap()
            .contains("retry-me"),
        "{err}"
    );
    // A new key is a new job; the listing has both, once each.
    let third: Value = post("another", spec).await.json().await.unwrap();
    assert_ne!(third["id"], first["id"]);
    let list: Value = srv.get("/v1/jobs").await.json().await.unwrap();
    assert_eq!(list["jobs"].as_array().unwrap().len(), 2);
    // Bad input names the header.
    let res = srv
        .client
        .post(srv.url("/v1/jobs"))
        .header("idempotency-key", "x".repeat(300))
        .json(&json!({ "preset": "drop", "frames": 4 }))
        .send()
        .await
        .unwrap();
    let (code, field, _) = error_of(res, 422).await;
    assert_eq!(
        (code.as_str(), field.as_deref()),
        ("invalid_field", Some("Idempotency-Key"))
    );
    srv.stop().await;
    db.drop_db().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL (TOONWATER_TEST_DATABASE_URL); .ci/run starts one"]
async fn an_expired_lease_goes_to_another_worker_and_the_stale_attempt_changes_nothing() {
    let db = TestDb::new("lease").await;
    let farm = db.farm(&data_dir("farm-lease")).await;
    let job = submit(&farm, json!({ "preset": "drop", "frames": 3 }), 3).await;
    register(&farm, "a").await;
    register(&farm, "b").await;
    let a = queue::claim(&farm.pool, "a", 0.2, 60.0)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(
        (a.kind, a.attempt, a.job.as_str()),
        (Kind::Segment, 1, job.as_str())
    );
    // Nothing else is ready while the first segment runs.
    assert!(
        queue::claim(&farm.pool, "b", 0.2, 60.0)
            .await
            .unwrap()
            .is_none()
    );
    tokio::time::sleep(Duration::from_millis(400)).await;
    let b = queue::claim(&farm.pool, "b", 30.0, 60.0)
        .await
        .unwrap()
        .unwrap();
    assert_eq!((b.id, b.attempt), (a.id, 2));
    // The stale attempt can neither renew, complete nor fail it.
    assert!(!queue::heartbeat(&farm.pool, "a", &a, 30.0).await.unwrap());
    assert!(!queue::complete(&farm.pool, "a", &a, 0, 0.1).await.unwrap());
    queue::fail(&farm.pool, "a", &a, "late").await.unwrap();
    assert!(queue::heartbeat(&farm.pool, "b", &b, 30.0).await.unwrap());
    assert!(queue::complete(&farm.pool, "b", &b, 7, 0.1).await.unwrap());
    let outcomes: Vec<(i32, String, String)> = sqlx::query_as(
        "SELECT attempt, worker, outcome FROM attempts WHERE task_id = $1 ORDER BY attempt",
    )
    .bind(a.id)
    .fetch_all(&farm.pool)
    .await
    .unwrap();
    assert_eq!(
        outcomes,
        [
            (1, "a".into(), "expired".into()),
            (2, "b".into(), "done".into())
        ]
    );
    // Its renders are ready now (frames 1..=3), the archive is not.
    let next = queue::claim(&farm.pool, "a", 30.0, 60.0)
        .await
        .unwrap()
        .unwrap();
    assert_eq!((next.kind, next.first), (Kind::Render, 1));
    let rec = farm.record(&job, &Owner::local(), true).await.unwrap();
    let seg = &rec.tasks.as_ref().unwrap()[0];
    assert_eq!(
        seg.failed_workers,
        ["a"],
        "the worker whose lease ran out is remembered"
    );
    farm.pool.close().await;
    db.drop_db().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL (TOONWATER_TEST_DATABASE_URL); .ci/run starts one"]
async fn a_failing_task_avoids_its_worker_and_fails_the_job_after_max_attempts() {
    let db = TestDb::new("fail").await;
    let farm = db.farm(&data_dir("farm-fail")).await;
    let job = submit(&farm, json!({ "preset": "drop", "frames": 2 }), 3).await;
    register(&farm, "a").await;
    register(&farm, "b").await;
    let t = queue::claim(&farm.pool, "a", 30.0, 60.0)
        .await
        .unwrap()
        .unwrap();
    queue::fail(&farm.pool, "a", &t, "boom 1").await.unwrap();
    // `a` failed it and `b` is alive: `a` does not get it again.
    assert!(
        queue::claim(&farm.pool, "a", 30.0, 60.0)
            .await
            .unwrap()
            .is_none()
    );
    let t2 = queue::claim(&farm.pool, "b", 30.0, 60.0)
        .await
        .unwrap()
        .unwrap();
    assert_eq!((t2.id, t2.attempt), (t.id, 2));
    queue::fail(&farm.pool, "b", &t2, "boom 2").await.unwrap();
    // Everyone alive has failed it: it may go back to one of them.
    let t3 = queue::claim(&farm.pool, "a", 30.0, 60.0)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(t3.attempt, 3);
    queue::fail(&farm.pool, "a", &t3, "boom 3").await.unwrap();
    let rec = farm.record(&job, &Owner::local(), true).await.unwrap();
    assert_eq!(rec.record.state.name(), "failed");
    let error = rec.record.error.unwrap();
    assert!(
        error.contains("3 times") && error.contains("boom 3"),
        "{error}"
    );
    let tasks = rec.tasks.unwrap();
    assert_eq!(tasks[0].failed_workers, ["a", "b", "a"]);
    assert!(tasks[1..].iter().all(|t| t.state == "cancelled"));
    assert!(
        queue::claim(&farm.pool, "b", 30.0, 60.0)
            .await
            .unwrap()
            .is_none()
    );
    // Resume queues it again with fresh attempts.
    let resumed = farm.resume(&job, &Owner::local(), 3).await.unwrap();
    assert_eq!(resumed.record.state.name(), "queued");
    let t4 = queue::claim(&farm.pool, "a", 30.0, 60.0)
        .await
        .unwrap()
        .unwrap();
    assert_eq!((t4.id, t4.attempt), (t.id, 4));
    farm.pool.close().await;
    db.drop_db().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL (TOONWATER_TEST_DATABASE_URL); .ci/run starts one"]
async fn a_cancelled_job_resumes_with_its_finished_tasks_kept() {
    let db = TestDb::new("resume").await;
    let farm = db.farm(&data_dir("farm-resume")).await;
    let job = submit(&farm, json!({ "preset": "drop", "frames": 25 }), 3).await;
    register(&farm, "a").await;
    let seg = queue::claim(&farm.pool, "a", 30.0, 60.0)
        .await
        .unwrap()
        .unwrap();
    assert!(
        queue::complete(&farm.pool, "a", &seg, 0, 0.1)
            .await
            .unwrap()
    );
    let render = queue::claim(&farm.pool, "a", 30.0, 60.0)
        .await
        .unwrap()
        .unwrap();
    // Segment 1 outranks renders.
    assert_eq!((render.kind, render.seq), (Kind::Segment, 1));
    let cancelled = farm.remove(&job, &Owner::local()).await.unwrap().unwrap();
    assert_eq!(cancelled.record.state.name(), "cancelled");
    assert!(
        !queue::heartbeat(&farm.pool, "a", &render, 30.0)
            .await
            .unwrap()
    );
    assert!(
        !queue::complete(&farm.pool, "a", &render, 0, 0.1)
            .await
            .unwrap()
    );
    farm.resume(&job, &Owner::local(), 3).await.unwrap();
    let rec = farm.record(&job, &Owner::local(), true).await.unwrap();
    let states: Vec<(String, i64, String)> = rec
        .tasks
        .unwrap()
        .into_iter()
        .map(|t| (t.kind, t.first_frame, t.state))
        .collect();
    assert_eq!(states[0], ("segment".into(), 1, "done".into()));
    assert_eq!(states[1], ("segment".into(), 11, "ready".into()));
    assert_eq!(states[2], ("segment".into(), 21, "waiting".into()));
    assert!(
        states[3..13]
            .iter()
            .all(|s| s.0 == "render" && s.2 == "ready")
    );
    assert!(states[13..].iter().all(|s| s.2 == "waiting"));
    farm.pool.close().await;
    db.drop_db().await;
}
