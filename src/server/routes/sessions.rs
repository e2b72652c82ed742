//! `/v1/sessions`: create, list, show, delete, step, run and pause.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::Value;

use crate::server::AppState;
use crate::server::compute::Priority;
use crate::server::config::Limit;
use crate::server::cpu_rate::CpuMeter;
use crate::server::error::ApiError;
use crate::server::extract::{ApiJson, optional_json};
use crate::server::owner::Owner;
use crate::server::scene_input::resolve_scene;
use crate::server::sessions::{RunMode, Session, SessionStatus, check_step_work};

/// Body of `POST /v1/sessions`: exactly one of `preset` and `scene`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreateSession {
    /// A preset name, or `scaled_dam_break:N` for the benchmark dam break of ≈N particles.
    #[serde(default, deserialize_with = "crate::server::extract::not_null")]
    pub preset: Option<String>,
    /// A full scene (see `GET /v1/presets/{name}` for examples).
    #[serde(default, deserialize_with = "crate::server::extract::not_null")]
    pub scene: Option<Value>,
    /// Merged into the preset or scene: objects merge key by key, anything else replaces.
    #[serde(default, deserialize_with = "crate::server::extract::not_null")]
    pub overrides: Option<Value>,
    /// A session id whose latest checkpoint (`POST /v1/sessions/{id}/checkpoint`) the new
    /// session starts from, on this node or any other (distributed mode only).
    #[serde(default, deserialize_with = "crate::server::extract::not_null")]
    pub checkpoint: Option<String>,
}

/// `POST /v1/sessions` → 201, `Location` and the status.
pub async fn create(
    State(state): State<AppState>,
    owner: Owner,
    ApiJson(body): ApiJson<CreateSession>,
) -> Result<Response, ApiError> {
    let session = if let Some(from) = body.checkpoint {
        if body.preset.is_some() || body.scene.is_some() || body.overrides.is_some() {
            return Err(ApiError::field(
                "checkpoint",
                "give `checkpoint` alone: the checkpoint holds its scene",
            ));
        }
        let Some(farm) = &state.farm else {
            return Err(ApiError::field(
                "checkpoint",
                "session checkpoints live in the distributed mode's store (--store-url, \
                 --database-url)",
            ));
        };
        let bytes = farm.session_checkpoint(&from, &owner).await?;
        let s = state.clone();
        state
            .compute
            .run(move || {
                let sim = crate::farm::state::load(&bytes, &s.config.limits.scene_limits())
                    .map_err(|e| ApiError::field("checkpoint", e))?;
                s.sessions.restore_blocking(sim, None, &owner)
            })
            .await?
    } else {
        let (scene, prefix) = resolve_scene(
            body.preset.as_deref(),
            body.scene.as_ref(),
            body.overrides.as_ref(),
        )?;
        let sessions = state.clone();
        state
            .compute
            .run(move || sessions.sessions.create_blocking(scene, prefix, &owner))
            .await?
    };
    if let Some(farm) = &state.farm {
        // Its first checkpoint, so that any node can adopt it from the start.
        state.checkpoint_session(farm, &session).await?;
    }
    state.metrics.sessions_created.inc();
    let location = format!("/v1/sessions/{}", session.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        axum::Json(session.status()),
    )
        .into_response())
}

/// `GET /v1/sessions`: the caller's sessions (an admin's: everyone's).
pub async fn list(State(state): State<AppState>, owner: Owner) -> axum::Json<Value> {
    let all: Vec<SessionStatus> = state
        .sessions
        .list(&owner)
        .iter()
        .map(|s| s.status())
        .collect();
    axum::Json(serde_json::json!({ "sessions": all }))
}

/// `GET /v1/sessions/{id}`: answers at once, even while the session computes.
pub async fn show(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<axum::Json<SessionStatus>, ApiError> {
    Ok(axum::Json(state.session(&id, &owner).await?.status()))
}

/// `DELETE /v1/sessions/{id}` → 204.
pub async fn remove(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    let removed = state.remove_session(&id, &owner);
    if let Some(farm) = &state.farm {
        // A session another node holds (or held) is forgotten everywhere: its row and
        // checkpoints go, so no node restores or adopts it again.
        if removed.is_ok() || farm.has_session(&id, &owner).await? {
            farm.forget_session(&id).await?;
            return Ok(StatusCode::NO_CONTENT);
        }
    }
    removed?;
    Ok(StatusCode::NO_CONTENT)
}

/// `POST /v1/sessions/{id}/checkpoint` → 201: the current frame's checkpoint, stored as
/// the session's latest (distributed mode; 409 otherwise).
pub async fn checkpoint(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let session = state.session(&id, &owner).await?;
    let Some(farm) = &state.farm else {
        return Err(ApiError::Conflict(
            "session checkpoints live in the distributed mode's store; start the server \
             with --database-url and --store-url"
                .into(),
        ));
    };
    let saved = state.checkpoint_session(farm, &session).await?;
    Ok((StatusCode::CREATED, axum::Json(saved)).into_response())
}

/// Body of `POST /v1/sessions/{id}/step`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepBody {
    /// Frames to advance, at least 1 (default 1).
    #[serde(default = "one")]
    pub frames: u64,
}

fn one() -> u64 {
    1
}

/// `POST /v1/sessions/{id}/step`: advances and answers the new status. The body is
/// optional (one frame).
pub async fn step(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    headers: axum::http::HeaderMap,
    body: axum::body::Bytes,
) -> Result<axum::Json<SessionStatus>, ApiError> {
    let session = state.session(&id, &owner).await?;
    let frames = optional_json::<StepBody>(&headers, &body)?.map_or(1, |b| b.frames);
    let max = state.config.limits.max_frames_per_step;
    if frames == 0 {
        return Err(ApiError::field("frames", "must be at least 1"));
    }
    if frames > max {
        return Err(ApiError::limit(
            Limit::MaxFramesPerStep,
            Some(frames),
            max,
            format!("frames: {frames} is more than the limit of {max} per step"),
        ));
    }
    check_step_work(
        &state.config.limits,
        session.status().max_particles,
        session.scene.solver.max_substeps,
        frames,
    )
    .map_err(|e| e.on_field("frames"))?;
    if session.running().is_some() {
        return Err(ApiError::Conflict(
            "the session is running; pause it before stepping".into(),
        ));
    }
    if let Some(f) = session.status().failure {
        return Err(ApiError::Conflict(format!(
            "the simulation has failed: {f}"
        )));
    }
    let (s, cancel) = (session.clone(), CancelOnDrop::default());
    let flag = cancel.0.clone();
    let before = session.status().frame;
    let result = state
        .compute
        .run(move || s.step_cancellable(frames, &flag))
        .await;
    state
        .metrics
        .frames_stepped
        .add(session.status().frame.saturating_sub(before));
    drop(cancel);
    state.outputs.advance(&session.id, session.status().frame);
    let (status, stopped) = result?;
    if stopped && *session.closed.borrow() {
        return Err(ApiError::NotFound(format!(
            "session `{id}` was deleted during the step, at frame {}",
            status.frame
        )));
    }
    if stopped {
        // Only a request that already timed out sets the flag: its client is gone, and
        // this answer is for the log.
        return Err(ApiError::limit(
            Limit::RequestTimeout,
            None,
            state.config.limits.request_timeout_s,
            format!(
                "the step was stopped at frame {} when its request ended",
                status.frame
            ),
        ));
    }
    Ok(axum::Json(status))
}

/// Set when dropped: the request timeout layer drops a handler's future, and the step it
/// started sees the flag before its next substep and stops.
#[derive(Default)]
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Body of `POST /v1/sessions/{id}/run`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunBody {
    /// `realtime` (default) or `fast`.
    #[serde(default = "realtime")]
    pub mode: RunMode,
}

fn realtime() -> RunMode {
    RunMode::Realtime
}

/// `POST /v1/sessions/{id}/run`: steps continuously until paused. Body optional.
pub async fn run(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    headers: axum::http::HeaderMap,
    body: axum::body::Bytes,
) -> Result<axum::Json<SessionStatus>, ApiError> {
    let session = state.session(&id, &owner).await?;
    let mode = optional_json::<RunBody>(&headers, &body)?.map_or(RunMode::Realtime, |b| b.mode);
    if let Some(f) = session.status().failure {
        return Err(ApiError::Conflict(format!(
            "the simulation has failed: {f}"
        )));
    }
    if let Some(generation) = session.start_run(mode) {
        // The loop's frames are charged to the owner who started it, as a step's are.
        let meter = CpuMeter::current();
        tokio::spawn(run_loop(state.clone(), session.clone(), generation, meter));
    }
    Ok(axum::Json(session.status()))
}

/// `POST /v1/sessions/{id}/pause`: stops after the current frame.
pub async fn pause(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<axum::Json<SessionStatus>, ApiError> {
    let session = state.session(&id, &owner).await?;
    session.pause();
    Ok(axum::Json(session.status()))
}

/// Steps `session` one frame at a time, each on the compute pool, until it is paused,
/// deleted or fails. In real-time mode it sleeps out the rest of each frame's `frame_dt`.
/// While the owner of `meter` is past its CPU rate the loop waits instead of stepping.
async fn run_loop(
    state: AppState,
    session: Arc<Session>,
    generation: u64,
    meter: Option<CpuMeter>,
) {
    let frame_dt = Duration::from_secs_f32(session.status().frame_dt);
    while let Some(mode) = session.run_mode(generation) {
        if let Some(wait) = meter.as_ref().and_then(CpuMeter::must_wait) {
            tokio::time::sleep(wait.min(Duration::from_millis(500))).await;
            continue;
        }
        let t0 = Instant::now();
        let s = session.clone();
        let priority = if session.watched() {
            Priority::Interactive
        } else {
            Priority::Background
        };
        let step = state.compute.run_as(priority, move || s.step_blocking(1));
        let stepped = match meter.clone() {
            Some(meter) => meter.scope(step).await,
            None => step.await,
        };
        match stepped {
            Ok(status) => {
                state.metrics.frames_stepped.add(1);
                state.outputs.advance(&session.id, status.frame);
            }
            Err(e) => {
                tracing::warn!(session = %session.id, error = %e.detail(), "run stopped");
                session.pause();
                break;
            }
        }
        if mode == RunMode::Realtime {
            tokio::time::sleep_until((t0 + frame_dt).into()).await;
        } else {
            // Let other tasks in between frames.
            tokio::task::yield_now().await;
        }
    }
}
