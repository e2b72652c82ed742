//! Synthetic water for tests, benches and previews: closed heightfield slabs, icospheres
//! and particle lattices, with no simulation involved.

use glam::{Vec2, Vec3};

use super::{NamedView, ObstacleShape, RenderScene};
use crate::mesh::Mesh;
use crate::sim::Particles;

/// Builds closed meshes one piece at a time.
#[derive(Default)]
struct Builder {
    mesh: Mesh,
}

impl Builder {
    fn vertex(&mut self, p: Vec3, n: Vec3) -> u32 {
        self.mesh.positions.push(p);
        self.mesh.normals.push(n);
        self.mesh.positions.len() as u32 - 1
    }

    fn quad(&mut self, c: [Vec3; 4], n: Vec3) {
        let v = c.map(|p| self.vertex(p, n));
        self.mesh.indices.push([v[0], v[1], v[2]]);
        self.mesh.indices.push([v[0], v[2], v[3]]);
    }
}

/// A closed slab of water over the rectangle `min..max` (metres) from `bottom` up to the
/// surface `height(x, y)`, with an `nx × ny` grid of cells on top (2·nx·ny triangles there).
pub fn heightfield_slab(
    min: Vec2,
    max: Vec2,
    bottom: f32,
    nx: u32,
    ny: u32,
    height: impl Fn(f32, f32) -> f32 + Sync,
) -> Mesh {
    let mut b = Builder::default();
    let at = |i: u32, j: u32| {
        let x = min.x + (max.x - min.x) * i as f32 / nx as f32;
        let y = min.y + (max.y - min.y) * j as f32 / ny as f32;
        Vec3::new(x, y, height(x, y).max(bottom + 1e-4))
    };
    let eps = 1e-3 * (max - min).max_element();
    for j in 0..=ny {
        for i in 0..=nx {
            let p = at(i, j);
            let dx = height(p.x + eps, p.y) - height(p.x - eps, p.y);
            let dy = height(p.x, p.y + eps) - height(p.x, p.y - eps);
            b.vertex(p, Vec3::new(-dx, -dy, 2.0 * eps).normalize());
        }
    }
    let row = nx + 1;
    for j in 0..ny {
        for i in 0..nx {
            let a = j * row + i;
            b.mesh.indices.push([a, a + 1, a + row + 1]);
            b.mesh.indices.push([a, a + row + 1, a + row]);
        }
    }
    // The boundary counter-clockwise from above; each skirt faces right of its travel.
    let mut ring: Vec<(u32, u32)> = (0..nx).map(|i| (i, 0)).collect();
    ring.extend((0..ny).map(|j| (nx, j)));
    ring.extend((0..nx).map(|i| (nx - i, ny)));
    ring.extend((0..ny).map(|j| (0, ny - j)));
    for k in 0..ring.len() {
        let (p, q) = (
            at(ring[k].0, ring[k].1),
            at(ring[(k + 1) % ring.len()].0, ring[(k + 1) % ring.len()].1),
        );
        let n = (q - p).cross(Vec3::Z).normalize_or_zero();
        let (pb, qb) = (p.with_z(bottom), q.with_z(bottom));
        b.quad([pb, qb, q, p], n);
    }
    let (lo, hi) = (min.extend(bottom), max.extend(bottom));
    b.quad(
        [
            lo,
            Vec3::new(lo.x, hi.y, bottom),
            hi,
            Vec3::new(hi.x, lo.y, bottom),
        ],
        -Vec3::Z,
    );
    b.mesh
}

/// An icosphere of `subdivisions` levels (20·4^s triangles) with outward normals.
pub fn icosphere(center: Vec3, radius: f32, subdivisions: u32) -> Mesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut dirs: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(faces.len() * 4);
        for f in &faces {
            let m = [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])].map(|(a, b)| {
                *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    dirs.push((dirs[a as usize] + dirs[b as usize]).normalize());
                    dirs.len() as u32 - 1
                })
            });
            next.extend([
                [f[0], m[0], m[2]],
                [f[1], m[1], m[0]],
                [f[2], m[2], m[1]],
                m,
            ]);
        }
        faces = next;
    }
    Mesh {
        positions: dirs.iter().map(|&d| center + d * radius).collect(),
        normals: dirs,
        indices: faces,
        speeds: None,
    }
}

/// Particles on a cubic lattice of `spacing` (metres) filling `min..max` below the surface
/// `height(x, y)`, with velocity `velocity(p)` and density `rest_density`; ids in lattice
/// order.
pub fn lattice_particles(
    min: Vec3,
    max: Vec3,
    spacing: f32,
    rest_density: f32,
    height: impl Fn(f32, f32) -> f32,
    velocity: impl Fn(Vec3) -> Vec3,
) -> Particles {
    let mut p = Particles::default();
    let n = ((max - min) / spacing).ceil().as_uvec3();
    for k in 0..n.z {
        for j in 0..n.y {
            for i in 0..n.x {
                let pos = min + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * spacing;
                if pos.z > height(pos.x, pos.y) - 0.5 * spacing {
                    continue;
                }
                p.id.push(p.position.len() as u32);
                p.position.push(pos);
                p.velocity.push(velocity(pos));
                p.density.push(rest_density);
            }
        }
    }
    p
}

/// A synthetic frame: water surface, particles and scenery.
pub struct SyntheticFrame {
    /// The water surface.
    pub mesh: Mesh,
    /// Particles under it (and spray above it).
    pub particles: Particles,
    /// The tank.
    pub scene: RenderScene,
}

/// Rest density of the synthetic frames, kg/m³ (the paper's water).
pub const REST_DENSITY: f32 = 998.29;

fn tank(spacing: f32, obstacles: Vec<ObstacleShape>) -> RenderScene {
    RenderScene {
        domain_min: Vec3::ZERO,
        domain_max: Vec3::new(1.0, 0.5, 0.6),
        open_top: true,
        obstacles,
        particle_spacing: spacing,
        view: NamedView::ThreeQuarter,
        frame: None,
    }
}

/// A resting tank, 1 × 0.5 m, water 0.22 m deep with a faint swell of phase `phase`
/// (radians); `cells` grid cells along x on the surface.
pub fn calm_tank(cells: u32, phase: f32) -> SyntheticFrame {
    let h = move |x: f32, y: f32| 0.22 + 0.002 * (x * 17.0 + phase).sin() * (y * 11.0).cos();
    let mesh = heightfield_slab(Vec2::ZERO, Vec2::new(1.0, 0.5), 0.0, cells, cells / 2, h);
    let spacing = 0.02;
    let particles = lattice_particles(
        Vec3::ZERO,
        Vec3::new(1.0, 0.5, 0.3),
        spacing,
        REST_DENSITY,
        h,
        |p| Vec3::new(0.03 * (p.y * 9.0).sin(), 0.03 * (p.x * 7.0).cos(), 0.0),
    );
    SyntheticFrame {
        mesh,
        particles,
        scene: tank(spacing, Vec::new()),
    }
}

/// Surface of a dam-break surge at time parameter `t` in [0, 1]: the column collapsing from
/// the left, a steep front running right with a crest on it.
fn surge_height(t: f32, x: f32, y: f32) -> f32 {
    let front = 0.25 + 0.6 * t;
    let body = 0.3 * (1.0 - x / front).max(0.0).powf(1.6) + 0.06;
    let crest = 0.09 * (-((x - front + 0.06) / 0.05).powi(2)).exp();
    let wobble = 0.008 * (x * 23.0 + y * 9.0).sin() * (y * 13.0 - x * 5.0).cos();
    let fall = 1.0 / (1.0 + ((x - front) / 0.012).exp());
    (body + crest + wobble) * fall + 0.004
}

/// A synthetic dam-break frame at `t` in [0, 1] with `cells × cells/2` surface cells
/// (548 gives about 300k triangles), fast particles at the front and spray above it.
pub fn dam_break(cells: u32, t: f32) -> SyntheticFrame {
    let h = move |x: f32, y: f32| surge_height(t, x, y);
    let mesh = heightfield_slab(Vec2::ZERO, Vec2::new(1.0, 0.5), 0.0, cells, cells / 2, h);
    let spacing = 0.015;
    let front = 0.25 + 0.6 * t;
    let mut particles = lattice_particles(
        Vec3::ZERO,
        Vec3::new(1.0, 0.5, 0.45),
        spacing,
        REST_DENSITY,
        h,
        |p| {
            let near = (-((p.x - front) / 0.15).powi(2)).exp();
            Vec3::new(0.3 + 2.2 * near, 0.0, 0.8 * near * (p.z / 0.2))
        },
    );
    // Spray: isolated particles flung ahead of and above the front, low density.
    for k in 0..140u32 {
        let u = |i: u32| super::hash::unit(9, k, i);
        let pos = Vec3::new(
            front - 0.05 + 0.12 * u(0),
            0.02 + 0.46 * u(1),
            0.08 + 0.12 * u(2),
        );
        particles.id.push(1_000_000 + k);
        particles.position.push(pos);
        particles.velocity.push(Vec3::new(2.0, 0.0, 0.5));
        particles.density.push(REST_DENSITY * 0.3 * u(3));
    }
    let obstacles = vec![ObstacleShape::Box {
        min: Vec3::new(0.78, 0.3, 0.0),
        max: Vec3::new(0.86, 0.38, 0.12),
    }];
    SyntheticFrame {
        mesh,
        particles,
        scene: tank(spacing, obstacles),
    }
}

/// A drop falling into a calm pool: an icosphere above a slab, with a ring of splash.
pub fn drop(cells: u32) -> SyntheticFrame {
    let h = |x: f32, y: f32| {
        let r = ((x - 0.5).powi(2) + (y - 0.25).powi(2)).sqrt();
        0.15 + 0.02 * (-(r / 0.05).powi(2)).exp()
            - 0.012 * (r * 40.0).cos() * (-(r / 0.15).powi(2)).exp()
    };
    let mut mesh = heightfield_slab(Vec2::ZERO, Vec2::new(1.0, 0.5), 0.0, cells, cells / 2, h);
    let ball = icosphere(Vec3::new(0.5, 0.25, 0.33), 0.045, 3);
    let base = mesh.positions.len() as u32;
    mesh.positions.extend(ball.positions);
    mesh.normals.extend(ball.normals);
    mesh.indices
        .extend(ball.indices.iter().map(|t| t.map(|i| i + base)));
    let spacing = 0.015;
    let mut particles = lattice_particles(
        Vec3::ZERO,
        Vec3::new(1.0, 0.5, 0.2),
        spacing,
        REST_DENSITY,
        h,
        |p| {
            let d = Vec2::new(p.x - 0.5, p.y - 0.25);
            let r = d.length().max(1e-3);
            let v = 1.2 * (-((r - 0.06) / 0.03).powi(2)).exp();
            (d / r * v).extend(v)
        },
    );
    for k in 0..90u32 {
        let a = std::f32::consts::TAU * k as f32 / 90.0;
        let r = 0.07 + 0.03 * super::hash::unit(5, k, 0);
        particles.id.push(1_000_000 + k);
        particles.position.push(Vec3::new(
            0.5 + r * a.cos(),
            0.25 + r * a.sin(),
            0.17 + 0.05 * super::hash::unit(5, k, 1),
        ));
        particles.velocity.push(Vec3::new(a.cos(), a.sin(), 1.5));
        particles.density.push(REST_DENSITY * 0.2);
    }
    let obstacles = vec![ObstacleShape::Sphere {
        center: Vec3::new(0.2, 0.3, 0.1),
        radius: 0.07,
    }];
    SyntheticFrame {
        mesh,
        particles,
        scene: tank(spacing, obstacles),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_outward(m: &Mesh) {
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let n = m.normals[t[0] as usize];
            assert!(
                (b - a).cross(c - a).dot(n) > 0.0,
                "triangle {t:?} winds inward"
            );
        }
    }

    #[test]
    fn synthetic_meshes_wind_outward() {
        check_outward(&icosphere(Vec3::ZERO, 1.0, 2));
        let slab = heightfield_slab(Vec2::ZERO, Vec2::ONE, 0.0, 8, 6, |x, y| {
            0.5 + 0.05 * (x * 9.0).sin() * (y * 7.0).cos()
        });
        assert_eq!(slab.indices.len(), 2 * 8 * 6 + 2 * 2 * (8 + 6) + 2);
        check_outward(&slab);
    }
}
