//! Tokens in the database (issue 13, "bearer tokens from a token file or, in distributed
//! mode, the database"): `toonwater token NAME --database-url` adds a token that a server
//! with `--database-tokens` accepts, for its owner only; `--revoke` makes every server
//! refuse it within one refresh; and a version-1 database is upgraded to the tokens table.
//! Needs PostgreSQL; ignored otherwise and run by name by `.ci/run`.

mod common;

use std::process::Command;
use std::time::Duration;

use common::farm::TestDb;
use common::{TestServer, data_dir, small_scene};
use serde_json::{Value, json};
use sqlx::Connection as _;

const BIN: &str = env!("CARGO_BIN_EXE_toonwater");

/// `toonwater token ARGS --database-url URL`: its stdout, after checking it succeeded.
fn token_cli(db: &TestDb, args: &[&str]) -> String {
    let out = Command::new(BIN)
        .arg("token")
        .args(args)
        .args(["--database-url", &db.url])
        .env_remove("TOONWATER_DATABASE_URL")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "token {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

async fn get(srv: &TestServer, path: &str, token: Option<&str>) -> reqwest::Response {
    let mut req = srv.client.get(srv.url(path));
    if let Some(t) = token {
        req = req.bearer_auth(t);
    }
    req.send().await.unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL (TOONWATER_TEST_DATABASE_URL); .ci/run starts one"]
async fn database_tokens_are_added_checked_per_owner_and_revoked_by_the_cli() {
    let db = TestDb::new("tokens").await;
    let alice = token_cli(&db, &["alice"]).trim().to_string();
    let ops = token_cli(&db, &["ops", "--admin"]).trim().to_string();
    assert_eq!(alice.len(), 64, "{alice}");
    assert_ne!(alice, ops);
    let list = token_cli(&db, &["--list"]);
    assert!(
        list.contains(" alice user ") && list.contains(" ops admin "),
        "{list}"
    );
    assert!(
        !list.contains(&alice),
        "the list shows ids, never tokens: {list}"
    );

    // The database keeps only the digest.
    let mut conn = sqlx::PgConnection::connect(&db.url).await.unwrap();
    let stored: Vec<String> = sqlx::query_scalar("SELECT digest FROM tokens")
        .fetch_all(&mut conn)
        .await
        .unwrap();
    assert!(stored.contains(&toonwater::server::auth::digest_hex(&alice)));
    assert!(!stored.contains(&alice));

    let dir = data_dir("farm-tokens");
    let config = db.config(&dir);
    let srv = TestServer::start_config(data_dir("farm-tokens-node"), move |c| {
        c.farm = config;
        c.access.database_tokens = true;
    })
    .await;
    assert_eq!(get(&srv, "/v1/sessions", None).await.status(), 401);
    assert_eq!(
        get(&srv, "/v1/sessions", Some(&"0".repeat(64)))
            .await
            .status(),
        401
    );
    let res = srv
        .client
        .post(srv.url("/v1/sessions"))
        .bearer_auth(&alice)
        .json(&json!({ "scene": small_scene() }))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 201, "{}", res.text().await.unwrap());
    let id = res.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let mine: Value = get(&srv, "/v1/sessions", Some(&alice))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(mine["sessions"][0]["id"], id.as_str(), "{mine}");
    // The admin sees alice's session and /metrics; alice does not get /metrics.
    let all: Value = get(&srv, "/v1/sessions", Some(&ops))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(all["sessions"].as_array().unwrap().len(), 1, "{all}");
    assert_eq!(get(&srv, "/metrics", Some(&ops)).await.status(), 200);
    assert_eq!(get(&srv, "/metrics", Some(&alice)).await.status(), 403);

    // A token added while the server runs is accepted once the server reads the table
    // again; a revoked one is refused from then on.
    let bob = token_cli(&db, &["bob"]).trim().to_string();
    token_cli(&db, &["--revoke", "alice"]);
    let refresh = toonwater::farm::tokens::REFRESH;
    let mut states = (0, 0);
    for _ in 0..(3 * refresh.as_millis() / 100) {
        states = (
            get(&srv, "/v1/sessions", Some(&alice))
                .await
                .status()
                .as_u16(),
            get(&srv, "/v1/sessions", Some(&bob))
                .await
                .status()
                .as_u16(),
        );
        if states == (401, 200) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert_eq!(states, (401, 200), "alice revoked, bob added");
    let list = token_cli(&db, &["--list"]);
    let alice_line = list.lines().find(|l| l.contains(" alice ")).unwrap();
    assert!(!alice_line.ends_with(" -"), "revoked has a time: {list}");
    // Revoking nothing is an error naming what was asked.
    let out = Command::new(BIN)
        .args(["token", "--revoke", "nobody", "--database-url", &db.url])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--revoke nobody"));

    srv.stop().await;
    conn.close().await.unwrap();
    db.drop_db().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL (TOONWATER_TEST_DATABASE_URL); .ci/run starts one"]
async fn database_tokens_schema_version_1_is_upgraded_and_a_newer_one_refused() {
    use toonwater::farm::schema::{SCHEMA_VERSION, migrate};
    let db = TestDb::new("tokens_schema").await;
    let pool = sqlx::PgPool::connect(&db.url).await.unwrap();
    migrate(&pool).await.unwrap();
    // What a version-1 node left: no tokens table.
    sqlx::raw_sql("DROP TABLE tokens; UPDATE toonwater_schema SET version = 1")
        .execute(&pool)
        .await
        .unwrap();
    migrate(&pool).await.unwrap();
    let version: i32 = sqlx::query_scalar("SELECT version FROM toonwater_schema")
        .fetch_one(&pool)
        .await
        .unwrap();
    assert_eq!(version, SCHEMA_VERSION);
    assert_eq!(SCHEMA_VERSION, 2);
    let rows: i64 = sqlx::query_scalar("SELECT count(*) FROM tokens")
        .fetch_one(&pool)
        .await
        .unwrap();
    assert_eq!(rows, 0);
    sqlx::raw_sql("UPDATE toonwater_schema SET version = 3")
        .execute(&pool)
        .await
        .unwrap();
    let e = migrate(&pool).await.unwrap_err().to_string();
    assert!(e.contains("version 3"), "{e}");
    pool.close().await;
    db.drop_db().await;
}
