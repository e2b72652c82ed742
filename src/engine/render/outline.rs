//! Outlines: silhouettes at depth discontinuities, creases at normal discontinuities and
//! contact lines where one object meets another, widened, anti-aliased and drawn in a
//! darkened version of the object's own colour.
//!
//! A pixel is marked when it is the nearer side of a discontinuity, so lines sit on the
//! object in front and take its colour. The one-pixel mask is widened with a separable max
//! filter and softened with a separable [1 2 1] tent for anti-aliasing.

use glam::Vec3;
use rayon::prelude::*;

use super::draw::blend;
use super::raster::{GBuffer, object};
use super::shade::Shader;
use super::style::Style;

/// Relative depth difference under which two objects touch (both sides get the line).
const CONTACT_DEPTH: f32 = 0.01;

/// Outline settings for one frame.
pub(crate) struct OutlineParams {
    /// Max-filter radius, pixels.
    pub radius: usize,
    /// Relative second difference of depth that marks a silhouette.
    pub depth_edge: f32,
    /// Normal cosine below which a crease is marked.
    pub crease_cos: f32,
    /// Outline colour as a fraction of the object's base colour.
    pub darken: f32,
}

impl OutlineParams {
    /// Settings from a style; `None` when outlines are off.
    pub fn new(style: &Style) -> Option<OutlineParams> {
        (style.outline_width > 0.0).then(|| OutlineParams {
            radius: ((style.outline_width - 2.0) * 0.5).round().max(0.0) as usize,
            depth_edge: style.depth_edge,
            crease_cos: style.crease_cos,
            darken: style.outline_darken,
        })
    }
}

/// Marks row `y` of the one-pixel edge mask: `0xff00 | object` where pixel (x, y) is the
/// near side of a discontinuity; `depth` is the view depth per pixel, metres.
fn edge_row(g: &GBuffer, depth: &[f32], p: &OutlineParams, y: usize, row: &mut [u16]) {
    let (w, h) = (g.width, g.height);
    let (obj, inv_w) = (&g.object, &g.inv_w);
    for (x, m) in row.iter_mut().enumerate() {
        let i = y * w + x;
        let o = obj[i];
        if o == object::NONE {
            continue;
        }
        // Neighbours; off the image a pixel is its own neighbour (so no edge there).
        let l = if x > 0 { i - 1 } else { i };
        let r = if x + 1 < w { i + 1 } else { i };
        let u = if y > 0 { i - w } else { i };
        let d = if y + 1 < h { i + w } else { i };
        // Contact lines and silhouettes against other objects or the background: the
        // nearer side is marked, and both sides where the depths nearly agree (a contact),
        // so the line does not break up where the nearer side alternates.
        let near = inv_w[i] / (1.0 - CONTACT_DEPTH);
        let contact = [l, r, u, d]
            .iter()
            .any(|&q| obj[q] != o && near >= inv_w[q]);
        // Silhouettes within one object: the depth curves sharply away from this pixel.
        let di = depth[i];
        let curve = |a: usize, b: usize| {
            obj[a] == o && obj[b] == o && depth[a] + depth[b] - 2.0 * di > p.depth_edge * di
        };
        // Creases: the normal turns sharply towards the next pixel right or down. Not on
        // water: a simulated surface is bumpy at the particle scale, and every bump would
        // get a scribble; its silhouettes come from depth.
        let n = g.normal(i);
        let crease =
            |q: usize| o != object::WATER && obj[q] == o && n.dot(g.normal(q)) < p.crease_cos;
        if contact || curve(l, r) || curve(u, d) || crease(r) || crease(d) {
            *m = 0xff00 | u16::from(o);
        }
    }
}

/// One-pixel edge mask: `strength << 8 | object` per pixel (strength 0 or 255).
fn edge_mask(g: &GBuffer, p: &OutlineParams) -> Vec<u16> {
    let depth: Vec<f32> = g.inv_w.par_iter().map(|&v| 1.0 / v).collect();
    let mut mask = vec![0u16; g.width * g.height];
    mask.par_chunks_mut(g.width)
        .enumerate()
        .for_each(|(y, row)| edge_row(g, &depth, p, y, row));
    mask
}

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
pub(crate) fn draw_outlines(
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
                let k = (v / (255.0 * 4.0)).min(1.0);
                blend(c, line[usize::from(line_object(&mask, w, h, x, y))], k);
            }
        }
    });
}
