//! Yu & Turk 2013 anisotropic kernels: each particle's kernel is an ellipsoid shaped by the
//! weighted covariance of its neighbours, centred on a Laplacian-smoothed position, so flat
//! water meshes flat and thin sheets stay thin.
//!
//! For particle i with neighbours j within the radius r (itself included), weights
//! `w_ij = 1 − (|x_j − x_i| / r)³` give the weighted mean `x̂_i = Σ w x_j / Σ w` and the
//! covariance `C_i = Σ w (x_j − x̂_i)(x_j − x̂_i)ᵀ / Σ w`. Its eigen-decomposition
//! `C = R diag(σ₁ ≥ σ₂ ≥ σ₃) Rᵀ` gives the axes: with more than `N_ε` neighbours,
//! `σ₂, σ₃ ← max(σ, σ₁ / k_r)`; otherwise all axes are `k_n`. The kernel is
//! `W(x) = det(G) P(|G (x − x̄_i)|)` with `G = (1/h) R Σ̃⁻¹ Rᵀ`, P the poly6 profile, and the
//! centre `x̄_i = (1 − λ) x_i + λ x̂_i`.
//!
//! One change from the paper: its `k_s` = 1400 is tied to its length unit. Here the
//! stretched axes are divided by their geometric mean (then scaled by `k_s`, default 1), so a
//! well-surrounded particle's kernel keeps the isotropic kernel's volume and peak whatever
//! the spacing, and an isotropic neighbourhood gives exactly the isotropic kernel.
//!
//! Sums run over the 5 × 5 × 5 cells of r/2 around a particle in a fixed order (the shared
//! sparse neighbour bins, each cell's particles in index order), so the kernels are the same
//! at every thread count.

use glam::{IVec3, Mat3, Vec3};
use rayon::prelude::*;

use std::ops::Range;

use super::eigen;
/// The eigen-solver the kernels were first built on, kept where callers found it.
pub use super::eigen::jacobi as jacobi_eigen;
use super::field::floor;
use crate::neighbourhood::{CellBins, cell_key, key_cell};

/// Neighbour cells per axis: cells of r/2, so the 5 × 5 × 5 around a particle's cell hold
/// its whole radius-r ball with 42 % fewer candidates than 27 cells of r.
const CELLS: i32 = 5;

/// The knobs of the anisotropic kernels (Yu & Turk 2013's r, λ, k_r, k_s, k_n, N_ε).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnisotropyParams {
    /// Radius r of the neighbourhood whose covariance shapes a kernel, in kernel radii, in
    /// [1, 3]. Default 1.5 (3 spacings at the default kernel radius, ≈ 110 neighbours in bulk
    /// water): the covariance pass costs ∝ r³, and the paper's 2 flattens a resting tank's
    /// top only a little more (docs/benchmarks.md).
    pub neighbour_scale: f32,
    /// Laplacian smoothing λ of the kernel centres toward their neighbours' weighted mean,
    /// dimensionless in [0, 1]; 0 keeps the particles' own positions. Default 0: the paper's
    /// 0.9 pulls every free surface and wall-side face in by about a spacing (a resting tank
    /// loses a fifth of its volume; docs/benchmarks.md).
    pub centre_smoothing: f32,
    /// k_r: most ratio of a kernel's longest axis to its shortest, ≥ 1; 1 keeps every kernel
    /// round. Default 4.
    pub max_stretch: f32,
    /// k_s: scale of a well-surrounded particle's axes (relative to the kernel radius, after
    /// the axes are divided by their geometric mean), > 0. Default 1.
    pub stretch_scale: f32,
    /// k_n: scale of a sparse particle's (round) kernel, relative to the kernel radius, > 0.
    /// Default 0.5: a lone droplet meshes as a sphere of about half a spacing.
    pub sparse_scale: f32,
    /// N_ε: a particle with this many neighbours or fewer (itself included) is sparse.
    /// Default 12 at the default radius (the paper's 25 at r = 2h scaled by r³: a tenth of
    /// bulk water's count, a quarter of a flat surface's).
    pub min_neighbours: u32,
}

impl AnisotropyParams {
    /// Yu & Turk's settings (k_r = 4, k_n = 0.5), with r = 1.5h and N_ε = 12 for cost and
    /// without the centre smoothing (see [`AnisotropyParams::neighbour_scale`] and
    /// [`AnisotropyParams::centre_smoothing`]).
    pub fn yu_turk() -> Self {
        Self {
            neighbour_scale: 1.5,
            centre_smoothing: 0.0,
            max_stretch: 4.0,
            stretch_scale: 1.0,
            sparse_scale: 0.5,
            min_neighbours: 12,
        }
    }

    /// Settings under which every kernel is the isotropic one on the particle itself: the
    /// reference the anisotropic path is tested against.
    pub fn round() -> Self {
        Self {
            centre_smoothing: 0.0,
            max_stretch: 1.0,
            sparse_scale: 1.0,
            ..Self::yu_turk()
        }
    }

    /// The first knob out of its range, if any: name, value, (min, max). The bounds keep a
    /// kernel's reach within a few kernel radii, so cost stays bounded.
    pub(crate) fn out_of_range(&self) -> Option<(&'static str, f32, (f32, f32))> {
        [
            ("neighbour_scale", self.neighbour_scale, (1.0, 3.0)),
            ("centre_smoothing", self.centre_smoothing, (0.0, 1.0)),
            ("max_stretch", self.max_stretch, (1.0, 16.0)),
            ("stretch_scale", self.stretch_scale, (0.25, 2.0)),
            ("sparse_scale", self.sparse_scale, (0.25, 2.0)),
        ]
        .into_iter()
        .find(|(_, v, (lo, hi))| !(v >= lo && v <= hi))
    }
}

/// One particle's kernel: where it sits, its shape and how far it reaches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// Kernel centre (the smoothed position), m.
    pub centre: Vec3,
    /// G: maps an offset from the centre (m) to kernel units, where |G d| < 1 is the support;
    /// symmetric, 1/m.
    pub g: Mat3,
    /// `det(G) h³`: the kernel's peak relative to the isotropic kernel's, dimensionless.
    pub scale: f32,
    /// Half-extents of the support's bounding box on each axis, m.
    pub half: Vec3,
    /// The kernel is the round one of radius h on `centre` (every axis within
    /// [`ROUND_TOLERANCE`] of 1, snapped to 1), so the field takes the isotropic splat.
    pub round: bool,
}

/// Largest difference of a kernel's axes from 1 (in kernel radii) that is snapped to the
/// round kernel: deep water, where the field is far from the iso-level, takes the faster
/// isotropic splat.
pub const ROUND_TOLERANCE: f32 = 0.03;

impl Ellipsoid {
    /// The (not snapped) kernel on `centre` whose support has semi-axes `axes[k] · h` (m)
    /// along the orthonormal columns of `rotation`.
    pub fn from_axes(centre: Vec3, rotation: Mat3, axes: [f32; 3], h: f32) -> Self {
        let inv = Mat3::from_diagonal(Vec3::from_array(axes.map(|a| 1.0 / (a * h))));
        let g = rotation * inv * rotation.transpose();
        let stretched = rotation * Mat3::from_diagonal(Vec3::from_array(axes)) * h;
        let half = Vec3::new(
            stretched.row(0).length(),
            stretched.row(1).length(),
            stretched.row(2).length(),
        );
        Ellipsoid {
            centre,
            g,
            scale: 1.0 / (axes[0] * axes[1] * axes[2]),
            half,
            round: false,
        }
    }

    /// The round kernel of radius `h` (m) on `centre`.
    pub fn round(centre: Vec3, h: f32) -> Self {
        Self {
            centre,
            g: Mat3::from_diagonal(Vec3::splat(1.0 / h)),
            scale: 1.0,
            half: Vec3::splat(h),
            round: true,
        }
    }
}

/// The kernel of every particle (radius `h`, m; each particle carrying `volume` m³),
/// indexed like `positions`.
///
/// A particle every one of whose cells (of r/2) within the kernel radius h is at least half
/// as full as resting water is deep in it: about h or more from any free surface, so its
/// kernel barely reaches the points whose field decides the mesh, and its shape there is
/// close to round anyway. It gets the round kernel without a covariance, which is where
/// most of the time would go (55 % of a 12-layer resting tank's particles; the mesh moves
/// by far less than a cell, see the `skipping_deep_water` test). Otherwise the sums visit
/// only the cells the radius-r ball touches. [`ellipsoids_unskipped`] is the reference
/// that computes every covariance from every candidate of the 5 × 5 × 5 cells.
pub fn ellipsoids(positions: &[Vec3], h: f32, volume: f32, p: &AnisotropyParams) -> Vec<Ellipsoid> {
    kernels(
        positions,
        h,
        volume,
        p,
        Candidates::Ball { skip_deep: true },
    )
}

/// [`ellipsoids`] without the deep-water shortcut and with every candidate of the
/// 5 × 5 × 5 cells summed: the slow, obvious reference (same units).
pub fn ellipsoids_unskipped(
    positions: &[Vec3],
    h: f32,
    volume: f32,
    p: &AnisotropyParams,
) -> Vec<Ellipsoid> {
    kernels(positions, h, volume, p, Candidates::Cube)
}

/// Which neighbour candidates the covariance sums visit.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Candidates {
    /// Every particle of the 5 × 5 × 5 cells around the particle's cell.
    Cube,
    /// Only the cells the particle's radius-r ball touches (the others hold no neighbour);
    /// with `skip_deep`, a particle whose touched cells are all half full gets the round
    /// kernel without sums.
    Ball { skip_deep: bool },
}

fn kernels(
    positions: &[Vec3],
    h: f32,
    volume: f32,
    p: &AnisotropyParams,
    candidates: Candidates,
) -> Vec<Ellipsoid> {
    let r = p.neighbour_scale * h;
    let inv_cell = 2.0 / r;
    let half_full = (0.5 * (0.5 * r).powi(3) / volume).max(1.0) as usize;
    let deep_radius = h.min(r);
    let cells: Vec<(IVec3, IVec3)> = positions
        .par_iter()
        .map(|&x| {
            let c = IVec3::from_array((x * inv_cell).to_array().map(floor));
            (c, c)
        })
        .collect();
    let bins = CellBins::new(&cells);
    let near = Binned::of(&bins, positions);
    let pass = Pass {
        positions,
        bins: &bins,
        near: &near,
        h,
        r,
        inv_cell,
        half_full,
        deep_radius,
        p,
        candidates,
    };
    // Cells in chunks, each chunk's in key order: the rows around one cell start at or after
    // those around the cell before, so each row's search resumes where it stopped.
    let chunks = bins.keys.len().div_ceil(CELL_CHUNK);
    let per_chunk: Vec<Vec<(u32, Ellipsoid)>> = (0..chunks)
        .into_par_iter()
        .map(|chunk| {
            pass.chunk(chunk * CELL_CHUNK..((chunk + 1) * CELL_CHUNK).min(bins.keys.len()))
        })
        .collect();
    let mut out = vec![Ellipsoid::round(Vec3::ZERO, h); positions.len()];
    for (i, e) in per_chunk.into_iter().flatten() {
        out[i as usize] = e;
    }
    out
}

/// The inputs of one kernel pass, shared by its tasks.
struct Pass<'a> {
    positions: &'a [Vec3],
    bins: &'a CellBins,
    near: &'a Binned,
    /// Kernel radius, neighbourhood radius and deep-water radius, m; 1 / cell size, 1/m.
    h: f32,
    r: f32,
    deep_radius: f32,
    inv_cell: f32,
    /// Particles a cell holds when at least half as full as resting water.
    half_full: usize,
    p: &'a AnisotropyParams,
    candidates: Candidates,
}

impl Pass<'_> {
    /// The kernels of the particles of cells `keys` (indices into the bins' keys,
    /// ascending), compiled for AVX2 where the CPU has it (the same bits on every path:
    /// the code has no vector sums of its own, only the compiler's choice of instructions).
    fn chunk(&self, keys: Range<usize>) -> Vec<(u32, Ellipsoid)> {
        #[cfg(target_arch = "x86_64")]
        if crate::sim::simd::Simd::detect() >= crate::sim::simd::Simd::Avx2 {
            // SAFETY: the CPU runs AVX2 (the detected level), checked just above; the
            // level honours `TOONWATER_SIMD` as the SPH passes do.
            return unsafe { self.chunk_avx2(keys) };
        }
        self.chunk_plain(keys)
    }

    /// [`Pass::chunk_plain`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn chunk_avx2(&self, keys: Range<usize>) -> Vec<(u32, Ellipsoid)> {
        self.chunk_plain(keys)
    }

    /// [`Pass::chunk`] in the instructions of its caller (inlined).
    #[inline(always)]
    fn chunk_plain(&self, keys: Range<usize>) -> Vec<(u32, Ellipsoid)> {
        let mut cursors = [0usize; ROWS];
        let mut out = Vec::new();
        let mut runs = Vec::with_capacity(ROWS);
        for k in keys {
            let c = key_cell(self.bins.keys[k]);
            let around = Around::of(self.bins, c, &mut cursors);
            let cube_full = around.cube_full(self.half_full);
            out.extend(self.bins.particles_of(k).iter().map(|&i| {
                let x = self.positions[i as usize];
                runs.clear();
                let deep = match self.candidates {
                    Candidates::Cube => {
                        around.cube_runs(&mut runs);
                        false
                    }
                    Candidates::Ball { skip_deep } => {
                        // A cell whose whole cube is half full holds only deep particles;
                        // otherwise each particle's ball is asked.
                        if skip_deep && cube_full {
                            true
                        } else {
                            let gaps = Gaps::of(x, c, self.inv_cell);
                            let deep = skip_deep
                                && around.all_full(&gaps, self.deep_radius, self.half_full);
                            if !deep {
                                around.ball_runs(&gaps, self.r, &mut runs);
                            }
                            deep
                        }
                    }
                };
                if deep {
                    return (i, Ellipsoid::round(x, self.h));
                }
                let hood = Neighbourhood::of(x, self.near, &runs, self.r);
                (i, hood.kernel(x, self.h, self.p))
            }));
        }
        out
    }
}

/// Lanes of one step of the neighbour sums: one AVX2 vector, or two SSE ones. The lane
/// count, not the instruction set, fixes the order of the sums, so every CPU gets the same
/// bits.
const LANES: usize = 8;

/// The binned particles' positions, by coordinate, so a run of candidates is three
/// contiguous slices.
struct Binned {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl Binned {
    fn of(bins: &CellBins, positions: &[Vec3]) -> Self {
        let at = |i: &u32| positions[*i as usize];
        Self {
            x: bins.particles.iter().map(|i| at(i).x).collect(),
            y: bins.particles.iter().map(|i| at(i).y).collect(),
            z: bins.particles.iter().map(|i| at(i).z).collect(),
        }
    }
}

/// Rows of neighbour cells around one cell.
const ROWS: usize = (CELLS * CELLS) as usize;
/// Cells whose kernels one task computes, in key order (see [`Around::of`]).
const CELL_CHUNK: usize = 64;

/// The 5 × 5 × 5 cells around one cell, as runs of `bins.particles`: for each row of x
/// neighbours (z outer, y inner), where each of its cells' particles start, and where the
/// last one's end.
struct Around {
    bounds: [[usize; CELLS as usize + 1]; ROWS],
}

impl Around {
    /// The runs around cell `c`. `cursors[row]` is where the row's search starts: every
    /// key before it must be below the row's first cell (zeros always are; the entries this
    /// leaves for a cell are for any cell after it in key order).
    fn of(bins: &CellBins, c: IVec3, cursors: &mut [usize; ROWS]) -> Self {
        let reach = CELLS / 2;
        let mut bounds = [[0; CELLS as usize + 1]; ROWS];
        for (row, (b, cursor)) in bounds.iter_mut().zip(cursors.iter_mut()).enumerate() {
            let (dy, dz) = (row as i32 % CELLS - reach, row as i32 / CELLS - reach);
            let first = cell_key(c + IVec3::new(-reach, dy, dz));
            // Keys of one row are consecutive; absent cells are empty runs.
            let mut a = search_from(&bins.keys, *cursor, first);
            *cursor = a;
            for (dx, start) in b[..CELLS as usize].iter_mut().enumerate() {
                *start = bins.starts[a];
                if bins.keys.get(a) == Some(&(first + dx as u64)) {
                    a += 1;
                }
            }
            b[CELLS as usize] = bins.starts[a];
        }
        Self { bounds }
    }

    /// Whether every cell of the cube holds at least `full` particles.
    fn cube_full(&self, full: usize) -> bool {
        self.bounds
            .iter()
            .all(|b| b.windows(2).all(|w| w[1] - w[0] >= full))
    }

    /// Every row's whole run.
    fn cube_runs(&self, runs: &mut Vec<Range<usize>>) {
        runs.extend(
            self.bounds
                .iter()
                .map(|b| b[0]..b[CELLS as usize])
                .filter(|run| !run.is_empty()),
        );
    }

    /// Calls `each(bounds, lo, hi)` (until it returns false) for every row holding a cell
    /// that the ball of radius `radius` (m) around the particle of `gaps` touches, with the
    /// row's first and last such cell (0..[`CELLS`]). A cell is kept when its box is within
    /// the radius by a margin of rounding, so no particle within it is ever missed.
    #[inline(always)]
    fn touched(
        &self,
        gaps: &Gaps,
        radius: f32,
        mut each: impl FnMut(&[usize; CELLS as usize + 1], usize, usize) -> bool,
    ) {
        let reach = CELLS / 2;
        let r2 = radius * radius;
        for (row, b) in self.bounds.iter().enumerate() {
            let d2 = gaps.y2[row % CELLS as usize] + gaps.z2[row / CELLS as usize];
            if d2 >= r2 {
                continue;
            }
            let e = (r2 - d2).sqrt() + gaps.slack;
            let lo = (floor((gaps.x - e) * gaps.inv_cell) - gaps.cx).max(-reach) + reach;
            let hi = (floor((gaps.x + e) * gaps.inv_cell) - gaps.cx).min(reach) + reach;
            if !each(b, lo as usize, hi as usize) {
                return;
            }
        }
    }

    /// Whether every cell the ball of radius `radius` (m) around the particle of `gaps`
    /// touches holds at least `full` particles (see [`Around::touched`]).
    fn all_full(&self, gaps: &Gaps, radius: f32, full: usize) -> bool {
        let mut deep = true;
        self.touched(gaps, radius, |b, lo, hi| {
            deep = (lo..=hi).all(|k| b[k + 1] - b[k] >= full);
            deep
        });
        deep
    }

    /// The runs of the cells the ball of radius `r` (m) around the particle of `gaps`
    /// touches: every neighbour within r, and about two thirds of the cube's candidates.
    fn ball_runs(&self, gaps: &Gaps, r: f32, runs: &mut Vec<Range<usize>>) {
        self.touched(gaps, r, |b, lo, hi| {
            if b[lo] < b[hi + 1] {
                runs.push(b[lo]..b[hi + 1]);
            }
            true
        });
    }
}

/// The first index of ascending `keys` whose key is `key` or more, given that every key
/// before `from` is below `key`: a galloping search from `from`, so a search that moves a
/// little costs a few compares. The same index as `keys.partition_point(|&k| k < key)`.
fn search_from(keys: &[u64], from: usize, key: u64) -> usize {
    let (mut lo, mut step) = (from, 1);
    while lo + step <= keys.len() && keys[lo + step - 1] < key {
        lo += step;
        step *= 2;
    }
    let hi = (lo + step - 1).min(keys.len());
    lo + keys[lo..hi].partition_point(|&k| k < key)
}

/// A particle's squared distances to the slabs of the rows of [`Around`]'s cells, along y
/// and z: the part of a row's test that does not depend on the radius, worked out once for
/// both the deep-water test and the ball's runs.
struct Gaps {
    /// The particle's x, m, and its cell's x index.
    x: f32,
    cx: i32,
    /// 1 / cell size, 1/m.
    inv_cell: f32,
    /// Rounding margin, m: positions are binned by `floor(x / cell)` in f32.
    slack: f32,
    /// Squared gap from the particle to the slab of cell offset `k − CELLS / 2`, m².
    y2: [f32; CELLS as usize],
    z2: [f32; CELLS as usize],
}

impl Gaps {
    fn of(x: Vec3, c: IVec3, inv_cell: f32) -> Self {
        let reach = CELLS / 2;
        let cell = 1.0 / inv_cell;
        let slack = 1e-3 * cell;
        // Distance from a coordinate to the slab of cell index `i` along one axis.
        let gap = |v: f32, i: i32| {
            let (lo, hi) = (i as f32 * cell, (i + 1) as f32 * cell);
            let g = ((lo - v).max(v - hi) - slack).max(0.0);
            g * g
        };
        Self {
            x: x.x,
            cx: c.x,
            inv_cell,
            slack,
            y2: std::array::from_fn(|k| gap(x.y, c.y + k as i32 - reach)),
            z2: std::array::from_fn(|k| gap(x.z, c.z + k as i32 - reach)),
        }
    }
}

/// Weighted moments of one particle's neighbourhood, offsets taken from the particle.
struct Neighbourhood {
    /// Neighbours within r, the particle itself included.
    count: u32,
    /// Weighted mean offset `x̂ − x`, m.
    mean: Vec3,
    /// Weighted covariance about the mean, m², as xx, yy, zz, xy, xz, yz.
    cov: [f64; 6],
}

impl Neighbourhood {
    /// The moments of the candidates in `runs` within `r` (m) of `x`, through the widest
    /// instructions this CPU has (the same bits on every path).
    fn of(x: Vec3, near: &Binned, runs: &[Range<usize>], r: f32) -> Self {
        #[cfg(target_arch = "x86_64")]
        if crate::sim::simd::Simd::detect() >= crate::sim::simd::Simd::Avx2 {
            // SAFETY: the CPU runs AVX2 (the detected level), checked just above; the
            // level honours `TOONWATER_SIMD` as the SPH passes do.
            return unsafe { Self::of_avx2(x, near, runs, r) };
        }
        Self::sums(x, near, runs, r)
    }

    /// [`Neighbourhood::sums`] compiled for AVX2: one vector a step instead of two.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn of_avx2(x: Vec3, near: &Binned, runs: &[Range<usize>], r: f32) -> Self {
        Self::sums(x, near, runs, r)
    }

    /// The moments, in the instructions of the caller (inlined): the reference the AVX2
    /// path is tested against.
    #[inline(always)]
    fn sums(x: Vec3, near: &Binned, runs: &[Range<usize>], r: f32) -> Self {
        let (r2, inv_r) = (r * r, 1.0 / r);
        // Lane sums of count, Σw, Σw d (3) and Σw d dᵀ (6), LANES candidates at a time.
        let mut acc = [[0.0f32; LANES]; 11];
        // A candidate beyond r on every axis: the padding of a run's last chunk.
        let far = x + 2.0 * r;
        for run in runs {
            let (xs, ys, zs) = (
                &near.x[run.clone()],
                &near.y[run.clone()],
                &near.z[run.clone()],
            );
            let (mut cx, mut cy, mut cz) = (
                xs.chunks_exact(LANES),
                ys.chunks_exact(LANES),
                zs.chunks_exact(LANES),
            );
            for ((qx, qy), qz) in (&mut cx).zip(&mut cy).zip(&mut cz) {
                let lane = |q: &[f32]| -> [f32; LANES] { std::array::from_fn(|i| q[i]) };
                add_lanes(&mut acc, x, [lane(qx), lane(qy), lane(qz)], r2, inv_r);
            }
            let pad = |q: &[f32], f: f32| -> [f32; LANES] {
                std::array::from_fn(|i| q.get(i).copied().unwrap_or(f))
            };
            let rest = [
                pad(cx.remainder(), far.x),
                pad(cy.remainder(), far.y),
                pad(cz.remainder(), far.z),
            ];
            add_lanes(&mut acc, x, rest, r2, inv_r);
        }
        let sum = acc.map(|lanes| lanes.iter().map(|&v| f64::from(v)).sum::<f64>());
        let count = sum[0] as u32;
        let sw = sum[1] as f32;
        let m1 = Vec3::new(sum[2] as f32, sum[3] as f32, sum[4] as f32);
        let m2 = [sum[5], sum[6], sum[7], sum[8], sum[9], sum[10]].map(|v| v as f32);
        let inv = 1.0 / f64::from(sw);
        let mean = m1 / sw;
        let mu = mean.as_dvec3();
        let cov = [
            f64::from(m2[0]) * inv - mu.x * mu.x,
            f64::from(m2[1]) * inv - mu.y * mu.y,
            f64::from(m2[2]) * inv - mu.z * mu.z,
            f64::from(m2[3]) * inv - mu.x * mu.y,
            f64::from(m2[4]) * inv - mu.x * mu.z,
            f64::from(m2[5]) * inv - mu.y * mu.z,
        ];
        Self { count, mean, cov }
    }

    /// The kernel of the particle at `x` (radius `h`, m) from these moments.
    fn kernel(&self, x: Vec3, h: f32, p: &AnisotropyParams) -> Ellipsoid {
        let centre = x + p.centre_smoothing * self.mean;
        let (values, vectors) = eigen::symmetric(self.cov);
        let s1 = values[0];
        let axes = if self.count > p.min_neighbours && s1 > 0.0 {
            let floor = s1 / f64::from(p.max_stretch);
            let s = [s1, values[1].max(floor), values[2].max(floor)];
            let mean = (s[0] * s[1] * s[2]).cbrt();
            s.map(|v| (f64::from(p.stretch_scale) * v / mean) as f32)
        } else {
            [p.sparse_scale; 3]
        };
        if axes.iter().all(|a| (a - 1.0).abs() < ROUND_TOLERANCE) {
            return Ellipsoid::round(centre, h);
        }
        let r = Mat3::from_cols(vectors[0], vectors[1], vectors[2]);
        Ellipsoid::from_axes(centre, r, axes, h)
    }
}

/// Adds LANES candidates (`q` = their x, y and z) to the lane sums of [`Neighbourhood::of`].
/// Branch-free: a candidate past r weighs +0.0, which changes no sum (most candidates are
/// past r, and a branch on it mispredicts).
#[inline(always)]
fn add_lanes(acc: &mut [[f32; LANES]; 11], x: Vec3, q: [[f32; LANES]; 3], r2: f32, inv_r: f32) {
    for i in 0..LANES {
        let (dx, dy, dz) = (q[0][i] - x.x, q[1][i] - x.y, q[2][i] - x.z);
        let d2 = dx * dx + dy * dy + dz * dz;
        let t = d2.sqrt() * inv_r;
        let inside = d2 < r2;
        let w = if inside { 1.0 - t * t * t } else { 0.0 };
        acc[0][i] += if inside { 1.0 } else { 0.0 };
        acc[1][i] += w;
        let (wx, wy, wz) = (w * dx, w * dy, w * dz);
        acc[2][i] += wx;
        acc[3][i] += wy;
        acc[4][i] += wz;
        acc[5][i] += wx * dx;
        acc[6][i] += wy * dy;
        acc[7][i] += wz * dz;
        acc[8][i] += wx * dy;
        acc[9][i] += wx * dz;
        acc[10][i] += wy * dz;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The galloping search finds what a binary search over all keys does, from any start
    /// that no key at or above the target precedes.
    #[test]
    fn search_from_is_partition_point() {
        let keys: Vec<u64> = (0..300u64).map(|i| i * i / 7 + 3 * i).collect();
        for key in 0..keys[keys.len() - 1] + 5 {
            let want = keys.partition_point(|&k| k < key);
            for from in [0, want / 3, want / 2, want.saturating_sub(1), want] {
                assert_eq!(search_from(&keys, from, key), want, "key {key} from {from}");
            }
        }
        assert_eq!(search_from(&[], 0, 5), 0);
    }

    /// The ball's runs hold every neighbour within r that the whole 5 × 5 × 5 cube holds
    /// (the same count) and give the same moments to rounding (the lanes add in another
    /// order), for particles inside a jittered block, on its faces, edges and corners, and
    /// scattered ones; and they visit fewer candidates. The AVX2 path (where the CPU has
    /// it) gives the plain path's bits.
    #[test]
    fn the_ball_runs_find_every_neighbour() {
        let s = 0.02;
        let r = 1.5 * 2.0 * s;
        let inv_cell = 2.0 / r;
        let mut positions = crate::surface::tests::block(
            Vec3::new(-0.11, 0.03, 0.0),
            IVec3::new(16, 14, 9),
            s,
            0.3,
        );
        positions.extend((0..300).map(|i| {
            let t = i as f32;
            Vec3::new((t * 0.37).sin(), (t * 0.73).cos(), (t * 0.11).sin()) * 0.3
        }));
        let cells: Vec<(IVec3, IVec3)> = positions
            .iter()
            .map(|&x| {
                let c = (x * inv_cell).floor().as_ivec3();
                (c, c)
            })
            .collect();
        let bins = CellBins::new(&cells);
        let near = Binned::of(&bins, &positions);
        let (mut cube, mut ball) = (Vec::new(), Vec::new());
        let (mut seen_cube, mut seen_ball) = (0, 0);
        let mut cursors = [0; ROWS];
        for k in 0..bins.keys.len() {
            let c = key_cell(bins.keys[k]);
            // Searches resumed from the cell before find what fresh ones do.
            let around = Around::of(&bins, c, &mut [0; ROWS]);
            assert_eq!(around.bounds, Around::of(&bins, c, &mut cursors).bounds);
            for &i in bins.particles_of(k) {
                let x = positions[i as usize];
                cube.clear();
                ball.clear();
                around.cube_runs(&mut cube);
                around.ball_runs(&Gaps::of(x, c, inv_cell), r, &mut ball);
                seen_cube += cube.iter().map(|run| run.len()).sum::<usize>();
                seen_ball += ball.iter().map(|run| run.len()).sum::<usize>();
                let (a, b) = (
                    Neighbourhood::of(x, &near, &cube, r),
                    Neighbourhood::of(x, &near, &ball, r),
                );
                assert_eq!(a.count, b.count, "particle {i} at {x}");
                // Whatever path `of` took, the plain instructions give the same bits.
                let plain = Neighbourhood::sums(x, &near, &ball, r);
                assert_eq!(
                    (b.count, b.mean, b.cov),
                    (plain.count, plain.mean, plain.cov),
                    "particle {i}: the vector path's bits"
                );
                assert!((a.mean - b.mean).length() < 1e-5 * r, "particle {i}");
                for (u, v) in a.cov.iter().zip(b.cov) {
                    assert!((u - v).abs() < 1e-5 * f64::from(r * r), "particle {i}");
                }
            }
        }
        assert!(
            5 * seen_ball < 4 * seen_cube,
            "{seen_ball} candidates against the cube's {seen_cube}"
        );
    }

    /// A particle on a flat layer's top gets a kernel flattened along the vertical, and one
    /// deep inside keeps a round one; a lone particle gets the sparse scale.
    #[test]
    fn kernels_flatten_at_a_flat_top() {
        let s = 0.02;
        let mut positions = Vec::new();
        for z in 0..12 {
            for y in -8..=8 {
                for x in -8..=8 {
                    positions.push(Vec3::new(x as f32, y as f32, z as f32) * s);
                }
            }
        }
        let lone = positions.len();
        positions.push(Vec3::new(1.0, 1.0, 1.0));
        let h = 2.0 * s;
        let smoothed = AnisotropyParams {
            centre_smoothing: 0.9,
            ..AnisotropyParams::yu_turk()
        };
        let k = ellipsoids(&positions, h, s * s * s, &smoothed);
        let top = positions
            .iter()
            .position(|p| *p == Vec3::new(0.0, 0.0, 11.0 * s));
        let top = &k[top.expect("top particle")];
        let up = top.g * Vec3::Z;
        let side = top.g * Vec3::X;
        assert!(up.z > 2.0 * side.x, "flattened: {up} vs {side}");
        assert!(top.centre.z < 11.0 * s, "smoothed inward: {}", top.centre.z);
        assert!((top.scale - 1.0).abs() < 1e-4, "volume kept: {}", top.scale);
        let inner = positions
            .iter()
            .position(|p| *p == Vec3::new(0.0, 0.0, 6.0 * s));
        let inner = &k[inner.expect("inner particle")];
        let d = (inner.g * h - Mat3::IDENTITY).to_cols_array();
        assert!(d.iter().all(|e| e.abs() < 0.05), "round inside: {d:?}");
        assert!((k[lone].scale - 8.0).abs() < 1e-4);
    }
}
