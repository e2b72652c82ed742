//! Bench command for the distributed mode (issue 15, "Scale, measured"): the same job run
//! by 1, 2 and 4 worker processes (one engine thread each) on PostgreSQL and a `file://`
//! store, rounds alternating the order, medians printed — once pipelined (segments of 10
//! frames) and once as a pure render fan-out (one segment, then every render at once:
//! the time from the chain's end to the last render); and the queue's overhead per task
//! (claim → done of an empty task, with the worker's reap and job read) from one
//! in-process worker.
//!
//! `TOONWATER_DATABASE_URL=postgres://… cargo run --release --example farm_scale --
//! [ROUNDS] [FRAMES]` (the `toonwater` binary must be built: `cargo build --release`;
//! `TOONWATER_BIN` overrides its path). Each run gets a fresh database, dropped after.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use sqlx::Connection as _;
use toonwater::farm::jobs::{Planning, Submitted};
use toonwater::farm::worker::{self, WorkerOptions};
use toonwater::farm::{Farm, FarmConfig};
use toonwater::server::owner::Owner;

struct Db {
    server: String,
    name: String,
    url: String,
}

async fn fresh_db(server: &str, tag: &str) -> Db {
    let name = format!("tw_bench_{tag}_{}", std::process::id());
    let mut conn = sqlx::PgConnection::connect(server).await.expect("database");
    let drop = format!("DROP DATABASE IF EXISTS \"{name}\" WITH (FORCE)");
    sqlx::raw_sql(sqlx::AssertSqlSafe(drop))
        .execute(&mut conn)
        .await
        .unwrap();
    let create = format!("CREATE DATABASE \"{name}\"");
    sqlx::raw_sql(sqlx::AssertSqlSafe(create))
        .execute(&mut conn)
        .await
        .unwrap();
    let base = server.rsplit_once('/').map_or(server, |(b, _)| b);
    Db {
        server: server.to_owned(),
        url: format!("{base}/{name}"),
        name,
    }
}

impl Db {
    async fn drop_db(self) {
        let mut conn = sqlx::PgConnection::connect(&self.server).await.unwrap();
        let drop = format!("DROP DATABASE IF EXISTS \"{}\" WITH (FORCE)", self.name);
        let _ = sqlx::raw_sql(sqlx::AssertSqlSafe(drop))
            .execute(&mut conn)
            .await;
    }
}

struct Kill(Vec<Child>);

impl Drop for Kill {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// One run of the job with `n` workers, the chain in segments of `segment` frames: (wall
/// s, render fan-out s: from the end of the chain to the last render, chain s: the
/// segments' summed time).
async fn run_job(server: &str, bin: &str, n: usize, frames: u64, segment: u64) -> (f64, f64, f64) {
    let db = fresh_db(server, &format!("w{n}")).await;
    let store = std::env::temp_dir().join(format!("tw-bench-store-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&store);
    let config = FarmConfig {
        database_url: Some(db.url.clone()),
        store_url: Some(format!("file://{}", store.display())),
    };
    let farm = Farm::connect(&config).await.unwrap().unwrap();
    let workers = Kill(
        (0..n)
            .map(|i| {
                Command::new(bin)
                    .args(["worker", "--name", &format!("bench-{i}"), "--threads", "1"])
                    .env("TOONWATER_DATABASE_URL", &db.url)
                    .env("TOONWATER_STORE_URL", config.store_url.as_ref().unwrap())
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .spawn()
                    .expect("TOONWATER_BIN: build the binary with `cargo build --release`")
            })
            .collect(),
    );
    // Let the workers connect before the clock starts.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let spec = serde_json::from_value(serde_json::json!({
        "preset": "drop", "frames": frames, "every": 1, "outputs": ["glb", "png"],
        "width": 1280, "height": 720
    }))
    .unwrap();
    let planning = Planning {
        segment_frames: segment,
        max_attempts: 3,
    };
    let start = Instant::now();
    let id = match farm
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
        Submitted::Created(r) | Submitted::Replayed(r) => r.record.id,
    };
    loop {
        let state: String = sqlx::query_scalar("SELECT state FROM jobs WHERE id = $1")
            .bind(&id)
            .fetch_one(&farm.pool)
            .await
            .unwrap();
        match state.as_str() {
            "done" => break,
            "failed" | "cancelled" => panic!("job {state}"),
            _ => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let (render_s, chain_s): (f64, f64) = sqlx::query_as(
        "SELECT extract(epoch FROM max(finished_at) FILTER (WHERE kind = 'render') \
                  - max(finished_at) FILTER (WHERE kind = 'segment'))::float8, \
                coalesce(sum(extract(epoch FROM finished_at - started_at)) \
                  FILTER (WHERE kind = 'segment'), 0)::float8 \
         FROM tasks WHERE job_id = $1",
    )
    .bind(&id)
    .fetch_one(&farm.pool)
    .await
    .unwrap();
    drop(workers);
    farm.pool.close().await;
    db.drop_db().await;
    let _ = std::fs::remove_dir_all(&store);
    (wall, render_s, chain_s)
}

/// Mean claim → done time of `count` empty tasks run by one in-process worker, ms.
async fn queue_overhead(server: &str, count: i64) -> f64 {
    let db = fresh_db(server, "noop").await;
    let store = std::env::temp_dir().join(format!("tw-bench-noop-{}", std::process::id()));
    let config = FarmConfig {
        database_url: Some(db.url.clone()),
        store_url: Some(format!("file://{}", store.display())),
    };
    let farm = Farm::connect(&config).await.unwrap().unwrap();
    sqlx::query(
        "INSERT INTO jobs (id, owner, spec, limits, state, frames_total, segment_frames, \
             body_sha256) \
         VALUES ('jnoop', 'anonymous', '{\"preset\": \"drop\", \"frames\": 1}', \
             '{\"max_particles\": 1, \"max_grid_cells\": 1, \"max_image_pixels\": 1}', \
             'running', 1, 1, '')",
    )
    .execute(&farm.pool)
    .await
    .unwrap();
    sqlx::query(
        "INSERT INTO tasks (job_id, kind, rank, seq, first_frame, last_frame, state, \
             max_attempts) \
         SELECT 'jnoop', 'noop', 1, g, g, g, 'ready', 3 FROM generate_series(1, $1) g",
    )
    .bind(count)
    .execute(&farm.pool)
    .await
    .unwrap();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let start = Instant::now();
    let w = tokio::spawn(worker::run(
        farm.clone(),
        WorkerOptions {
            name: "noop".into(),
            lease_s: 30.0,
            poll: Duration::from_millis(1),
        },
        async move {
            let _ = rx.await;
        },
    ));
    loop {
        let done: i64 = sqlx::query_scalar("SELECT count(*) FROM tasks WHERE state = 'done'")
            .fetch_one(&farm.pool)
            .await
            .unwrap();
        if done == count {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "{done} of {count} empty tasks done"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let per_task_ms = start.elapsed().as_secs_f64() * 1e3 / count as f64;
    let _ = tx.send(());
    let _ = w.await;
    farm.pool.close().await;
    db.drop_db().await;
    let _ = std::fs::remove_dir_all(&store);
    per_task_ms
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[tokio::main]
async fn main() {
    let server = std::env::var("TOONWATER_DATABASE_URL")
        .expect("set TOONWATER_DATABASE_URL to a PostgreSQL server (.ci/postgres.sh starts one)");
    let bin = std::env::var("TOONWATER_BIN").unwrap_or_else(|_| "target/release/toonwater".into());
    let mut args = std::env::args().skip(1);
    let rounds: usize = args.next().map_or(3, |a| a.parse().expect("ROUNDS"));
    let frames: u64 = args.next().map_or(40, |a| a.parse().expect("FRAMES"));
    let counts = [1usize, 2, 4];
    // Pipelined: segments of 10 frames, renders start as each segment lands. Fan-out: one
    // segment, so every render is ready at once when the chain ends.
    for (name, segment) in [("pipelined", 10), ("fan-out", frames)] {
        let mut results: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); counts.len()];
        for round in 0..rounds {
            let order: Vec<usize> = if round % 2 == 0 {
                (0..counts.len()).collect()
            } else {
                (0..counts.len()).rev().collect()
            };
            for i in order {
                let r = run_job(&server, &bin, counts[i], frames, segment).await;
                eprintln!("{name} round {round}: {} workers: {:.2} s", counts[i], r.0);
                results[i].push(r);
            }
        }
        println!(
            "\n{name}: drop, {frames} frames, glb + png 1280x720 every frame, segments of \
             {segment} frames; {rounds} rounds alternating, medians"
        );
        let fan_out = segment >= frames;
        if fan_out {
            println!("| workers | wall s | speed-up | fan-out s | fan-out speed-up | chain s |");
            println!("|---|---|---|---|---|---|");
        } else {
            println!("| workers | wall s | speed-up | chain s |");
            println!("|---|---|---|---|");
        }
        let base = median(results[0].iter().map(|r| r.0).collect());
        let base_fan = median(results[0].iter().map(|r| r.1).collect());
        for (i, n) in counts.iter().enumerate() {
            let wall = median(results[i].iter().map(|r| r.0).collect());
            let fan = median(results[i].iter().map(|r| r.1).collect());
            let chain = median(results[i].iter().map(|r| r.2).collect());
            if fan_out {
                println!(
                    "| {n} | {wall:.2} | {:.2}x | {fan:.2} | {:.2}x | {chain:.2} |",
                    base / wall,
                    base_fan / fan
                );
            } else {
                println!("| {n} | {wall:.2} | {:.2}x | {chain:.2} |", base / wall);
            }
        }
    }
    let overhead: Vec<f64> = {
        let mut v = Vec::new();
        for _ in 0..rounds {
            v.push(queue_overhead(&server, 500).await);
        }
        v
    };
    println!(
        "queue overhead (claim -> done of an empty task, one worker, 500 tasks): median {:.2} \
         ms per task",
        median(overhead)
    );
}
