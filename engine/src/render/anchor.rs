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
use crate::sim::Particles;

/// A particle under the visible water surface.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Anchor {
    /// Stable particle id (keys every random draw of its strokes).
    pub id: u32,
    /// The particle's position, metres.
    pub position: Vec3,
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
    let found: Vec<Anchor> = (0..p.len())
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
                position: p.position[i],
                surface: view.unproject(s, depth),
                screen: s,
                depth,
                normal: g.normal(k),
                velocity: p.velocity[i],
                visibility,
            })
        })
        .collect();
    in_id_order(found)
}

/// `anchors` sorted by id, stably: the same order as `sort_by_key(|a| a.id)`.
///
/// Sorts packed (id, position) keys, 8 bytes each, instead of moving the 64-byte anchors
/// through every merge: the position breaks ties as a stable sort would, so the order is
/// exactly the reference's.
fn in_id_order(anchors: Vec<Anchor>) -> Vec<Anchor> {
    let mut keys: Vec<u64> = anchors
        .iter()
        .enumerate()
        .map(|(i, a)| (u64::from(a.id) << 32) | i as u64)
        .collect();
    keys.sort_unstable();
    keys.iter()
        .map(|&k| anchors[(k & u64::from(u32::MAX)) as usize])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn anchor(id: u32, tag: f32) -> Anchor {
        Anchor {
            id,
            position: Vec3::splat(tag),
            surface: Vec3::splat(tag),
            screen: Vec2::splat(tag),
            depth: tag,
            normal: Vec3::Z,
            velocity: Vec3::ZERO,
            visibility: 1.0,
        }
    }

    /// The key sort gives the reference's order, ties (repeated ids) included.
    #[test]
    fn id_order_matches_a_stable_sort() {
        let mut rng = 0x9e37_79b9_u32;
        let anchors: Vec<Anchor> = (0..5000)
            .map(|i| {
                rng ^= rng << 13;
                rng ^= rng >> 17;
                rng ^= rng << 5;
                // Small ids so many repeat.
                anchor(rng % 3000, i as f32)
            })
            .collect();
        let mut reference = anchors.clone();
        reference.sort_by_key(|a| a.id);
        let fast = in_id_order(anchors);
        assert_eq!(fast.len(), reference.len());
        for (f, r) in fast.iter().zip(&reference) {
            assert_eq!((f.id, f.depth), (r.id, r.depth));
        }
    }
}
