//! The distributed mode on an S3-compatible server (issue 15): create-if-absent writes,
//! and a job run by an in-process worker through `s3://`, whose archive equals an embedded
//! run's. Needs PostgreSQL and an S3 endpoint (`TOONWATER_TEST_S3_ENDPOINT`, e.g. moto's
//! server, which `.ci/run` starts); ignored otherwise and run by name.

mod common;

use std::time::Duration;

use common::farm::TestDb;
use common::{TestServer, data_dir};
use serde_json::{Value, json};
use toonwater::farm::worker::{self, WorkerOptions};
use toonwater::farm::{Farm, FarmConfig, Store};

fn endpoint() -> String {
    std::env::var("TOONWATER_TEST_S3_ENDPOINT").expect(
        "this test needs an S3-compatible server: set TOONWATER_TEST_S3_ENDPOINT \
         (e.g. `moto_server -p 55433` and http://127.0.0.1:55433)",
    )
}

/// Makes a fresh bucket and points the `AWS_*` variables at the endpoint.
async fn bucket(name: &str) -> String {
    let ep = endpoint();
    // SAFETY: set before any thread of this test binary reads the environment; this file
    // has one test.
    unsafe {
        std::env::set_var("AWS_ENDPOINT_URL", &ep);
        std::env::set_var("AWS_ALLOW_HTTP", "true");
        std::env::set_var("AWS_ACCESS_KEY_ID", "test");
        std::env::set_var("AWS_SECRET_ACCESS_KEY", "test");
        std::env::set_var("AWS_REGION", "us-east-1");
    }
    let res = reqwest::Client::new()
        .put(format!("{ep}/{name}"))
        .send()
        .await
        .unwrap();
    assert!(
        res.status().is_success(),
        "cannot make bucket: {}",
        res.status()
    );
    format!("s3://{name}/farm")
}

async fn archive(srv: &TestServer, id: &str) -> Vec<u8> {
    for _ in 0..3000 {
        let r: Value = srv
            .get(&format!("/v1/jobs/{id}"))
            .await
            .json()
            .await
            .unwrap();
        match r["state"].as_str() {
            Some("done") => {
                let res = srv.get(&format!("/v1/jobs/{id}/archive.tar")).await;
                assert_eq!(res.status(), 200);
                return res.bytes().await.unwrap().to_vec();
            }
            Some("failed" | "cancelled") => panic!("{r}"),
            _ => tokio::time::sleep(Duration::from_millis(100)).await,
        }
    }
    panic!("job {id} not done in 300 s");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL and an S3-compatible server; .ci/run starts both"]
async fn an_s3_store_writes_once_and_serves_a_job_identical_to_an_embedded_run() {
    let url = bucket(&format!("tw-{}", std::process::id())).await;
    let store = Store::open(&url).unwrap();
    assert!(store.put_new("probe/one", b"first".to_vec()).await.unwrap());
    assert!(
        !store
            .put_new("probe/one", b"second".to_vec())
            .await
            .unwrap()
    );
    assert_eq!(&store.get("probe/one").await.unwrap()[..], b"first");
    assert_eq!(store.size("probe/none").await.unwrap(), None);
    store.delete_prefix("probe/").await.unwrap();
    assert_eq!(store.size("probe/one").await.unwrap(), None);

    let db = TestDb::new("s3").await;
    let config = FarmConfig {
        database_url: Some(db.url.clone()),
        store_url: Some(url),
    };
    let farm = Farm::connect(&config).await.unwrap().unwrap();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let w = tokio::spawn(worker::run(
        farm.clone(),
        WorkerOptions {
            name: "s3-worker".into(),
            lease_s: 10.0,
            poll: Duration::from_millis(50),
        },
        async move {
            let _ = stop_rx.await;
        },
    ));
    let spec = json!({
        "preset": "drop", "frames": 8, "every": 4, "outputs": ["glb", "png"],
        "width": 320, "height": 180
    });
    let srv = TestServer::start_config(data_dir("farm-s3"), |c| c.farm = config).await;
    let id = srv.create_job(spec.clone()).await;
    let farm_tar = archive(&srv, &id).await;
    let single = TestServer::start("farm-s3-single", |_| {}).await;
    let sid = single.create_job(spec).await;
    let single_tar = archive(&single, &sid).await;
    assert!(farm_tar == single_tar, "s3 archive equals the embedded one");
    // Deleting the finished job removes its objects.
    assert_eq!(srv.delete(&format!("/v1/jobs/{id}")).await.status(), 204);
    assert_eq!(
        farm.store
            .size(&format!("jobs/{id}/files/archive.tar"))
            .await
            .unwrap(),
        None
    );
    let _ = stop_tx.send(());
    w.await.unwrap().unwrap();
    srv.stop().await;
    single.stop().await;
    farm.pool.close().await;
    db.drop_db().await;
}
