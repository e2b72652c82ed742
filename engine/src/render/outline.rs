//! Outlines: silhouettes at depth discontinuities, creases at normal discontinuities and
//! contact lines where one object meets another, widened, anti-aliased and drawn in a
//! darkened version of the object's own colour.
//!
//! A pixel is marked when it is the nearer side of a discontinuity, so lines sit on the
//! object in front and take its colour. The one-pixel mask is widened with a separable max
//! filter and softened with a separable [1 2 1] tent for anti-aliasing.

use glam::Vec3;
use rayon::prelude::*;
use std::ops::Range;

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
    /// Tent sum (of 16 for a pixel inside a wide line) that is full coverage: 4 draws a
    /// one-pixel mask three pixels wide, 8 two pixels, more draws it fainter still.
    pub full: f32,
    /// Relative second difference of depth that marks a silhouette.
    pub depth_edge: f32,
    /// Normal cosine below which a crease is marked.
    pub crease_cos: f32,
    /// Outline colour as a fraction of the object's base colour.
    pub darken: f32,
}

impl OutlineParams {
    /// Settings from a style for an image `height` rows high; `None` when outlines are off.
    pub fn new(style: &Style, height: usize) -> Option<OutlineParams> {
        // At least a pixel: thinner, a thumbnail's outlines read as grey hairlines.
        let width = (style.outline_width * Style::px_scale(height)).max(1.0);
        let (radius, full) = line_shape(width);
        (style.outline_width > 0.0).then_some(OutlineParams {
            radius,
            full,
            depth_edge: style.depth_edge,
            crease_cos: style.crease_cos,
            darken: style.outline_darken,
        })
    }
}

/// Max-filter radius and full-coverage tent sum of a line `width` pixels wide.
///
/// A mask widened to `2r + 1` pixels and tented is `2r + 1` pixels at full coverage plus
/// a side pixel each way at coverage `4 / full` (capped at 1), so a width between `2r + 2`
/// and `2r + 3` is met exactly by `full` in [4, 8]; under 2 pixels the centre fades too.
pub(crate) fn line_shape(width: f32) -> (usize, f32) {
    if width < 2.0 {
        return (0, 16.0 / width.max(0.25));
    }
    let radius = ((width - 3.0) * 0.5).ceil().max(0.0);
    let side = ((width - 2.0 * radius - 1.0) * 0.5).clamp(0.5, 1.0);
    (radius as usize, 4.0 / side)
}

/// Marks row `y` of the one-pixel edge mask: `0xff00 | object` where pixel (x, y) is the
/// near side of a discontinuity; `depth` is the view depth per pixel (metres) of rows
/// `depth_row0..`, which must cover rows `y − 1..=y + 1` inside the image.
pub(crate) fn edge_row(
    g: &GBuffer,
    depth: (&[f32], usize),
    p: &OutlineParams,
    y: usize,
    row: &mut [u16],
) {
    edge_span(g, depth, p, y, 0..g.width, row);
}

/// [`edge_row`] for the pixels `xs` of row `y` only, into `out` (one entry per pixel).
fn edge_span(
    g: &GBuffer,
    (depth, depth_row0): (&[f32], usize),
    p: &OutlineParams,
    y: usize,
    xs: Range<usize>,
    out: &mut [u16],
) {
    let (w, h) = (g.width, g.height);
    let (obj, inv_w) = (&g.object, &g.inv_w);
    let depth = |i: usize| depth[i - depth_row0 * w];
    for (x, m) in xs.zip(out.iter_mut()) {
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
        let di = depth(i);
        let curve = |a: usize, b: usize| {
            obj[a] == o && obj[b] == o && depth(a) + depth(b) - 2.0 * di > p.depth_edge * di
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

/// Rows per outline task. Each task recomputes `radius + 1` halo rows above and below
/// itself, so the whole outline of a band is made while its rows are in cache.
const OUTLINE_ROWS: usize = 32;

/// One outline pixel: band-local index, [1 2 1]² tent sum of the widened mask (1..=16,
/// 4 or more is full coverage) and the object whose darkened colour the line takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LinePixel {
    i: u32,
    sum: u8,
    object: u8,
}

/// The one-pixel edge mask of a whole G-buffer (see [`edge_row`]).
pub(crate) fn edge_mask(g: &GBuffer, p: &OutlineParams) -> Vec<u16> {
    let depth: Vec<f32> = g.inv_w.par_iter().map(|&v| 1.0 / v).collect();
    let mut mask = vec![0u16; g.width * g.height];
    mask.par_chunks_mut(g.width)
        .enumerate()
        .for_each(|(y, row)| edge_row(g, (&depth, 0), p, y, row));
    mask
}

/// The outline pixels of every band of [`OUTLINE_ROWS`] rows, in band order. `layer` is
/// the edge mask of the scenery layer `g` was rasterised over, if it was.
pub(crate) fn line_pixels(
    g: &GBuffer,
    p: &OutlineParams,
    layer: Option<&[u16]>,
) -> Vec<Vec<LinePixel>> {
    (0..g.height.div_ceil(OUTLINE_ROWS))
        .into_par_iter()
        .map(|b| {
            let rows = b * OUTLINE_ROWS..((b + 1) * OUTLINE_ROWS).min(g.height);
            band_lines(g, p, layer, rows)
        })
        .collect()
}

/// Row `y` of the one-pixel edge mask, taking the scenery layer's mask `layer` where no
/// water is in a pixel's 4-neighbourhood: [`edge_row`] reads only the pixel and those
/// neighbours, and a pixel without water holds exactly the layer's values.
fn edge_row_over(
    g: &GBuffer,
    depth: (&[f32], usize),
    p: &OutlineParams,
    layer: &[u16],
    y: usize,
    row: &mut [u16],
) {
    let (w, h) = (g.width, g.height);
    let obj = |yy: usize| &g.object[yy * w..(yy + 1) * w];
    let (up, mid, down) = (obj(y.saturating_sub(1)), obj(y), obj((y + 1).min(h - 1)));
    let water = |o: u8| o == object::WATER;
    let lrow = &layer[y * w..(y + 1) * w];
    let mut x = 0;
    while x < w {
        // Runs of pixels with no water around them copy the layer; the rest are computed.
        let dry = |x: usize| {
            !(water(up[x])
                || water(mid[x])
                || water(down[x])
                || water(mid[x.saturating_sub(1)])
                || water(mid[(x + 1).min(w - 1)]))
        };
        let start = x;
        while x < w && dry(x) {
            x += 1;
        }
        row[start..x].copy_from_slice(&lrow[start..x]);
        let start = x;
        while x < w && !dry(x) {
            x += 1;
        }
        if x > start {
            edge_span(g, depth, p, y, start..x, &mut row[start..x]);
        }
    }
}

/// Rows `r` widened by `k` rows each way, clipped to `0..h`.
fn widen(r: &Range<usize>, k: usize, h: usize) -> Range<usize> {
    r.start.saturating_sub(k)..(r.end + k).min(h)
}

/// The outline pixels of rows `rows`: the one-pixel mask, its max filter and the tent,
/// each on exactly the rows the next step reads (the same clamping at the image border as
/// a whole-image pass).
fn band_lines(
    g: &GBuffer,
    p: &OutlineParams,
    layer: Option<&[u16]>,
    rows: Range<usize>,
) -> Vec<LinePixel> {
    let (w, h, rad) = (g.width, g.height, p.radius);
    // Rows of the widened mask (read by the tent and the colour pick), of the raw mask
    // (read by the max filter) and of depth (read by the mask's neighbours).
    let wide = widen(&rows, 1, h);
    let raw = widen(&wide, rad, h);
    let deep = widen(&raw, 1, h);
    let depth: Vec<f32> = g.inv_w[deep.start * w..deep.end * w]
        .iter()
        .map(|&v| 1.0 / v)
        .collect();
    let mut mask = vec![0u16; raw.len() * w];
    for (k, row) in mask.chunks_mut(w).enumerate() {
        match layer {
            Some(l) => edge_row_over(g, (&depth, deep.start), p, l, raw.start + k, row),
            None => edge_row(g, (&depth, deep.start), p, raw.start + k, row),
        }
    }
    let mask = if rad == 0 {
        mask
    } else {
        let mut tmp = vec![0u16; mask.len()];
        for (t, src) in tmp.chunks_mut(w).zip(mask.chunks(w)) {
            for (x, t) in t.iter_mut().enumerate() {
                let (a, b) = (x.saturating_sub(rad), (x + rad).min(w - 1));
                *t = src[a..=b].iter().copied().max().unwrap_or(0);
            }
        }
        let mut out = vec![0u16; wide.len() * w];
        for (k, row) in out.chunks_mut(w).enumerate() {
            let y = wide.start + k;
            let (a, b) = (y.saturating_sub(rad), (y + rad).min(h - 1));
            for (x, o) in row.iter_mut().enumerate() {
                *o = (a..=b)
                    .map(|yy| tmp[(yy - raw.start) * w + x])
                    .max()
                    .unwrap_or(0);
            }
        }
        out
    };
    // `mask` now holds rows `wide` of the widened mask. The tent runs on whole rows (so
    // it vectorises), with the image-border clamping written out at both ends.
    let m = |y: usize, x: usize| mask[(y - wide.start) * w + x];
    let mut tent = vec![0u8; wide.len() * w];
    let mut on = vec![0u8; w];
    for (row, mrow) in tent.chunks_mut(w).zip(mask.chunks(w)) {
        if mrow.iter().all(|&v| v == 0) {
            continue;
        }
        for (o, &v) in on.iter_mut().zip(mrow) {
            *o = u8::from(v >> 8 != 0);
        }
        for (t, k) in row[1..w - 1].iter_mut().zip(on.windows(3)) {
            *t = k[0] + 2 * k[1] + k[2];
        }
        row[0] = 3 * on[0] + on[1];
        row[w - 1] = on[w - 2] + 3 * on[w - 1];
    }
    let t = |y: usize| &tent[(y - wide.start) * w..(y - wide.start + 1) * w];
    let mut sums = vec![0u8; w];
    let mut out = Vec::new();
    for y in rows.clone() {
        let (u, d) = (y.saturating_sub(1), (y + 1).min(h - 1));
        for (((s, &a), &b), &c) in sums.iter_mut().zip(t(u)).zip(t(y)).zip(t(d)) {
            *s = a + 2 * b + c;
        }
        for (x, &sum) in sums.iter().enumerate() {
            if sum > 0 {
                let mut best = 0u16;
                for yy in u..=d {
                    for xx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                        best = best.max(m(yy, xx));
                    }
                }
                out.push(LinePixel {
                    i: ((y - rows.start) * w + x) as u32,
                    sum,
                    object: best as u8,
                });
            }
        }
    }
    out
}

/// Coverage of a tent sum, `full` being full coverage (see [`OutlineParams::full`]).
/// (The arithmetic of the whole-image pass, whose sums were 255 per unit: exact in f32.)
fn coverage(sum: u8, full: f32) -> f32 {
    (255.0 * f32::from(sum) / (255.0 * full)).min(1.0)
}

/// Darkens outline pixels of `colour` in place; `layer` as for [`line_pixels`].
pub(crate) fn draw_outlines(
    g: &GBuffer,
    colour: &mut [[u8; 3]],
    shader: &Shader,
    p: &OutlineParams,
    layer: Option<&[u16]>,
) {
    let lines = line_pixels(g, p, layer);
    let line: Vec<Vec3> = (0..=255u8).map(|o| shader.base(o) * p.darken).collect();
    colour
        .par_chunks_mut(OUTLINE_ROWS * g.width)
        .zip(lines.par_iter())
        .for_each(|(band, lines)| {
            for l in lines {
                let k = coverage(l.sum, p.full);
                blend(&mut band[l.i as usize], line[usize::from(l.object)], k);
            }
        });
}
