//! Issue 13, "State lost or resurrected": DELETE that stays deleted across restarts, jobs
//! on a broken disk, corrupt records, no server paths in answers, retention, the
//! archive's manifest and owners of old records. Disk faults are made with a non-empty
//! directory where a file must go: a rename over it fails even for root.

mod common;

use std::path::Path;
use std::time::Duration;

use common::{TestServer, error_of, small_scene};
use serde_json::{Value, json};

async fn record(srv: &TestServer, id: &str) -> Value {
    srv.get(&format!("/v1/jobs/{id}"))
        .await
        .json()
        .await
        .unwrap()
}

async fn wait_for(srv: &TestServer, id: &str, done: impl Fn(&Value) -> bool) -> Value {
    for _ in 0..1200 {
        let r = record(srv, id).await;
        if done(&r) {
            return r;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    panic!("job {id} did not get there: {:?}", record(srv, id).await);
}

async fn post_job(srv: &TestServer, spec: Value) -> String {
    let res = srv.post_json("/v1/jobs", spec).await;
    assert_eq!(res.status(), 202, "{}", res.text().await.unwrap());
    let v: Value = res.json().await.unwrap();
    v["id"].as_str().unwrap().to_string()
}

fn finished(r: &Value) -> bool {
    !matches!(r["state"].as_str(), Some("queued" | "running"))
}

/// Names in `dir` ending in `.tmp`.
fn temp_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

/// Makes `path` a non-empty directory, so no file can be renamed over it.
fn block(path: &Path) {
    loop {
        let _ = std::fs::remove_file(path);
        if std::fs::create_dir(path).is_ok() {
            break;
        }
    }
    std::fs::write(path.join("blocker"), b"").unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_delete_within_50ms_no_longer_resurrects_cancelled_jobs_after_restart() {
    let dir = common::data_dir("double-delete");
    let srv = TestServer::start_in(dir.clone(), |_| {}).await;
    let mut ids = Vec::new();
    for _ in 0..4 {
        ids.push(post_job(&srv, json!({ "scene": small_scene(), "frames": 2000 })).await);
    }
    for id in &ids {
        wait_for(&srv, id, |r| r["state"] == "running").await;
        let url = srv.url(&format!("/v1/jobs/{id}"));
        let first = srv.client.delete(&url).send().await.unwrap();
        assert_eq!(first.status(), 200);
        let second = srv.client.delete(&url).send().await.unwrap();
        assert_eq!(second.status(), 204, "the cancelled job is removed");
        let third = srv.client.delete(&url).send().await.unwrap();
        assert_eq!(third.status(), 404);
    }
    // Let the cancelled runs finish their frames.
    tokio::time::sleep(Duration::from_millis(500)).await;
    srv.stop().await;
    let srv = TestServer::start_in(dir.clone(), |_| {}).await;
    let list: Value = srv.get("/v1/jobs").await.json().await.unwrap();
    assert_eq!(list["jobs"], json!([]), "nothing comes back");
    let left: Vec<_> = std::fs::read_dir(dir.join("jobs")).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_failing_on_a_broken_disk_says_failed_on_disk_too_leaves_no_tmp_and_resumes() {
    let dir = common::data_dir("broken-disk");
    let srv = TestServer::start_in(dir.clone(), |_| {}).await;
    let id = post_job(&srv, json!({ "scene": small_scene(), "frames": 60 })).await;
    let job_dir = dir.join("jobs").join(&id);
    block(&job_dir.join("frame_000030.glb"));
    let r = wait_for(&srv, &id, finished).await;
    assert_eq!(r["state"], "failed", "{r}");
    assert_eq!(r["frames_done"], 29);
    let error = r["error"].as_str().unwrap();
    assert!(
        !error.contains(dir.to_str().unwrap()),
        "no server path: {error}"
    );
    let on_disk: Value =
        serde_json::from_slice(&std::fs::read(job_dir.join("job.json")).unwrap()).unwrap();
    assert_eq!(
        on_disk["state"], "failed",
        "job.json says what the API says"
    );
    assert_eq!(temp_files(&job_dir), Vec::<String>::new());
    // The 409 of a job without archive names the state in the API's words.
    let res = srv.get(&format!("/v1/jobs/{id}/archive.tar")).await;
    let v: Value = res.json().await.unwrap();
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("is failed"),
        "{v}"
    );

    // Once the disk is fixed, resume goes on without a restart.
    std::fs::remove_dir_all(job_dir.join("frame_000030.glb")).unwrap();
    let res = srv
        .client
        .post(srv.url(&format!("/v1/jobs/{id}/resume")))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 202, "{}", res.text().await.unwrap());
    let r = wait_for(&srv, &id, finished).await;
    assert_eq!(r["state"], "done", "{r}");
    assert_eq!(r["files"].as_array().unwrap().len(), 60);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unwritable_job_record_marks_that_job_corrupt_and_the_server_goes_on() {
    let dir = common::data_dir("unwritable-record");
    let srv = TestServer::start_in(dir.clone(), |_| {}).await;
    let id = post_job(&srv, json!({ "preset": "drop", "frames": 2000 })).await;
    wait_for(&srv, &id, |r| r["frames_done"].as_u64() >= Some(1)).await;
    block(&dir.join("jobs").join(&id).join("job.json"));
    let r = wait_for(&srv, &id, finished).await;
    assert_eq!(r["state"], "corrupt", "{r}");
    let error = r["error"].as_str().unwrap();
    assert!(
        !error.contains(dir.to_str().unwrap()) && !error.contains("job.json/"),
        "{error}"
    );
    // The run's last save may still be failing: what survives it is what counts.
    let job_dir = dir.join("jobs").join(&id);
    let mut left = temp_files(&job_dir);
    for _ in 0..100 {
        if left.is_empty() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
        left = temp_files(&job_dir);
    }
    assert_eq!(left, Vec::<String>::new());
    // Other work goes on.
    let other = post_job(&srv, json!({ "scene": small_scene(), "frames": 2 })).await;
    assert_eq!(wait_for(&srv, &other, finished).await["state"], "done");
    srv.stop().await;

    // A record that cannot be read does not stop the next start either: it is listed as
    // corrupt, and DELETE removes it.
    std::fs::create_dir_all(dir.join("jobs/jgarbage")).unwrap();
    std::fs::write(dir.join("jobs/jgarbage/job.json"), b"{ not json").unwrap();
    let srv = TestServer::start_in(dir.clone(), |_| {}).await;
    let list: Value = srv.get("/v1/jobs").await.json().await.unwrap();
    let state = |id: &str| {
        list["jobs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|j| j["id"] == id)
            .map(|j| j["state"].clone())
    };
    assert_eq!(state(&id), Some(json!("corrupt")));
    assert_eq!(state("jgarbage"), Some(json!("corrupt")));
    assert_eq!(state(&other), Some(json!("done")));
    let (code, _, _) = error_of(
        srv.client
            .post(srv.url("/v1/jobs/jgarbage/resume"))
            .send()
            .await
            .unwrap(),
        409,
    )
    .await;
    assert_eq!(code, "conflict");
    for id in [id.as_str(), "jgarbage"] {
        let res = srv.delete(&format!("/v1/jobs/{id}")).await;
        assert_eq!(res.status(), 204);
        assert!(!dir.join("jobs").join(id).exists());
    }
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn post_jobs_on_a_broken_disk_answers_500_without_the_server_path() {
    let dir = common::data_dir("broken-create");
    let srv = TestServer::start_in(dir.clone(), |_| {}).await;
    // Once it answers, the jobs directory exists.
    assert_eq!(srv.get("/healthz").await.status(), 200);
    std::fs::remove_dir_all(dir.join("jobs")).unwrap();
    std::fs::write(dir.join("jobs"), b"not a directory").unwrap();
    let res = srv
        .post_json("/v1/jobs", json!({ "scene": small_scene(), "frames": 1 }))
        .await;
    assert_eq!(res.status(), 500);
    let text = res.text().await.unwrap();
    assert!(
        !text.contains(dir.to_str().unwrap()) && !text.contains("/jobs"),
        "{text}"
    );
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["error"]["message"], "internal error");
    assert!(v["error"]["request_id"].is_string(), "{v}");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn finished_jobs_no_longer_pile_up_retention_by_age_and_bytes() {
    let dir = common::data_dir("retention");
    let spec = json!({ "scene": small_scene(), "frames": 3 });
    let srv = TestServer::start_config(dir.clone(), |c| c.retention.job_max_bytes = 0).await;
    let a = post_job(&srv, spec.clone()).await;
    let bytes = wait_for(&srv, &a, finished).await["bytes"]
        .as_u64()
        .unwrap();
    assert!(bytes > 0);
    let old = post_job(&srv, spec.clone()).await;
    wait_for(&srv, &old, finished).await;
    srv.stop().await;
    // Age: a record from long ago goes at the next start.
    let path = dir.join("jobs").join(&old).join("job.json");
    let mut r: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    r["created_unix_s"] = json!(1000);
    std::fs::write(&path, serde_json::to_vec(&r).unwrap()).unwrap();
    // Bytes: room for one and a half jobs; the next one to finish pushes out the oldest.
    let srv =
        TestServer::start_config(dir.clone(), |c| c.retention.job_max_bytes = bytes * 3 / 2).await;
    assert_eq!(record(&srv, &old).await["error"]["code"], "not_found");
    assert!(!dir.join("jobs").join(&old).exists());
    assert_eq!(record(&srv, &a).await["state"], "done");
    let b = post_job(&srv, spec).await;
    wait_for(&srv, &b, finished).await;
    let list: Value = srv.get("/v1/jobs").await.json().await.unwrap();
    let ids: Vec<_> = list["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["id"].clone())
        .collect();
    assert_eq!(ids, [json!(b)]);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_runs_of_one_spec_give_the_same_archive_with_a_manifest_of_its_files() {
    let srv = TestServer::start("archive-manifest", |_| {}).await;
    let spec = json!({ "scene": small_scene(), "frames": 2 });
    let a = post_job(&srv, spec.clone()).await;
    let b = post_job(&srv, spec).await;
    let mut archives = Vec::new();
    for id in [&a, &b] {
        assert_eq!(wait_for(&srv, id, finished).await["state"], "done");
        let bytes = srv
            .get(&format!("/v1/jobs/{id}/archive.tar"))
            .await
            .bytes()
            .await
            .unwrap();
        archives.push(bytes);
    }
    assert!(
        archives[0] == archives[1],
        "the archive depends only on the spec"
    );
    let mut archive = tar::Archive::new(&archives[0][..]);
    let mut manifest = None;
    let mut sizes = Vec::new();
    for entry in archive.entries().unwrap() {
        let mut entry = entry.unwrap();
        if entry.path().unwrap().to_str() == Some("manifest.json") {
            manifest = Some(serde_json::from_reader::<_, Value>(&mut entry).unwrap());
        } else {
            sizes.push(entry.header().size().unwrap());
        }
    }
    let manifest = manifest.expect("manifest.json in the archive");
    let listed: Vec<u64> = manifest["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["bytes"].as_u64().unwrap())
        .collect();
    assert_eq!(listed, sizes);
    assert_eq!(manifest["spec"]["frames"], 2);
    // Served as a tar through files/ too.
    let res = srv.get(&format!("/v1/jobs/{a}/files/archive.tar")).await;
    assert_eq!(res.headers()["content-type"], "application/x-tar");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn old_job_records_without_an_owner_stay_readable_as_the_anonymous_owners() {
    let dir = common::data_dir("old-owner");
    let srv = TestServer::start_in(dir.clone(), |_| {}).await;
    let id = post_job(&srv, json!({ "scene": small_scene(), "frames": 1 })).await;
    wait_for(&srv, &id, finished).await;
    srv.stop().await;
    let path = dir.join("jobs").join(&id).join("job.json");
    let mut r: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    r.as_object_mut().unwrap().remove("owner");
    r.as_object_mut().unwrap().remove("bytes");
    std::fs::write(&path, serde_json::to_vec(&r).unwrap()).unwrap();

    let srv = TestServer::start_in(dir.clone(), |_| {}).await;
    let r = record(&srv, &id).await;
    assert_eq!(
        (r["state"].clone(), r["owner"].clone()),
        (json!("done"), json!("anonymous"))
    );
    assert!(r["bytes"].as_u64().unwrap() > 0, "counted again at start");
    srv.stop().await;
}
