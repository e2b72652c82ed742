//! Extractors whose rejections use the API's error shape and name the offending field:
//! [`ApiJson`] for bodies and [`ApiQuery`] for query strings. Also the catch-all that gives
//! errors from layers (body limit, timeout, 405) the same shape.

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request, State};
use axum::http::{StatusCode, header, request::Parts};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;

use super::AppState;
use super::config::Limit;
use super::error::ApiError;

/// A JSON body, deserialised with the failing field's path named.
pub struct ApiJson<T>(pub T);

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        let json_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| {
                v.split(';')
                    .next()
                    .is_some_and(|t| t.trim() == "application/json")
            });
        if !json_type {
            return Err(ApiError::Status {
                status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
                code: "unsupported_media_type",
                message: "the body must be JSON with `Content-Type: application/json`".into(),
            });
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            let status = rejection.status();
            if status == StatusCode::PAYLOAD_TOO_LARGE {
                body_too_large(state)
            } else {
                ApiError::Status {
                    status,
                    code: "bad_request",
                    message: rejection.body_text(),
                }
            }
        })?;
        parse_json(&bytes).map(ApiJson)
    }
}

/// Parses JSON text into `T`: syntax errors are 400, schema errors 422 with the path.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let de = &mut serde_json::Deserializer::from_slice(bytes);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if inner.is_data() {
            let field = if path == "." {
                "body".to_string()
            } else {
                path
            };
            ApiError::field(field, inner.to_string())
        } else {
            ApiError::InvalidJson(format!("the body is not valid JSON: {inner}"))
        }
    })
}

/// A query string, deserialised with the failing parameter named.
pub struct ApiQuery<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequestParts<S> for ApiQuery<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, ApiError> {
        let query = parts.uri.query().unwrap_or("");
        let de = serde_urlencoded::Deserializer::new(form_urlencoded::parse(query.as_bytes()));
        serde_path_to_error::deserialize(de)
            .map(ApiQuery)
            .map_err(|e| {
                let path = e.path().to_string();
                let field = if path == "." {
                    "query".to_string()
                } else {
                    path
                };
                ApiError::field(field, e.into_inner().to_string())
            })
    }
}

/// The body is longer than `max_body_bytes` (its length is unknown: reading stopped there).
fn body_too_large(state: &AppState) -> ApiError {
    let max = state.config.limits.max_body_bytes;
    ApiError::limit(
        Limit::MaxBodyBytes,
        None,
        max as u64,
        format!("the request body is larger than the limit of {max} bytes"),
    )
}

/// Gives any error response that is not already JSON (from tower layers: body limit,
/// timeout; from axum: 405) the API's error shape.
pub async fn json_errors(State(state): State<AppState>, response: Response) -> Response {
    let status = response.status();
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(b"application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return response;
    }
    let error = match status {
        StatusCode::PAYLOAD_TOO_LARGE => body_too_large(&state),
        StatusCode::REQUEST_TIMEOUT => {
            let max = state.config.limits.request_timeout_s;
            ApiError::limit(
                Limit::RequestTimeout,
                None,
                max,
                format!("the request took longer than the request timeout of {max} s"),
            )
        }
        StatusCode::METHOD_NOT_ALLOWED => ApiError::Status {
            status,
            code: "method_not_allowed",
            message: "this path does not take that method".into(),
        },
        _ => ApiError::Status {
            status,
            code: if status.is_server_error() {
                "internal"
            } else {
                "bad_request"
            },
            message: status
                .canonical_reason()
                .unwrap_or("request failed")
                .to_string(),
        },
    };
    let mut out = error.into_response();
    // Keep `Allow` on a 405; the rest (content encoding, length) was about the old body.
    if let Some(allow) = response.headers().get(header::ALLOW) {
        out.headers_mut().insert(header::ALLOW, allow.clone());
    }
    out
}
