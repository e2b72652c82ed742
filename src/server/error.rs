//! The one error type of the API: every failure a handler returns becomes a status and the
//! body `{"error": {"code", "message", "field"?, "limit"?}}`.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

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
    /// A request asked past a configured limit: 413, 422 or 429 `limit_exceeded`, with the
    /// limit's name.
    #[error("{message}")]
    Limit {
        /// 413, 422 or 429.
        status: StatusCode,
        /// Name of the limit (the flag, with `_`).
        limit: &'static str,
        /// What was asked and what the limit is.
        message: String,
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
    /// A bug or an I/O failure on the server (500 `internal`). Never caused by input.
    #[error("{0}")]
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
}

impl ApiError {
    /// A 422 naming `field`.
    pub fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        ApiError::InvalidField {
            field: field.into(),
            message: message.into(),
        }
    }

    /// A limit error.
    pub fn limit(status: StatusCode, limit: &'static str, message: impl Into<String>) -> Self {
        ApiError::Limit {
            status,
            limit,
            message: message.into(),
        }
    }

    /// The status and the machine-readable code.
    pub fn status_code(&self) -> (StatusCode, &'static str) {
        match self {
            ApiError::InvalidJson(_) => (StatusCode::BAD_REQUEST, "invalid_json"),
            ApiError::InvalidField { .. } => (StatusCode::UNPROCESSABLE_ENTITY, "invalid_field"),
            ApiError::Limit { status, .. } => (*status, "limit_exceeded"),
            ApiError::NotFound(_) => (StatusCode::NOT_FOUND, "not_found"),
            ApiError::Conflict(_) => (StatusCode::CONFLICT, "conflict"),
            ApiError::Simulation(_) => (StatusCode::CONFLICT, "simulation_failed"),
            ApiError::Unprocessable(_) => (StatusCode::UNPROCESSABLE_ENTITY, "unprocessable"),
            ApiError::Status { status, code, .. } => (*status, code),
            ApiError::NotImplemented(_) => (StatusCode::NOT_IMPLEMENTED, "not_implemented"),
            ApiError::Internal(_) => (StatusCode::INTERNAL_SERVER_ERROR, "internal"),
        }
    }

    /// Maps a scene error under the JSON path `prefix` (`scene` or `overrides`); a
    /// too-many-particles scene is a limit error.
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
            SceneError::TooManyParticles { .. } => ApiError::limit(
                StatusCode::UNPROCESSABLE_ENTITY,
                "max_particles",
                format!("{prefix}: {e}"),
            ),
            SceneError::Parse { path, message } => {
                // The line and column are of the JSON the server rebuilt, not the client's.
                let message = message.split(" at line ").next().unwrap_or(message);
                ApiError::field(join(path), message)
            }
            SceneError::Invalid { field, reason } if reason.contains("grid cells") => {
                ApiError::limit(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "max_grid_cells",
                    format!("{}: {reason}", join(field)),
                )
            }
            SceneError::Invalid { field, reason } => ApiError::field(join(field), reason.clone()),
            SceneError::UnknownPreset { .. } => ApiError::field("preset", e.to_string()),
        }
    }

    /// Maps a surface error: bad parameters name the query parameter, the rest is a state
    /// the mesh cannot be made from.
    pub fn from_surface(e: SurfaceError) -> Self {
        match e {
            SurfaceError::InvalidParams(what) => {
                let field = what.split_whitespace().next().unwrap_or("surface");
                ApiError::field(field, what)
            }
            SurfaceError::TooManyCells { .. } => ApiError::limit(
                StatusCode::UNPROCESSABLE_ENTITY,
                "surface_max_cells",
                e.to_string(),
            ),
            SurfaceError::Internal(_) => ApiError::Internal(e.to_string()),
            other => ApiError::Unprocessable(other.to_string()),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let (status, code) = self.status_code();
        if status.is_server_error() {
            tracing::error!(%status, error = %self, "request failed");
        }
        let (field, limit) = match &self {
            ApiError::InvalidField { field, .. } => (Some(field.as_str()), None),
            ApiError::Limit { limit, .. } => (None, Some(*limit)),
            _ => (None, None),
        };
        let body = Body {
            error: Inner {
                code,
                message: self.to_string(),
                field,
                limit,
            },
        };
        (status, axum::Json(body)).into_response()
    }
}
