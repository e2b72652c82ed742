//! `/v1/jobs`: create (202 + `Location`), list, show, cancel/delete, and downloads.

use axum::extract::{Path, Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use tower::ServiceExt;
use tower_http::services::ServeFile;

use crate::server::AppState;
use crate::server::error::ApiError;
use crate::server::extract::ApiJson;
use crate::server::jobs::{self, JobRecord, JobSpec};
use crate::server::owner::Owner;

/// `POST /v1/jobs` → 202, `Location` and the record.
pub async fn create(
    State(state): State<AppState>,
    owner: Owner,
    ApiJson(spec): ApiJson<JobSpec>,
) -> Result<Response, ApiError> {
    let s = state.clone();
    // Validation sizes the scene: cheap, but it is engine work, so off the runtime.
    let job = state
        .compute
        .run(move || {
            s.jobs
                .create(spec, &s.config.limits, &s.config.quotas, &owner)
        })
        .await?;
    tokio::spawn(jobs::run(state.clone(), job.clone()));
    let record = job.record();
    let location = format!("/v1/jobs/{}", record.id);
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, location)],
        axum::Json(record),
    )
        .into_response())
}

/// `POST /v1/jobs/{id}/resume` → 202 and the record: an interrupted or cancelled job goes
/// on from its last written frame.
pub async fn resume(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let s = state.clone();
    let id2 = id.clone();
    // Resuming writes the record (an fsync): off the async threads.
    let job = state
        .compute
        .run(move || {
            s.jobs
                .resume(&id2, &s.config.limits, &s.config.quotas, &owner)
        })
        .await?;
    tokio::spawn(jobs::run(state.clone(), job.clone()));
    Ok((StatusCode::ACCEPTED, axum::Json(job.record())).into_response())
}

/// `GET /v1/jobs`: the caller's jobs (an admin's: everyone's).
pub async fn list(State(state): State<AppState>, owner: Owner) -> axum::Json<serde_json::Value> {
    axum::Json(serde_json::json!({ "jobs": state.jobs.list(&owner) }))
}

/// `GET /v1/jobs/{id}`.
pub async fn show(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<axum::Json<JobRecord>, ApiError> {
    Ok(axum::Json(state.jobs.get(&id, &owner)?.record()))
}

/// `DELETE /v1/jobs/{id}`: cancels an active job (200 and its record) or removes a
/// finished one and its files (204).
pub async fn remove(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let jobs = state.jobs.clone();
    let (id2, owner2) = (id.clone(), owner.clone());
    let cancelled = state
        .compute
        .run(move || jobs.remove(&id2, &owner2))
        .await?;
    if cancelled {
        Ok(axum::Json(state.jobs.get(&id, &owner)?.record()).into_response())
    } else {
        Ok(StatusCode::NO_CONTENT.into_response())
    }
}

/// `GET /v1/jobs/{id}/archive.tar`: every written file and `job.json`, once done.
pub async fn archive(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    req: Request,
) -> Result<Response, ApiError> {
    let job = state.jobs.get(&id, &owner)?;
    if !job.record().archive {
        return Err(ApiError::Conflict(format!(
            "job `{id}` is {}; the archive exists once it is done",
            job.record().state.name()
        )));
    }
    serve(job.file("archive.tar")?, "application/x-tar", req).await
}

/// `GET /v1/jobs/{id}/files/{name}`: one written frame file.
pub async fn file(
    State(state): State<AppState>,
    owner: Owner,
    Path((id, name)): Path<(String, String)>,
    req: Request,
) -> Result<Response, ApiError> {
    let path = state.jobs.get(&id, &owner)?.file(&name)?;
    let mime = match name.rsplit_once('.').map(|(_, ext)| ext) {
        Some("png") => "image/png",
        Some("glb") => "model/gltf-binary",
        Some("tar") => "application/x-tar",
        Some("json") => "application/json",
        Some("csv") => "text/csv",
        _ => "application/octet-stream",
    };
    serve(path, mime, req).await
}

async fn serve(
    path: std::path::PathBuf,
    mime: &'static str,
    req: Request,
) -> Result<Response, ApiError> {
    let (parts, _) = req.into_parts();
    // Only the headers matter to ServeFile (ranges, conditionals); the body is not read.
    let req = Request::from_parts(parts, axum::body::Body::empty());
    let res = ServeFile::new(path)
        .oneshot(req)
        .await
        .map_err(|e| ApiError::Internal(format!("cannot read the file: {e}")))?;
    let mut res = res.map(axum::body::Body::new);
    if res.status().is_success() {
        res.headers_mut()
            .insert(header::CONTENT_TYPE, HeaderValue::from_static(mime));
    }
    Ok(res)
}
