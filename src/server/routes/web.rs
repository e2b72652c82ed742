//! `/`: the browser viewer, `clients/web/index.html`, built into the binary so that it works
//! offline after nothing more than `cargo run --release`.

use axum::http::{HeaderValue, header};
use axum::response::IntoResponse;

/// The viewer page (HTML with its script inline; no external resources).
pub const INDEX_HTML: &str = include_str!("../../../clients/web/index.html");

/// `GET /`.
pub async fn index() -> impl IntoResponse {
    (
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("text/html; charset=utf-8"),
        )],
        INDEX_HTML,
    )
}
