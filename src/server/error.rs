//! The one error type of the API: every failure a handler returns becomes a status and the
//! body `{"error": {"code", "message", "field"?, "limit"?, "request_id"?}}`. The status
//! and code follow from the variant alone; engine errors are mapped by their variants and
//! data, never by their text. A server error's body says "internal error" and carries the
//! request id; its detail goes to the log under that id.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::config::Limit;
use super::request_id::RequestId;
use toonwater_engine::scene::SceneError;
use toonwater_engine::sim::SimError;
use toonwater_engine::surface::SurfaceError;

/// Why a request failed.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The body is not JSON at all (400 `invalid_json`).
    #[error("{0}")]
    InvalidJson(String),
    /// A field or parameter is unknown, of the wrong type or out of range (422
    /// `invalid_field`); `field` is its path, e.g. `scene.fluid.kernel_radius`.
    #[error("{field}: {message}")]
    InvalidField {
        /// Path of the field or name of the query parameter.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A request asked past a limit: `limit_exceeded` with the limit's name, at the
    /// status the limit answers with ([`Limit::status`]).
    #[error("{message}")]
    Limit {
        /// Which limit.
        limit: Limit,
        /// What the request asked for, in the limit's unit, when it is known (a body cut
        /// off at the limit, or a request that ran out of time, has no asked value).
        asked: Option<u64>,
        /// The limit, in its unit.
        max: u64,
        /// What was asked and what the limit is, for people.
        message: String,
        /// The request's field or parameter that asked past it, when one did (e.g.
        /// `cell_size` for a mesh past `max_output_bytes`).
        field: Option<String>,
    },
    /// No such session, job, file or route (404 `not_found`).
    #[error("{0}")]
    NotFound(String),
    /// The request conflicts with the resource's state (409 `conflict`).
    #[error("{0}")]
    Conflict(String),
    /// The simulation cannot go on (409 `simulation_failed`).
    #[error(transparent)]
    Simulation(#[from] SimError),
    /// The output cannot be produced from this state (422 `unprocessable`).
    #[error("{0}")]
    Unprocessable(String),
    /// Any other client error with its own status (e.g. 405, 406, 408, 413, 415).
    #[error("{message}")]
    Status {
        /// The status to answer with.
        status: StatusCode,
        /// Machine-readable code.
        code: &'static str,
        /// What happened.
        message: String,
    },
    /// A feature this build does not have yet (501 `not_implemented`).
    #[error("{0}")]
    NotImplemented(String),
    /// A bug or an I/O failure on the server (500 `internal`), never caused by input. The
    /// detail (which may name server paths) is for the log only: the error reads
    /// "internal error" wherever it is shown.
    #[error("internal error")]
    Internal(String),
}

#[derive(Serialize)]
struct Body<'a> {
    error: Inner<'a>,
}

#[derive(Serialize)]
struct Inner<'a> {
    code: &'a str,
    message: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    field: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    limit: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    request_id: Option<String>,
}

impl ApiError {
    /// A 422 naming `field`.
    pub fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        ApiError::InvalidField {
            field: field.into(),
            message: message.into(),
        }
    }

    /// A request past `limit`: it asked for `asked` (when known), the limit is `max`.
    pub fn limit(limit: Limit, asked: Option<u64>, max: u64, message: impl Into<String>) -> Self {
        ApiError::Limit {
            limit,
            asked,
            max,
            message: message.into(),
            field: None,
        }
    }

    /// This error naming `field` as what asked past its limit (a no-op on other errors).
    pub fn on_field(mut self, name: impl Into<String>) -> Self {
        if let ApiError::Limit { field, .. } = &mut self {
            *field = Some(name.into());
        }
        self
    }

    /// The status and the machine-readable code.
    pub fn status_code(&self) -> (StatusCode, &'static str) {
        match self {
            ApiError::InvalidJson(_) => (StatusCode::BAD_REQUEST, "invalid_json"),
            ApiError::InvalidField { .. } => (StatusCode::UNPROCESSABLE_ENTITY, "invalid_field"),
            ApiError::Limit { limit, .. } => (limit.status(), "limit_exceeded"),
            ApiError::NotFound(_) => (StatusCode::NOT_FOUND, "not_found"),
            ApiError::Conflict(_) => (StatusCode::CONFLICT, "conflict"),
            ApiError::Simulation(_) => (StatusCode::CONFLICT, "simulation_failed"),
            ApiError::Unprocessable(_) => (StatusCode::UNPROCESSABLE_ENTITY, "unprocessable"),
            ApiError::Status { status, code, .. } => (*status, code),
            ApiError::NotImplemented(_) => (StatusCode::NOT_IMPLEMENTED, "not_implemented"),
            ApiError::Internal(_) => (StatusCode::INTERNAL_SERVER_ERROR, "internal"),
        }
    }

    /// What the server log should say: the internal detail of a server error, the
    /// client's message otherwise.
    pub fn detail(&self) -> String {
        match self {
            ApiError::Internal(detail) => detail.clone(),
            other => other.to_string(),
        }
    }

    /// Maps a scene error under the JSON path `prefix` (`scene`, `preset` or
    /// `overrides`); a scene past the particle or grid-cell limit is a limit error.
    pub fn from_scene(prefix: &str, e: SceneError) -> Self {
        let join = |f: &str| {
            let f = f.trim_start_matches('.');
            if f.is_empty() {
                prefix.to_string()
            } else if f.starts_with('[') {
                format!("{prefix}{f}")
            } else {
                format!("{prefix}.{f}")
            }
        };
        match &e {
            SceneError::TooManyParticles { count, limit, .. } => ApiError::limit(
                Limit::MaxParticles,
                Some(*count),
                *limit as u64,
                format!("{prefix}: {e}"),
            ),
            SceneError::TooManyGridCells { cells, limit, .. } => ApiError::limit(
                Limit::MaxGridCells,
                Some(*cells),
                *limit as u64,
                format!("{prefix}: {e}"),
            ),
            // The line and column are of the JSON the server rebuilt, not the client's:
            // the message goes without them.
            SceneError::Parse { path, message, .. } => ApiError::field(join(path), message),
            SceneError::Invalid { field, problem } => {
                ApiError::field(join(field), problem.to_string())
            }
            SceneError::UnknownPreset { .. } | SceneError::ScaledDamBreak { .. } => {
                ApiError::field("preset", e.to_string())
            }
        }
    }

    /// Maps a surface error: a bad parameter names the query parameter, the cell budget is
    /// a limit, a broken invariant is internal, the rest is a state the mesh cannot be made
    /// from.
    pub fn from_surface(e: SurfaceError) -> Self {
        if let Some(param) = e.param() {
            return ApiError::field(param, e.to_string());
        }
        match e {
            SurfaceError::TooManyCells { cells, max } => {
                ApiError::limit(Limit::SurfaceMaxCells, Some(cells), max, e.to_string())
            }
            SurfaceError::Internal(_) => ApiError::Internal(e.to_string()),
            other => ApiError::Unprocessable(other.to_string()),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let (status, code) = self.status_code();
        let request_id = RequestId::current().map(|id| id.to_string());
        if status.is_server_error() {
            tracing::error!(
                request_id = request_id.as_deref().unwrap_or("-"),
                %status,
                error = %self.detail(),
                "request failed"
            );
        }
        let (field, limit) = match &self {
            ApiError::InvalidField { field, .. } => (Some(field.as_str()), None),
            ApiError::Limit { limit, field, .. } => (field.as_deref(), Some(limit.name())),
            _ => (None, None),
        };
        let body = Body {
            error: Inner {
                code,
                message: self.to_string(),
                field,
                limit,
                request_id,
            },
        };
        let mut res = (status, axum::Json(body)).into_response();
        if status == StatusCode::SERVICE_UNAVAILABLE {
            // Saturation clears as work in flight finishes: about a second.
            res.headers_mut().insert(
                axum::http::header::RETRY_AFTER,
                axum::http::HeaderValue::from_static("1"),
            );
        }
        res
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use toonwater_engine::scene::{Limits, Scene, validate};

    #[test]
    fn an_internal_error_reads_as_internal_error_wherever_it_is_shown() {
        let e = ApiError::Internal("cannot write /srv/data/jobs/j1/job.json: disk full".into());
        assert_eq!(e.to_string(), "internal error");
        assert!(e.detail().contains("/srv/data"));
        assert_eq!(e.status_code().0, StatusCode::INTERNAL_SERVER_ERROR);
    }

    #[test]
    fn scene_limits_map_by_variant_to_their_limit() {
        let scene = Scene::from_json(
            r#"{"domain": {"min": [0, 0, 0], "max": [100, 100, 100]},
                "fluid": {"particle_spacing": 0.02, "kernel_ratio": 1.7}}"#,
        )
        .unwrap();
        let e = validate(&scene, &Limits::default()).unwrap_err();
        match ApiError::from_scene("scene", e) {
            ApiError::Limit {
                limit: Limit::MaxGridCells,
                asked: Some(asked),
                max,
                ..
            } => assert!(asked > max && max == Limits::DEFAULT.max_grid_cells as u64),
            other => panic!("{other:?}"),
        }
    }
}
