//! Neighbour lists kept across substeps (Verlet lists): `muller2003`'s density pass
//! without a sort or a grid scan on most substeps.
//!
//! A build, on particles just sorted by a grid of cells h + s wide (s the skin), lists for
//! every particle the others within h + s and keeps the positions it saw. While no
//! particle has moved s/2 since, a pair now closer than h was closer than h + s then, so
//! the substeps after a build take their exact lists (r < h) and poly6 densities from
//! filtering these lists, and the particles keep their order.
//!
//! The result is that of a fresh search over the same particles, bit for bit: the grid's
//! rows come in ascending particle order (cells numbered x-fastest, rows visited z then y),
//! so a build's lists and a filter's are ascending, as a fresh scan's are; the squared
//! distances are the scan's operations and the density sums run in the same order (tests
//! hold both equal to [`density_pass`](super::density::density_pass) and to the naive
//! search).
//!
//! The simulation rebuilds at every frame's first substep (no list is stored in a
//! checkpoint, and a resumed frame must build exactly where the original did), when the
//! particle count changed (emission), after a stopped substep that had built, and after a
//! drift that took some particle s/2 or more from where the last build saw it.

use super::density_simd::{self, SoaPositions};
use super::kernels::{Kernels, poly6_cube};
use super::neighbours::{CHUNK, ChunkNeighbours, NeighbourLists};
use super::simd::Simd;
use super::skin_simd;
use super::stop::StopCheck;
use crate::neighbourhood::Grid;
use glam::Vec3;
use rayon::prelude::*;

/// The skin s as a share of the support radius h, dimensionless: a wider skin rebuilds
/// less often but filters longer lists (docs/benchmarks.md has the trade measured).
pub(crate) const SKIN_RATIO: f32 = 0.2;

/// Share of s/2 a particle may move before the lists are rebuilt, dimensionless: below 1
/// so that the rounding of the squared distances can never lose a pair.
const MOVE_MARGIN: f32 = 0.98;

/// The lists of the last build and what decides the next one.
#[derive(Clone, Debug, Default)]
pub(crate) struct SkinLists {
    /// Skin s, metres.
    skin: f32,
    /// Per chunk of [`CHUNK`] particles: every other particle within h + s at the last
    /// build, ascending.
    chunks: Vec<ChunkNeighbours>,
    /// Positions at the last build (sorted order), metres.
    reference: Vec<Vec3>,
    /// The lists hold for the particles as they are ordered now.
    valid: bool,
    /// A drift since the last build took some particle s/2 or more from its reference.
    moved: bool,
}

impl SkinLists {
    /// Lists with skin `skin` (metres, > 0), empty until the first build.
    pub(crate) fn new(skin: f32) -> Self {
        Self {
            skin,
            ..Self::default()
        }
    }

    /// The build's search radius h + s for support radius `h`, metres: the grid's cells
    /// must be at least this wide.
    pub(crate) fn reach(&self, h: f32) -> f32 {
        h + self.skin
    }

    /// Whether the substep about to run on `n` particles must sort and build (see the
    /// module doc); `frame_start` for the first substep of a frame.
    pub(crate) fn must_rebuild(&self, frame_start: bool, n: usize) -> bool {
        frame_start || !self.valid || self.moved || self.reference.len() != n
    }

    /// Marks the lists as not holding (a stopped build, particles reordered under them).
    pub(crate) fn invalidate(&mut self) {
        self.valid = false;
    }

    /// The positions of the last build, metres, for the drift to measure how far each
    /// particle has gone.
    pub(crate) fn reference(&self) -> &[Vec3] {
        &self.reference
    }

    /// Records the largest squared distance, m², of a particle from its reference after a
    /// drift.
    pub(crate) fn note_moved(&mut self, moved2: f32) {
        let half = 0.5 * self.skin * MOVE_MARGIN;
        // A NaN (a particle gone non-finite) rebuilds too; the guard stops such a run.
        self.moved |= moved2 >= half * half || moved2.is_nan();
    }

    /// Bytes of heap the lists and the reference positions hold.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.chunks
            .iter()
            .map(|c| (c.indices.capacity() + c.offsets.capacity()) * 4)
            .sum::<usize>()
            + self.chunks.capacity() * std::mem::size_of::<ChunkNeighbours>()
            + self.reference.capacity() * 12
    }

    /// The build: for particles sorted by `grid` (cells at least [`SkinLists::reach`]
    /// wide), lists every j ≠ i within h + s, writes the exact lists (r < h) into `exact`
    /// and ρ_i = m Σ_j W_poly6 (self included) into `density` (kg/m³), as
    /// [`density_pass`](super::density::density_pass) with `scan` would; keeps
    /// `positions` as the reference. Chunks that start after `stop` is seen are skipped:
    /// the caller drops the substep and [`SkinLists::invalidate`]s.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn build(
        &mut self,
        scan: Simd,
        grid: &Grid,
        positions: &[Vec3],
        kernels: &Kernels,
        mass: f32,
        exact: &mut NeighbourLists,
        density: &mut [f32],
        stop: &StopCheck,
    ) {
        let n = positions.len();
        let h2 = kernels.h2;
        let reach = self.reach(kernels.h);
        let reach2 = reach * reach;
        let scale = mass * kernels.poly6_coef;
        exact.resize_for(n);
        self.chunks.resize_with(n.div_ceil(CHUNK), Default::default);
        self.reference.resize(n, Vec3::ZERO);
        let NeighbourLists { chunks, soa } = exact;
        if scan != Simd::Scalar {
            soa.fill(positions);
        } else {
            *soa = SoaPositions::default();
        }
        let soa = &*soa;
        density
            .par_chunks_mut(CHUNK)
            .zip(chunks.par_iter_mut())
            .zip(self.chunks.par_iter_mut())
            .zip(self.reference.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (((dens, list), skin), reference))| {
                if stop.at_chunk(c) {
                    return;
                }
                let first = c * CHUNK;
                reference.copy_from_slice(&positions[first..first + dens.len()]);
                list.begin(dens.len());
                skin.begin(dens.len());
                let mut idx = vec![0u32; 1024];
                let mut r2 = vec![0f32; 1024];
                // The rows of the last particle's cell: sorted particles come cell by cell.
                let mut rows = (usize::MAX, [(0u32, 0u32); 9], 0usize);
                for (k, rho) in dens.iter_mut().enumerate() {
                    let i = first + k;
                    let xi = positions[i];
                    let (r, count) = match scan {
                        Simd::Scalar => grid.neighbour_rows(xi, reach),
                        _ => {
                            let cell = grid.cell_of(xi);
                            if cell != rows.0 {
                                let (r, count) = grid.cell_neighbour_rows(cell, reach);
                                rows = (cell, r, count);
                            }
                            (rows.1, rows.2)
                        }
                    };
                    let r = &r[..count];
                    let candidates: usize = r.iter().map(|&(a, b)| (b - a) as usize).sum();
                    let room = candidates + density_simd::SLACK;
                    if idx.len() < room {
                        idx.resize(room.next_power_of_two(), 0);
                        r2.resize(room.next_power_of_two(), 0.0);
                    }
                    let hits = match scan {
                        Simd::Scalar => compact_rows_scalar(
                            positions, r, xi, i as u32, reach2, &mut idx, &mut r2,
                        ),
                        level => density_simd::compact_rows(
                            level, soa, r, xi, i as u32, reach2, &mut idx, &mut r2,
                        ),
                    };
                    skin.reserve_particle(hits);
                    skin.indices.extend_from_slice(&idx[..hits]);
                    skin.end_particle();
                    let near = keep_within(h2, &mut idx[..hits], &mut r2[..hits]);
                    *rho = scale * density_sum(h2, &r2[..near]);
                    list.reserve_particle(near);
                    list.indices.extend_from_slice(&idx[..near]);
                    list.end_particle();
                }
            });
        self.valid = !stop.seen();
        self.moved = false;
    }

    /// A substep between builds: from the lists of the last build (which must hold, see
    /// [`SkinLists::must_rebuild`]), with the candidates tested one at a time
    /// ([`Simd::Scalar`]) or 8 at a time ([`skin_simd`]), writes the exact lists (r < h) of `positions` into
    /// `exact` and their poly6 densities into `density` (kg/m³), the bits of a fresh
    /// search. Chunks that start after `stop` is seen are skipped (the lists of the build
    /// are left as they are).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn filter(
        &self,
        scan: Simd,
        positions: &[Vec3],
        kernels: &Kernels,
        mass: f32,
        exact: &mut NeighbourLists,
        density: &mut [f32],
        stop: &StopCheck,
    ) {
        assert!(self.valid && self.reference.len() == positions.len());
        let h2 = kernels.h2;
        let scale = mass * kernels.poly6_coef;
        exact.resize_for(positions.len());
        density
            .par_chunks_mut(CHUNK)
            .zip(exact.chunks.par_iter_mut())
            .zip(self.chunks.par_iter())
            .enumerate()
            .for_each(|(c, ((dens, list), skin))| {
                if stop.at_chunk(c) {
                    return;
                }
                list.begin(dens.len());
                let mut idx = vec![0u32; 256];
                let mut r2 = vec![0f32; 256];
                for (k, rho) in dens.iter_mut().enumerate() {
                    let xi = positions[c * CHUNK + k];
                    let candidates = skin.of(k);
                    let room = candidates.len() + skin_simd::SLACK;
                    if idx.len() < room {
                        idx.resize(room.next_power_of_two(), 0);
                        r2.resize(room.next_power_of_two(), 0.0);
                    }
                    let near = match scan {
                        Simd::Scalar => {
                            compact_list(positions, candidates, xi, h2, &mut idx, &mut r2)
                        }
                        level => skin_simd::compact_list(
                            level, positions, candidates, xi, h2, &mut idx, &mut r2,
                        ),
                    };
                    *rho = scale * density_sum(h2, &r2[..near]);
                    list.reserve_particle(near);
                    list.indices.extend_from_slice(&idx[..near]);
                    list.end_particle();
                }
            });
    }
}

/// Σ (h² − r²)³ over the particle itself and the squared distances `r2` (m²), in order:
/// the density pass's sum.
#[inline]
fn density_sum(h2: f32, r2: &[f32]) -> f32 {
    let mut sum = poly6_cube(h2);
    for &d2 in r2 {
        sum += poly6_cube(h2 - d2);
    }
    sum
}

/// Moves the entries of `idx` and `r2` with r² < `h2` to the front, in order; returns how
/// many. Branch-free: which pairs lie within h is as good as random.
#[inline]
fn keep_within(h2: f32, idx: &mut [u32], r2: &mut [f32]) -> usize {
    let mut n = 0;
    for m in 0..idx.len() {
        let (j, d2) = (idx[m], r2[m]);
        idx[n] = j;
        r2[n] = d2;
        n += (d2 < h2) as usize;
    }
    n
}

/// Writes to the front of `idx` and `r2` the `candidates` closer than √`h2` to `xi`, in
/// order, with their squared distances (m²); returns how many. Both buffers must hold
/// every candidate.
#[inline]
fn compact_list(
    positions: &[Vec3],
    candidates: &[u32],
    xi: Vec3,
    h2: f32,
    idx: &mut [u32],
    r2: &mut [f32],
) -> usize {
    let (idx, r2) = (&mut idx[..candidates.len()], &mut r2[..candidates.len()]);
    let mut n = 0;
    for &j in candidates {
        let d2 = (xi - positions[j as usize]).length_squared();
        // n ≤ the candidates seen so far, so the slots exist.
        if let (Some(a), Some(b)) = (idx.get_mut(n), r2.get_mut(n)) {
            *a = j;
            *b = d2;
        }
        n += (d2 < h2) as usize;
    }
    n
}

/// The scalar scan over grid `rows` (ranges of the sorted `positions`): writes every
/// candidate closer than √`h2` to `xi` but `me` to the front of `idx`, its squared
/// distance (m²) to the front of `r2`, in candidate order; returns how many. Both buffers
/// must hold every candidate.
#[inline]
fn compact_rows_scalar(
    positions: &[Vec3],
    rows: &[(u32, u32)],
    xi: Vec3,
    me: u32,
    h2: f32,
    idx: &mut [u32],
    r2: &mut [f32],
) -> usize {
    let mut n = 0;
    for &(a, b) in rows {
        for (k, &xj) in positions[a as usize..b as usize].iter().enumerate() {
            let j = a + k as u32;
            let d2 = (xi - xj).length_squared();
            if let (Some(s), Some(t)) = (idx.get_mut(n), r2.get_mut(n)) {
                *s = j;
                *t = d2;
            }
            n += ((d2 < h2) & (j != me)) as usize;
        }
    }
    n
}

#[cfg(test)]
#[path = "skin_tests.rs"]
mod tests;
