//! Cartoon frames (`frame.png`, `kind=frame` streams, png job outputs): the query that
//! picks size, camera and style, checked against the pixel limit, and the session frame
//! drawn by the engine's frame pipeline (surface → toon renderer → PNG) on the compute
//! pool with the session's reused renderer, cached per frame and parameters.

use std::sync::{Arc, Mutex, TryLockError};

use serde::Deserialize;

use super::AppState;
use super::config::Limit;
use super::error::ApiError;
use super::outputs::check_output_bytes;
use super::sessions::Session;
use toonwater_engine::pipeline::{
    CameraSpec, FrameInput, FrameOutputs, FrameRenderer, FrameSpec, Outputs, PipelineError,
};
use toonwater_engine::render::{MAX_SIDE, MIN_SIDE, NamedView, RenderError, Style};
use toonwater_engine::surface::{SurfaceError, SurfaceKernel};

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
    /// Named camera: `front`, `three_quarter` or `top`; absent: the scene's own shot (its
    /// `camera`, three_quarter where it has none).
    pub camera: Option<String>,
    /// Style as JSON text (fields as in the renderer's `Style`; missing ones default).
    pub style: Option<String>,
    /// The surface's kernel, as for `mesh.glb`: `anisotropic` (default) or `isotropic`.
    pub kernel: Option<String>,
}

/// A checked frame request.
#[derive(Clone, Debug)]
pub struct FrameParams {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The camera's view; `None`: the scene's own.
    pub view: Option<NamedView>,
    /// The style.
    pub style: Style,
    /// The surface's kernel.
    pub kernel: SurfaceKernel,
    key: String,
}

impl FrameParams {
    /// The camera: the named view (or the scene's) at the checked size.
    pub fn camera(&self) -> CameraSpec {
        let (width, height) = (self.width, self.height);
        match self.view {
            Some(view) => CameraSpec::Named {
                view,
                width,
                height,
            },
            None => CameraSpec::Scene { width, height },
        }
    }
}

impl FrameQuery {
    /// Checks the size against `max_pixels`, the camera name and the style.
    pub fn check(&self, max_pixels: u64) -> Result<FrameParams, ApiError> {
        let w = self.width.unwrap_or(DEFAULT_SIZE.0);
        let h = self.height.unwrap_or(DEFAULT_SIZE.1);
        for (field, v) in [("width", w), ("height", h)] {
            if !(MIN_SIDE..=MAX_SIDE).contains(&v) {
                return Err(ApiError::field(
                    field,
                    format!("must be between {MIN_SIDE} and {MAX_SIDE} pixels, got {v}"),
                ));
            }
        }
        let pixels = w as u64 * h as u64;
        if pixels > max_pixels {
            return Err(ApiError::limit(
                Limit::MaxImagePixels,
                Some(pixels),
                max_pixels,
                format!("{w}×{h} = {pixels} pixels is more than the limit of {max_pixels}"),
            ));
        }
        let view = match self.camera.as_deref() {
            None => None,
            Some(camera) => Some(NamedView::parse(camera).ok_or_else(|| {
                ApiError::field(
                    "camera",
                    format!("unknown camera `{camera}`; known: {}", CAMERAS.join(", ")),
                )
            })?),
        };
        // The scene's own shot is fixed for a session, so "scene" keys it.
        let camera = self.camera.as_deref().unwrap_or("scene");
        let style = match &self.style {
            Some(text) => Style::from_json(text).map_err(from_render)?,
            None => Style::default(),
        };
        let kernel = match self.kernel.as_deref() {
            None => SurfaceKernel::default(),
            Some(name) => SurfaceKernel::from_name(name).ok_or_else(|| {
                ApiError::from_surface(SurfaceError::UnknownKernel { name: name.into() })
            })?,
        };
        Ok(FrameParams {
            width: w,
            height: h,
            view,
            key: format!(
                "png:{w}:{h}:{camera}:{}:{}",
                kernel.name(),
                self.style.as_deref().unwrap_or("")
            ),
            style,
            kernel,
        })
    }
}

/// Maps a renderer error: bad parameters name their field.
pub fn from_render(e: RenderError) -> ApiError {
    match &e {
        RenderError::ImageSize { field, .. } => ApiError::field(*field, e.to_string()),
        RenderError::Camera(_) => ApiError::field("camera", e.to_string()),
        RenderError::StyleJson { .. } => ApiError::field("style", e.to_string()),
        RenderError::Style { field, .. } => {
            ApiError::field(format!("style.{field}"), e.to_string())
        }
        RenderError::Png(_) => ApiError::Internal(e.to_string()),
        _ => ApiError::Unprocessable(e.to_string()),
    }
}

/// Maps a pipeline error to the stage's mapping: surface and renderer errors name their
/// field, a mesh that cannot be encoded is unprocessable.
pub fn from_pipeline(e: PipelineError) -> ApiError {
    match e {
        PipelineError::Sim(e) => e.into(),
        PipelineError::Surface(e) => ApiError::from_surface(e),
        PipelineError::Glb(e) => ApiError::Unprocessable(e.to_string()),
        PipelineError::Render(e) => from_render(e),
    }
}

/// Draws `want` of `input` with the renderer in `slot` (its buffers and scenery layer kept
/// from the last frame), or with a fresh one while another request of the same session
/// holds it, so requests never queue behind each other. Blocking.
pub fn draw_with(
    slot: &Mutex<FrameRenderer>,
    input: &FrameInput<'_>,
    spec: &FrameSpec,
    want: Outputs,
) -> Result<FrameOutputs, ApiError> {
    let drawn = match slot.try_lock() {
        Ok(mut renderer) => renderer.draw(input, spec, want),
        Err(TryLockError::WouldBlock) => FrameRenderer::new().draw(input, spec, want),
        Err(TryLockError::Poisoned(poisoned)) => {
            // A panic mid-frame may have left the buffers half-painted: start afresh.
            let mut renderer = poisoned.into_inner();
            *renderer = FrameRenderer::new();
            slot.clear_poison();
            renderer.draw(input, spec, want)
        }
    };
    drawn.map_err(from_pipeline)
}

/// Bytes of the image buffer behind a frame: 4 per pixel (RGBA), the most its PNG can
/// hold before compression.
pub fn frame_bytes_estimate(p: &FrameParams) -> u64 {
    4 * p.width as u64 * p.height as u64
}

/// The current frame of `session` as a PNG: (frame, bytes), cached server-wide per session,
/// frame and params. A frame past `max_output_bytes` is refused, naming `width`.
pub async fn frame_png(
    state: &AppState,
    session: &Arc<Session>,
    p: FrameParams,
) -> Result<(u64, Arc<Vec<u8>>), ApiError> {
    let max = state.config.limits.max_output_bytes;
    check_output_bytes(frame_bytes_estimate(&p), max, "width", "a frame buffer")?;
    let frame = *session.frames.borrow();
    let cache = state.outputs.clone();
    if let Some(hit) = cache.get(&session.id, frame, &p.key) {
        return Ok((frame, hit));
    }
    let s = session.clone();
    state
        .compute
        .run(move || {
            let snap = s.snapshot_blocking();
            if let Some(hit) = cache.get(&s.id, snap.frame, &p.key) {
                return Ok((snap.frame, hit));
            }
            let input = FrameInput::new(&snap.particles, &s.scene, &s.fluid, snap.time);
            let mut spec = FrameSpec {
                camera: p.camera(),
                style: p.style.clone(),
                ..FrameSpec::for_spacing(s.fluid.spacing)
            };
            spec.surface.kernel = p.kernel;
            let drawn = draw_with(&s.renderer, &input, &spec, Outputs::PNG)?;
            let png = drawn
                .png
                .ok_or_else(|| ApiError::Internal("the pipeline made no PNG".into()))?;
            let png = Arc::new(png);
            cache.put(&s.id, snap.frame, &p.key, png.clone());
            Ok((snap.frame, png))
        })
        .await
}
