//! The distributed mode: jobs on PostgreSQL and object storage, run by workers anywhere.
//!
//! # Layout
//! - `schema`: the tables, created when a node connects.
//! - `plan`: a job as tasks (a chain of simulation segments, a render per written frame,
//!   an archive) and the store keys they use.
//! - `queue`: claim under a lease, heartbeat, complete, fail.
//! - `exec`: what a worker does with a task; `state`: checkpoints in the store.
//! - `worker`: the worker loop (`toonwater worker`).
//! - `jobs`: the API node's side: submission with idempotency keys, status with per-task
//!   state, cancel, downloads from the store; `workers`: `GET /v1/workers`.
//! - `store`: the object store (`file://` or `s3://`); `tokens`: bearer tokens in the
//!   database (`serve --database-tokens`, `toonwater token --database-url`).
//!
//! The simulation is deterministic to the byte, so any worker can redo any task and write
//! the same bytes: outputs are written create-if-absent and a lost lease only costs time.

pub mod exec;
pub mod jobs;
pub mod plan;
pub mod queue;
pub mod schema;
pub mod sessions;
pub mod state;
pub mod store;
pub mod tokens;
pub mod worker;
pub mod workers;

use sqlx::postgres::PgPoolOptions;

pub use store::Store;

/// Where the distributed mode keeps its state: flags shared by `serve` and `worker`.
#[derive(Clone, Debug, Default, clap::Args)]
pub struct FarmConfig {
    /// PostgreSQL URL (`postgres://user@host/db`): switches `serve` to the distributed
    /// mode (needs `--store-url` too); required by `worker`.
    #[arg(long, env = "TOONWATER_DATABASE_URL")]
    pub database_url: Option<String>,
    /// Object store for checkpoints and outputs: `file:///shared/dir` or
    /// `s3://bucket[/prefix]` (S3 settings from `AWS_*` variables).
    #[arg(long, env = "TOONWATER_STORE_URL")]
    pub store_url: Option<String>,
}

/// Why the distributed mode cannot start.
#[derive(Debug, thiserror::Error)]
pub enum FarmError {
    /// One of the two flags without the other.
    #[error("--database-url and --store-url go together: give both or neither")]
    Half,
    /// The database cannot be reached or its schema is another version.
    #[error("database (--database-url): {0}")]
    Database(#[from] sqlx::Error),
    /// The store cannot be opened.
    #[error(transparent)]
    Store(#[from] store::StoreError),
}

/// A connection to the farm: the database pool and the store.
#[derive(Clone, Debug)]
pub struct Farm {
    /// The database.
    pub pool: sqlx::PgPool,
    /// The object store.
    pub store: Store,
}

impl Farm {
    /// Connects as `config` says; `None` when neither flag is given (the embedded mode).
    pub async fn connect(config: &FarmConfig) -> Result<Option<Farm>, FarmError> {
        let (db, store) = match (&config.database_url, &config.store_url) {
            (None, None) => return Ok(None),
            (Some(db), Some(store)) => (db, store),
            _ => return Err(FarmError::Half),
        };
        let store = Store::open(store)?;
        let pool = PgPoolOptions::new()
            .max_connections(8)
            .acquire_timeout(std::time::Duration::from_secs(10))
            .connect(db)
            .await?;
        schema::migrate(&pool).await?;
        Ok(Some(Farm { pool, store }))
    }
}

/// A database error as the API answers it: 503 while the pool cannot get a connection
/// (the database is away: try again), else 500 with the detail in the log.
pub(crate) fn db(e: sqlx::Error) -> crate::server::error::ApiError {
    use crate::server::error::ApiError;
    match e {
        sqlx::Error::PoolTimedOut => ApiError::Status {
            status: axum::http::StatusCode::SERVICE_UNAVAILABLE,
            code: "unavailable",
            message: "the database is not answering; try again".into(),
        },
        e => ApiError::Internal(format!("database: {e}")),
    }
}
