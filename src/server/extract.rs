//! Extractors whose rejections use the API's error shape and name the offending field:
//! [`ApiJson`] for bodies and [`ApiQuery`] for query strings. Also the catch-all that gives
//! errors from layers (body limit, timeout, 405) the same shape.

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::{StatusCode, header, request::Parts};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;

use super::error::ApiError;

/// A JSON body, deserialised with the failing field's path named.
pub struct ApiJson<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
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
                ApiError::limit(status, "max_body_bytes", "the request body is too large")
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

/// Gives any error response that is not already JSON (from tower layers: body limit,
/// timeout; from axum: 405) the API's error shape.
pub async fn json_errors(response: Response) -> Response {
    let status = response.status();
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(b"application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return response;
    }
    let error = match status {
        StatusCode::PAYLOAD_TOO_LARGE => {
            ApiError::limit(status, "max_body_bytes", "the request body is too large")
        }
        StatusCode::REQUEST_TIMEOUT => ApiError::limit(
            status,
            "request_timeout_s",
            "the request took longer than the request timeout",
        ),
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
