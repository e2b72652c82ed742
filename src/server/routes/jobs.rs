//! `/v1/jobs`: create (202 + `Location`), list, show, cancel/delete, and downloads.

use axum::extract::{Path, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use tower::ServiceExt;
use tower_http::services::ServeFile;

use crate::server::AppState;
use crate::server::error::ApiError;
use crate::server::extract::ApiJson;
use crate::server::jobs::{self, JobRecord, JobSpec};
use crate::server::owner::Owner;

/// `POST /v1/jobs` → 202, `Location` and the record. In the distributed mode an
/// `Idempotency-Key` header makes a retried request return the first job.
pub async fn create(
    State(state): State<AppState>,
    owner: Owner,
    headers: HeaderMap,
    ApiJson(spec): ApiJson<JobSpec>,
) -> Result<Response, ApiError> {
    let key = match headers.get("idempotency-key") {
        None => None,
        Some(v) => Some(
            v.to_str()
                .map_err(|_| {
                    ApiError::field("Idempotency-Key", "must be visible ASCII characters")
                })?
                .to_owned(),
        ),
    };
    if let Some(farm) = &state.farm {
        let planning = crate::farm::jobs::Planning {
            segment_frames: state.config.segment_frames,
            max_attempts: state.config.max_attempts,
        };
        let submitted = farm
            .submit(
                spec,
                key,
                &owner,
                &state.config.limits,
                &state.config.quotas,
                planning,
            )
            .await?;
        let (record, replayed) = match submitted {
            crate::farm::jobs::Submitted::Created(r) => (r, false),
            crate::farm::jobs::Submitted::Replayed(r) => (r, true),
        };
        let location = format!("/v1/jobs/{}", record.record.id);
        let mut res = (
            StatusCode::ACCEPTED,
            [(header::LOCATION, location)],
            axum::Json(record),
        )
            .into_response();
        if replayed {
            res.headers_mut()
                .insert("idempotent-replayed", HeaderValue::from_static("true"));
        }
        return Ok(res);
    }
    if key.is_some() {
        return Err(ApiError::field(
            "Idempotency-Key",
            "is honoured in the distributed mode (--database-url); this server runs jobs \
             in its data directory",
        ));
    }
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
    if let Some(farm) = &state.farm {
        let record = farm.resume(&id, &owner, state.config.max_attempts).await?;
        return Ok((StatusCode::ACCEPTED, axum::Json(record)).into_response());
    }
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
pub async fn list(
    State(state): State<AppState>,
    owner: Owner,
) -> Result<axum::Json<serde_json::Value>, ApiError> {
    if let Some(farm) = &state.farm {
        return Ok(axum::Json(
            serde_json::json!({ "jobs": farm.list(&owner).await? }),
        ));
    }
    Ok(axum::Json(
        serde_json::json!({ "jobs": state.jobs.list(&owner) }),
    ))
}

/// `GET /v1/jobs/{id}`.
pub async fn show(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    if let Some(farm) = &state.farm {
        return Ok(axum::Json(farm.record(&id, &owner, true).await?).into_response());
    }
    Ok(axum::Json::<JobRecord>(state.jobs.get(&id, &owner)?.record()).into_response())
}

/// `DELETE /v1/jobs/{id}`: cancels an active job (200 and its record) or removes a
/// finished one and its files (204).
pub async fn remove(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    if let Some(farm) = &state.farm {
        return Ok(match farm.remove(&id, &owner).await? {
            Some(record) => axum::Json(record).into_response(),
            None => StatusCode::NO_CONTENT.into_response(),
        });
    }
    // The record is written on the compute pool; a frame of this job may hold its last
    // slot, so the job is told to stop first.
    state.jobs.stop_early(&id, &owner);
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
    if let Some(farm) = &state.farm {
        let key = farm.file_key(&id, "archive.tar", &owner).await?;
        return stream(farm, &key, "application/x-tar").await;
    }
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
    let mime = mime_of(&name);
    if let Some(farm) = &state.farm {
        let key = farm.file_key(&id, &name, &owner).await?;
        return stream(farm, &key, mime).await;
    }
    let path = state.jobs.get(&id, &owner)?.file(&name)?;
    serve(path, mime, req).await
}

fn mime_of(name: &str) -> &'static str {
    match name.rsplit_once('.').map(|(_, ext)| ext) {
        Some("png") => "image/png",
        Some("glb") => "model/gltf-binary",
        Some("tar") => "application/x-tar",
        Some("json") => "application/json",
        Some("csv") => "text/csv",
        _ => "application/octet-stream",
    }
}

/// A store object as the response body, streamed.
async fn stream(
    farm: &crate::farm::Farm,
    key: &str,
    mime: &'static str,
) -> Result<Response, ApiError> {
    let obj = farm
        .store
        .stream(key)
        .await
        .map_err(|e| ApiError::Internal(e.to_string()))?;
    Ok((
        [
            (header::CONTENT_TYPE, HeaderValue::from_static(mime)),
            (header::CONTENT_LENGTH, HeaderValue::from(obj.size)),
        ],
        axum::body::Body::from_stream(obj.body),
    )
        .into_response())
}

/// `GET /v1/workers`: the distributed mode's workers (an empty list in the embedded mode,
/// where the server runs jobs itself). Only an admin (or the loopback owner) sees which
/// job a worker is on.
pub async fn workers(
    State(state): State<AppState>,
    owner: Owner,
) -> Result<axum::Json<serde_json::Value>, ApiError> {
    let Some(farm) = &state.farm else {
        return Ok(axum::Json(
            serde_json::json!({ "mode": "embedded", "workers": [] }),
        ));
    };
    let mut workers = farm.workers().await?;
    if !owner.is_admin() {
        for w in &mut workers {
            if let Some(t) = &mut w.current_task {
                t["job"] = serde_json::Value::Null;
            }
        }
    }
    Ok(axum::Json(
        serde_json::json!({ "mode": "distributed", "workers": workers }),
    ))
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
