//! The density pass: poly6 density of every particle, building the neighbour lists that
//! the force pass then reuses.

use super::density_simd::{self, SoaPositions};
use super::kernels::{Kernels, poly6_cube};
use super::neighbours::{CHUNK, NeighbourLists};
use super::simd::Simd;
use super::stop::StopCheck;
use crate::neighbourhood::Grid;
use glam::Vec3;
use rayon::prelude::*;

/// Computes ρ_i = m Σ_j W_poly6(|x_i − x_j|) (self included) into `density` (kg/m³) and
/// rebuilds `lists` with every j ≠ i closer than h. `grid` must be sorted for `positions`.
///
/// Chunks that start after `stop` is seen are skipped, leaving their densities and lists
/// as they were: the caller drops the substep then.
pub(crate) fn density_pass(
    grid: &Grid,
    positions: &[Vec3],
    kernels: &Kernels,
    mass: f32,
    lists: &mut NeighbourLists,
    density: &mut [f32],
    stop: &StopCheck,
) {
    density_pass_with(
        Simd::detect(),
        grid,
        positions,
        kernels,
        mass,
        lists,
        density,
        stop,
    );
}

/// [`density_pass`] with the scan's vector level chosen by the caller (tests hold the levels
/// equal): [`Simd::Scalar`] tests one candidate at a time, the others 16 or 8 at a time
/// ([`density_simd`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn density_pass_with(
    scan: Simd,
    grid: &Grid,
    positions: &[Vec3],
    kernels: &Kernels,
    mass: f32,
    lists: &mut NeighbourLists,
    density: &mut [f32],
    stop: &StopCheck,
) {
    let h = kernels.h;
    let scale = mass * kernels.poly6_coef;
    lists.resize_for(positions.len());
    let NeighbourLists { chunks, soa } = lists;
    if scan != Simd::Scalar {
        soa.fill(positions);
    } else {
        *soa = SoaPositions::default();
    }
    let soa = &*soa;
    density
        .par_chunks_mut(CHUNK)
        .zip(chunks.par_iter_mut())
        .enumerate()
        .for_each(|(c, (dens, list))| {
            if stop.at_chunk(c) {
                return;
            }
            list.begin(dens.len());
            let mut buf = vec![0u32; 1024];
            let mut r2 = vec![0f32; 1024];
            // The rows of the last particle's cell: sorted particles come cell by cell.
            let mut rows = (usize::MAX, [(0u32, 0u32); 9], 0usize);
            for (k, rho) in dens.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let (sum, hits) = match scan {
                    Simd::Scalar => scan_scalar(grid, positions, i, h, &mut buf),
                    level => {
                        let xi = positions[i];
                        let cell = grid.cell_of(xi);
                        if cell != rows.0 {
                            let (r, n) = grid.cell_neighbour_rows(cell, h);
                            rows = (cell, r, n);
                        }
                        scan_simd(level, soa, &rows.1[..rows.2], xi, i, h, &mut buf, &mut r2)
                    }
                };
                list.reserve_particle(hits);
                list.indices.extend_from_slice(&buf[..hits]);
                list.end_particle();
                *rho = scale * sum;
            }
        });
}

/// [`scan_scalar`] with [`density_simd::compact_rows`] over `rows`, the ranges of the
/// particle's cell ([`Grid::cell_neighbour_rows`]: each row a superset of the particle's
/// own, so the hits and their order are the same). The hits' squared distances come with
/// them and the sum runs over those in the same order, so the bits are the same too.
#[inline]
#[allow(clippy::too_many_arguments)]
fn scan_simd(
    level: Simd,
    soa: &SoaPositions,
    rows: &[(u32, u32)],
    xi: Vec3,
    i: usize,
    h: f32,
    buf: &mut Vec<u32>,
    r2: &mut Vec<f32>,
) -> (f32, usize) {
    let h2 = h * h;
    let candidates: usize = rows.iter().map(|&(a, b)| (b - a) as usize).sum();
    let room = candidates + density_simd::SLACK;
    if buf.len() < room {
        buf.resize(room.next_power_of_two(), 0);
        r2.resize(room.next_power_of_two(), 0.0);
    }
    let n = density_simd::compact_rows(level, soa, rows, xi, i as u32, h2, buf, r2);
    let mut sum = poly6_cube(h2);
    for &d2 in &r2[..n] {
        sum += poly6_cube(h2 - d2);
    }
    (sum, n)
}

/// Writes particle i's neighbours (self excluded) to the front of `buf` and returns
/// Σ (h² − r²)³ over them and itself (the caller applies the constant factor) with the
/// neighbour count.
///
/// Two passes, both short of dependency chains and unpredictable branches. The candidate
/// pass only compacts: once the flow has disordered the initial lattice, which candidates
/// lie within h is as good as random (a branch on it mispredicts about every third), so
/// every index is written at the fill position and the count advances on a hit. The sum
/// then runs over the ≈20 hits instead of the ≈75 candidates, so its serial floating-point
/// adds stay few.
#[inline]
fn scan_scalar(
    grid: &Grid,
    positions: &[Vec3],
    i: usize,
    h: f32,
    buf: &mut Vec<u32>,
) -> (f32, usize) {
    let xi = positions[i];
    let h2 = h * h;
    let (rows, count) = grid.neighbour_rows(xi, h);
    let candidates: usize = rows[..count].iter().map(|&(a, b)| (b - a) as usize).sum();
    if buf.len() < candidates {
        buf.resize(candidates.next_power_of_two(), 0);
    }
    let mut n = 0usize;
    for &(a, b) in &rows[..count] {
        n = compact_row(
            xi,
            &positions[a as usize..b as usize],
            a,
            i as u32,
            h2,
            &mut buf[..],
            n,
        );
    }
    // Self contributes (h² − 0)³.
    let mut sum = poly6_cube(h2);
    for &j in &buf[..n] {
        sum += poly6_cube(h2 - (xi - positions[j as usize]).length_squared());
    }
    (sum, n)
}

/// Appends to `buf[n..]` the indices (`base` + k) of the `row` positions within h of `xi`,
/// skipping `me`; returns the new fill count. `buf` must have room for the whole row.
#[inline(always)]
fn compact_row(
    xi: Vec3,
    row: &[Vec3],
    base: u32,
    me: u32,
    h2: f32,
    buf: &mut [u32],
    mut n: usize,
) -> usize {
    for (k, &xj) in row.iter().enumerate() {
        let r2 = (xi - xj).length_squared();
        let j = base + k as u32;
        if let Some(slot) = buf.get_mut(n) {
            *slot = j;
        }
        n += ((r2 < h2) & (j != me)) as usize;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::neighbours::naive_neighbours;
    use proptest::prelude::*;

    fn sorted_positions(raw: &[(f32, f32, f32)], grid: &mut Grid) -> Vec<Vec3> {
        let pos: Vec<Vec3> = raw.iter().map(|&(x, y, z)| Vec3::new(x, y, z)).collect();
        let (mut keys, mut perm) = (vec![0; pos.len()], Vec::new());
        grid.sort(&pos, &mut keys, &mut perm);
        perm.iter().map(|&p| pos[p as usize]).collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn grid_search_equals_naive_search(
            raw in prop::collection::vec((-0.05f32..0.45, -0.05f32..0.3, -0.05f32..0.6), 1..1500),
            h in 0.02f32..0.08,
        ) {
            // Some points lie outside the grid on purpose: they are clamped into border cells.
            let mut grid = Grid::new(Vec3::ZERO, Vec3::new(0.4, 0.25, 0.5), h);
            let pos = sorted_positions(&raw, &mut grid);
            let mut lists = NeighbourLists::default();
            let mut density = vec![0.0; pos.len()];
            density_pass(&grid, &pos, &Kernels::new(h), 1.0, &mut lists, &mut density, &StopCheck::never());
            let naive = naive_neighbours(&pos, h);
            for (i, expected) in naive.iter().enumerate() {
                let mut got = lists.of(i).to_vec();
                got.sort_unstable();
                prop_assert_eq!(&got, expected, "particle {}", i);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// Each vector scan this CPU runs (AVX2, AVX-512F) is the scalar scan's arithmetic in
        /// another shape: the same lists and the same density bits.
        #[test]
        fn simd_scan_gives_the_scalar_scan_s_bits(
            raw in prop::collection::vec((-0.05f32..0.45, -0.05f32..0.3, -0.05f32..0.6), 1..3000),
            h in 0.02f32..0.08,
        ) {
            let mut grid = Grid::new(Vec3::ZERO, Vec3::new(0.4, 0.25, 0.5), h);
            let pos = sorted_positions(&raw, &mut grid);
            let kernels = Kernels::new(h);
            let mut runs = Vec::new();
            for &scan in Simd::supported() {
                let mut lists = NeighbourLists::default();
                let mut density = vec![0.0f32; pos.len()];
                density_pass_with(scan, &grid, &pos, &kernels, 0.02, &mut lists, &mut density, &StopCheck::never());
                let lists: Vec<Vec<u32>> = (0..pos.len()).map(|i| lists.of(i).to_vec()).collect();
                let bits: Vec<u32> = density.iter().map(|d| d.to_bits()).collect();
                runs.push((lists, bits));
            }
            for (run, scan) in runs.iter().zip(Simd::supported()).skip(1) {
                prop_assert!(run == &runs[0], "the {:?} scan differs from the scalar one", scan);
            }
        }
    }

    #[test]
    fn density_of_a_lattice_interior_is_near_rest_density() {
        let s = 0.0272f32;
        let rho0 = 998.29f32;
        let mass = rho0 * s * s * s;
        let h = 0.0457;
        let mut raw = Vec::new();
        for x in 0..12 {
            for y in 0..12 {
                for z in 0..12 {
                    raw.push((x as f32 * s, y as f32 * s, z as f32 * s));
                }
            }
        }
        let mut grid = Grid::new(Vec3::ZERO, Vec3::splat(12.0 * s), h);
        let pos = sorted_positions(&raw, &mut grid);
        let mut lists = NeighbourLists::default();
        let mut density = vec![0.0; pos.len()];
        density_pass(
            &grid,
            &pos,
            &Kernels::new(h),
            mass,
            &mut lists,
            &mut density,
            &StopCheck::never(),
        );
        let centre = Vec3::splat(5.5 * s);
        let i = (0..pos.len())
            .min_by(|&a, &b| pos[a].distance(centre).total_cmp(&pos[b].distance(centre)))
            .unwrap();
        // A poly6 sum over a coarse lattice (≈20 neighbours) is not exactly ρ0; within 15%.
        assert!((density[i] / rho0 - 1.0).abs() < 0.15, "ρ = {}", density[i]);
    }
}
