//! Anti-aliased 2D drawing onto the shaded frame, hidden where the z-buffer says the
//! stroke is behind something: tapered polylines (ripples) and outlined unions of discs
//! (crests, foam, spray).
//!
//! Coverage is the exact distance to the shape minus the radius, clamped to one pixel of
//! ramp; overlapping parts of one shape take the maximum coverage, so joints and
//! overlapping discs never double-darken.

use glam::{Vec2, Vec3};

use super::raster::{GBuffer, object};

/// Largest stroke bounding box side, pixels: anything bigger is a degenerate projection
/// (an anchor right in front of the eye) and is skipped.
const MAX_SHAPE_PX: f32 = 1024.0;

/// A [0, 1] colour rounded to 8 bits per channel.
#[inline]
pub(crate) fn pack(c: Vec3) -> [u8; 3] {
    let q = (c.clamp(Vec3::ZERO, Vec3::ONE) * 255.0 + 0.5).as_uvec3();
    [q.x as u8, q.y as u8, q.z as u8]
}

/// An 8-bit colour as [0, 1] floats.
#[inline]
pub(crate) fn unpack(c: [u8; 3]) -> Vec3 {
    Vec3::new(f32::from(c[0]), f32::from(c[1]), f32::from(c[2])) * (1.0 / 255.0)
}

/// Paints `c` over `px` with coverage `k` in [0, 1].
#[inline]
pub(crate) fn blend(px: &mut [u8; 3], c: Vec3, k: f32) {
    *px = pack(unpack(*px).lerp(c, k));
}

/// Where a stroke may show.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DepthTest {
    /// How far behind the visible surface a stroke may lie and still show, metres.
    pub tolerance: f32,
    /// Show only on water pixels (ripples), not on scenery or background.
    pub water_only: bool,
}

impl DepthTest {
    fn visible(&self, g: &GBuffer, i: usize, depth: f32) -> bool {
        if self.water_only && g.object[i] != object::WATER {
            return false;
        }
        depth <= g.depth(i) + self.tolerance
    }
}

/// A frame being painted: colours plus the G-buffer for depth tests.
pub(crate) struct Canvas<'a> {
    /// 8-bit sRGB colours, row-major.
    pub colour: &'a mut [[u8; 3]],
    /// The frame's G-buffer.
    pub g: &'a GBuffer,
}

/// A polyline vertex: screen position (pixels), view depth (metres), half width (pixels).
#[derive(Clone, Copy, Debug)]
pub(crate) struct StrokePoint {
    pub s: Vec2,
    pub depth: f32,
    pub half: f32,
}

/// Pixel box `[x0, x1) × [y0, y1)` around a shape, clipped to the image.
fn pixel_box(lo: Vec2, hi: Vec2, w: usize, h: usize) -> Option<(usize, usize, usize, usize)> {
    if !(lo.is_finite() && hi.is_finite()) || (hi - lo).max_element() > MAX_SHAPE_PX {
        return None;
    }
    let x0 = lo.x.floor().max(0.0) as usize;
    let y0 = lo.y.floor().max(0.0) as usize;
    let x1 = (hi.x.ceil().max(0.0) as usize).min(w);
    let y1 = (hi.y.ceil().max(0.0) as usize).min(h);
    (x0 < x1 && y0 < y1).then_some((x0, y0, x1, y1))
}

/// Distance from `p` to segment `a b`, and the parameter of the closest point.
fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> (f32, f32) {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    ((p - (a + ab * t)).length(), t)
}

/// Draws a tapered polyline of `colour` at opacity `alpha`.
pub(crate) fn stroke(
    canvas: &mut Canvas<'_>,
    pts: &[StrokePoint],
    colour: Vec3,
    alpha: f32,
    test: DepthTest,
) {
    let (w, h) = (canvas.g.width, canvas.g.height);
    let pad = pts.iter().map(|p| p.half).fold(0.0, f32::max) + 1.0;
    let lo = pts.iter().fold(Vec2::INFINITY, |m, p| m.min(p.s)) - pad;
    let hi = pts.iter().fold(Vec2::NEG_INFINITY, |m, p| m.max(p.s)) + pad;
    let Some((x0, y0, x1, y1)) = pixel_box(lo, hi, w, h) else {
        return;
    };
    let bw = x1 - x0;
    let n = bw * (y1 - y0);
    let (mut cover, mut depth) = (vec![0f32; n], vec![0f32; n]);
    for seg in pts.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let pad = Vec2::splat(a.half.max(b.half) + 1.0);
        let Some((sx0, sy0, sx1, sy1)) = pixel_box(a.s.min(b.s) - pad, a.s.max(b.s) + pad, w, h)
        else {
            continue;
        };
        for y in sy0.max(y0)..sy1.min(y1) {
            for x in sx0.max(x0)..sx1.min(x1) {
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let (d, t) = segment_distance(c, a.s, b.s);
                let k = (a.half + (b.half - a.half) * t + 0.5 - d).clamp(0.0, 1.0);
                let j = (y - y0) * bw + (x - x0);
                if k > cover[j] {
                    cover[j] = k;
                    depth[j] = a.depth + (b.depth - a.depth) * t;
                }
            }
        }
    }
    for y in y0..y1 {
        for x in x0..x1 {
            let (i, j) = (y * w + x, (y - y0) * bw + (x - x0));
            if cover[j] > 0.0 && test.visible(canvas.g, i, depth[j]) {
                blend(&mut canvas.colour[i], colour, cover[j] * alpha);
            }
        }
    }
}

/// A disc of [`blobs`]: centre and radius (pixels), view depth (metres), opacity.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Disc {
    pub c: Vec2,
    pub r: f32,
    pub depth: f32,
    pub alpha: f32,
}

/// Outlined unions of discs: every disc's ring is painted under every disc's fill, so
/// touching discs merge into one cloud with one outline.
pub(crate) fn blobs(
    canvas: &mut Canvas<'_>,
    discs: &[Disc],
    ring: f32,
    fill: Vec3,
    line: Vec3,
    test: DepthTest,
) {
    let (w, h) = (canvas.g.width, canvas.g.height);
    let mut boxes = Vec::with_capacity(discs.len());
    let (mut lo, mut hi) = (Vec2::INFINITY, Vec2::NEG_INFINITY);
    for d in discs {
        let pad = Vec2::splat(d.r + ring + 1.0);
        let b = pixel_box(d.c - pad, d.c + pad, w, h);
        if b.is_some() {
            lo = lo.min(d.c - pad);
            hi = hi.max(d.c + pad);
        }
        boxes.push(b);
    }
    let Some((bx0, by0, bx1, by1)) = pixel_box(lo, hi, w, h).or_else(|| {
        // The union may exceed the per-shape limit while every disc is small: use the frame.
        boxes.iter().any(Option::is_some).then_some((0, 0, w, h))
    }) else {
        return;
    };
    let bw = bx1 - bx0;
    let n = bw * (by1 - by0);
    // Small discs (growing in, or far away) get a thinner ring, or they read as dark specks.
    let ring_of = |r: f32| ring.min(0.3 * r + 0.25);
    let (mut fill_k, mut ring_k, mut depth) =
        (vec![0f32; n], vec![0f32; n], vec![f32::INFINITY; n]);
    for (d, b) in discs.iter().zip(&boxes) {
        let Some((x0, y0, x1, y1)) = *b else { continue };
        for y in y0..y1 {
            for x in x0..x1 {
                let dist = (Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - d.c).length();
                let outer = (d.r + ring_of(d.r) + 0.5 - dist).clamp(0.0, 1.0) * d.alpha;
                if outer <= 0.0 {
                    continue;
                }
                let j = (y - by0) * bw + (x - bx0);
                ring_k[j] = ring_k[j].max(outer);
                fill_k[j] = fill_k[j].max((d.r + 0.5 - dist).clamp(0.0, 1.0) * d.alpha);
                depth[j] = depth[j].min(d.depth);
            }
        }
    }
    for y in by0..by1 {
        for x in bx0..bx1 {
            let j = (y - by0) * bw + (x - bx0);
            let i = y * w + x;
            if ring_k[j] > 0.0 && test.visible(canvas.g, i, depth[j]) {
                let c = unpack(canvas.colour[i]).lerp(line, ring_k[j]);
                canvas.colour[i] = pack(c.lerp(fill, fill_k[j]));
            }
        }
    }
}
