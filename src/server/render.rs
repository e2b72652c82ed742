//! Cartoon frames (`frame.png`, `kind=frame` streams, png job outputs): the query that
//! picks size, camera and style, checked against the pixel limit, and the render itself
//! (surface → toon renderer → PNG) on the compute pool, cached per frame and parameters.

use std::sync::Arc;

use serde::Deserialize;

use super::compute::Compute;
use super::config::Limit;
use super::error::ApiError;
use super::sessions::{Session, lock};
use toonwater_engine::mesh::Mesh;
use toonwater_engine::render::{
    Camera, MAX_SIDE, MIN_SIDE, NamedView, RenderError, RenderScene, Style, encode_png,
    render_frame,
};
use toonwater_engine::scene::{FluidParams, Scene};
use toonwater_engine::sim::Particles;
use toonwater_engine::surface::{SurfaceParams, extract};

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
    /// Style as JSON text (fields as in the renderer's `Style`; missing ones default).
    pub style: Option<String>,
}

/// A checked frame request.
#[derive(Clone, Debug)]
pub struct FrameParams {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The camera's view.
    pub view: NamedView,
    /// The style.
    pub style: Style,
    key: String,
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
        let camera = self.camera.as_deref().unwrap_or("three_quarter");
        let view = NamedView::parse(camera).ok_or_else(|| {
            ApiError::field(
                "camera",
                format!("unknown camera `{camera}`; known: {}", CAMERAS.join(", ")),
            )
        })?;
        let style = match &self.style {
            Some(text) => Style::from_json(text).map_err(from_render)?,
            None => Style::default(),
        };
        Ok(FrameParams {
            width: w,
            height: h,
            view,
            key: format!(
                "png:{w}:{h}:{camera}:{}",
                self.style.as_deref().unwrap_or("")
            ),
            style,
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

/// Draws `particles` (and `mesh`, their surface, if already made) at simulated time `time`
/// (seconds; it places moving obstacles) as a PNG. Blocking.
pub fn render_png(
    particles: &Particles,
    mesh: Option<&Mesh>,
    scene: &Scene,
    fluid: &FluidParams,
    time: f64,
    p: &FrameParams,
) -> Result<Vec<u8>, ApiError> {
    let owned;
    let mesh = match mesh {
        Some(m) => m,
        None => {
            let params = SurfaceParams::for_spacing(fluid.spacing);
            owned = extract(&particles.position, Some(&particles.velocity), &params)
                .map_err(ApiError::from_surface)?;
            &owned
        }
    };
    let render_scene = RenderScene::from_scene(scene, fluid, time);
    let camera = Camera::named(
        p.view,
        render_scene.domain_min,
        render_scene.domain_max,
        p.width,
        p.height,
    );
    let image = render_frame(
        mesh,
        particles,
        &render_scene,
        &camera,
        &p.style,
        fluid.rest_density,
    )
    .map_err(from_render)?;
    encode_png(&image).map_err(from_render)
}

/// The current frame of `session` as a PNG: (frame, bytes), cached per frame and params.
pub async fn frame_png(
    session: &Arc<Session>,
    compute: &Compute,
    p: FrameParams,
) -> Result<(u64, Arc<Vec<u8>>), ApiError> {
    let frame = *session.frames.borrow();
    if let Some(hit) = lock(&session.cache).output(frame, &p.key) {
        return Ok((frame, hit));
    }
    let s = session.clone();
    compute
        .run(move || {
            let snap = s.snapshot_blocking();
            if let Some(hit) = lock(&s.cache).output(snap.frame, &p.key) {
                return Ok((snap.frame, hit));
            }
            let png = Arc::new(render_png(
                &snap.particles,
                None,
                &s.scene,
                &s.fluid,
                snap.time,
                &p,
            )?);
            lock(&s.cache).put_output(snap.frame, p.key.clone(), png.clone());
            Ok((snap.frame, png))
        })
        .await
}
