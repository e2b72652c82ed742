//! The sparse scalar field: which grid blocks the particles reach (binned as cells of the
//! shared sparse neighbour bins), and the field sampled in one block.
//!
//! The field is the SPH colour field `f(x) = Σ_j V W(|x − x_j|, h)` with the poly6 kernel
//! `W = 315/(64 π h⁹) (h² − r²)³` and `V = spacing³`, the volume each particle carries. Deep
//! in the fluid `f ≈ 1`; on a flat free surface `f = 0.5` exactly where the particles'
//! volume ends (the kernel is symmetric), so the iso-level means the same surface at every
//! cell size and kernel radius.
//!
//! Grid points sit at integer multiples of the cell size. The grid is cut into cubic blocks
//! of [`BLOCK`] cells, offset by [`BLOCK_ORIGIN`]; a block is sampled only when some
//! particle's kernel support reaches it, so memory and time follow the fluid, not the
//! domain. Each block stores its points
//! plus a halo of one point on every side, for central-difference gradients.
//!
//! Determinism: a grid point's value is the sum of its particles' terms in particle-index
//! order, whichever block computes it, so a point shared by two blocks gets bit-identical
//! values in both, and the result does not depend on the thread count.

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use super::SurfaceError;
use super::anisotropy::Ellipsoid;
use super::ellipsoid_splat::{reach, splat_ellipsoid};
use crate::neighbourhood::CellBins;
use crate::sim::kernels::poly6_cube;
// Blocks are the neighbour bins' cells: a block's key is its cell key.
pub(crate) use crate::neighbourhood::{cell_key as key_of, key_cell as key_block};

/// Cells per block edge.
pub const BLOCK: i32 = 32;
/// Grid index of block 0's first point on each axis: blocks start at `BLOCK_ORIGIN + b·BLOCK`.
/// Half a block, so the planes where scenes put their floor and walls (coordinate 0) run
/// through the middle of blocks, not along their faces: a layer of water on a floor at
/// z = 0 would otherwise reach two layers of blocks (its support and halo cross z = 0),
/// and each block costs a field, a classification and a splat of every particle near it.
pub const BLOCK_ORIGIN: i32 = -BLOCK / 2;
/// Points per axis stored for a block: its `BLOCK + 1` points and one halo point each side.
pub const SIDE: usize = BLOCK as usize + 3;
/// Largest grid index magnitude on any axis: keeps `i as f32` exact and block keys in 21 bits.
const MAX_INDEX: f32 = (1 << 22) as f32;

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
        let lo = ((p - self.radius) * self.inv_cell).to_array().map(floor);
        let hi = ((p + self.radius) * self.inv_cell).to_array().map(ceil);
        (IVec3::from_array(lo), IVec3::from_array(hi))
    }
}

/// `x.floor() as i32` for |x| < 2³¹, without the libm call that `floor` is on baseline
/// x86-64 (no SSE4.1): truncate, then step down where truncation rounded up.
#[inline]
pub(crate) fn floor(x: f32) -> i32 {
    let t = x as i32;
    t - i32::from((t as f32) > x)
}

/// `x.ceil() as i32` for |x| < 2³¹, likewise.
#[inline]
pub(crate) fn ceil(x: f32) -> i32 {
    let t = x as i32;
    t + i32::from((t as f32) < x)
}

/// The poly6 term `(1 − r²/h²)³`, zero outside the support, from the offsets along each
/// axis in units of h. Both the sparse and the dense field call this, in this form, so
/// their sums are bit-identical.
#[inline]
pub(crate) fn poly6_term(dx: f32, dy: f32, dz: f32) -> f32 {
    poly6_cube(1.0 - (dx * dx + (dy * dy + dz * dz)))
}

/// Errors on a non-finite position or one too far from the origin for the grid (with
/// kernels reaching up to `reach` metres).
pub(crate) fn check_positions(
    positions: &[Vec3],
    lattice: &Lattice,
    reach: f32,
) -> Result<(), SurfaceError> {
    if let Some(index) = positions.iter().position(|p| !p.is_finite()) {
        return Err(SurfaceError::NonFinitePosition { index });
    }
    let limit = (MAX_INDEX - 4.0 * reach * lattice.inv_cell) * lattice.cell;
    if let Some(index) = positions.iter().position(|p| p.abs().max_element() > limit) {
        return Err(SurfaceError::OutOfRange { index, limit });
    }
    Ok(())
}

/// Finds the blocks each particle's kernel reaches (including their halos) and groups
/// particles by block, keyed by [`key_of`]: the round kernels of `lattice`, or `kernels`
/// (positions checked with [`check_positions`] first).
pub(crate) fn bin_particles(
    positions: &[Vec3],
    kernels: Option<&[Ellipsoid]>,
    lattice: &Lattice,
) -> Result<CellBins, SurfaceError> {
    let reach_m = kernels.map_or(lattice.radius, |k| {
        k.iter()
            .fold(lattice.radius, |m, e| m.max(e.half.max_element()))
    });
    check_positions(positions, lattice, reach_m)?;
    let ranges: Vec<(IVec3, IVec3)> = match kernels {
        None => positions
            .par_iter()
            .map(|&p| block_range(lattice.support(p)))
            .collect(),
        Some(k) => k
            .par_iter()
            .map(|e| block_range(reach(e, lattice)))
            .collect(),
    };
    Ok(CellBins::new(&ranges))
}

/// The first and last block (inclusive, per axis) whose stored points a kernel reaching the
/// grid points `lo..=hi` reaches: block b's stored points run from o − 1 to o + BLOCK + 1,
/// o = b·BLOCK + [`BLOCK_ORIGIN`].
fn block_range((lo, hi): (IVec3, IVec3)) -> (IVec3, IVec3) {
    let b = IVec3::splat(BLOCK);
    let first = |i: IVec3| (i - BLOCK_ORIGIN).div_euclid(b);
    (first(lo - 2), first(hi + 1))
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
    /// Anisotropic kernels, when the field uses them instead of round ones.
    pub kernels: Option<&'a [Ellipsoid]>,
}

/// Lanes of one splat chunk: a row of a particle's support is added in chunks of this many
/// points (one AVX2 vector, or two SSE ones), so the inner loop has a fixed trip count and
/// no scalar tail. Each point's term is computed alone, so the width changes no bit.
const LANES: usize = 8;
/// Entries of a block's sample arrays: its `SIDE³` points, plus room for the last chunk of
/// a row that starts near the end of the last row.
const STORED: usize = SIDE * SIDE * SIDE + 2 * LANES;
/// A squared offset past the support, in units of h²: its poly6 term is exactly zero.
const PAST_SUPPORT: f32 = 2.0;

/// One block's samples: colour field and, when asked for, the speed-weighted field.
#[derive(Debug, Default)]
pub struct BlockField {
    /// Block coordinates.
    pub block: IVec3,
    /// Colour field at the `SIDE³` stored points, x fastest (then a few padding entries).
    pub values: Vec<f32>,
    /// Speed-weighted kernel sum `Σ W |v_j|` (m/s; *not* yet scaled by [`Lattice::norm`]),
    /// valid only on the rows [`BlockField::fill_speeds`] was asked for; empty when speeds
    /// are not wanted.
    pub speed: Vec<f32>,
}

/// One particle's support box clipped to a block, with its squared offsets per point.
/// Reused from particle to particle: a fresh one per particle costs more to fill and move
/// than the offsets themselves.
struct Footprint {
    /// Lowest and highest stored point reached, local coordinates.
    lo: IVec3,
    hi: IVec3,
    /// `dx²` in units of h² for lanes `0..` from `lo.x`; [`PAST_SUPPORT`] for the
    /// [`LANES`] lanes past `hi.x`.
    dx2: [f32; SIDE + LANES],
    /// `dy²` and `dz²` likewise from `lo.y` and `lo.z`.
    dy2: [f32; SIDE],
    dz2: [f32; SIDE],
}

impl Footprint {
    fn new() -> Self {
        Self {
            lo: IVec3::ZERO,
            hi: IVec3::ZERO,
            dx2: [PAST_SUPPORT; SIDE + LANES],
            dy2: [0.0; SIDE],
            dz2: [0.0; SIDE],
        }
    }

    /// Sets this to the stored points of the block with stored point 0 at global index
    /// `base` that a particle at `p` reaches; false when it reaches none.
    #[inline(always)]
    fn reset(&mut self, base: IVec3, p: Vec3, lattice: &Lattice) -> bool {
        let (lo, hi) = lattice.support(p);
        let (lo, hi) = (lo.max(base), hi.min(base + SIDE as i32 - 1));
        if lo.cmpgt(hi).any() {
            return false;
        }
        let squares = |out: &mut [f32], axis: usize| {
            let n = (hi[axis] - lo[axis] + 1) as usize;
            for (k, d) in out[..n].iter_mut().enumerate() {
                let o = (p[axis] - lattice.coord(lo[axis] + k as i32)) * lattice.inv_radius;
                *d = o * o;
            }
            n
        };
        let nx = squares(&mut self.dx2, 0);
        self.dx2[nx..nx + LANES].fill(PAST_SUPPORT);
        squares(&mut self.dy2, 1);
        squares(&mut self.dz2, 2);
        self.lo = lo - base;
        self.hi = hi - base;
        true
    }
}

impl BlockField {
    /// Global grid index of stored point (0, 0, 0).
    pub fn base(&self) -> IVec3 {
        self.block * BLOCK + BLOCK_ORIGIN - 1
    }

    /// Index into `values` of the stored point at local coordinates `l`.
    #[inline]
    pub fn at(l: IVec3) -> usize {
        (l.z as usize * SIDE + l.y as usize) * SIDE + l.x as usize
    }

    /// Samples the colour field of block `block` from the particles that reach it
    /// (`members`, ascending); `factors` scale particles' volumes (see [`super::spray`]).
    /// With `particles.speeds`, also sizes `speed` for [`BlockField::fill_speeds`].
    /// Runs in AVX2 instructions where the CPU has them (the same bits as without).
    pub fn fill(&mut self, block: IVec3, members: &[u32], particles: Sources, lattice: &Lattice) {
        #[cfg(target_arch = "x86_64")]
        if crate::sim::simd::Simd::detect() >= crate::sim::simd::Simd::Avx2 {
            // SAFETY: the CPU runs AVX2 (the detected level), checked just above; the
            // level honours `TOONWATER_SIMD` as the SPH passes do.
            return unsafe { self.fill_avx2(block, members, particles, lattice) };
        }
        self.fill_plain(block, members, particles, lattice);
    }

    /// [`BlockField::fill_plain`] compiled for AVX2: the splats' chunks are one vector.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn fill_avx2(
        &mut self,
        block: IVec3,
        members: &[u32],
        particles: Sources,
        lattice: &Lattice,
    ) {
        self.fill_plain(block, members, particles, lattice);
    }

    /// [`BlockField::fill`] in the instructions of its caller (inlined): the reference the
    /// AVX2 path is tested against.
    #[inline(always)]
    fn fill_plain(&mut self, block: IVec3, members: &[u32], particles: Sources, lattice: &Lattice) {
        self.block = block;
        self.values.clear();
        self.values.resize(STORED, 0.0);
        if particles.speeds.is_some() {
            // Not cleared: `fill_speeds` zeroes the rows it is asked for, and only those
            // are read.
            self.speed.resize(STORED, 0.0);
        } else {
            self.speed.clear();
        }
        let mut fp = Footprint::new();
        let base = self.base();
        for &j in members {
            let j = j as usize;
            let factor = particles.factors.map_or(1.0, |f| f[j]);
            let p = match particles.kernels {
                Some(kernels) if !kernels[j].round => {
                    splat_ellipsoid(&mut self.values, base, &kernels[j], factor, lattice, None);
                    continue;
                }
                Some(kernels) => kernels[j].centre,
                None => particles.positions[j],
            };
            if fp.reset(self.base(), p, lattice) {
                splat(&mut self.values, &fp, factor, None);
            }
        }
        for v in &mut self.values[..SIDE * SIDE * SIDE] {
            *v *= lattice.norm;
        }
    }

    /// Sums the speed-weighted field in the same particle order as [`BlockField::fill`],
    /// but only along the rows of stored points where `rows[z * SIDE + y]` (bit x) marks a
    /// point that will be read: speeds are wanted only at the ends of edges that carry a
    /// vertex, a thin shell of the block, so most particles' rows are skipped.
    /// Runs in AVX2 instructions where the CPU has them (the same bits as without).
    pub fn fill_speeds(
        &mut self,
        members: &[u32],
        particles: Sources,
        lattice: &Lattice,
        rows: &[u64],
    ) {
        #[cfg(target_arch = "x86_64")]
        if crate::sim::simd::Simd::detect() >= crate::sim::simd::Simd::Avx2 {
            // SAFETY: the CPU runs AVX2 (the detected level), checked just above; the
            // level honours `TOONWATER_SIMD` as the SPH passes do.
            return unsafe { self.fill_speeds_avx2(members, particles, lattice, rows) };
        }
        self.fill_speeds_plain(members, particles, lattice, rows);
    }

    /// [`BlockField::fill_speeds_plain`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn fill_speeds_avx2(
        &mut self,
        members: &[u32],
        particles: Sources,
        lattice: &Lattice,
        rows: &[u64],
    ) {
        self.fill_speeds_plain(members, particles, lattice, rows);
    }

    /// [`BlockField::fill_speeds`] in the instructions of its caller (inlined).
    #[inline(always)]
    fn fill_speeds_plain(
        &mut self,
        members: &[u32],
        particles: Sources,
        lattice: &Lattice,
        rows: &[u64],
    ) {
        let Some(speeds) = particles.speeds else {
            return;
        };
        for (r, &bits) in rows.iter().enumerate() {
            if bits != 0 {
                self.speed[r * SIDE..(r + 1) * SIDE].fill(0.0);
            }
        }
        // A particle's box lies within ceil(h / cell) + 1 points of its centre per axis; with
        // the wanted points dilated by `reach`, one bit says whether the box holds any.
        // (One point more than the bound, for rounding in `support`.)
        let reach = (lattice.radius * lattice.inv_cell).ceil() as i32 + 2;
        let near = dilate(rows, reach as usize);
        let mut planes = [0u64; SIDE];
        for (z, plane) in planes.iter_mut().enumerate() {
            for y in 0..SIDE {
                *plane |= u64::from(rows[z * SIDE + y] != 0) << y;
            }
        }
        let wanted = Wanted {
            rows,
            planes: &planes,
        };
        let base = self.base();
        let mut fp = Footprint::new();
        for &j in members {
            let j = j as usize;
            let p = match particles.kernels {
                Some(kernels) if !kernels[j].round => {
                    let weight = particles.factors.map_or(1.0, |f| f[j]) * speeds[j];
                    splat_ellipsoid(
                        &mut self.speed,
                        base,
                        &kernels[j],
                        weight,
                        lattice,
                        Some(rows),
                    );
                    continue;
                }
                Some(kernels) => kernels[j].centre,
                None => particles.positions[j],
            };
            let (lo, hi) = lattice.support(p);
            let (lo, hi) = (lo.max(base) - base, hi.min(base + SIDE as i32 - 1) - base);
            if lo.cmpgt(hi).any() {
                continue;
            }
            let c = ((lo + hi) / 2).as_uvec3();
            if near[c.z as usize * SIDE + c.y as usize] >> c.x & 1 == 0 {
                continue;
            }
            let factor = particles.factors.map_or(1.0, |f| f[j]);
            if fp.reset(base, p, lattice) {
                splat(&mut self.speed, &fp, factor, Some((speeds[j], wanted)));
            }
        }
    }
}

/// The stored points whose speed is read: bit x of `rows[z * SIDE + y]`, and bit y of
/// `planes[z]` where that row has any.
#[derive(Clone, Copy)]
struct Wanted<'a> {
    rows: &'a [u64],
    planes: &'a [u64],
}

/// The points within `reach` points (on every axis) of a point set in `rows` (bit x of
/// `rows[z * SIDE + y]`), in the same layout: separable, one axis after the other.
fn dilate(rows: &[u64], reach: usize) -> Vec<u64> {
    let mut a: Vec<u64> = rows
        .iter()
        .map(|&m| (0..reach).fold(m, |m, _| m | m << 1 | m >> 1))
        .collect();
    let mut b = vec![0u64; SIDE * SIDE];
    for z in 0..SIDE {
        for y in 0..SIDE {
            let (y0, y1) = (y.saturating_sub(reach), (y + reach).min(SIDE - 1));
            b[z * SIDE + y] = a[z * SIDE + y0..=z * SIDE + y1]
                .iter()
                .fold(0, |m, &r| m | r);
        }
    }
    for z in 0..SIDE {
        let (z0, z1) = (z.saturating_sub(reach), (z + reach).min(SIDE - 1));
        for y in 0..SIDE {
            a[z * SIDE + y] = (z0..=z1).fold(0, |m, k| m | b[k * SIDE + y]);
        }
    }
    a
}

/// Adds one particle's terms to `out`: the colour field, or with `speed` = (the particle's
/// speed, the points wanted) the speed-weighted field on the rows holding those only. Each row of the
/// support box is added in whole chunks of [`LANES`] points; lanes past the box's end add
/// exactly +0.0 (their offset is [`PAST_SUPPORT`], so the term is `max(0, ·)³ = 0`), which
/// changes no bit of a non-negative sum, so the sums are those of the support box alone.
#[inline(always)]
fn splat(out: &mut [f32], fp: &Footprint, factor: f32, speed: Option<(f32, Wanted)>) {
    let nx = (fp.hi.x - fp.lo.x + 1) as usize;
    let chunks = nx.div_ceil(LANES);
    // The box's x lanes and y rows as bit masks over a block's stored points.
    let lanes = ((1u64 << nx) - 1) << fp.lo.x;
    let ybox = ((1u64 << (fp.hi.y - fp.lo.y + 1)) - 1) << fp.lo.y;
    let dx2 = &fp.dx2[..chunks * LANES];
    let nz = (fp.hi.z - fp.lo.z + 1) as usize;
    for (z, &dz2) in (fp.lo.z as usize..).zip(&fp.dz2[..nz]) {
        if dz2 >= 1.0 {
            continue;
        }
        // Only the rows with a wanted point, for speeds: most rows of a box have none.
        let mut ys = speed.map_or(ybox, |(_, w)| w.planes[z] & ybox);
        while ys != 0 {
            let y = ys.trailing_zeros() as usize;
            ys &= ys - 1;
            // As `poly6_term` adds them, so the dense reference agrees bitwise.
            let yz = fp.dy2[y - fp.lo.y as usize] + dz2;
            if yz >= 1.0 {
                continue;
            }
            let r = z * SIDE + y;
            let scale = match speed {
                None => 1.0,
                Some((s, w)) if w.rows[r] & lanes != 0 => s,
                Some(_) => continue,
            };
            let row = r * SIDE + fp.lo.x as usize;
            let out = &mut out[row..row + chunks * LANES];
            for (v, d) in out.chunks_exact_mut(LANES).zip(dx2.chunks_exact(LANES)) {
                let mut t = [0.0f32; LANES];
                for i in 0..LANES {
                    // Same arithmetic as `poly6_term` (a factor or scale of 1 changes no
                    // bit).
                    let term = poly6_cube(1.0 - (d[i] + yz)) * factor;
                    t[i] = if speed.is_some() { term * scale } else { term };
                }
                for (v, t) in v.iter_mut().zip(t) {
                    *v += t;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            kernels: None,
        };
        field.fill(IVec3::ZERO, &members, sources, &lattice);
        // Grid point (0, 0, 0), at the lattice's centre.
        let v = field.values[BlockField::at(IVec3::ZERO - field.base())];
        assert!((v - 1.0).abs() < 0.01, "field {v}");
    }

    /// The ellipsoid splat of the round kernel I/h (not snapped to the round path) gives the
    /// isotropic splat's field to rounding.
    #[test]
    fn the_round_ellipsoid_gives_the_isotropic_field() {
        let spacing = 0.02;
        let h = 2.0 * spacing;
        let lattice = Lattice::new(spacing / 2.0, h, spacing * spacing * spacing);
        let positions: Vec<Vec3> = (0..400)
            .map(|i| {
                let t = i as f32;
                Vec3::new((t * 0.37).sin(), (t * 0.73).cos(), (t * 0.11).sin()) * 0.12
            })
            .collect();
        let kernels: Vec<Ellipsoid> = positions
            .iter()
            .map(|&p| Ellipsoid {
                round: false,
                ..Ellipsoid::round(p, h)
            })
            .collect();
        let members: Vec<u32> = (0..positions.len() as u32).collect();
        let sources = Sources {
            positions: &positions,
            speeds: None,
            factors: None,
            kernels: None,
        };
        let (mut iso, mut aniso) = (BlockField::default(), BlockField::default());
        iso.fill(IVec3::ZERO, &members, sources, &lattice);
        let kernels = Sources {
            kernels: Some(&kernels),
            ..sources
        };
        aniso.fill(IVec3::ZERO, &members, kernels, &lattice);
        let n = SIDE * SIDE * SIDE;
        let worst = (0..n).fold(0.0f32, |m, i| {
            m.max((iso.values[i] - aniso.values[i]).abs())
        });
        let peak = iso.values[..n].iter().fold(0.0f32, |m, &v| m.max(v));
        assert!(peak > 0.5, "the cloud reaches the block: {peak}");
        assert!(worst < 1e-5, "largest difference {worst}");
    }

    /// The AVX2 fill (where the CPU has it) gives the plain fill's bits, colour field and
    /// speeds, with round and stretched kernels mixed.
    #[test]
    fn the_vector_fill_gives_the_plain_bits() {
        let spacing = 0.02;
        let h = 2.0 * spacing;
        let lattice = Lattice::new(spacing / 2.0, h, spacing * spacing * spacing);
        let positions: Vec<Vec3> = (0..600)
            .map(|i| {
                let t = i as f32;
                Vec3::new((t * 0.37).sin(), (t * 0.73).cos(), (t * 0.11).sin()) * 0.12
            })
            .collect();
        let kernels: Vec<Ellipsoid> = positions
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                if i % 3 == 0 {
                    return Ellipsoid::round(p, h);
                }
                let t = i as f32;
                let rotation = glam::Mat3::from_quat(glam::Quat::from_euler(
                    glam::EulerRot::ZYX,
                    t * 0.7,
                    t * 1.3,
                    t * 0.4,
                ));
                Ellipsoid::from_axes(p, rotation, [1.8, 1.0, 0.55], h)
            })
            .collect();
        let speeds: Vec<f32> = (0..positions.len()).map(|i| 0.01 * i as f32).collect();
        let members: Vec<u32> = (0..positions.len() as u32).collect();
        let sources = Sources {
            positions: &positions,
            speeds: Some(&speeds),
            factors: None,
            kernels: Some(&kernels),
        };
        let rows = vec![u64::MAX >> (64 - SIDE); SIDE * SIDE];
        let (mut a, mut b) = (BlockField::default(), BlockField::default());
        // The vector path itself where the CPU runs it, whatever `TOONWATER_SIMD` caps.
        let mut vector = false;
        #[cfg(target_arch = "x86_64")]
        if crate::sim::simd::Simd::Avx2.available() {
            // SAFETY: the CPU runs AVX2, checked just above.
            unsafe {
                a.fill_avx2(IVec3::ZERO, &members, sources, &lattice);
                a.fill_speeds_avx2(&members, sources, &lattice, &rows);
            }
            vector = true;
        }
        if !vector {
            a.fill(IVec3::ZERO, &members, sources, &lattice);
            a.fill_speeds(&members, sources, &lattice, &rows);
        }
        b.fill_plain(IVec3::ZERO, &members, sources, &lattice);
        b.fill_speeds_plain(&members, sources, &lattice, &rows);
        assert!(
            a.values.iter().any(|&v| v > 0.5),
            "the cloud reaches the block"
        );
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert!(
            bits(&a.values) == bits(&b.values),
            "colour field bits differ"
        );
        assert!(bits(&a.speed) == bits(&b.speed), "speed field bits differ");
    }

    #[test]
    fn binning_rejects_bad_positions() {
        let lattice = Lattice::new(0.01, 0.04, 8e-6);
        let nan = [Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0)];
        assert!(matches!(
            bin_particles(&nan, None, &lattice),
            Err(SurfaceError::NonFinitePosition { index: 1 })
        ));
        let far = [Vec3::new(0.0, 1e6, 0.0)];
        assert!(matches!(
            bin_particles(&far, None, &lattice),
            Err(SurfaceError::OutOfRange { index: 0, .. })
        ));
    }
}
