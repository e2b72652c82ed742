//! Foam and spray: isolated particles (density well under the rest density, so few
//! neighbours) drawn as white outlined blobs that merge where they touch.

use rayon::prelude::*;

use super::camera::View;
use super::draw::Disc;
use super::hash::{range, smoothstep};
use super::style::Style;
use crate::sim::Particles;

/// Draw index of a foam blob's radius.
const SALT: u32 = 0x3000;

/// Foam discs of every isolated particle, appended to `out` in id order.
///
/// A particle's blob grows from nothing as its density falls from `foam_density_ratio` to
/// three quarters of it, so blobs appear gradually as spray separates (growing rather
/// than fading: a faint outlined blob reads as a grey ghost). `spacing` is the particle spacing and
/// `rest_density` the fluid's rest density (kg/m³).
pub(crate) fn foam_discs(
    p: &Particles,
    view: &View,
    style: &Style,
    spacing: f32,
    rest_density: f32,
    out: &mut Vec<Disc>,
) {
    let ratio = style.foam_density_ratio;
    let mut discs: Vec<(u32, Disc)> = (0..p.len())
        .into_par_iter()
        .filter_map(|i| {
            let alpha = 1.0 - smoothstep(0.75 * ratio, ratio, p.density[i] / rest_density);
            if alpha < 0.02 {
                return None;
            }
            let (c, w) = view.project(p.position[i])?;
            let radius = style.foam_size * spacing * range(style.seed, p.id[i], SALT, 0.7, 1.3);
            let r = alpha * radius * view.focal_px / w;
            if r < 0.5 {
                return None;
            }
            let alpha = 1.0;
            Some((
                p.id[i],
                Disc {
                    c,
                    r,
                    depth: w - radius,
                    alpha,
                },
            ))
        })
        .collect();
    discs.sort_by_key(|d| d.0);
    out.extend(discs.into_iter().map(|d| d.1));
}
