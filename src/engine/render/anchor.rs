//! Stroke anchors: particles that lie just under the visible water surface, with the
//! surface point, normal and depth the z-buffer shows there.
//!
//! Anchors are what makes strokes follow the flow: a ripple or a crest is drawn around the
//! surface point above its particle, so it moves as the particle moves. Visibility fades
//! smoothly with the particle's distance under the surface, so strokes fade in and out as
//! particles rise to or sink from the surface instead of popping.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::camera::View;
use super::hash::smoothstep;
use super::raster::{GBuffer, object};
use crate::engine::sim::Particles;

/// A particle under the visible water surface.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Anchor {
    /// Stable particle id (keys every random draw of its strokes).
    pub id: u32,
    /// Visible surface point above the particle, metres.
    pub surface: Vec3,
    /// Its screen position, pixels.
    pub screen: Vec2,
    /// Its view depth, metres.
    pub depth: f32,
    /// Unit surface normal there.
    pub normal: Vec3,
    /// Particle velocity, m/s.
    pub velocity: Vec3,
    /// 1 at the surface, fading to 0 for particles `tolerance/2..tolerance` away from it.
    pub visibility: f32,
}

/// Anchors of every particle near the visible water surface, in id order.
pub(crate) fn surface_anchors(
    p: &Particles,
    g: &GBuffer,
    view: &View,
    tolerance: f32,
) -> Vec<Anchor> {
    let mut out: Vec<Anchor> = (0..p.len())
        .into_par_iter()
        .filter_map(|i| {
            let (s, w) = view.project(p.position[i])?;
            if !(s.x >= 0.0 && s.y >= 0.0 && s.x < view.width && s.y < view.height) {
                return None;
            }
            let k = s.y as usize * g.width + s.x as usize;
            if g.object[k] != object::WATER {
                return None;
            }
            let depth = g.depth(k);
            // Only the top layer or so: deeper particles would double the stroke count.
            let visibility = 1.0 - smoothstep(0.5 * tolerance, tolerance, (w - depth).abs());
            (visibility > 0.0).then(|| Anchor {
                id: p.id[i],
                surface: view.unproject(s, depth),
                screen: s,
                depth,
                normal: g.normal(k),
                velocity: p.velocity[i],
                visibility,
            })
        })
        .collect();
    out.sort_by_key(|a| a.id);
    out
}
