//! A session's outputs: `particles` (JSON or binary), `mesh.glb` and `frame.png`.

use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

use crate::server::AppState;
use crate::server::error::ApiError;
use crate::server::extract::ApiQuery;
use crate::server::outputs::{MeshQuery, ParticlesJson, mesh_glb, particles_binary, snapshot};
use crate::server::owner::Owner;
use crate::server::render::{FrameQuery, frame_png};

/// Whether the client asked for the binary layout. JSON is the default; an `Accept` that
/// allows neither is 406.
fn wants_binary(headers: &HeaderMap) -> Result<bool, ApiError> {
    let Some(accept) = headers.get(header::ACCEPT).and_then(|v| v.to_str().ok()) else {
        return Ok(false);
    };
    let types: Vec<&str> = accept
        .split(',')
        .map(|t| t.split(';').next().unwrap_or("").trim())
        .collect();
    if types.contains(&"application/octet-stream") {
        return Ok(true);
    }
    if types
        .iter()
        .any(|t| matches!(*t, "application/json" | "application/*" | "*/*" | ""))
    {
        return Ok(false);
    }
    Err(ApiError::Status {
        status: StatusCode::NOT_ACCEPTABLE,
        code: "not_acceptable",
        message: "particles come as application/json or application/octet-stream".into(),
    })
}

fn frame_header(frame: u64) -> (header::HeaderName, HeaderValue) {
    (
        header::HeaderName::from_static("x-frame"),
        HeaderValue::from(frame),
    )
}

/// `GET /v1/sessions/{id}/particles`.
pub async fn particles(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let session = state.session(&id, &owner).await?;
    let binary = wants_binary(&headers)?;
    let snap = snapshot(&session, &state.compute).await?;
    let frame = frame_header(snap.frame);
    // Encoding 200k particles takes milliseconds: off the runtime too.
    let body = state
        .compute
        .run(move || {
            if binary {
                Ok(particles_binary(&snap))
            } else {
                serde_json::to_vec(&ParticlesJson::new(&snap))
                    .map_err(|e| ApiError::Internal(e.to_string()))
            }
        })
        .await?;
    let content_type = if binary {
        "application/octet-stream"
    } else {
        "application/json"
    };
    Ok((
        [
            (header::CONTENT_TYPE, HeaderValue::from_static(content_type)),
            frame,
        ],
        body,
    )
        .into_response())
}

/// `GET /v1/sessions/{id}/mesh.glb`.
pub async fn mesh(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<MeshQuery>,
) -> Result<Response, ApiError> {
    let session = state.session(&id, &owner).await?;
    let (frame, glb) = mesh_glb(&state, &session, &q).await?;
    state.metrics.meshes.inc();
    Ok((
        [
            (
                header::CONTENT_TYPE,
                HeaderValue::from_static("model/gltf-binary"),
            ),
            frame_header(frame),
        ],
        glb.as_ref().clone(),
    )
        .into_response())
}

/// `GET /v1/sessions/{id}/frame.png`.
pub async fn frame(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<FrameQuery>,
) -> Result<Response, ApiError> {
    let session = state.session(&id, &owner).await?;
    let params = q.check(state.config.limits.max_image_pixels)?;
    let (frame, png) = frame_png(&state, &session, params).await?;
    Ok((
        [
            (header::CONTENT_TYPE, HeaderValue::from_static("image/png")),
            frame_header(frame),
        ],
        png.as_ref().clone(),
    )
        .into_response())
}
