//! Issue 15's end-to-end check, with real processes on loopback: one API node and three
//! workers on PostgreSQL and a `file://` store render a job; one worker is killed with
//! SIGKILL mid-task (frozen first, and killed only while its task is still its own) and
//! the API node is killed and started again once; the job completes
//! and its archive is byte-identical to a single-process (embedded) run of the same job.
//! Ignored without a database: `.ci/run` starts one and runs it by name.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::data_dir;
use common::farm::TestDb;
use serde_json::{Value, json};

const BIN: &str = env!("CARGO_BIN_EXE_toonwater");

/// A child process killed when dropped.
struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `toonwater serve` and returns it with its base URL (read from its first line).
fn serve(args: &[&str], envs: &[(&str, String)]) -> (Proc, String) {
    let mut cmd = Command::new(BIN);
    cmd.arg("serve").args(["--addr", "127.0.0.1:0"]).args(args);
    cmd.env_remove("TOONWATER_DATABASE_URL")
        .env_remove("TOONWATER_STORE_URL");
    for (k, v) in envs {
        cmd.env(k, v);
    }
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line
        .trim()
        .strip_prefix("toonwater serving on ")
        .unwrap_or_else(|| panic!("unexpected first line `{line}`"))
        .to_owned();
    (Proc(child), url)
}

fn worker(name: &str, envs: &[(&str, String)]) -> Proc {
    let mut cmd = Command::new(BIN);
    cmd.args([
        "worker",
        "--name",
        name,
        "--lease-s",
        "1.5",
        "--threads",
        "1",
    ]);
    for (k, v) in envs {
        cmd.env(k, v);
    }
    Proc(
        cmd.stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

fn signal(sig: &str, pid: &str) {
    let ok = Command::new("kill")
        .args([sig, pid])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {sig} {pid}");
}

async fn get(client: &reqwest::Client, url: &str) -> Value {
    client.get(url).send().await.unwrap().json().await.unwrap()
}

async fn wait_done(client: &reqwest::Client, base: &str, id: &str, limit: Duration) -> Value {
    let start = Instant::now();
    loop {
        let r = get(client, &format!("{base}/v1/jobs/{id}")).await;
        match r["state"].as_str() {
            Some("done") => return r,
            Some("failed" | "cancelled") => panic!("job ended {r}"),
            _ => {}
        }
        assert!(start.elapsed() < limit, "not done in {limit:?}: {r}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn archive(client: &reqwest::Client, base: &str, id: &str) -> Vec<u8> {
    let res = client
        .get(format!("{base}/v1/jobs/{id}/archive.tar"))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    res.bytes().await.unwrap().to_vec()
}

fn spec() -> Value {
    json!({
        "preset": "drop", "frames": 36, "every": 2, "outputs": ["glb", "png"],
        "width": 480, "height": 270
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL (TOONWATER_TEST_DATABASE_URL); .ci/run starts one"]
async fn three_workers_survive_a_killed_worker_and_a_restarted_api_node_byte_identical() {
    let db = TestDb::new("e2e").await;
    let dir = data_dir("farm-e2e");
    let envs = [
        ("TOONWATER_DATABASE_URL", db.url.clone()),
        (
            "TOONWATER_STORE_URL",
            format!("file://{}", dir.join("store").display()),
        ),
    ];
    let client = reqwest::Client::new();
    let api_dir = dir.join("api").display().to_string();
    let (mut api, base) = serve(&["--data-dir", &api_dir, "--segment-frames", "6"], &envs);
    let mut workers: Vec<(String, Proc)> = ["w1", "w2", "w3"]
        .iter()
        .map(|n| (n.to_string(), worker(n, &envs)))
        .collect();
    let created: Value = client
        .post(format!("{base}/v1/jobs"))
        .json(&spec())
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let id = created["id"].as_str().unwrap().to_owned();

    // Kill a worker while it holds a task, once the job is under way. The worker is
    // frozen (SIGSTOP) first and killed (SIGKILL) only if its task is still running as
    // its attempt: then the kill is certainly mid-task, however fast tasks are.
    let start = Instant::now();
    let (victim, mut killed) = loop {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no worker caught mid-task"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
        let job = get(&client, &format!("{base}/v1/jobs/{id}")).await;
        if job["progress"]["segments_done"].as_u64().unwrap() < 1 {
            continue;
        }
        let w = get(&client, &format!("{base}/v1/workers")).await;
        let Some(busy) = w["workers"]
            .as_array()
            .unwrap()
            .iter()
            .find(|w| w["current_task"].is_object())
        else {
            continue;
        };
        let name = busy["id"].as_str().unwrap().to_owned();
        let task = busy["current_task"]["id"].as_i64().unwrap();
        let at = workers.iter().position(|(n, _)| *n == name).unwrap();
        let pid = workers[at].1.0.id().to_string();
        signal("-STOP", &pid);
        let job = get(&client, &format!("{base}/v1/jobs/{id}")).await;
        let held =
            job["tasks"].as_array().unwrap().iter().any(|t| {
                t["id"] == task && t["state"] == "running" && t["worker"] == name.as_str()
            });
        if held {
            let (_, proc_) = workers.remove(at);
            break (name, proc_);
        }
        signal("-CONT", &pid);
    };
    killed.0.kill().unwrap(); // SIGKILL
    killed.0.wait().unwrap();

    // The API node goes down hard too, and comes back on another port.
    api.0.kill().unwrap();
    api.0.wait().unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let (_api2, base) = serve(&["--data-dir", &api_dir, "--segment-frames", "6"], &envs);
    let done = wait_done(&client, &base, &id, Duration::from_secs(300)).await;
    let tasks = done["tasks"].as_array().unwrap();
    assert!(
        tasks.iter().any(|t| t["attempts"].as_i64().unwrap() >= 2
            && t["failed_workers"]
                .as_array()
                .unwrap()
                .contains(&json!(victim))),
        "the killed worker's task was redone elsewhere: {done}"
    );
    assert!(tasks.iter().all(|t| t["state"] == "done"));
    let w = get(&client, &format!("{base}/v1/workers")).await;
    let listed = w["workers"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["id"] == victim.as_str())
        .unwrap()
        .clone();
    assert_ne!(
        listed["state"], "stopped",
        "it was killed, not stopped: {listed}"
    );
    let farm_tar = archive(&client, &base, &id).await;

    // The same job in one process, no database.
    let (_single, single) = serve(
        &["--data-dir", &dir.join("single").display().to_string()],
        &[],
    );
    let created: Value = client
        .post(format!("{single}/v1/jobs"))
        .json(&spec())
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let sid = created["id"].as_str().unwrap().to_owned();
    wait_done(&client, &single, &sid, Duration::from_secs(300)).await;
    let single_tar = archive(&client, &single, &sid).await;
    assert_eq!(farm_tar.len(), single_tar.len());
    assert!(
        farm_tar == single_tar,
        "the farm's archive is byte-identical"
    );
    drop(workers);
    drop(_api2);
    db.drop_db().await;
}
