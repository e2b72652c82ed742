//! The walls' and obstacles' share of a particle's density and density gradient for
//! `dfsph`: each solid surface within h of a particle counts as a flat solid half-space
//! ([`WallTable`]), the continuous limit of a layer of Akinci 2012 boundary particles.
//!
//! Why not boundary particles: for the axis-aligned domain faces the half-space integral
//! is exact and costs a table look-up per face within reach, no particles, no grid, no
//! memory. Obstacles use the same table along their distance and normal: exact for box
//! faces, an approximation at box edges and on balls (which curve away from the fluid, so
//! the planar wall slightly over-counts their solid). Edges and corners of the domain
//! count the overlap of two faces twice; that region is beyond both faces, reached only by
//! particles within h of both, and shows as a slightly larger corner push.

use super::cubic::WallTable;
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
    /// Φ and Φ' of one flat wall.
    pub table: WallTable,
    /// Support radius, metres.
    pub h: f32,
}

impl WallDensity {
    /// Σ Φ over every surface within h of `x` (dimensionless; ρ0 × it is the solid's
    /// density share) and Σ ∇Φ (1/m), which points from the fluid into the solid.
    #[inline]
    pub fn at(&self, x: Vec3) -> (f32, Vec3) {
        let (mut phi, mut grad) = (0.0f32, Vec3::ZERO);
        let mut add = |d: f32, n: Vec3| {
            if d < self.h {
                let (p, dp) = self.table.eval(d);
                phi += p;
                // d grows along n (into the fluid); Φ' < 0, so ∇Φ points into the solid.
                grad += n * dp;
            }
        };
        for a in 0..3 {
            let mut n = Vec3::ZERO;
            n[a] = 1.0;
            add(x[a] - self.min[a], n);
            if !(a == 2 && self.open_top) {
                add(self.max[a] - x[a], -n);
            }
        }
        for o in &self.obstacles {
            let (d, n) = distance(o, x);
            add(d, n);
        }
        (phi, grad)
    }
}

/// Distance from `x` to the obstacle's surface (0 inside) and the unit normal pointing
/// away from the solid.
fn distance(o: &Obstacle, x: Vec3) -> (f32, Vec3) {
    match *o {
        Obstacle::Box { min, max } => {
            let (lo, hi) = (Vec3::from_array(min), Vec3::from_array(max));
            let out = (lo - x).max(x - hi).max(Vec3::ZERO);
            let d = out.length();
            if d > 0.0 {
                return (d, out * (x - (lo + hi) * 0.5).signum() / d);
            }
            // Inside: the nearest face's normal, so the push leads out.
            let (below, above) = (x - lo, hi - x);
            let mut best = (f32::INFINITY, Vec3::Z);
            for a in 0..3 {
                let mut n = Vec3::ZERO;
                n[a] = 1.0;
                if below[a] < best.0 {
                    best = (below[a], -n);
                }
                if above[a] < best.0 {
                    best = (above[a], n);
                }
            }
            (0.0, best.1)
        }
        Obstacle::Sphere { center, radius } => {
            let off = x - Vec3::from_array(center);
            let len = off.length();
            let n = if len > 0.0 { off / len } else { Vec3::Z };
            ((len - radius).max(0.0), n)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::sim::cubic::CubicKernel;

    fn walls(obstacles: Vec<Obstacle>) -> WallDensity {
        let k = CubicKernel::new(0.02);
        WallDensity {
            min: Vec3::ZERO,
            max: Vec3::ONE,
            open_top: true,
            obstacles,
            table: WallTable::new(&k),
            h: 0.02,
        }
    }

    #[test]
    fn the_floor_pushes_up_and_an_open_top_does_not_push_down() {
        let w = walls(vec![]);
        let (phi, grad) = w.at(Vec3::new(0.5, 0.5, 0.005));
        assert!(phi > 0.1 && phi < 0.5, "{phi}");
        assert!(grad.z < 0.0 && grad.x == 0.0 && grad.y == 0.0, "{grad}");
        assert_eq!(w.at(Vec3::new(0.5, 0.5, 0.9995)).0, 0.0);
        assert_eq!(w.at(Vec3::splat(0.5)), (0.0, Vec3::ZERO));
    }

    #[test]
    fn a_box_face_reads_like_a_wall() {
        let b = Obstacle::Box {
            min: [0.4, 0.4, 0.4],
            max: [0.6, 0.6, 0.6],
        };
        let w = walls(vec![b]);
        let (phi, grad) = w.at(Vec3::new(0.61, 0.5, 0.5));
        let (wall, wall_grad) = w.at(Vec3::new(0.5, 0.5, 0.01));
        assert!((phi - wall).abs() < 1e-6);
        assert!((grad.x - wall_grad.z).abs() < 1e-3 && grad.x < 0.0, "{grad}");
    }
}
