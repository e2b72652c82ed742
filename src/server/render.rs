//! Cartoon frames (`frame.png`): the query that picks size, camera and style, checked
//! against the pixel limit. The renderer is not on this branch yet, so a valid request
//! answers `501 not_implemented`.

use axum::http::StatusCode;
use serde::Deserialize;

use super::error::ApiError;

/// Default frame width and height, pixels.
pub const DEFAULT_SIZE: (u32, u32) = (640, 360);

/// Named cameras a frame may be seen from.
pub const CAMERAS: &[&str] = &["front", "three_quarter", "top"];

/// Query of a frame request.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameQuery {
    /// Image width, pixels (default 640).
    pub width: Option<u32>,
    /// Image height, pixels (default 360).
    pub height: Option<u32>,
    /// Named camera: `front`, `three_quarter` (default) or `top`.
    pub camera: Option<String>,
    /// Style name (default `default`).
    pub style: Option<String>,
}

impl FrameQuery {
    /// Checks the size against `max_pixels` and the camera name; returns (width, height).
    pub fn check(&self, max_pixels: u64) -> Result<(u32, u32), ApiError> {
        let w = self.width.unwrap_or(DEFAULT_SIZE.0);
        let h = self.height.unwrap_or(DEFAULT_SIZE.1);
        for (field, v) in [("width", w), ("height", h)] {
            if v == 0 {
                return Err(ApiError::field(field, "must be at least 1 pixel"));
            }
        }
        let pixels = w as u64 * h as u64;
        if pixels > max_pixels {
            return Err(ApiError::limit(
                StatusCode::UNPROCESSABLE_ENTITY,
                "max_image_pixels",
                format!("{w}×{h} = {pixels} pixels is more than the limit of {max_pixels}"),
            ));
        }
        if let Some(c) = self.camera.as_deref().filter(|c| !CAMERAS.contains(c)) {
            return Err(ApiError::field(
                "camera",
                format!("unknown camera `{c}`; known: {}", CAMERAS.join(", ")),
            ));
        }
        Ok((w, h))
    }
}

/// Why frames are refused in this build.
pub fn not_implemented() -> ApiError {
    ApiError::NotImplemented(
        "cartoon frames are not in this build yet (the renderer lands separately); \
         meshes and particles are available"
            .into(),
    )
}
