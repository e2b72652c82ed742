//! The sparse scalar field: which grid blocks the particles reach, and the field sampled in
//! one block.
//!
//! The field is the SPH colour field `f(x) = Σ_j V W(|x − x_j|, h)` with the poly6 kernel
//! `W = 315/(64 π h⁹) (h² − r²)³` and `V = spacing³`, the volume each particle carries. Deep
//! in the fluid `f ≈ 1`; on a flat free surface `f = 0.5` exactly where the particles'
//! volume ends (the kernel is symmetric), so the iso-level means the same surface at every
//! cell size and kernel radius.
//!
//! Grid points sit at integer multiples of the cell size. The grid is cut into cubic blocks
//! of [`BLOCK`] cells; a block is sampled only when some particle's kernel support reaches
//! it, so memory and time follow the fluid, not the domain. Each block stores its points
//! plus a halo of one point on every side, for central-difference gradients.
//!
//! Determinism: a grid point's value is the sum of its particles' terms in particle-index
//! order, whichever block computes it, so a point shared by two blocks gets bit-identical
//! values in both, and the result does not depend on the thread count.

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use super::SurfaceError;

/// Cells per block edge.
pub const BLOCK: i32 = 32;
/// Points per axis stored for a block: its `BLOCK + 1` points and one halo point each side.
pub const SIDE: usize = BLOCK as usize + 3;
/// Largest grid index magnitude on any axis: keeps `i as f32` exact and block keys in 21 bits.
const MAX_INDEX: f32 = (1 << 22) as f32;
const KEY_OFFSET: i32 = 1 << 20;

/// Grid and kernel constants, in metres.
#[derive(Clone, Copy, Debug)]
pub struct Lattice {
    /// Grid spacing, m.
    pub cell: f32,
    /// 1 / cell, 1/m.
    pub inv_cell: f32,
    /// Kernel support radius h, m.
    pub radius: f32,
    /// 1 / h, 1/m.
    pub inv_radius: f32,
    /// Factor from the kernel sum `Σ (1 − r²/h²)³` to the colour field: `V · 315/(64 π h³)`.
    pub norm: f32,
}

impl Lattice {
    /// The lattice for a cell size, kernel radius and particle volume (m, m, m³).
    pub fn new(cell: f32, radius: f32, volume: f32) -> Self {
        let h3 = f64::from(radius).powi(3);
        let norm = f64::from(volume) * 315.0 / (64.0 * std::f64::consts::PI * h3);
        Self {
            cell,
            inv_cell: 1.0 / cell,
            radius,
            inv_radius: 1.0 / radius,
            norm: norm as f32,
        }
    }

    /// Position of grid point `i` along one axis, m.
    #[inline]
    pub fn coord(&self, i: i32) -> f32 {
        i as f32 * self.cell
    }

    /// Grid points a particle at `p` may reach: a box a little larger than its support,
    /// so rounding never drops a point with a non-zero term.
    pub fn support(&self, p: Vec3) -> (IVec3, IVec3) {
        let lo = ((p - self.radius) * self.inv_cell).floor();
        let hi = ((p + self.radius) * self.inv_cell).ceil();
        (lo.as_ivec3(), hi.as_ivec3())
    }
}

/// The poly6 term `(1 − r²/h²)³`, zero outside the support, from the offsets along each
/// axis in units of h. Both the sparse and the dense field call this, in this form, so
/// their sums are bit-identical.
#[inline]
pub fn poly6_term(dx: f32, dy: f32, dz: f32) -> f32 {
    let w = (1.0 - (dx * dx + (dy * dy + dz * dz))).max(0.0);
    w * w * w
}

/// Block `b`'s sort key: z-major, so blocks come out in (z, y, x) order.
fn block_key(b: IVec3) -> u64 {
    let u = (b + KEY_OFFSET).as_uvec3();
    (u64::from(u.z) << 42) | (u64::from(u.y) << 21) | u64::from(u.x)
}

/// The block coordinates of a key made by [`key_of`].
pub fn key_block(key: u64) -> IVec3 {
    let m = (1u64 << 21) - 1;
    IVec3::new(
        (key & m) as i32,
        ((key >> 21) & m) as i32,
        (key >> 42) as i32,
    ) - KEY_OFFSET
}

/// The key of block `b`, for looking up neighbours.
pub fn key_of(b: IVec3) -> u64 {
    block_key(b)
}

/// The active blocks, each with the particles that reach it, in ascending key order.
pub struct BlockLists {
    /// Block keys, ascending.
    pub keys: Vec<u64>,
    /// `particles[starts[i]..starts[i + 1]]` reach block `i`, ascending.
    pub starts: Vec<usize>,
    /// Particle indices, grouped by block.
    pub particles: Vec<u32>,
}

impl BlockLists {
    /// The particles that reach block `i`.
    pub fn particles_of(&self, i: usize) -> &[u32] {
        &self.particles[self.starts[i]..self.starts[i + 1]]
    }
}

/// Finds the blocks each particle reaches (including their halos) and groups particles by
/// block. Errors on a non-finite position or one too far from the origin for the grid.
pub fn bin_particles(positions: &[Vec3], lattice: &Lattice) -> Result<BlockLists, SurfaceError> {
    if let Some(index) = positions.iter().position(|p| !p.is_finite()) {
        return Err(SurfaceError::NonFinitePosition { index });
    }
    let limit = (MAX_INDEX - 4.0 * lattice.radius * lattice.inv_cell) * lattice.cell;
    if let Some(index) = positions.iter().position(|p| p.abs().max_element() > limit) {
        return Err(SurfaceError::OutOfRange { index, limit });
    }
    let mut pairs: Vec<(u64, u32)> = positions
        .par_iter()
        .enumerate()
        .flat_map_iter(|(i, &p)| {
            let (lo, hi) = lattice.support(p);
            // Block b's stored points run from b·BLOCK − 1 to b·BLOCK + BLOCK + 1.
            let b0 = (lo - 2).div_euclid(IVec3::splat(BLOCK));
            let b1 = (hi + 1).div_euclid(IVec3::splat(BLOCK));
            let range = move |a: usize| b0[a]..=b1[a];
            range(2).flat_map(move |z| {
                range(1).flat_map(move |y| {
                    range(0).map(move |x| (block_key(IVec3::new(x, y, z)), i as u32))
                })
            })
        })
        .collect();
    // Pairs are unique, so the unstable sort is deterministic.
    pairs.par_sort_unstable();
    let mut lists = BlockLists {
        keys: Vec::new(),
        starts: Vec::new(),
        particles: Vec::with_capacity(pairs.len()),
    };
    for (key, particle) in pairs {
        if lists.keys.last() != Some(&key) {
            lists.keys.push(key);
            lists.starts.push(lists.particles.len());
        }
        lists.particles.push(particle);
    }
    lists.starts.push(lists.particles.len());
    Ok(lists)
}

/// The per-particle inputs of the field, all indexed like `positions`.
#[derive(Clone, Copy, Debug)]
pub struct Sources<'a> {
    /// Positions, m.
    pub positions: &'a [Vec3],
    /// Speeds, m/s, when the mesh should carry them.
    pub speeds: Option<&'a [f32]>,
    /// Volume factors (≥ 1) for sparse particles, when spray boosting is on.
    pub factors: Option<&'a [f32]>,
}

/// One block's samples: colour field and, when asked for, the speed-weighted field.
#[derive(Debug, Default)]
pub struct BlockField {
    /// Block coordinates.
    pub block: IVec3,
    /// Colour field at the `SIDE³` stored points, x fastest.
    pub values: Vec<f32>,
    /// `Σ V W |v_j|` at the same points (m/s × field), empty when speeds are not wanted.
    pub speed: Vec<f32>,
}

impl BlockField {
    /// Global grid index of stored point (0, 0, 0).
    pub fn base(&self) -> IVec3 {
        self.block * BLOCK - 1
    }

    /// Index into `values` of the stored point at local coordinates `l`.
    #[inline]
    pub fn at(l: IVec3) -> usize {
        (l.z as usize * SIDE + l.y as usize) * SIDE + l.x as usize
    }

    /// Samples block `block` from the particles that reach it (`members`, ascending);
    /// `factors` scale particles' volumes (see [`super::spray`]).
    pub fn fill(&mut self, block: IVec3, members: &[u32], particles: Sources, lattice: &Lattice) {
        self.block = block;
        self.values.clear();
        self.values.resize(SIDE * SIDE * SIDE, 0.0);
        self.speed.clear();
        if particles.speeds.is_some() {
            self.speed.resize(SIDE * SIDE * SIDE, 0.0);
        }
        for &j in members {
            let j = j as usize;
            let speed = particles.speeds.map(|s| s[j]);
            let factor = particles.factors.map_or(1.0, |f| f[j]);
            self.splat(particles.positions[j], factor, speed, lattice);
        }
        for v in &mut self.values {
            *v *= lattice.norm;
        }
        for v in &mut self.speed {
            *v *= lattice.norm;
        }
    }

    /// Adds one particle's terms to the stored points it reaches, row by row along x with
    /// the x offsets computed once: the inner loop has no branches, so it vectorises.
    fn splat(&mut self, p: Vec3, factor: f32, speed: Option<f32>, lattice: &Lattice) {
        let base = self.base();
        let (lo, hi) = lattice.support(p);
        let (lo, hi) = (lo.max(base), hi.min(base + SIDE as i32 - 1));
        if lo.cmpgt(hi).any() {
            return;
        }
        let off = |i: i32, c: f32| (c - lattice.coord(i)) * lattice.inv_radius;
        let nx = (hi.x - lo.x + 1) as usize;
        let mut dx2 = [0.0f32; SIDE];
        for (k, d) in dx2[..nx].iter_mut().enumerate() {
            let dx = off(lo.x + k as i32, p.x);
            *d = dx * dx;
        }
        let dx2 = &dx2[..nx];
        for z in lo.z..=hi.z {
            let dz = off(z, p.z);
            for y in lo.y..=hi.y {
                let dy = off(y, p.y);
                let yz = dy * dy + dz * dz;
                if yz >= 1.0 {
                    continue;
                }
                let row = Self::at(IVec3::new(lo.x, y, z) - base);
                let values = &mut self.values[row..row + nx];
                // Same arithmetic as `poly6_term`, so the dense reference agrees bitwise
                // (a factor of 1 changes no bit).
                let term = |d: f32| {
                    let w = (1.0 - (d + yz)).max(0.0);
                    w * w * w * factor
                };
                for (v, &d) in values.iter_mut().zip(dx2) {
                    *v += term(d);
                }
                if let Some(s) = speed {
                    let speeds = &mut self.speed[row..row + nx];
                    for (v, &d) in speeds.iter_mut().zip(dx2) {
                        *v += term(d) * s;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_keys_round_trip_and_sort_z_major() {
        let blocks = [IVec3::new(-3, 7, 2), IVec3::new(5, -1, -9), IVec3::ZERO];
        for b in blocks {
            assert_eq!(key_block(block_key(b)), b);
        }
        assert!(block_key(IVec3::new(9, 9, 0)) < block_key(IVec3::new(0, 0, 1)));
        assert!(block_key(IVec3::new(9, 0, 0)) < block_key(IVec3::new(0, 1, 0)));
    }

    /// Deep inside a lattice of particles the colour field is 1: the kernel is normalised.
    #[test]
    fn field_is_one_inside_a_lattice() {
        let spacing = 0.02;
        let lattice = Lattice::new(spacing / 2.0, 2.0 * spacing, spacing * spacing * spacing);
        let mut positions = Vec::new();
        for z in -6..=6 {
            for y in -6..=6 {
                for x in -6..=6 {
                    let jitter = Vec3::new(0.3, 0.1, 0.2) * spacing;
                    positions.push(IVec3::new(x, y, z).as_vec3() * spacing + jitter);
                }
            }
        }
        let members: Vec<u32> = (0..positions.len() as u32).collect();
        let mut field = BlockField::default();
        let sources = Sources {
            positions: &positions,
            speeds: None,
            factors: None,
        };
        field.fill(IVec3::ZERO, &members, sources, &lattice);
        // Stored point local (1,1,1) is grid point (0,0,0), at the lattice's centre.
        let v = field.values[BlockField::at(IVec3::ONE)];
        assert!((v - 1.0).abs() < 0.01, "field {v}");
    }

    #[test]
    fn binning_rejects_bad_positions() {
        let lattice = Lattice::new(0.01, 0.04, 8e-6);
        let nan = [Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0)];
        assert!(matches!(
            bin_particles(&nan, &lattice),
            Err(SurfaceError::NonFinitePosition { index: 1 })
        ));
        let far = [Vec3::new(0.0, 1e6, 0.0)];
        assert!(matches!(
            bin_particles(&far, &lattice),
            Err(SurfaceError::OutOfRange { index: 0, .. })
        ));
    }
}
