//! One anisotropic kernel added to a block's samples: the field term
//! `scale · P(|G (x − c)|)` of an [`Ellipsoid`] at every stored point inside its support.
//!
//! Every quantity a point's term depends on comes from the particle and the point's global
//! grid index alone (never from the block the point is stored in), so a point shared by two
//! blocks gets bit-identical sums in both and the stitched mesh stays closed.

use glam::IVec3;

use super::anisotropy::Ellipsoid;
use super::field::{Lattice, SIDE, ceil, floor};
use crate::sim::kernels::poly6_cube;

/// Points added per chunk of a row: one AVX2 vector, or two SSE ones (each point's term is
/// computed alone, so the width changes no bit).
const LANES: usize = 8;
/// Rows whose span is set up together.
const ROW_GROUP: usize = 4;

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
    // with a few multiply-adds a row (the per-row set-up is most of a small kernel's cost).
    let m = e.g * e.g;
    let (axx, axy, axz) = (m.x_axis.x, m.x_axis.y, m.x_axis.z);
    let (ayy, ayz, azz) = (m.y_axis.y, m.y_axis.z, m.z_axis.z);
    let cell = lattice.cell;
    let a = cell * cell * axx;
    let inv_a = 1.0 / a;
    let w = weight * e.scale;
    let yz = YzShadow::of(e);
    // Offsets from the centre of the particle's own box's first x point (not the block's),
    // so every term depends on the particle and the point's global index alone.
    let dx0 = lattice.coord(lo.x) - e.centre.x;
    for z in clo.z..=chi.z {
        let dz = lattice.coord(z) - e.centre.z;
        let Some((y0, y1)) = yz.rows(dz, e.centre.y, lattice) else {
            continue;
        };
        // The parts of b and c that do not depend on dy.
        let cz = dx0 * (axx * dx0 + 2.0 * axz * dz) + azz * dz * dz - 1.0;
        let cy = 2.0 * (axy * dx0 + ayz * dz);
        let bz = cell * (axx * dx0 + axz * dz);
        let by = cell * axy;
        let (ya, yb) = (y0.max(clo.y), y1.min(chi.y));
        // Rows in groups of ROW_GROUP: the set-up (a square root and two roundings a row) runs
        // on all of a group's rows at once, where one row at a time it was most of a
        // kernel's cost; every value is the one the row alone would get.
        let mut y = ya;
        while y <= yb {
            let mut span = [(0i32, -1i32); ROW_GROUP];
            let (mut bs, mut cs) = ([0.0f32; ROW_GROUP], [0.0f32; ROW_GROUP]);
            for i in 0..ROW_GROUP {
                let dy = lattice.coord(y + i as i32) - e.centre.y;
                // |G d|² < 1 for k between the roots of a k² + 2 b k + c = 0.
                let b = bz + by * dy;
                let c = cz + dy * (cy + ayy * dy);
                let disc = b * b - a * c;
                let root = disc.max(0.0).sqrt();
                let first = floor((-b - root) * inv_a).max(clo.x - lo.x);
                let last = ceil((-b + root) * inv_a).min(chi.x - lo.x);
                let hit = disc > 0.0 && y + (i as i32) <= yb;
                span[i] = if hit { (first, last) } else { (0, -1) };
                (bs[i], cs[i]) = (b, c);
            }
            for (i, &(first, last)) in span.iter().enumerate() {
                if last < first {
                    continue;
                }
                let r = ((z - base.z) as usize) * SIDE + (y + i as i32 - base.y) as usize;
                if rows.is_some_and(|rows| rows[r] == 0) {
                    continue;
                }
                add_row(
                    out,
                    (r * SIDE) as i32 + lo.x - base.x,
                    first,
                    last,
                    a,
                    bs[i],
                    cs[i],
                    w,
                );
            }
            y += ROW_GROUP as i32;
        }
    }
}

/// Adds `w · P` along one row, where `|G d|² − 1 = a k² + 2 b k + c` at the row's point
/// `k` (counted from `row`, an index into `out`), for k in `first..=last`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn add_row(out: &mut [f32], row: i32, first: i32, last: i32, a: f32, b: f32, c: f32, w: f32) {
    // Whole chunks of LANES points; lanes past `last` add exactly +0.0, which changes no
    // bit of a non-negative sum (the stored rows have LANES points of padding).
    let lastf = last as f32;
    let b2 = 2.0 * b;
    let mut k = first;
    while k <= last {
        let at = (row + k) as usize;
        // |u0 + k·step|² − 1 = c + k (2b + a k): two multiply-adds a point, where the
        // vector form costs six multiplies (the splat's inner loop). Points past the
        // support get q ≥ 0, a term of exactly 0.
        let kf: [f32; LANES] = std::array::from_fn(|i| (k + i as i32) as f32);
        let mut t = [0.0f32; LANES];
        for i in 0..LANES {
            let q = c + kf[i] * (b2 + a * kf[i]);
            let term = poly6_cube(-q) * w;
            t[i] = if kf[i] <= lastf { term } else { 0.0 };
        }
        for (v, t) in out[at..at + LANES].iter_mut().zip(t) {
            *v += t;
        }
        k += LANES as i32;
    }
}

/// The support's shadow on the y–z plane, `B_yy y² + 2 B_yz y z + B_zz z² < 1` (offsets
/// from the centre, m), from `A = G²` with x eliminated (a Schur complement): which rows of
/// a z-plane the ellipsoid crosses, so the rows of its bounding box it misses cost nothing.
struct YzShadow {
    yy: f32,
    yz: f32,
    zz: f32,
}

impl YzShadow {
    fn of(e: &Ellipsoid) -> Self {
        let a = e.g * e.g;
        let (xx, xy, xz) = (a.x_axis.x, a.x_axis.y, a.x_axis.z);
        Self {
            yy: a.y_axis.y - xy * xy / xx,
            yz: a.y_axis.z - xy * xz / xx,
            zz: a.z_axis.z - xz * xz / xx,
        }
    }

    /// Grid rows (inclusive y indices) the support crosses in the plane `dz` metres from the
    /// centre; `None` when it misses the plane. (A row it only grazes has terms of ≈ 0.)
    fn rows(&self, dz: f32, cy: f32, lattice: &Lattice) -> Option<(i32, i32)> {
        let b = self.yz * dz;
        let disc = b * b - self.yy * (self.zz * dz * dz - 1.0);
        if disc <= 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let lo = cy + (-b - root) / self.yy;
        let hi = cy + (-b + root) / self.yy;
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
