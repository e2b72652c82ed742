//! The global fluid lattice: where blocks and spheres put their particles.
//!
//! Every shape fills points of one lattice anchored half a spacing inside the domain's lower
//! corner, so overlapping shapes share points instead of stacking particles on top of each
//! other; a point belongs to the first shape that contains it. Points inside obstacles are
//! skipped. Counting and filling walk the same points, so the count checked against the
//! limit before allocation is exactly what gets allocated.

use super::error::SceneError;
use super::schema::{Emitter, Obstacle, Scene, WallModel};
use super::valid::{FluidParams, ValidScene};
use glam::Vec3;
use std::ops::ControlFlow;

/// A fluid shape of the scene, borrowed.
#[derive(Clone, Copy)]
enum Shape {
    Block { min: [f32; 3], max: [f32; 3] },
    Ball { center: [f32; 3], radius: f32 },
}

impl Shape {
    fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        match *self {
            Shape::Block { min, max } => (min, max),
            Shape::Ball {
                center: c,
                radius: r,
            } => (
                [c[0] - r, c[1] - r, c[2] - r],
                [c[0] + r, c[1] + r, c[2] + r],
            ),
        }
    }

    fn contains(&self, p: [f64; 3]) -> bool {
        match *self {
            Shape::Block { min, max } => {
                (0..3).all(|a| p[a] >= min[a] as f64 && p[a] < max[a] as f64)
            }
            Shape::Ball { center, radius } => {
                let d2: f64 = (0..3).map(|a| (p[a] - center[a] as f64).powi(2)).sum();
                d2 <= (radius as f64).powi(2)
            }
        }
    }

    fn volume(&self) -> f64 {
        let (lo, hi) = self.bounds();
        match *self {
            Shape::Block { .. } => (0..3).map(|a| (hi[a] - lo[a]) as f64).product(),
            Shape::Ball { radius, .. } => {
                4.0 / 3.0 * std::f64::consts::PI * (radius as f64).powi(3)
            }
        }
    }
}

fn shapes(scene: &Scene) -> Vec<(String, Shape, [f32; 3])> {
    let blocks = scene.blocks.iter().enumerate().map(|(i, b)| {
        (
            format!("blocks[{i}]"),
            Shape::Block {
                min: b.min,
                max: b.max,
            },
            b.velocity,
        )
    });
    let balls = scene.spheres.iter().enumerate().map(|(i, s)| {
        let shape = Shape::Ball {
            center: s.center,
            radius: s.radius,
        };
        (format!("spheres[{i}]"), shape, s.velocity)
    });
    blocks.chain(balls).collect()
}

/// Grid indices k along one axis whose points dmin + (k + ½) s lie in [lo, hi], for the
/// grid step `s` on that axis.
fn k_range(dmin: f32, lo: f32, hi: f32, s: f64) -> std::ops::Range<i64> {
    let a = ((lo - dmin) as f64 / s - 0.5).ceil() as i64;
    let b = ((hi - dmin) as f64 / s - 0.5).floor() as i64 + 1;
    a.max(0)..b.max(a.max(0))
}

/// splitmix64: a fast, well-mixed hash for keyed random draws.
fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// A uniform draw in [-1, 1) keyed by seed, lattice point and axis.
fn jitter_unit(seed: u64, k: [i64; 3], axis: u64) -> f64 {
    let mut h = splitmix(seed ^ 0x746f_6f6e_7761_7465);
    for c in k {
        h = splitmix(h ^ c as u64);
    }
    h = splitmix(h ^ axis);
    (h >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Walks every initial particle in creation order: `visit(field, position, velocity)`.
/// Refuses up front a shape whose volume alone needs more than `budget` particles.
fn for_each_point(
    scene: &Scene,
    fluid: &FluidParams,
    budget: u64,
    limit: usize,
    mut visit: impl FnMut(&str, Vec3, Vec3) -> ControlFlow<()>,
) -> Result<(), SceneError> {
    let s = fluid.spacing as f64;
    let grid = &fluid.lattice;
    let pitch = grid.pitch.map(|p| p as f64);
    let (dmin, dmax) = (scene.domain.min, scene.domain.max);
    // Mirror walls reflect a particle and its neighbours across each wall, assuming the
    // lattice's last point lies half a pitch inside it, as at the lower corner. Where the
    // domain is not a whole number of pitches the last point can lie nearer (0.045 s in
    // SPHERIC test 2 at s = 0.55/30 m) and meets its own image almost on it: the start
    // blows up. Such points are not filled (the points' cells of pitch³ stay inside the
    // walls); the tolerance keeps a layer that fits to rounding. Akinci's points continue the lattice beyond the walls, so they keep the
    // lattice's spacing to any point and need no such rule.
    let wall_gap = |a: usize, p: f64| {
        let top = a < 2 || !scene.domain.open_top;
        top && p > dmax[a] as f64 - 0.5 * pitch[a] * (1.0 - 1e-3)
    };
    let mirror = scene.solver.walls == WallModel::Mirror;
    let shapes = shapes(scene);
    for (i, (field, shape, velocity)) in shapes.iter().enumerate() {
        let estimate = shape.volume() / (s * s * s);
        if estimate > 2.0 * budget as f64 + 1000.0 {
            return Err(SceneError::TooManyParticles {
                field: field.clone(),
                count: estimate as u64,
                limit,
            });
        }
        let (lo, hi) = shape.bounds();
        let r: Vec<_> = (0..3)
            .map(|a| k_range(dmin[a], lo[a], hi[a], pitch[a]))
            .collect();
        for kz in r[2].clone() {
            for ky in r[1].clone() {
                for kx in r[0].clone() {
                    let k = [kx, ky, kz];
                    if !grid.holds(k) {
                        continue;
                    }
                    let p = [0, 1, 2].map(|a| dmin[a] as f64 + (k[a] as f64 + 0.5) * pitch[a]);
                    if !shape.contains(p) || shapes[..i].iter().any(|(_, o, _)| o.contains(p)) {
                        continue;
                    }
                    if mirror && (0..3).any(|a| wall_gap(a, p[a])) {
                        continue;
                    }
                    let j = scene.jitter as f64 * s;
                    let p =
                        [0, 1, 2].map(|a| (p[a] + j * jitter_unit(scene.seed, k, a as u64)) as f32);
                    let p = Vec3::from_array(p);
                    if scene.obstacles.iter().any(|o| o.contains(p)) {
                        continue;
                    }
                    if visit(field, p, Vec3::from_array(*velocity)).is_break() {
                        return Ok(());
                    }
                }
            }
        }
    }
    Ok(())
}

/// Counts the initial particles exactly, refusing past `budget` without allocating them.
/// `limit` is the configured maximum reported in the error; `budget` what is left of it
/// after the emitters.
pub(crate) fn count_initial(
    scene: &Scene,
    fluid: &FluidParams,
    budget: u64,
    limit: usize,
) -> Result<u64, SceneError> {
    let mut count = 0u64;
    let mut over: Option<String> = None;
    for_each_point(scene, fluid, budget, limit, |field, _, _| {
        count += 1;
        if count > budget {
            over = Some(field.to_string());
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    })?;
    match over {
        Some(field) => Err(SceneError::TooManyParticles {
            field,
            count,
            limit,
        }),
        None => Ok(count),
    }
}

/// The initial particles of a validated scene: positions (metres) and velocities (m/s) in
/// creation order, each with room reserved for everything its emitters will add.
pub fn fill(valid: &ValidScene) -> (Vec<Vec3>, Vec<Vec3>) {
    let n = valid.initial_particles;
    let cap = valid.max_particles;
    let (mut position, mut velocity) = (Vec::with_capacity(cap), Vec::with_capacity(cap));
    // Validation already walked these points, so the budget cannot be exceeded here.
    let walked = for_each_point(&valid.scene, &valid.fluid, n as u64, n, |_, x, v| {
        position.push(x);
        velocity.push(v);
        ControlFlow::Continue(())
    });
    debug_assert!(walked.is_ok() && position.len() == n);
    (position, velocity)
}

/// The emitter rate that fills its nozzle disc at the particle spacing: π r²/s² · speed/s.
pub fn natural_emitter_rate(e: &Emitter, spacing: f32) -> f32 {
    let disc = (std::f32::consts::PI * e.radius * e.radius / (spacing * spacing)).max(1.0);
    disc * e.speed / spacing
}

impl Obstacle {
    /// True when `p` (metres) lies strictly inside the obstacle.
    pub fn contains(&self, p: Vec3) -> bool {
        match *self {
            Obstacle::Box { min, max, .. } => {
                let (lo, hi) = (Vec3::from_array(min), Vec3::from_array(max));
                p.cmpgt(lo).all() && p.cmplt(hi).all()
            }
            Obstacle::Sphere { center, radius, .. } => {
                p.distance_squared(Vec3::from_array(center)) < radius * radius
            }
            Obstacle::Ramp { from, to, .. } => super::RampPlanes::new(from, to).contains(p),
        }
    }
}
