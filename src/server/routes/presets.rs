//! `/v1/presets`: the built-in scenes.

use axum::extract::Path;
use serde::Serialize;

use crate::server::error::ApiError;
use toonwater_engine::scene::{PRESETS, Scene};

/// One listed preset.
#[derive(Serialize)]
pub struct PresetInfo {
    name: &'static str,
    summary: &'static str,
}

/// `GET /v1/presets`.
pub async fn list() -> axum::Json<serde_json::Value> {
    let presets: Vec<_> = PRESETS
        .iter()
        .map(|p| PresetInfo {
            name: p.name,
            summary: p.summary,
        })
        .collect();
    axum::Json(serde_json::json!({ "presets": presets }))
}

/// `GET /v1/presets/{name}`: the preset's scene JSON, to copy and edit.
pub async fn show(Path(name): Path<String>) -> Result<axum::Json<Scene>, ApiError> {
    toonwater_engine::scene::preset(&name)
        .map(axum::Json)
        .ok_or_else(|| ApiError::NotFound(format!("no preset `{name}`")))
}
