//! The database schema of the distributed mode, created (or checked) when a node connects.
//!
//! PostgreSQL is the system of record and the queue: `jobs`, their `tasks` (claimed with
//! `FOR UPDATE SKIP LOCKED` under a lease), every `attempts` row (which worker ran what,
//! how it ended), the `workers` and their heartbeats, checkpointed `sessions`, and the
//! bearer `tokens` of `serve --database-tokens` (their SHA-256 only).
//!
//! Versions: 1 had no `tokens`; 2 added it. A version-1 database is upgraded in place (the
//! table is created, nothing else changes); a binary refuses a database newer than it.

use sqlx::PgPool;

/// The schema version this binary writes; a database at another version is refused.
pub const SCHEMA_VERSION: i32 = 2;

/// An arbitrary constant: the advisory lock that serialises schema creation between nodes
/// starting at once.
const SCHEMA_LOCK: i64 = 0x746f_6f6e_7761_7472;

const DDL: &str = r#"
CREATE TABLE IF NOT EXISTS toonwater_schema (version integer NOT NULL);
CREATE TABLE IF NOT EXISTS jobs (
    id              text PRIMARY KEY,
    seq             bigserial,
    owner           text NOT NULL,
    spec            jsonb NOT NULL,
    limits          jsonb NOT NULL,
    state           text NOT NULL,
    error           text,
    frames_total    bigint NOT NULL,
    segment_frames  bigint NOT NULL,
    idempotency_key text,
    body_sha256     text NOT NULL,
    created_at      timestamptz NOT NULL DEFAULT now(),
    finished_at     timestamptz,
    UNIQUE (owner, idempotency_key)
);
CREATE TABLE IF NOT EXISTS tasks (
    id             bigserial PRIMARY KEY,
    job_id         text NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    kind           text NOT NULL,
    rank           integer NOT NULL,
    seq            bigint NOT NULL,
    first_frame    bigint NOT NULL,
    last_frame     bigint NOT NULL,
    state          text NOT NULL,
    attempts       integer NOT NULL DEFAULT 0,
    max_attempts   integer NOT NULL,
    worker         text,
    lease_until    timestamptz,
    failed_workers text[] NOT NULL DEFAULT '{}',
    last_error     text,
    started_at     timestamptz,
    finished_at    timestamptz,
    bytes          bigint NOT NULL DEFAULT 0
);
CREATE INDEX IF NOT EXISTS tasks_claimable ON tasks (rank, id) WHERE state IN ('ready', 'running');
CREATE INDEX IF NOT EXISTS tasks_of_job ON tasks (job_id, kind, seq);
CREATE TABLE IF NOT EXISTS attempts (
    task_id     bigint NOT NULL REFERENCES tasks(id) ON DELETE CASCADE,
    attempt     integer NOT NULL,
    worker      text NOT NULL,
    started_at  timestamptz NOT NULL DEFAULT now(),
    finished_at timestamptz,
    outcome     text NOT NULL DEFAULT 'running',
    error       text,
    PRIMARY KEY (task_id, attempt)
);
CREATE TABLE IF NOT EXISTS workers (
    id           text PRIMARY KEY,
    host         text NOT NULL,
    pid          integer NOT NULL,
    started_at   timestamptz NOT NULL DEFAULT now(),
    heartbeat_at timestamptz NOT NULL DEFAULT now(),
    current_task bigint,
    tasks_done   bigint NOT NULL DEFAULT 0,
    busy_s       double precision NOT NULL DEFAULT 0,
    stopped      boolean NOT NULL DEFAULT false
);
CREATE TABLE IF NOT EXISTS tokens (
    digest      text PRIMARY KEY,
    owner       text NOT NULL,
    role        text NOT NULL CHECK (role IN ('user', 'admin')),
    created_at  timestamptz NOT NULL DEFAULT now(),
    revoked_at  timestamptz
);
CREATE TABLE IF NOT EXISTS sessions (
    id          text PRIMARY KEY,
    owner       text NOT NULL,
    node        text NOT NULL,
    frame       bigint NOT NULL,
    checkpoint  text NOT NULL,
    saved_at    timestamptz NOT NULL DEFAULT now()
);
"#;

/// Creates the schema if it is missing and checks its version.
pub async fn migrate(pool: &PgPool) -> Result<(), sqlx::Error> {
    let mut tx = pool.begin().await?;
    sqlx::query("SELECT pg_advisory_xact_lock($1)")
        .bind(SCHEMA_LOCK)
        .execute(&mut *tx)
        .await?;
    sqlx::raw_sql(DDL).execute(&mut *tx).await?;
    let found: Option<i32> = sqlx::query_scalar("SELECT version FROM toonwater_schema LIMIT 1")
        .fetch_optional(&mut *tx)
        .await?;
    match found {
        None => {
            sqlx::query("INSERT INTO toonwater_schema (version) VALUES ($1)")
                .bind(SCHEMA_VERSION)
                .execute(&mut *tx)
                .await?;
        }
        Some(v) if v == SCHEMA_VERSION => {}
        // The DDL above has just added what version 1 lacked.
        Some(1) => {
            sqlx::query("UPDATE toonwater_schema SET version = $1")
                .bind(SCHEMA_VERSION)
                .execute(&mut *tx)
                .await?;
        }
        Some(v) => {
            return Err(sqlx::Error::Protocol(format!(
                "the database's toonwater schema is version {v}; this binary uses version \
                 {SCHEMA_VERSION}"
            )));
        }
    }
    tx.commit().await
}
