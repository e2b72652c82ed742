//! The route table: every path the server answers, with its methods. [`routes`] is the
//! single list the router is built from, so the OpenAPI test can compare it to the spec.

mod health;
mod jobs;
mod outputs;
mod presets;
mod probes;
mod sessions;
mod web;

use axum::routing::{MethodRouter, get, post};

use super::AppState;
use super::stream;

/// Every path and its handlers, in the order of `api/openapi.yaml`.
pub fn routes() -> Vec<(&'static str, MethodRouter<AppState>)> {
    vec![
        ("/", get(web::index)),
        ("/healthz", get(health::healthz)),
        ("/metrics", get(health::metrics)),
        ("/v1/presets", get(presets::list)),
        ("/v1/presets/{name}", get(presets::show)),
        ("/v1/sessions", post(sessions::create).get(sessions::list)),
        (
            "/v1/sessions/{id}",
            get(sessions::show).delete(sessions::remove),
        ),
        ("/v1/sessions/{id}/step", post(sessions::step)),
        ("/v1/sessions/{id}/run", post(sessions::run)),
        ("/v1/sessions/{id}/pause", post(sessions::pause)),
        ("/v1/sessions/{id}/checkpoint", post(sessions::checkpoint)),
        ("/v1/sessions/{id}/particles", get(outputs::particles)),
        ("/v1/sessions/{id}/mesh.glb", get(outputs::mesh)),
        ("/v1/sessions/{id}/frame.png", get(outputs::frame)),
        ("/v1/sessions/{id}/probes", get(probes::show)),
        ("/v1/sessions/{id}/stream", get(stream::upgrade)),
        ("/v1/jobs", post(jobs::create).get(jobs::list)),
        ("/v1/jobs/{id}", get(jobs::show).delete(jobs::remove)),
        ("/v1/jobs/{id}/resume", post(jobs::resume)),
        ("/v1/jobs/{id}/archive.tar", get(jobs::archive)),
        ("/v1/jobs/{id}/files/{name}", get(jobs::file)),
        (
            "/v1/jobs/{id}/progress",
            get(crate::server::job_progress::upgrade),
        ),
        ("/v1/workers", get(jobs::workers)),
    ]
}
