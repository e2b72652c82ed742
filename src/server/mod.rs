//! The service: sessions over HTTP and WebSocket, render jobs, limits and errors.
//!
//! # Layout
//! - [`run`] serves an [`app`] on a listener until a shutdown future resolves, so tests
//!   start and stop real servers on port 0.
//! - `config`: flags and environment variables (address, data directory, limits).
//! - `error`: [`ApiError`], the one error type, and its JSON shape; `request_id`: the id
//!   every response carries and every server error is logged under.
//! - `extract`: JSON and query extractors whose rejections use that shape.
//! - `sessions`: the session store; `cache`: snapshots and the server-wide output cache;
//!   `outputs`: particles and meshes; `render`: frames.
//! - `compute`: the bounded pool all CPU work runs on; `listen`: the accept loop, with
//!   the connection cap and header timeouts; `parse_errors`: the request head's limits,
//!   and the error shape on what hyper refuses itself.
//! - `routes`: the route table and the handlers; `stream`: the WebSocket stream;
//!   `ws_guard`: what a stream's client may send.
//! - `jobs`: render jobs in the data directory (`job_frames`: a job's frames, which stop
//!   between substeps); `durable`: fsynced atomic writes;
//!   `retention`: how long finished jobs stay; `metrics`: `/metrics`; `expiry`: idle
//!   sessions;
//!   `shutdown`: SIGINT/SIGTERM.
//! - Security (docs/service.md, "Security"): `access` (the flags and the refusal to serve
//!   off loopback without tokens), `auth` (bearer tokens, the middleware), `owner` (who a
//!   request acts for), `host` (the `Host` allow-list), `cors`, `quota` (per-owner quotas
//!   and rate limit), `cpu_rate` (the rate limit in compute seconds), `ids` (random ids).

pub mod access;
pub mod archive;
pub mod auth;
pub mod cache;
pub mod compute;
pub mod config;
mod cors;
pub mod cpu_rate;
pub mod durable;
pub mod error;
pub mod expiry;
pub mod extract;
pub mod host;
pub mod ids;
pub mod job_frames;
pub mod job_progress;
pub mod jobs;
pub mod listen;
pub mod metrics;
pub mod outputs;
pub mod owner;
mod parse_errors;
pub mod quota;
pub mod render;
pub mod request_id;
pub mod retention;
pub mod routes;
pub mod scene_input;
pub mod sessions;
pub mod shutdown;
pub mod stream;
pub mod ws_guard;

use std::future::Future;
use std::sync::Arc;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::StatusCode;
use tokio::net::TcpListener;
use tokio::sync::{Semaphore, watch};
use tower_http::compression::CompressionLayer;
use tower_http::compression::predicate::{DefaultPredicate, Predicate};
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::{DefaultMakeSpan, DefaultOnResponse, TraceLayer};
use tracing::Level;

pub use config::{Config, ServerLimits};
pub use error::ApiError;

use cache::OutputCache;
use compute::Compute;
use jobs::Jobs;
use metrics::Metrics;
use sessions::Sessions;

/// Everything handlers share.
pub struct Inner {
    /// The configuration the server runs with.
    pub config: Config,
    /// Tokens, the `Host` allow-list and the per-owner rate limit.
    pub access: access::Access,
    /// Live sessions.
    pub sessions: Sessions,
    /// Jobs, live and reloaded from the data directory.
    pub jobs: Arc<Jobs>,
    /// The distributed mode's database and store: when set, jobs live there and workers
    /// run them (`jobs` stays empty).
    pub farm: Option<crate::farm::Farm>,
    /// This node's name (`--node-name`, default the host name).
    pub node: String,
    /// The CPU pool.
    pub compute: Compute,
    /// Encoded meshes and frames of every session, under `max_cache_bytes`.
    pub outputs: Arc<OutputCache>,
    /// Counters for `/metrics`.
    pub metrics: Metrics,
    /// One permit per open stream.
    pub streams: Arc<Semaphore>,
    /// Becomes true when the server shuts down.
    pub shutdown: watch::Receiver<bool>,
}

impl Inner {
    /// The session `id` if `owner` sees it. In the distributed mode a session this node
    /// does not hold but whose checkpoint is in the store is adopted: restored here under
    /// its id at its latest checkpoint, and recorded as this node's. A proxy that hashes
    /// on the session id thus moves sessions with its ring (docs/deployment.md).
    pub async fn session(
        self: &Arc<Self>,
        id: &str,
        owner: &owner::Owner,
    ) -> Result<Arc<sessions::Session>, ApiError> {
        let missing = match self.sessions.get(id, owner) {
            Ok(s) => return Ok(s),
            Err(e) => e,
        };
        let Some(farm) = &self.farm else {
            return Err(missing);
        };
        let Some((row_owner, frame, bytes)) = farm.adoptable(id, owner).await? else {
            return Err(missing);
        };
        match self.restore_session(bytes, id, &row_owner).await {
            Ok(session) => {
                farm.claim_session(id, &self.node).await?;
                tracing::info!(session = %id, frame, "session adopted from its checkpoint");
                Ok(session)
            }
            // Another request adopted it first.
            Err(ApiError::Conflict(_)) => self.sessions.get(id, owner),
            Err(e) => Err(e),
        }
    }

    /// Restores a checkpoint as session `id` of the owner named `owner` (on the compute
    /// pool): the one way in for a restart's and an adoption's sessions.
    pub async fn restore_session(
        self: &Arc<Self>,
        bytes: Vec<u8>,
        id: &str,
        owner: &str,
    ) -> Result<Arc<sessions::Session>, ApiError> {
        let (state, id, owner) = (self.clone(), id.to_owned(), owner::Owner::of_record(owner));
        self.compute
            .run(move || {
                let limits = state.config.limits.scene_limits();
                let sim = crate::farm::state::load(&bytes, &limits).map_err(ApiError::Conflict)?;
                state.sessions.restore_blocking(sim, Some(id), &owner)
            })
            .await
    }

    /// Stores the current frame of `session` as its latest checkpoint (distributed mode).
    pub async fn checkpoint_session(
        &self,
        farm: &crate::farm::Farm,
        session: &Arc<sessions::Session>,
    ) -> Result<crate::farm::sessions::Saved, ApiError> {
        let s = session.clone();
        let (frame, bytes) = self.compute.run(move || s.checkpoint_blocking()).await?;
        farm.save_session(&session.id, &session.owner, &self.node, frame, bytes)
            .await
    }

    /// Deletes session `id` if `owner` sees it (404 otherwise) and drops its cached
    /// outputs: the cache budget is server-wide, so a gone session must not hold it.
    pub fn remove_session(&self, id: &str, owner: &owner::Owner) -> Result<(), ApiError> {
        self.sessions.remove(id, owner)?;
        self.outputs.forget(id);
        Ok(())
    }
}

/// Shared state handed to every handler.
pub type AppState = Arc<Inner>;

/// Builds the state for a server listening on `config.addr`: reads the token file
/// (refusing to serve off loopback without one) and the data directory's jobs (marking
/// unfinished ones interrupted) and applies job retention. `shutdown` becomes true when the
/// server stops.
pub fn state(config: Config, shutdown: watch::Receiver<bool>) -> std::io::Result<AppState> {
    state_with_farm(config, None, shutdown)
}

/// [`state`] in the distributed mode when `farm` is set.
pub fn state_with_farm(
    config: Config,
    farm: Option<crate::farm::Farm>,
    shutdown: watch::Receiver<bool>,
) -> std::io::Result<AppState> {
    let access = access::Access::new(&config.access, &config.quotas, config.addr)
        .map_err(std::io::Error::other)?;
    let jobs = Arc::new(Jobs::load(&config.data_dir)?);
    let state = Arc::new(Inner {
        access,
        sessions: Sessions::new(config.limits.clone(), config.quotas.clone()),
        compute: Compute::bounded(
            config.limits.compute_slots(),
            config.limits.max_compute_queue,
        ),
        outputs: Arc::new(OutputCache::new(config.limits.max_cache_bytes)),
        streams: Arc::new(Semaphore::new(config.limits.max_streams)),
        metrics: Metrics::default(),
        jobs,
        farm,
        node: config
            .node_name
            .clone()
            .unwrap_or_else(crate::farm::worker::host),
        shutdown,
        config,
    });
    retention::sweep_blocking(&state);
    Ok(state)
}

/// The router with every route and layer.
pub fn app(state: AppState) -> Router {
    let limits = &state.config.limits;
    // Checked in `state`; an error here cannot happen.
    let cors = cors::layer(&state.config.access.cors_origins).unwrap_or(None);
    let mut router = Router::new();
    for (path, methods) in routes::routes() {
        router = router.route(path, methods);
    }
    router
        .fallback(|| async { ApiError::NotFound("no such route".into()) })
        .layer(
            CompressionLayer::new()
                .compress_when(DefaultPredicate::new().and(SizeAtMost(limits.max_compress_bytes))),
        )
        .layer(DefaultBodyLimit::max(limits.max_body_bytes))
        .layer(RequestBodyLimitLayer::new(limits.max_body_bytes))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            limits.request_timeout(),
        ))
        // Outside the limit and timeout layers, so their errors get the JSON shape too.
        .layer(axum::middleware::map_response_with_state(
            state.clone(),
            extract::json_errors,
        ))
        // Host check, tokens, rate limit: outside the handlers, inside the counting.
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            auth::middleware,
        ))
        .layer(axum::middleware::from_fn_with_state(state.clone(), count))
        // Before authentication: an over-long URI is refused whoever sends it.
        .layer(axum::middleware::from_fn(parse_errors::uri_limit))
        // Outside authentication: preflights carry no token.
        .layer(tower::util::option_layer(cors))
        // One INFO line per request: its method, path, status and latency.
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(DefaultMakeSpan::new().level(Level::INFO))
                .on_response(DefaultOnResponse::new().level(Level::INFO)),
        )
        // Outermost: every response, and every log line of the request, has the id.
        .layer(axum::middleware::from_fn(request_id::middleware))
        .with_state(state)
}

/// In the distributed mode, brings back the sessions this node checkpointed before it
/// stopped, each at its latest checkpoint and under its id; one that cannot be restored is
/// logged and skipped.
async fn restore_sessions(state: &AppState) {
    let Some(farm) = &state.farm else { return };
    let rows = match farm.node_sessions(&state.node).await {
        Ok(rows) => rows,
        Err(e) => {
            tracing::error!(error = %e.detail(), "cannot list this node's sessions");
            return;
        }
    };
    for row in rows {
        let bytes = match farm.store.get(&row.checkpoint).await {
            Ok(b) => b.to_vec(),
            Err(e) => {
                tracing::warn!(session = %row.id, error = %e, "cannot read its checkpoint");
                continue;
            }
        };
        match state.restore_session(bytes, &row.id, &row.owner).await {
            Ok(session) => {
                tracing::info!(session = %session.id, frame = session.status().frame, "session restored")
            }
            Err(e) => {
                tracing::warn!(session = %row.id, error = %e.detail(), "cannot restore session")
            }
        }
    }
}

/// Counts requests and error responses for `/metrics`.
async fn count(
    axum::extract::State(state): axum::extract::State<AppState>,
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    let res = next.run(req).await;
    state.metrics.requests.inc();
    if res.status().is_client_error() {
        state.metrics.client_errors.inc();
    } else if res.status().is_server_error() {
        state.metrics.server_errors.inc();
    }
    res
}

/// Compresses only responses whose size is known and at most this many bytes: gzip of a
/// large mesh would hold an async thread for seconds and stall every other request.
#[derive(Clone, Copy, Debug)]
pub struct SizeAtMost(pub u64);

impl Predicate for SizeAtMost {
    fn should_compress<B>(&self, response: &axum::http::Response<B>) -> bool
    where
        B: http_body::Body,
    {
        let header = response
            .headers()
            .get(axum::http::header::CONTENT_LENGTH)
            .and_then(|v| v.to_str().ok()?.parse::<u64>().ok());
        header
            .or(response.body().size_hint().exact())
            .is_some_and(|n| n <= self.0)
    }
}

/// Reads the database's live tokens into the server's (`--database-tokens`).
async fn read_tokens(state: &AppState) -> Result<(), crate::farm::tokens::TokenError> {
    if let (Some(farm), Some(tokens)) = (&state.farm, &state.access.tokens) {
        tokens.replace(crate::farm::tokens::load(&farm.pool).await?);
    }
    Ok(())
}

/// Reads the tokens again every [`crate::farm::tokens::REFRESH`] until shutdown; while the
/// database is away the tokens last read stay.
async fn refresh_tokens(state: AppState) {
    let mut shutdown = state.shutdown.clone();
    loop {
        tokio::select! {
            _ = tokio::time::sleep(crate::farm::tokens::REFRESH) => {}
            _ = shutdown.wait_for(|s| *s) => return,
        }
        if let Err(e) = read_tokens(&state).await {
            tracing::warn!(error = %e, "cannot read the tokens again; keeping the last ones");
        }
    }
}

/// Serves on `listener` until `shutdown` resolves, then stops every session loop and step
/// (they stop between substeps), closes every stream with a close frame, and gives
/// requests in flight and running jobs `shutdown_grace_s` to finish before it returns
/// (jobs still running are then marked interrupted when the server next starts).
/// `config.addr` is ignored: the listener decides (and off loopback, the server refuses
/// to start without tokens).
pub async fn run(
    listener: TcpListener,
    shutdown: impl Future<Output = ()> + Send + 'static,
    mut config: Config,
) -> std::io::Result<()> {
    let (tx, rx) = watch::channel(false);
    let addr = listener.local_addr()?;
    config.addr = addr;
    let farm = crate::farm::Farm::connect(&config.farm)
        .await
        .map_err(std::io::Error::other)?;
    if farm.is_some() {
        tracing::info!("distributed mode: jobs go to the database, workers run them");
    }
    if config.access.database_tokens && farm.is_none() {
        return Err(std::io::Error::other(
            "--database-tokens needs the distributed mode: give --database-url and --store-url",
        ));
    }
    let state = state_with_farm(config, farm, rx)?;
    if state.config.access.database_tokens {
        // Refuse to start on a database whose tokens cannot be read, rather than refuse
        // every request.
        read_tokens(&state).await.map_err(std::io::Error::other)?;
        tokio::spawn(refresh_tokens(state.clone()));
    }
    restore_sessions(&state).await;
    let app = app(state.clone());
    tokio::spawn(retention::periodically(state.clone()));
    tracing::info!(%addr, "serving");
    let grace = state.config.limits.shutdown_grace();
    let began = Arc::new(std::sync::OnceLock::new());
    let on_shutdown = {
        let (state, began) = (state.clone(), began.clone());
        async move {
            shutdown.await;
            let _ = began.set(tokio::time::Instant::now());
            tx.send_replace(true);
            state.sessions.close_all();
        }
    };
    tokio::spawn(expiry::sweep(state.clone()));
    listen::serve(listener, app, &state.config.limits, on_shutdown, grace).await;
    // Jobs see the flag before their next frame; give the one in flight the rest of the
    // grace period to land.
    let deadline = *began.get_or_init(tokio::time::Instant::now) + grace;
    while state.jobs.any_running() && tokio::time::Instant::now() < deadline {
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    tracing::info!("stopped");
    Ok(())
}
