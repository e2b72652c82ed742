//! One anisotropic kernel added to a block's samples: the field term
//! `scale · P(|G (x − c)|)` of an [`Ellipsoid`] at every stored point inside its support.
//!
//! Every quantity a point's term depends on comes from the particle and the point's global
//! grid index alone (never from the block the point is stored in), so a point shared by two
//! blocks gets bit-identical sums in both and the stitched mesh stays closed.

use glam::{IVec3, Vec3};

use super::anisotropy::Ellipsoid;
use super::field::{Lattice, SIDE, ceil, floor};
use crate::sim::kernels::poly6_cube;

/// Points added per chunk of a row (one SSE vector).
const LANES: usize = 4;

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
/// only on the rows of stored points where `rows[z * SIDE + y]` is non-zero.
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
    // G is symmetric: one grid step along x moves u = G d by G's first column times a cell.
    let step = e.g.x_axis * lattice.cell;
    let a = step.length_squared();
    let inv_a = 1.0 / a;
    let w = weight * e.scale;
    let yz = YzShadow::of(e);
    for z in clo.z..=chi.z {
        let Some((y0, y1)) = yz.rows(lattice.coord(z) - e.centre.z, e.centre.y, lattice) else {
            continue;
        };
        for y in y0.max(clo.y)..=y1.min(chi.y) {
            let r = ((z - base.z) as usize) * SIDE + (y - base.y) as usize;
            if rows.is_some_and(|rows| rows[r] == 0) {
                continue;
            }
            // u at the row's first point of the particle's own box, not the block's.
            let d0 = Vec3::new(lattice.coord(lo.x), lattice.coord(y), lattice.coord(z)) - e.centre;
            let u0 = e.g * d0;
            // |u0 + k·step|² < 1 for k between the roots of a k² + 2 b k + c = 0.
            let b = u0.dot(step);
            let c = u0.length_squared() - 1.0;
            let disc = b * b - a * c;
            if disc <= 0.0 {
                continue;
            }
            let root = disc.sqrt();
            let first = floor((-b - root) * inv_a).max(clo.x - lo.x);
            let last = ceil((-b + root) * inv_a).min(chi.x - lo.x);
            // Whole chunks of LANES points; lanes past `last` add exactly +0.0, which changes
            // no bit of a non-negative sum (the stored rows have LANES points of padding).
            let row = (r * SIDE) as i32 + lo.x - base.x;
            let lastf = last as f32;
            let mut k = first;
            while k <= last {
                let at = (row + k) as usize;
                // Per component, so the lanes vectorise; the same arithmetic as u0 + step·k.
                let kf: [f32; LANES] = std::array::from_fn(|i| (k + i as i32) as f32);
                let mut t = [0.0f32; LANES];
                for i in 0..LANES {
                    let (ux, uy, uz) = (
                        u0.x + step.x * kf[i],
                        u0.y + step.y * kf[i],
                        u0.z + step.z * kf[i],
                    );
                    let term = poly6_cube(1.0 - (ux * ux + uy * uy + uz * uz)) * w;
                    t[i] = if kf[i] <= lastf { term } else { 0.0 };
                }
                for (v, t) in out[at..at + LANES].iter_mut().zip(t) {
                    *v += t;
                }
                k += LANES as i32;
            }
        }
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
