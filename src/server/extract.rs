//! Extractors whose rejections use the API's error shape and name the offending field:
//! [`ApiJson`] for bodies and [`ApiQuery`] for query strings. Also the catch-all that gives
//! errors from layers (body limit, timeout, 405) the same shape.

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request, State};
use axum::http::{HeaderMap, StatusCode, header, request::Parts};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer};

use super::AppState;
use super::config::Limit;
use super::error::ApiError;

/// A JSON body, deserialised with the failing field's path named.
pub struct ApiJson<T>(pub T);

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        require_json(req.headers())?;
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

/// 415 unless the headers declare `Content-Type: application/json` (any case, any
/// parameters); the message names the type given.
pub fn require_json(headers: &HeaderMap) -> Result<(), ApiError> {
    let given = headers.get(header::CONTENT_TYPE);
    let essence = given
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .map(str::trim);
    if essence.is_some_and(|t| t.eq_ignore_ascii_case("application/json")) {
        return Ok(());
    }
    let what = match (given, essence) {
        (None, _) => "no Content-Type".to_string(),
        (Some(_), Some(t)) => format!("Content-Type `{}`", t.chars().take(100).collect::<String>()),
        (Some(_), None) => "a Content-Type that is not text".to_string(),
    };
    Err(ApiError::Status {
        status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
        code: "unsupported_media_type",
        message: format!(
            "the body must be JSON with `Content-Type: application/json`; the request has {what}"
        ),
    })
}

/// An optional JSON body (`step`, `run`): none without a body and without a
/// `Content-Type`; otherwise it must be declared JSON (415), so a cross-site form post is
/// refused, and parse.
pub fn optional_json<T: DeserializeOwned>(
    headers: &HeaderMap,
    body: &[u8],
) -> Result<Option<T>, ApiError> {
    if body.is_empty() && !headers.contains_key(header::CONTENT_TYPE) {
        return Ok(None);
    }
    require_json(headers)?;
    if body.is_empty() {
        return Ok(None);
    }
    parse_json(body).map(Some)
}

/// Parses JSON text into `T`: text that is not one JSON value (trailing data included) is
/// 400 `invalid_json`; a value of the wrong shape is 422 with the field's path. Parsing to
/// a `Value` first keeps the two apart: `{"mode": null}` is well-formed JSON with a bad
/// field, whatever `T`'s deserializer makes of a null.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let value: serde_json::Value = serde_json::from_slice(bytes)
        .map_err(|e| ApiError::InvalidJson(format!("the body is not one JSON value: {e}")))?;
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." {
            "body".to_string()
        } else {
            path
        };
        ApiError::field(field, e.into_inner().to_string())
    })
}

/// For optional fields the spec does not make nullable: absent is `None`, `null` is refused
/// (serde would read it as absent).
pub fn not_null<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    match Option::<T>::deserialize(d)? {
        Some(v) => Ok(Some(v)),
        None => Err(serde::de::Error::custom(
            "must not be null; leave the field out instead",
        )),
    }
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
