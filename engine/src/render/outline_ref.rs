//! The whole-image outline passes the banded ones in `outline` are tested against: the
//! one-pixel mask of the full frame, then its max filter, the tent and the blend, each over
//! every pixel.

use glam::Vec3;
use rayon::prelude::*;

use super::draw::blend;
use super::outline::{OutlineParams, edge_mask};
use super::raster::GBuffer;
use super::shade::Shader;

/// Separable max filter of `radius` over packed mask values (ties keep the higher id).
fn dilate(mask: Vec<u16>, w: usize, h: usize, radius: usize) -> Vec<u16> {
    if radius == 0 {
        return mask;
    }
    let mut tmp = vec![0u16; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let src = &mask[y * w..(y + 1) * w];
        for (x, t) in row.iter_mut().enumerate() {
            let (a, b) = (x.saturating_sub(radius), (x + radius).min(w - 1));
            *t = src[a..=b].iter().copied().max().unwrap_or(0);
        }
    });
    let mut out = vec![0u16; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (a, b) = (y.saturating_sub(radius), (y + radius).min(h - 1));
        for (x, o) in row.iter_mut().enumerate() {
            *o = (a..=b).map(|yy| tmp[yy * w + x]).max().unwrap_or(0);
        }
    });
    out
}

/// Horizontal [1 2 1] tent of the mask strengths.
fn tent_rows(mask: &[u16], w: usize) -> Vec<f32> {
    let s = |v: u16| f32::from(v >> 8);
    let mut tmp = vec![0f32; mask.len()];
    tmp.par_chunks_mut(w)
        .zip(mask.par_chunks(w))
        .for_each(|(row, m)| {
            if m.iter().all(|&v| v == 0) {
                return;
            }
            for (x, t) in row.iter_mut().enumerate() {
                let l = s(m[x.saturating_sub(1)]);
                let r = s(m[(x + 1).min(w - 1)]);
                *t = l + 2.0 * s(m[x]) + r;
            }
        });
    tmp
}

/// Object whose colour the line at (x, y) takes: the strongest marked pixel among it and
/// its 8 neighbours (the tent spreads coverage one pixel past the mask).
fn line_object(mask: &[u16], w: usize, h: usize, x: usize, y: usize) -> u8 {
    let mut best = 0u16;
    for yy in y.saturating_sub(1)..=(y + 1).min(h - 1) {
        for xx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
            best = best.max(mask[yy * w + xx]);
        }
    }
    best as u8
}

/// Darkens outline pixels of `colour` in place.
pub(crate) fn draw_outlines_reference(
    g: &GBuffer,
    colour: &mut [[u8; 3]],
    shader: &Shader,
    p: &OutlineParams,
) {
    let (w, h) = (g.width, g.height);
    let mask = dilate(edge_mask(g, p), w, h, p.radius);
    let tmp = tent_rows(&mask, w);
    let line: Vec<Vec3> = (0..=255u8).map(|o| shader.base(o) * p.darken).collect();
    colour.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (u, d) = (y.saturating_sub(1), (y + 1).min(h - 1));
        for (x, c) in row.iter_mut().enumerate() {
            // Vertical [1 2 1] on the horizontal tent; a lone line sums to 255·4 at its
            // centre, which is full coverage.
            let v = tmp[u * w + x] + 2.0 * tmp[y * w + x] + tmp[d * w + x];
            if v > 0.0 {
                let k = (v / (255.0 * p.full)).min(1.0);
                blend(c, line[usize::from(line_object(&mask, w, h, x, y))], k);
            }
        }
    });
}
