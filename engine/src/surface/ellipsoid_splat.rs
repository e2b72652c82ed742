//! One anisotropic kernel added to a block's samples: the field term
//! `scale · P(|G (x − c)|)` of an [`Ellipsoid`] at every stored point inside its support.
//!
//! Every quantity a point's term depends on comes from the particle and the point's global
//! grid index alone (never from the block the point is stored in), so a point shared by two
//! blocks gets bit-identical sums in both and the stitched mesh stays closed.

use glam::{IVec3, Mat3};

use super::anisotropy::Ellipsoid;
use super::field::{Lattice, SIDE, ceil, floor};
use crate::sim::kernels::poly6_cube;

/// Points added per chunk of a row: one AVX2 vector, or two SSE ones (each point's term is
/// computed alone, so the width changes no bit).
const LANES: usize = 8;

/// Grid points (inclusive, global indices) an ellipsoid may reach: its support's bounding box
/// widened to whole points, plus one, so rounding never drops a point with a non-zero term.
pub(crate) fn reach(e: &Ellipsoid, lattice: &Lattice) -> (IVec3, IVec3) {
    let lo = ((e.centre - e.half) * lattice.inv_cell)
        .to_array()
        .map(floor);
    let hi = ((e.centre + e.half) * lattice.inv_cell)
        .to_array()
        .map(ceil);
    (IVec3::from_array(lo) - 1, IVec3::from_array(hi) + 1)
}

/// Adds `weight · e.scale · P(|G (x − c)|)` to `out` (a block's stored points, x fastest,
/// stored point 0 at global index `base`) at the points inside `e`'s support; with `rows`,
/// only on the rows of stored points where `rows[z * SIDE + y]` is non-zero. Inlined, so
/// it runs in the instructions its caller is compiled for (see `BlockField::fill`).
#[inline(always)]
pub(crate) fn splat_ellipsoid(
    out: &mut [f32],
    base: IVec3,
    e: &Ellipsoid,
    weight: f32,
    lattice: &Lattice,
    rows: Option<&[u64]>,
) {
    let (lo, hi) = reach(e, lattice);
    let (clo, chi) = (lo.max(base), hi.min(base + SIDE as i32 - 1));
    if clo.cmpgt(chi).any() {
        return;
    }
    // |G d|² = dᵀ A d with A = G² (G is symmetric). Along a row, d = d0 + k·cell·x̂, so
    // |G d|² − 1 = a k² + 2 b k + c with a = cell² A_xx, b = cell (A d0)_x and
    // c = d0ᵀ A d0 − 1; b and c are polynomials in the row's offsets dy, dz, evaluated
    // with a few multiply-adds a row.
    let m = e.g * e.g;
    let (axx, axy, axz) = (m.x_axis.x, m.x_axis.y, m.x_axis.z);
    let (ayy, ayz, azz) = (m.y_axis.y, m.y_axis.z, m.z_axis.z);
    let cell = lattice.cell;
    let a = cell * cell * axx;
    let w = weight * e.scale;
    let yz = Shadow::of(&m, Axis::X);
    let xz = Shadow::of(&m, Axis::Y);
    // Offsets from the centre of the particle's own box's first x point (not the block's),
    // so every term depends on the particle and the point's global index alone.
    let dx0 = lattice.coord(lo.x) - e.centre.x;
    for z in clo.z..=chi.z {
        let dz = lattice.coord(z) - e.centre.z;
        // The plane's rows, and one span of points for all of them: the x extent of the
        // support's cross-section. Every row takes the whole span, so a row costs two
        // multiply-adds of set-up and no square root or rounding (which, row by row, were
        // most of a kernel's cost); the points of the span outside the row's own chord
        // have q ≥ 0 and add exactly +0.0, so the sums are those of the chords alone.
        let (Some((y0, y1)), Some((x0, x1))) = (
            yz.span(dz, e.centre.y, lattice),
            xz.span(dz, e.centre.x, lattice),
        ) else {
            continue;
        };
        let (ya, yb) = (y0.max(clo.y), y1.min(chi.y));
        let (first, last) = ((x0 - 1).max(clo.x) - lo.x, (x1 + 1).min(chi.x) - lo.x);
        if last < first {
            continue;
        }
        let span = Span::new(first, last, a);
        // The parts of b and c that do not depend on dy.
        let cz = dx0 * (axx * dx0 + 2.0 * axz * dz) + azz * dz * dz - 1.0;
        let cy = 2.0 * (axy * dx0 + ayz * dz);
        let bz = cell * (axx * dx0 + axz * dz);
        let by = cell * axy;
        for y in ya..=yb {
            let r = ((z - base.z) as usize) * SIDE + (y - base.y) as usize;
            if rows.is_some_and(|rows| rows[r] == 0) {
                continue;
            }
            let dy = lattice.coord(y) - e.centre.y;
            let b = bz + by * dy;
            let c = cz + dy * (cy + ayy * dy);
            span.add_row(out, (r * SIDE) as i32 + lo.x - base.x, b, c, w);
        }
    }
}

/// Most chunks of [`LANES`] points a span of one block's row holds.
const MAX_CHUNKS: usize = SIDE.div_ceil(LANES);

/// One z-plane's span of points `first..=last` (counted from a row's start), in chunks of
/// [`LANES`], with what every row of the plane shares: each point's index `k` as f32 and
/// `a·k`. Lanes past `last` hold +∞ in both, which makes their term exactly 0 (see
/// [`Span::add_row`]), so no lane needs a mask.
struct Span {
    first: i32,
    chunks: usize,
    k: [[f32; LANES]; MAX_CHUNKS],
    ak: [[f32; LANES]; MAX_CHUNKS],
}

impl Span {
    #[inline(always)]
    fn new(first: i32, last: i32, a: f32) -> Self {
        let chunks = ((last - first) as usize / LANES + 1).min(MAX_CHUNKS);
        let mut span = Self {
            first,
            chunks,
            k: [[f32::INFINITY; LANES]; MAX_CHUNKS],
            ak: [[f32::INFINITY; LANES]; MAX_CHUNKS],
        };
        for j in 0..chunks {
            for i in 0..LANES {
                let k = first + (j * LANES + i) as i32;
                if k <= last {
                    span.k[j][i] = k as f32;
                    span.ak[j][i] = a * k as f32;
                }
            }
        }
        span
    }

    /// Adds `w · P` along one row, where `|G d|² − 1 = a k² + 2 b k + c` at the row's point
    /// `k` (counted from `row`, an index into `out`), over the span. Lanes past its end add
    /// exactly +0.0 (q = +∞), which changes no bit of a non-negative sum (the stored rows
    /// have LANES points of padding).
    #[inline(always)]
    fn add_row(&self, out: &mut [f32], row: i32, b: f32, c: f32, w: f32) {
        let b2 = 2.0 * b;
        let at = (row + self.first) as usize;
        for (j, (k, ak)) in self.k[..self.chunks].iter().zip(&self.ak).enumerate() {
            // |u0 + k·step|² − 1 = c + k (2b + a k): two multiply-adds a point, where the
            // vector form costs six multiplies (the splat's inner loop). Points past the
            // support get q ≥ 0, a term of exactly 0.
            let mut t = [0.0f32; LANES];
            for i in 0..LANES {
                let q = c + k[i] * (b2 + ak[i]);
                t[i] = poly6_cube(-q) * w;
            }
            let at = at + j * LANES;
            for (v, t) in out[at..at + LANES].iter_mut().zip(t) {
                *v += t;
            }
        }
    }
}

/// The axis a [`Shadow`] eliminates.
#[derive(Clone, Copy)]
enum Axis {
    X,
    Y,
}

/// The support's shadow on the plane of z and one other axis u (y when x is eliminated, x
/// when y is), `B_uu u² + 2 B_uz u z + B_zz z² < 1` (offsets from the centre, m), from
/// `A = G²` with the eliminated axis' row and column folded in (a Schur complement): which
/// rows (or columns) of a z-plane the ellipsoid crosses, so the points of its bounding box
/// it misses cost nothing.
struct Shadow {
    uu: f32,
    uz: f32,
    zz: f32,
}

impl Shadow {
    /// The shadow of the support `dᵀ a d < 1` (`a` = G², 1/m²).
    fn of(a: &Mat3, eliminated: Axis) -> Self {
        // (A_vv, A_vu, A_vz) for the eliminated axis v, and (A_uu, A_uz) for the kept one.
        let (vv, vu, vz, uu, uz) = match eliminated {
            Axis::X => (a.x_axis.x, a.x_axis.y, a.x_axis.z, a.y_axis.y, a.y_axis.z),
            Axis::Y => (a.y_axis.y, a.y_axis.x, a.y_axis.z, a.x_axis.x, a.x_axis.z),
        };
        Self {
            uu: uu - vu * vu / vv,
            uz: uz - vu * vz / vv,
            zz: a.z_axis.z - vz * vz / vv,
        }
    }

    /// Grid indices (inclusive, along the kept axis u, whose centre coordinate is `cu`, m)
    /// the support crosses in the plane `dz` metres from the centre; `None` when it misses
    /// the plane. (A point it only grazes has a term of ≈ 0.)
    fn span(&self, dz: f32, cu: f32, lattice: &Lattice) -> Option<(i32, i32)> {
        let b = self.uz * dz;
        let disc = b * b - self.uu * (self.zz * dz * dz - 1.0);
        if disc <= 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let lo = cu + (-b - root) / self.uu;
        let hi = cu + (-b + root) / self.uu;
        Some((floor(lo * lattice.inv_cell), ceil(hi * lattice.inv_cell)))
    }
}

#[cfg(test)]
mod tests {
    use glam::{Mat3, Quat, Vec3};

    use super::*;
    use crate::surface::field::BlockField;

    /// The splat against the kernel evaluated directly at every stored point of a block,
    /// `w · scale · P(|G (x − c)|)`, for stretched, tilted ellipsoids, some crossing the
    /// block's faces: same values to rounding, and nothing reached outside the support.
    #[test]
    fn the_splat_is_the_kernel_at_every_point() {
        let spacing = 0.02;
        let h = 2.0 * spacing;
        let lattice = Lattice::new(spacing / 2.0, h, spacing * spacing * spacing);
        let block = BlockField {
            block: IVec3::ZERO,
            ..BlockField::default()
        };
        let base = block.base();
        let n = SIDE * SIDE * SIDE;
        let mut reached = 0;
        for case in 0..24 {
            let t = case as f32;
            let rotation = Mat3::from_quat(Quat::from_euler(
                glam::EulerRot::ZYX,
                t * 0.7,
                t * 1.3,
                t * 0.4,
            ));
            let axes = [1.6 - 0.05 * t, 1.0 + 0.02 * t, 0.3 + 0.03 * t];
            // Centres from the block's middle to past its faces.
            let centre = Vec3::new(
                (t * 0.37).sin() * 0.2,
                (t * 0.73).cos() * 0.15,
                (t * 0.11).sin() * 0.18,
            );
            let e = Ellipsoid::from_axes(centre, rotation, axes, h);
            let weight = 1.0 + 0.1 * t;
            let mut out = vec![0.0f32; n + 2 * LANES];
            splat_ellipsoid(&mut out, base, &e, weight, &lattice, None);
            let mut worst = 0.0f32;
            for z in 0..SIDE {
                for y in 0..SIDE {
                    for x in 0..SIDE {
                        let g = base + IVec3::new(x as i32, y as i32, z as i32);
                        let p =
                            Vec3::new(lattice.coord(g.x), lattice.coord(g.y), lattice.coord(g.z));
                        let u = e.g * (p - e.centre);
                        let direct = poly6_cube(1.0 - u.length_squared()) * weight * e.scale;
                        let got = out[BlockField::at(IVec3::new(x as i32, y as i32, z as i32))];
                        worst = worst.max((got - direct).abs());
                    }
                }
            }
            assert!(
                worst < 1e-4 * weight * e.scale,
                "case {case}: largest difference {worst}"
            );
            assert!(out[n..].iter().all(|&v| v == 0.0), "padding untouched");
            reached += usize::from(out.iter().any(|&v| v > 0.5 * weight * e.scale));
        }
        assert!(
            reached >= 12,
            "only {reached} kernels reach the block near their peak"
        );
    }
}
