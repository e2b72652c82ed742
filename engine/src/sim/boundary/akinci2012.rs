//! Akinci et al. 2012 ("Versatile rigid-fluid coupling for incompressible SPH", SIGGRAPH
//! 2012) boundary particles: the walls' and obstacles' share of a particle's density and
//! density gradient, placed on the fluid's own lattice and generated on the fly instead of
//! stored.
//!
//! The solid is sampled where the fluid's lattice `min + (k + ½) s` would continue: its
//! points beyond the walls (none above an open top) and inside obstacles (exactly the ones
//! the initial fill leaves out). Continuing the fill's own lattice matters when the domain
//! is not a whole number of spacings: the last fluid layer can sit anywhere up to the wall,
//! and the first boundary layer must still be one spacing beyond it. Each carries the
//! fluid's SPH mass (Akinci's volume Ψ = ρ0 / Σ W on a regular lattice), so a resting
//! lattice reads ρ0 next to a wall, in an edge and in a corner exactly as in the bulk: no
//! start-up jolt. Nothing is allocated per boundary point: a particle within h of a solid
//! scans the ≤ (2h/s + 1)³ lattice points around it, once per substep; the solves reuse
//! the result. An obstacle thinner than the spacing may hold no lattice point and then
//! exerts no pressure; the collision pass still keeps particles out of it.
//!
//! The kernel is the solver's: `dfsph` sums the cubic spline, `muller2003` poly6 for the
//! density and the spiky gradient for the pressure ([`BoundaryKernel`]).

use crate::scene::Obstacle;
use crate::sim::cubic::CubicKernel;
use glam::Vec3;

/// The kernel a solver sums the boundary points with: W for its density, ∇W for its
/// pressure (they may be two kernels, as in `muller2003`).
pub(crate) trait BoundaryKernel: Copy + std::fmt::Debug {
    /// Support radius h, metres.
    fn h(&self) -> f32;
    /// W(r), 1/m³.
    fn w(&self, r: f32) -> f32;
    /// ∇W at offset `d` = x − x_b with length `r`, 1/m⁴ (zero at r = 0 and beyond h).
    fn grad(&self, d: Vec3, r: f32) -> Vec3;
}

impl BoundaryKernel for CubicKernel {
    #[inline]
    fn h(&self) -> f32 {
        self.h
    }
    #[inline]
    fn w(&self, r: f32) -> f32 {
        CubicKernel::w(self, r)
    }
    #[inline]
    fn grad(&self, d: Vec3, r: f32) -> Vec3 {
        CubicKernel::grad(self, d, r)
    }
}

/// The solid geometry seen by the density and pressure sums.
#[derive(Clone, Debug)]
pub(crate) struct Akinci2012<K: BoundaryKernel = CubicKernel> {
    /// Lower domain corner, metres.
    min: Vec3,
    /// Upper domain corner, metres.
    max: Vec3,
    /// No ceiling.
    open_top: bool,
    /// Obstacles at rest.
    obstacles: Vec<Obstacle>,
    /// Moving obstacles: their boundary points are their t = 0 lattice points carried
    /// along, so a gate at rest against a resting column reads exactly as a still one.
    moving: Vec<MovingSolid>,
    /// Lattice spacing s, metres.
    spacing: f32,
    /// The density and pressure kernel.
    kernel: K,
    /// Whether the points beyond the domain's walls count; without them (the walls are
    /// `mirror` walls) only the obstacles' points inside the domain do.
    walls: bool,
}

/// A moving obstacle and where it is at the time last set.
#[derive(Clone, Debug)]
struct MovingSolid {
    /// Its t = 0 shape (motion included).
    shape: Obstacle,
    /// Displacement from that shape now, metres.
    offset: Vec3,
    /// Velocity now, m/s.
    velocity: Vec3,
}

/// Most lattice coordinates per axis within h of a particle (h ≤ 6 s is enforced by the
/// neighbour range, so 2·6 + 1 = 13 suffice; a few spare).
const MAX_AXIS: usize = 16;

impl<K: BoundaryKernel> Akinci2012<K> {
    /// The solid of a domain box and its obstacles (moving ones at their t = 0 place),
    /// sampled on the lattice of spacing `spacing` (metres).
    pub(crate) fn new(
        min: Vec3,
        max: Vec3,
        open_top: bool,
        obstacles: &[Obstacle],
        spacing: f32,
        kernel: K,
    ) -> Self {
        let (moving, still): (Vec<_>, Vec<_>) =
            obstacles.iter().partition(|o| o.motion().is_some());
        Self {
            min,
            max,
            open_top,
            obstacles: still.into_iter().cloned().collect(),
            moving: moving
                .into_iter()
                .map(|o| MovingSolid {
                    shape: o.clone(),
                    offset: Vec3::ZERO,
                    velocity: Vec3::ZERO,
                })
                .collect(),
            spacing,
            kernel,
            walls: true,
        }
    }

    /// The obstacles alone: the domain's walls are left to another model (`mirror`), and
    /// an obstacle's points beyond a wall do not count (the wall's model stands for them).
    pub(crate) fn without_walls(self) -> Self {
        Self {
            walls: false,
            ..self
        }
    }

    /// The first two values of [`Self::at_with_rate`].
    #[cfg(test)]
    fn at(&self, x: Vec3) -> (f32, Vec3) {
        let (w, g, _) = self.at_with_rate(x);
        (w, g)
    }

    /// Places the moving obstacles where they are at time `t`, seconds.
    pub(crate) fn set_time(&mut self, t: f64) {
        for m in &mut self.moving {
            m.offset = m.shape.displacement(t);
            m.velocity = m.shape.velocity_at(t);
        }
    }

    /// True when some obstacle moves (then [`Self::at_with_rate`]'s third value can be
    /// non-zero).
    pub(crate) fn has_moving(&self) -> bool {
        !self.moving.is_empty()
    }

    /// (Σ_b W(x − x_b), Σ_b ∇W(x − x_b)) over the boundary points within h of `x`, in
    /// 1/m³ and 1/m⁴, and Σ_b v_b·∇W(x − x_b) (1/(m³ s)), the moving boundary points'
    /// share of Dρ/Dt (a still solid's points have v_b = 0); the caller multiplies by the
    /// boundary mass.
    #[inline]
    pub(crate) fn at_with_rate(&self, x: Vec3) -> (f32, Vec3, f32) {
        let (mut w, mut g) = self.still_at(x);
        let mut rate = 0.0f32;
        for m in &self.moving {
            let (mw, mg) = self.moving_at(m, x);
            w += mw;
            g += mg;
            rate += m.velocity.dot(mg);
        }
        (w, g, rate)
    }

    /// True when lattice point `b` is solid without the moving obstacles: beyond a wall
    /// or inside a still obstacle.
    fn still_solid(&self, b: Vec3) -> bool {
        let beyond = (0..3)
            .any(|a| b[a] < self.min[a] || (b[a] > self.max[a] && !(a == 2 && self.open_top)));
        beyond || self.obstacles.iter().any(|o| o.contains(b))
    }

    /// The share of one moving obstacle: its t = 0 lattice points, carried by its offset,
    /// that are not solid already (a point beyond a wall counts once, as the wall's).
    fn moving_at(&self, m: &MovingSolid, x: Vec3) -> (f32, Vec3) {
        let h = self.kernel.h();
        let xr = x - m.offset;
        if gap(&m.shape, xr) >= h {
            return (0.0, Vec3::ZERO);
        }
        let mut axes = [[0.0f32; MAX_AXIS]; 3];
        let mut counts = [0usize; 3];
        for a in 0..3 {
            self.lattice_near(xr, a, |c| {
                axes[a][counts[a]] = c;
                counts[a] += 1;
            });
        }
        let mut sum = (0.0f32, Vec3::ZERO);
        for &cx in &axes[0][..counts[0]] {
            for &cy in &axes[1][..counts[1]] {
                for &cz in &axes[2][..counts[2]] {
                    let rest = Vec3::new(cx, cy, cz);
                    let b = rest + m.offset;
                    if m.shape.contains(rest) && !self.still_solid(b) {
                        self.add_point(x, b, &mut sum);
                    }
                }
            }
        }
        sum
    }

    /// Calls `f` with each lattice coordinate `min + (k + ½) s` on axis `a` within h of
    /// `x` (at most [`MAX_AXIS`] of them).
    #[inline]
    fn lattice_near(&self, x: Vec3, a: usize, mut f: impl FnMut(f32)) {
        let (h, s, lo) = (self.kernel.h(), self.spacing, self.min[a]);
        let first = ((x[a] - h - lo) / s - 0.5).ceil() as i64;
        let last = ((x[a] + h - lo) / s - 0.5).floor() as i64;
        let mut n = 0;
        for k in first..=last {
            let c = lo + (k as f32 + 0.5) * s;
            if (c - x[a]).abs() < h && n < MAX_AXIS {
                f(c);
                n += 1;
            }
        }
    }

    /// Adds boundary point `b`'s W and ∇W at `x` to `sum` (nothing beyond h).
    #[inline]
    fn add_point(&self, x: Vec3, b: Vec3, sum: &mut (f32, Vec3)) {
        let d = x - b;
        let r = d.length();
        if r < self.kernel.h() {
            sum.0 += self.kernel.w(r);
            sum.1 += self.kernel.grad(d, r);
        }
    }

    /// The walls' and still obstacles' share.
    #[inline]
    fn still_at(&self, x: Vec3) -> (f32, Vec3) {
        let mut sum = (0.0f32, Vec3::ZERO);
        self.still_points(x, |b| self.add_point(x, b, &mut sum));
        sum
    }

    /// [`Self::at_with_rate`]'s first two values and Σ_b W₂(x − x_b) of a second kernel
    /// `other` (the same h) over the same points, in one sweep of the lattice: the sums,
    /// bit for bit, of this solid and of one with the same geometry and `other`'s kernel.
    /// For a solid without moving obstacles.
    #[inline]
    pub(crate) fn still_at_with<K2: BoundaryKernel>(
        &self,
        x: Vec3,
        other: &K2,
    ) -> (f32, Vec3, f32) {
        debug_assert!(!self.has_moving() && other.h() == self.kernel.h());
        let mut sum = (0.0f32, Vec3::ZERO, 0.0f32);
        let h = self.kernel.h();
        self.still_points(x, |b| {
            let d = x - b;
            let r = d.length();
            if r < h {
                sum.0 += self.kernel.w(r);
                sum.1 += self.kernel.grad(d, r);
                sum.2 += other.w(r);
            }
        });
        sum
    }

    /// Calls `visit` with every lattice point of the walls and still obstacles within
    /// reach of `x` (some beyond h), in a fixed order.
    #[inline]
    fn still_points(&self, x: Vec3, mut visit: impl FnMut(Vec3)) {
        let h = self.kernel.h();
        let near_wall = self.walls
            && (0..3).any(|a| {
                x[a] - self.min[a] < h || (self.max[a] - x[a] < h && !(a == 2 && self.open_top))
            });
        let near: Vec<&Obstacle> = self.obstacles.iter().filter(|o| gap(o, x) < h).collect();
        if !near_wall && near.is_empty() {
            return;
        }
        // Per axis: the lattice coordinates within h, and whether each is in the solid.
        let mut coords = [[(0.0f32, false); MAX_AXIS]; 3];
        let mut counts = [0usize; 3];
        for a in 0..3 {
            let open = a == 2 && self.open_top;
            let (lo, hi) = (self.min[a], self.max[a]);
            self.lattice_near(x, a, |c| {
                coords[a][counts[a]] = (c, c < lo || (c > hi && !open));
                counts[a] += 1;
            });
        }
        for &(cx, sx) in &coords[0][..counts[0]] {
            for &(cy, sy) in &coords[1][..counts[1]] {
                for &(cz, sz) in &coords[2][..counts[2]] {
                    let b = Vec3::new(cx, cy, cz);
                    let beyond = sx || sy || sz;
                    let solid = if beyond {
                        self.walls
                    } else {
                        near.iter().any(|o| o.contains(b))
                    };
                    if solid {
                        visit(b);
                    }
                }
            }
        }
    }
}

/// Distance from `x` to the obstacle's bounding shape, metres (0 inside).
fn gap(o: &Obstacle, x: Vec3) -> f32 {
    match *o {
        Obstacle::Box { min, max, .. } => {
            let (lo, hi) = (Vec3::from_array(min), Vec3::from_array(max));
            (lo - x).max(x - hi).max(Vec3::ZERO).length()
        }
        Obstacle::Sphere { center, radius, .. } => {
            ((x - Vec3::from_array(center)).length() - radius).max(0.0)
        }
        // A lower bound, which is all the "within h?" tests need.
        Obstacle::Ramp { from, to, .. } => crate::scene::RampPlanes::new(from, to)
            .signed_bound(x)
            .max(0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walls(obstacles: Vec<Obstacle>, open_top: bool) -> Akinci2012 {
        Akinci2012::new(
            Vec3::ZERO,
            Vec3::ONE,
            open_top,
            &obstacles,
            0.01,
            CubicKernel::new(0.02),
        )
    }

    /// Σ W over the fluid lattice points within h of `x` plus the boundary's share.
    fn total(w: &Akinci2012, x: Vec3) -> f32 {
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
            motion: None,
        };
        let w = walls(vec![box_obstacle], false);
        let t = total(&w, Vec3::new(0.615, 0.455, 0.205));
        assert!(
            (t / bulk - 1.0).abs() < 1e-4,
            "beside the box: {t} vs {bulk}"
        );
    }

    /// A second kernel of the same h, for the one-sweep sums.
    #[derive(Clone, Copy, Debug)]
    struct Tent(f32);

    impl BoundaryKernel for Tent {
        fn h(&self) -> f32 {
            self.0
        }
        fn w(&self, r: f32) -> f32 {
            self.0 - r
        }
        fn grad(&self, _d: Vec3, _r: f32) -> Vec3 {
            Vec3::ZERO
        }
    }

    #[test]
    fn one_sweep_gives_the_bits_of_the_two_solids_it_stands_for() {
        let obstacle = Obstacle::Sphere {
            center: [0.5, 0.5, 0.1],
            radius: 0.08,
            motion: None,
        };
        let solid = walls(vec![obstacle.clone()], true);
        let tent = Akinci2012::new(Vec3::ZERO, Vec3::ONE, true, &[obstacle], 0.01, Tent(0.02));
        let mut near = 0;
        for i in 0..4000 {
            let f = i as f32;
            let x = Vec3::new(
                (f * 0.37).fract(),
                (f * 0.61).fract(),
                (f * 0.113).fract() * 0.3,
            );
            let (w, g, t) = solid.still_at_with(x, &Tent(0.02));
            let (w0, g0) = solid.at(x);
            let t0 = tent.at(x).0;
            assert_eq!(
                (w.to_bits(), t.to_bits()),
                (w0.to_bits(), t0.to_bits()),
                "{x}"
            );
            assert_eq!(
                g.to_array().map(f32::to_bits),
                g0.to_array().map(f32::to_bits)
            );
            near += (w > 0.0) as usize;
        }
        assert!(near > 100, "{near} points near the solid");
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

#[cfg(test)]
mod moving_tests {
    use super::*;
    use crate::scene::Motion;

    fn paddle(motion: Option<Motion>) -> Obstacle {
        Obstacle::Box {
            min: [0.3, 0.3, 0.0],
            max: [0.6, 0.6, 0.4],
            motion,
        }
    }

    fn walls(obstacles: Vec<Obstacle>, open_top: bool) -> Akinci2012 {
        Akinci2012::new(
            Vec3::ZERO,
            Vec3::ONE,
            open_top,
            &obstacles,
            0.01,
            CubicKernel::new(0.02),
        )
    }

    const UP: Motion = Motion {
        velocity: [0.0, 0.0, 2.0],
        start: 0.0,
        stop: 1.0,
    };

    #[test]
    fn a_moving_obstacle_before_it_moves_reads_as_a_still_one() {
        let still = walls(vec![paddle(None)], false);
        let mut moving = walls(vec![paddle(Some(UP))], false);
        moving.set_time(0.0);
        for x in [
            Vec3::new(0.615, 0.455, 0.205),
            Vec3::new(0.455, 0.295, 0.005),
            Vec3::new(0.595, 0.605, 0.395),
        ] {
            let (a, b) = (still.at(x), moving.at(x));
            assert!(
                (a.0 - b.0).abs() <= 1e-6 * a.0.abs().max(1.0),
                "{x}: {a:?} vs {b:?}"
            );
            assert!(
                (a.1 - b.1).length() <= 1e-5 * a.1.length().max(1.0),
                "{x}: {a:?} vs {b:?}"
            );
        }
        // Before the start it has no velocity, so no density rate.
        assert_eq!(moving.at_with_rate(Vec3::new(0.615, 0.455, 0.205)).2, 0.0);
    }

    #[test]
    fn a_moved_obstacle_carries_its_boundary_points_and_their_velocity() {
        let still = walls(vec![paddle(None)], true);
        let mut moving = walls(vec![paddle(Some(UP))], true);
        // 0.1 s at 2 m/s: 0.2 m up, a whole number of spacings plus a third of one.
        moving.set_time(0.101_666);
        let d = Vec3::new(0.0, 0.0, 0.2 + 0.01 / 3.0);
        // Beside the box, away from the floor and the box's old place: the same sums as
        // the still box at the point moved back.
        let x = Vec3::new(0.608, 0.455, 0.305);
        let (w0, g0) = still.at(x);
        let (w1, g1, rate) = moving.at_with_rate(x + d);
        assert!(w0 > 0.0);
        assert!((w0 - w1).abs() <= 1e-4 * w0, "{w0} vs {w1}");
        assert!((g0 - g1).length() <= 1e-3 * g0.length(), "{g0} vs {g1}");
        assert!((rate - 2.0 * g1.z).abs() <= 1e-5 * g1.length().max(1.0));
        // Where the box was and no longer is, only the floor is felt.
        let below = Vec3::new(0.455, 0.455, 0.105);
        assert_eq!(moving.at(below), (0.0, Vec3::ZERO));
        assert!(still.at(below).0 > 0.0);
    }

    #[test]
    fn a_moving_obstacle_s_points_beyond_a_wall_count_once() {
        // A box through the ceiling of a closed domain, lifted by 0.05 m: above the ceiling
        // the solid is the wall's, and the box must not add its points there again. So it
        // reads exactly as a still box of its in-domain part, [0.55, 1.0] in z.
        let tall = Obstacle::Box {
            min: [0.3, 0.3, 0.5],
            max: [0.6, 0.6, 1.2],
            motion: Some(UP),
        };
        let mut w = walls(vec![tall], false);
        w.set_time(0.025);
        let inside = Obstacle::Box {
            min: [0.3, 0.3, 0.55],
            max: [0.6, 0.6, 1.0],
            motion: None,
        };
        let still = walls(vec![inside], false);
        let plain = walls(vec![], false);
        let x = Vec3::new(0.608, 0.455, 0.995);
        let (with_box, _) = w.at(x);
        let (expected, _) = still.at(x);
        assert!(expected > plain.at(x).0, "the box adds density beside it");
        assert!(
            (with_box - expected).abs() <= 1e-4 * expected,
            "{with_box} vs {expected}"
        );
    }
}
