//! The walls' and obstacles' share of a particle's density and density gradient for
//! `dfsph`: Akinci et al. 2012 boundary particles, placed on the fluid's own lattice and
//! generated on the fly instead of stored.
//!
//! The solid is sampled where the fluid's lattice `min + (k + ½) s` would continue: its
//! points beyond the walls (none above an open top) and inside obstacles (exactly the ones
//! the initial fill leaves out). Continuing the fill's own lattice matters when the domain
//! is not a whole number of spacings: the last fluid layer can sit anywhere up to the wall,
//! and the first boundary layer must still be one spacing beyond it. Each carries the fluid's SPH mass (Akinci's volume
//! Ψ = ρ0 / Σ W on a regular lattice), so a resting lattice reads ρ0 next to a wall, in an
//! edge and in a corner exactly as in the bulk: no start-up jolt. Nothing is allocated per
//! boundary point: a particle within h of a solid scans the ≤ (2h/s + 1)³ lattice points
//! around it, once per substep; the solves reuse the result. An obstacle thinner than the
//! spacing may hold no lattice point and then exerts no pressure; the collision pass still
//! keeps particles out of it.

use super::cubic::CubicKernel;
use crate::engine::scene::Obstacle;
use glam::Vec3;

/// The solid geometry seen by the density and pressure sums.
#[derive(Clone, Debug)]
pub struct WallDensity {
    /// Lower domain corner, metres.
    pub min: Vec3,
    /// Upper domain corner, metres.
    pub max: Vec3,
    /// No ceiling.
    pub open_top: bool,
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Lattice spacing s, metres.
    pub spacing: f32,
    /// The density kernel.
    pub kernel: CubicKernel,
}

/// Most lattice coordinates per axis within h of a particle (h ≤ 6 s is enforced by the
/// neighbour range, so 2·6 + 1 = 13 suffice; a few spare).
const MAX_AXIS: usize = 16;

impl WallDensity {
    /// (Σ_b W(x − x_b), Σ_b ∇W(x − x_b)) over the boundary points within h of `x`, in
    /// 1/m³ and 1/m⁴; the caller multiplies by the boundary mass.
    #[inline]
    pub fn at(&self, x: Vec3) -> (f32, Vec3) {
        let h = self.kernel.h;
        let near_wall = (0..3).any(|a| {
            x[a] - self.min[a] < h || (self.max[a] - x[a] < h && !(a == 2 && self.open_top))
        });
        let near: Vec<&Obstacle> = self.obstacles.iter().filter(|o| gap(o, x) < h).collect();
        if !near_wall && near.is_empty() {
            return (0.0, Vec3::ZERO);
        }
        // Per axis: the lattice coordinates within h, and whether each is in the solid.
        let mut coords = [[(0.0f32, false); MAX_AXIS]; 3];
        let mut counts = [0usize; 3];
        for a in 0..3 {
            let open = a == 2 && self.open_top;
            let mut push = |c: f32, solid: bool| {
                if (c - x[a]).abs() < h && counts[a] < MAX_AXIS {
                    coords[a][counts[a]] = (c, solid);
                    counts[a] += 1;
                }
            };
            let s = self.spacing;
            let (lo, hi) = (self.min[a], self.max[a]);
            let first = ((x[a] - h - lo) / s - 0.5).ceil() as i64;
            let last = ((x[a] + h - lo) / s - 0.5).floor() as i64;
            for k in first..=last {
                let c = lo + (k as f32 + 0.5) * s;
                push(c, c < lo || (c > hi && !open));
            }
        }
        let (mut w, mut g) = (0.0f32, Vec3::ZERO);
        for &(cx, sx) in &coords[0][..counts[0]] {
            for &(cy, sy) in &coords[1][..counts[1]] {
                for &(cz, sz) in &coords[2][..counts[2]] {
                    let b = Vec3::new(cx, cy, cz);
                    let solid = sx || sy || sz || near.iter().any(|o| o.contains(b));
                    if solid {
                        let d = x - b;
                        let r = d.length();
                        if r < h {
                            w += self.kernel.w(r);
                            g += self.kernel.grad(d, r);
                        }
                    }
                }
            }
        }
        (w, g)
    }
}

/// Distance from `x` to the obstacle's bounding shape, metres (0 inside).
fn gap(o: &Obstacle, x: Vec3) -> f32 {
    match *o {
        Obstacle::Box { min, max } => {
            let (lo, hi) = (Vec3::from_array(min), Vec3::from_array(max));
            (lo - x).max(x - hi).max(Vec3::ZERO).length()
        }
        Obstacle::Sphere { center, radius } => {
            ((x - Vec3::from_array(center)).length() - radius).max(0.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walls(obstacles: Vec<Obstacle>, open_top: bool) -> WallDensity {
        WallDensity {
            min: Vec3::ZERO,
            max: Vec3::ONE,
            open_top,
            obstacles,
            spacing: 0.01,
            kernel: CubicKernel::new(0.02),
        }
    }

    /// Σ W over the fluid lattice points within h of `x` plus the boundary's share.
    fn total(w: &WallDensity, x: Vec3) -> f32 {
        let s = w.spacing;
        let mut sum = w.at(x).0;
        for i in 0..100 {
            for j in 0..100 {
                for k in 0..100 {
                    let p = (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * s;
                    if (p - x).length() < w.kernel.h && !w.obstacles.iter().any(|o| o.contains(p)) {
                        sum += w.kernel.w((p - x).length());
                    }
                }
            }
        }
        sum
    }

    #[test]
    fn a_resting_lattice_reads_the_same_at_a_wall_an_edge_and_a_corner_as_in_the_bulk() {
        let w = walls(vec![], false);
        let bulk = total(&w, Vec3::splat(0.505));
        for x in [
            Vec3::new(0.505, 0.505, 0.005),
            Vec3::new(0.005, 0.505, 0.005),
            Vec3::new(0.995, 0.995, 0.995),
        ] {
            let t = total(&w, x);
            assert!((t / bulk - 1.0).abs() < 1e-4, "{x}: {t} vs {bulk}");
        }
        let box_obstacle = Obstacle::Box {
            min: [0.3, 0.3, 0.0],
            max: [0.6, 0.6, 0.4],
        };
        let w = walls(vec![box_obstacle], false);
        let t = total(&w, Vec3::new(0.615, 0.455, 0.205));
        assert!(
            (t / bulk - 1.0).abs() < 1e-4,
            "beside the box: {t} vs {bulk}"
        );
    }

    #[test]
    fn the_floor_pushes_up_and_an_open_top_does_not_push_down() {
        let w = walls(vec![], true);
        let (phi, grad) = w.at(Vec3::new(0.505, 0.505, 0.005));
        assert!(phi > 0.0);
        // ∇W summed over points below points down (it grows towards them).
        assert!(grad.z < 0.0 && grad.x.abs() < 1e-3 * grad.z.abs(), "{grad}");
        assert_eq!(w.at(Vec3::new(0.505, 0.505, 0.995)).0, 0.0);
        assert_eq!(w.at(Vec3::splat(0.5)), (0.0, Vec3::ZERO));
    }
}
