//! The rasteriser: fixed-point edge functions with a top-left fill rule, a z-buffer on
//! 1/depth, perspective-correct normals, parallel over bands of rows.
//!
//! Triangles are binned to bands of [`BAND_ROWS`] rows in submission order and each band is
//! drawn by one task, so a pixel always sees the same triangles in the same order whatever
//! the thread count: the image is byte-identical on 1 or 64 threads.

use glam::Vec3;
use rayon::prelude::*;

use super::tri::{BAND_ROWS, RTri, SUB_BITS, TriChunk, signed_area};

/// Object ids written to the G-buffer.
pub mod object {
    /// Nothing drawn: background.
    pub const NONE: u8 = 0;
    /// The water surface.
    pub const WATER: u8 = 1;
    /// The tank floor.
    pub const FLOOR: u8 = 2;
    /// First tank wall (walls and ceiling use 3..=7).
    pub const WALL: u8 = 3;
    /// First obstacle (obstacles use 8..=255).
    pub const OBSTACLE: u8 = 8;
}

/// Per-pixel results of rasterisation, row-major, y down.
#[derive(Clone, Debug, PartialEq)]
pub struct GBuffer {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// 1 / view depth of the nearest surface, 1/metres; 0 where nothing was drawn.
    pub inv_w: Vec<f32>,
    /// Unit perspective-correct normal of the nearest surface (facing the camera); stored
    /// as arrays so a fresh buffer comes zeroed from the allocator.
    pub normal: Vec<[f32; 3]>,
    /// Object id of the nearest surface (see [`object`]).
    pub object: Vec<u8>,
    /// 1 / view depth of the farthest water surface, 1/metres; 0 where there is no water.
    pub water_back: Vec<f32>,
}

impl GBuffer {
    /// An empty buffer: background everywhere.
    pub fn new(width: usize, height: usize) -> GBuffer {
        let n = width * height;
        GBuffer {
            width,
            height,
            inv_w: vec![0.0; n],
            normal: vec![[0.0; 3]; n],
            object: vec![object::NONE; n],
            water_back: vec![0.0; n],
        }
    }

    /// View depth at pixel `i`, metres (+∞ for background).
    pub fn depth(&self, i: usize) -> f32 {
        1.0 / self.inv_w[i]
    }

    /// Unit normal at pixel `i` (zero for background).
    pub fn normal(&self, i: usize) -> Vec3 {
        Vec3::from(self.normal[i])
    }
}

/// Mutable views of one band of a [`GBuffer`].
pub(crate) struct Band<'a> {
    pub row0: usize,
    pub width: usize,
    pub inv_w: &'a mut [f32],
    pub normal: &'a mut [[f32; 3]],
    pub object: &'a mut [u8],
    pub water_back: &'a mut [f32],
}

/// Edge-function constants of one triangle.
pub(crate) struct Edges {
    /// Per edge (v0→v1, v1→v2, v2→v0): (dx, dy, ax, ay, bias), fixed point.
    e: [(i64, i64, i64, i64, i64); 3],
    /// 1 / (twice the area).
    pub inv_area: f32,
}

impl Edges {
    pub fn new(t: &RTri) -> Edges {
        let edge = |a: usize, b: usize| {
            let (a, b) = (t.v[a], t.v[b]);
            let dx = b.x as i64 - a.x as i64;
            let dy = b.y as i64 - a.y as i64;
            // Top-left rule for positive area on a y-down screen: a top edge is horizontal
            // going right, a left edge goes up. Pixels exactly on other edges are left out,
            // so a pixel on a shared edge belongs to exactly one triangle.
            let top_left = (dy == 0 && dx > 0) || dy < 0;
            (
                dx,
                dy,
                a.x as i64,
                a.y as i64,
                if top_left { 0 } else { -1 },
            )
        };
        Edges {
            e: [edge(0, 1), edge(1, 2), edge(2, 0)],
            inv_area: 1.0 / signed_area(&t.v) as f32,
        }
    }

    /// Edge values (v0→v1, v1→v2, v2→v0) at a fixed-point sample.
    #[inline]
    pub fn at(&self, px: i64, py: i64) -> [i64; 3] {
        let f = |(dx, dy, ax, ay, _): (i64, i64, i64, i64, i64)| dx * (py - ay) - dy * (px - ax);
        [f(self.e[0]), f(self.e[1]), f(self.e[2])]
    }

    /// The top-left biases (0 or −1) of the three edges.
    pub fn bias(&self) -> [i64; 3] {
        [self.e[0].4, self.e[1].4, self.e[2].4]
    }

    /// Change of each edge value for one pixel step right.
    fn step_x(&self) -> [i64; 3] {
        [
            -self.e[0].1 << SUB_BITS,
            -self.e[1].1 << SUB_BITS,
            -self.e[2].1 << SUB_BITS,
        ]
    }

    /// Change of each edge value for one pixel step down.
    fn step_y(&self) -> [i64; 3] {
        [
            self.e[0].0 << SUB_BITS,
            self.e[1].0 << SUB_BITS,
            self.e[2].0 << SUB_BITS,
        ]
    }
}

/// Fixed-point coordinate of the centre of pixel `p`.
pub(crate) fn centre(p: usize) -> i64 {
    ((p as i64) << SUB_BITS) + (1 << (SUB_BITS - 1))
}

/// 1/depth and the unnormalised perspective-correct normal at edge values `e`.
#[inline]
pub(crate) fn fragment(t: &RTri, e: [i64; 3], inv_area: f32) -> (f32, Vec3) {
    // The edge opposite a vertex weighs it: v0 ← e[1], v1 ← e[2], v2 ← e[0].
    let a0 = e[1] as f32 * inv_area * t.v[0].inv_w;
    let a1 = e[2] as f32 * inv_area * t.v[1].inv_w;
    let a2 = e[0] as f32 * inv_area * t.v[2].inv_w;
    // Back faces of a closed surface are hidden behind its front faces, and are drawn for
    // the thickness band: give them one vertex's normal instead of interpolating.
    if t.back {
        return (a0 + a1 + a2, t.v[0].n);
    }
    // Normals interpolate as n/w, linear in screen space; the scale is dropped later.
    (a0 + a1 + a2, t.v[0].n * a0 + t.v[1].n * a1 + t.v[2].n * a2)
}

impl Band<'_> {
    /// Normalises the band's normals once, so every later pass reads unit normals.
    pub fn finish(&mut self) {
        self.finish_where(|o| o != object::NONE);
    }

    /// Normalises the normals of pixels whose object passes `drawn`.
    #[inline]
    fn finish_where(&mut self, drawn: impl Fn(u8) -> bool) {
        for (n, &o) in self.normal.iter_mut().zip(self.object.iter()) {
            if drawn(o) {
                *n = Vec3::from(*n).normalize_or(Vec3::Z).to_array();
            }
        }
    }

    /// Writes one fragment at band-local index `i` through the depth test.
    #[inline]
    pub fn write(&mut self, t: &RTri, inv_w: f32, n: Vec3, i: usize) {
        let back = self.water_back[i];
        if t.water && (back == 0.0 || inv_w < back) {
            self.water_back[i] = inv_w;
        }
        // Strictly nearer wins, so on a tie the earlier triangle stays: order decides, and
        // the order is the submission order in every band.
        if inv_w > self.inv_w[i] {
            self.inv_w[i] = inv_w;
            self.normal[i] = n.to_array();
            self.object[i] = t.object;
        }
    }
}

fn raster_band<'a>(tris: impl Iterator<Item = &'a RTri>, band: &mut Band<'_>) {
    let rows = band.inv_w.len() / band.width;
    let (r0, r1) = (band.row0, band.row0 + rows - 1);
    for t in tris {
        let edges = Edges::new(t);
        let (bias, sx, sy) = (edges.bias(), edges.step_x(), edges.step_y());
        let (ys, ye) = ((t.y0 as usize).max(r0), (t.y1 as usize).min(r1));
        let mut row = edges.at(centre(t.x0 as usize), centre(ys));
        for y in ys..=ye {
            let mut e = row;
            let base = (y - r0) * band.width;
            for x in t.x0 as usize..=t.x1 as usize {
                if (e[0] + bias[0]) | (e[1] + bias[1]) | (e[2] + bias[2]) >= 0 {
                    let (iw, n) = fragment(t, e, edges.inv_area);
                    band.write(t, iw, n, base + x);
                }
                e = [e[0] + sx[0], e[1] + sx[1], e[2] + sx[2]];
            }
            row = [row[0] + sy[0], row[1] + sy[1], row[2] + sy[2]];
        }
    }
}

/// Rasterises set-up triangle chunks (in submission order) into a fresh G-buffer.
#[cfg(test)]
pub fn rasterize(chunks: &[TriChunk], width: usize, height: usize) -> GBuffer {
    let mut g = GBuffer::new(width, height);
    rasterize_into(chunks, &mut g);
    g
}

/// Rasterises set-up triangle chunks into `g`, reusing its memory: each band is cleared
/// right before it is drawn, while it is in cache.
pub fn rasterize_into(chunks: &[TriChunk], g: &mut GBuffer) {
    let width = g.width;
    let n = BAND_ROWS * width;
    g.inv_w
        .par_chunks_mut(n)
        .zip(g.normal.par_chunks_mut(n))
        .zip(g.object.par_chunks_mut(n))
        .zip(g.water_back.par_chunks_mut(n))
        .enumerate()
        .for_each(|(b, (((inv_w, normal), object), water_back))| {
            inv_w.fill(0.0);
            normal.fill([0.0; 3]);
            object.fill(object::NONE);
            water_back.fill(0.0);
            let mut band = Band {
                row0: b * BAND_ROWS,
                width,
                inv_w,
                normal,
                object,
                water_back,
            };
            raster_band(chunks.iter().flat_map(|c| c.band(b)), &mut band);
            band.finish();
        });
}

/// Rasterises set-up triangle chunks into `g` on top of `base`, a finished G-buffer of
/// everything drawn before them (the static scenery layer, normals already unit): the same
/// buffer as rasterising the base's triangles and then `chunks` in one go.
///
/// With `fresh` false, `g` must hold `base` plus one earlier call's triangles: then only
/// the pixels that call touched (those with a water fragment) are restored from `base`,
/// instead of copying the whole ~19 MB layer. Only water may be drawn over a base.
pub fn rasterize_over(chunks: &[TriChunk], base: &GBuffer, g: &mut GBuffer, fresh: bool) {
    let width = g.width;
    let n = BAND_ROWS * width;
    g.inv_w
        .par_chunks_mut(n)
        .zip(g.normal.par_chunks_mut(n))
        .zip(g.object.par_chunks_mut(n))
        .zip(g.water_back.par_chunks_mut(n))
        .enumerate()
        .for_each(|(b, (((inv_w, normal), object), water_back))| {
            let at = b * n;
            let end = at + inv_w.len();
            if fresh {
                inv_w.copy_from_slice(&base.inv_w[at..end]);
                normal.copy_from_slice(&base.normal[at..end]);
                object.copy_from_slice(&base.object[at..end]);
                water_back.copy_from_slice(&base.water_back[at..end]);
            } else {
                // A pixel no water fragment reached still holds exactly the base's values.
                // Runs of such pixels are skipped by a test that vectorises.
                const RUN: usize = 32;
                for s in (0..water_back.len()).step_by(RUN) {
                    let e = (s + RUN).min(water_back.len());
                    if !(water_back[s..e].iter().any(|&v| v != 0.0)
                        || object[s..e].contains(&object::WATER))
                    {
                        continue;
                    }
                    for i in s..e {
                        if water_back[i] != 0.0 || object[i] == object::WATER {
                            water_back[i] = 0.0;
                            inv_w[i] = base.inv_w[at + i];
                            normal[i] = base.normal[at + i];
                            object[i] = base.object[at + i];
                        }
                    }
                }
            }
            let mut band = Band {
                row0: b * BAND_ROWS,
                width,
                inv_w,
                normal,
                object,
                water_back,
            };
            raster_band(chunks.iter().flat_map(|c| c.band(b)), &mut band);
            // Base pixels are unit already; normalising them again could move an ulp.
            band.finish_where(|o| o == object::WATER);
        });
}
