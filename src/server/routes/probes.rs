//! `GET /v1/sessions/{id}/probes`: the session's probe samples, as JSON or CSV.

use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use crate::server::AppState;
use crate::server::error::ApiError;
use crate::server::extract::ApiQuery;
use crate::server::owner::Owner;

/// Query of a probes request.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbesQuery {
    /// `json` or `csv`; absent: from the `Accept` header (JSON by default).
    pub format: Option<String>,
}

/// CSV when `?format=csv` or an `Accept` of `text/csv`; JSON when `?format=json`, no
/// `Accept`, or one that allows JSON. Anything else: 422 naming `format`, or 406.
fn wants_csv(q: &ProbesQuery, headers: &HeaderMap) -> Result<bool, ApiError> {
    match q.format.as_deref() {
        Some("csv") => return Ok(true),
        Some("json") => return Ok(false),
        Some(other) => {
            return Err(ApiError::field(
                "format",
                format!("must be `json` or `csv`, got `{other}`"),
            ));
        }
        None => {}
    }
    let Some(accept) = headers.get(header::ACCEPT).and_then(|v| v.to_str().ok()) else {
        return Ok(false);
    };
    let types: Vec<&str> = accept
        .split(',')
        .map(|t| t.split(';').next().unwrap_or("").trim())
        .collect();
    if types.contains(&"text/csv") {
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
        message: "probes come as application/json or text/csv".into(),
    })
}

/// `GET /v1/sessions/{id}/probes`: every sample of the frames completed so far (the
/// newest [`toonwater_engine::probes::MAX_PROBE_ROWS`]); 404 when the session's scene
/// has no probes.
pub async fn show(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<ProbesQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let session = state.sessions.get(&id, &owner)?;
    let csv = wants_csv(&q, &headers)?;
    // A full series is a few megabytes: copy and encode it off the runtime.
    let (body, content_type) = state
        .compute
        .run(move || {
            let Some(series) = session.probes() else {
                return Err(ApiError::NotFound(format!(
                    "session {id} has no probes: its scene has no `probes` list"
                )));
            };
            if csv {
                Ok((series.to_csv().into_bytes(), "text/csv"))
            } else {
                serde_json::to_vec(&series)
                    .map(|b| (b, "application/json"))
                    .map_err(|e| ApiError::Internal(e.to_string()))
            }
        })
        .await?;
    Ok((
        [(header::CONTENT_TYPE, HeaderValue::from_static(content_type))],
        body,
    )
        .into_response())
}
