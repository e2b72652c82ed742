//! Triangle setup: project vertices, clip against the near plane and a guard band, cull
//! back faces, and snap to fixed-point screen coordinates.
//!
//! Snapping to 1/256 pixel happens once per vertex, here, so every band and every thread
//! sees exactly the same integer triangle and the edge tests agree bit for bit.

use glam::{Vec3, Vec4};
use rayon::prelude::*;

use super::camera::View;
use super::tri::{BAND_ROWS, RTri, RVert, SUB_BITS, TriChunk, signed_area};

/// Guard band: vertices further than this from the image (pixels) are clipped, which keeps
/// every edge-function product inside an i64.
const GUARD_PX: f32 = 65536.0;
/// Triangles set up per parallel task.
const CHUNK: usize = 4096;

/// A triangle list to draw: borrowed mesh arrays plus how to draw them.
pub struct Part<'a> {
    /// Vertex positions, metres.
    pub positions: &'a [Vec3],
    /// Unit vertex normals.
    pub normals: &'a [Vec3],
    /// Triangles, counter-clockwise seen from the front.
    pub indices: &'a [[u32; 3]],
    /// Object id per triangle, or one for all when it has a single entry.
    pub objects: &'a [u8],
    /// Draw back faces too (water); otherwise they are culled (walls seen from inside).
    pub two_sided: bool,
    /// Whether this part is water.
    pub water: bool,
}

/// A clip-space vertex with its normal, for clipping.
#[derive(Clone, Copy)]
struct CVert {
    c: Vec4,
    n: Vec3,
}

/// Sets up every part's triangles: chunks in part then triangle order.
pub fn setup(view: &View, parts: &[Part<'_>]) -> Vec<TriChunk> {
    let mut buffers = SetupBuffers::default();
    let used = setup_into(view, parts, &mut buffers).len();
    buffers.chunks.truncate(used);
    buffers.chunks
}

/// Set-up memory kept from frame to frame (a [`super::Renderer`]'s): projected vertices
/// and triangle chunks, so a frame refills them instead of allocating and faulting in
/// megabytes of fresh pages.
#[derive(Debug, Default)]
pub struct SetupBuffers {
    /// One part's projected vertices.
    verts: Vec<RVert>,
    /// Chunks, the first ones in use; the rest keep their memory for a bigger frame.
    chunks: Vec<TriChunk>,
}

/// [`setup`] into reused `buffers`: the same chunks, returned as a slice of them.
pub fn setup_into<'b>(
    view: &View,
    parts: &[Part<'_>],
    buffers: &'b mut SetupBuffers,
) -> &'b [TriChunk] {
    let bands = (view.height as usize).div_ceil(BAND_ROWS);
    let mut used = 0;
    for part in parts {
        // Snapped once per vertex; a negative 1/w marks a vertex outside the guard band,
        // whose triangles take the clipping path.
        part.positions
            .par_iter()
            .zip(part.normals.par_iter())
            .map(|(&p, &n)| {
                let c = view.clip(p);
                if inside_guard(view, c) {
                    snap(view, CVert { c, n })
                } else {
                    RVert {
                        x: 0,
                        y: 0,
                        inv_w: -1.0,
                        n,
                    }
                }
            })
            .collect_into_vec(&mut buffers.verts);
        let verts = &buffers.verts;
        let n = part.indices.len().div_ceil(CHUNK);
        if buffers.chunks.len() < used + n {
            buffers.chunks.resize_with(used + n, TriChunk::default);
        }
        buffers.chunks[used..used + n]
            .par_iter_mut()
            .zip(part.indices.par_chunks(CHUNK))
            .enumerate()
            .for_each(|(k, (chunk, tris))| {
                let local = chunk.refill();
                for (j, t) in tris.iter().enumerate() {
                    let object = part.objects[if part.objects.len() == 1 {
                        0
                    } else {
                        k * CHUNK + j
                    }];
                    let v = [
                        verts[t[0] as usize],
                        verts[t[1] as usize],
                        verts[t[2] as usize],
                    ];
                    if v[0].inv_w > 0.0 && v[1].inv_w > 0.0 && v[2].inv_w > 0.0 {
                        emit(view, v, object, part, local);
                    } else {
                        let cv = t.map(|i| CVert {
                            c: view.clip(part.positions[i as usize]),
                            n: part.normals[i as usize],
                        });
                        clip_triangle(view, cv, object, part, local);
                    }
                }
                chunk.bin(bands);
            });
        used += n;
    }
    &buffers.chunks[..used]
}

fn inside_guard(view: &View, c: Vec4) -> bool {
    let gx = GUARD_PX / (view.width * 0.5);
    let gy = GUARD_PX / (view.height * 0.5);
    c.w > view.near && c.x.abs() <= gx * c.w && c.y.abs() <= gy * c.w && c.is_finite()
}

fn clip_triangle(view: &View, cv: [CVert; 3], object: u8, part: &Part<'_>, out: &mut Vec<RTri>) {
    if cv.iter().any(|v| !v.c.is_finite()) {
        return;
    }
    let poly = clip_polygon(view, &cv);
    for i in 1..poly.len().saturating_sub(1) {
        let tri = [poly[0], poly[i], poly[i + 1]].map(|v| snap(view, v));
        emit(view, tri, object, part, out);
    }
}

/// Sutherland–Hodgman against the near plane and the four guard planes.
fn clip_polygon(view: &View, tri: &[CVert; 3]) -> Vec<CVert> {
    let gx = GUARD_PX / (view.width * 0.5);
    let gy = GUARD_PX / (view.height * 0.5);
    let planes = [
        (Vec4::new(0.0, 0.0, 0.0, 1.0), -view.near * 1.0001),
        (Vec4::new(-1.0, 0.0, 0.0, gx), 0.0),
        (Vec4::new(1.0, 0.0, 0.0, gx), 0.0),
        (Vec4::new(0.0, -1.0, 0.0, gy), 0.0),
        (Vec4::new(0.0, 1.0, 0.0, gy), 0.0),
    ];
    let mut poly: Vec<CVert> = tri.to_vec();
    for (a, b) in planes {
        let mut next = Vec::with_capacity(poly.len() + 2);
        for i in 0..poly.len() {
            let p = poly[i];
            let q = poly[(i + 1) % poly.len()];
            let dp = a.dot(p.c) + b;
            let dq = a.dot(q.c) + b;
            if dp >= 0.0 {
                next.push(p);
            }
            if (dp >= 0.0) != (dq >= 0.0) {
                let t = dp / (dp - dq);
                next.push(CVert {
                    c: p.c + (q.c - p.c) * t,
                    n: p.n + (q.n - p.n) * t,
                });
            }
        }
        poly = next;
        if poly.len() < 3 {
            return Vec::new();
        }
    }
    poly
}

fn snap(view: &View, v: CVert) -> RVert {
    let s = view.clip_to_screen(v.c);
    let scale = (1u32 << SUB_BITS) as f32;
    RVert {
        x: (s.x * scale).round() as i32,
        y: (s.y * scale).round() as i32,
        inv_w: 1.0 / v.c.w,
        n: v.n,
    }
}

fn emit(view: &View, mut v: [RVert; 3], object: u8, part: &Part<'_>, out: &mut Vec<RTri>) {
    let one = 1i32 << SUB_BITS;
    let half = one / 2;
    // Pixel (px, py) has its centre at px*256 + 128; the box holds every centre that can
    // be inside. Most triangles of a fine mesh hold none and leave here, before any more
    // arithmetic.
    let lo = |a: i32| (a - half + one - 1).div_euclid(one);
    let hi = |a: i32| (a - half).div_euclid(one);
    let x0 = lo(v[0].x.min(v[1].x).min(v[2].x)).max(0);
    let x1 = hi(v[0].x.max(v[1].x).max(v[2].x)).min(view.width as i32 - 1);
    if x0 > x1 {
        return;
    }
    let y0 = lo(v[0].y.min(v[1].y).min(v[2].y)).max(0);
    let y1 = hi(v[0].y.max(v[1].y).max(v[2].y)).min(view.height as i32 - 1);
    if y0 > y1 {
        return;
    }
    let area = signed_area(&v);
    // Counter-clockwise from the front becomes negative area once y points down.
    let front = area < 0;
    if area == 0 || (!front && !part.two_sided) {
        return;
    }
    if front {
        v.swap(1, 2);
    } else {
        for r in &mut v {
            r.n = -r.n;
        }
    }
    out.push(RTri {
        v,
        x0: x0 as u16,
        x1: x1 as u16,
        y0: y0 as u16,
        y1: y1 as u16,
        object,
        water: part.water,
        back: !front,
    });
}
