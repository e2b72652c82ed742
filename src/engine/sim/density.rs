//! The density pass: poly6 density of every particle, building the neighbour lists that
//! the force pass then reuses.

use super::grid::Grid;
use super::kernels::Kernels;
use super::neighbours::{CHUNK, NeighbourLists};
use glam::Vec3;
use rayon::prelude::*;

/// Computes ρ_i = m Σ_j W_poly6(|x_i − x_j|) (self included) into `density` (kg/m³) and
/// rebuilds `lists` with every j ≠ i closer than h. `grid` must be sorted for `positions`.
pub fn density_pass(
    grid: &Grid,
    positions: &[Vec3],
    kernels: &Kernels,
    mass: f32,
    lists: &mut NeighbourLists,
    density: &mut [f32],
) {
    let h = kernels.h;
    let scale = mass * kernels.poly6_coef;
    lists.resize_for(positions.len());
    density
        .par_chunks_mut(CHUNK)
        .zip(lists.chunks.par_iter_mut())
        .enumerate()
        .for_each(|(c, (dens, list))| {
            list.begin(dens.len());
            let mut buf = vec![0u32; 1024];
            for (k, rho) in dens.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let (sum, hits) = scan(grid, positions, i, h, &mut buf);
                list.reserve_particle(hits);
                list.indices.extend_from_slice(&buf[..hits]);
                list.end_particle();
                *rho = scale * sum;
            }
        });
}

/// Writes particle i's neighbours (self excluded) to the front of `buf` and returns
/// Σ (h² − r²)³ over them and itself (the caller applies the constant factor) with the
/// neighbour count.
///
/// Branch-free over candidates: once the flow has disordered the initial lattice, which of
/// a particle's candidates lie within h is as good as random, and a branch on it
/// mispredicts about every third candidate. Every candidate index is written at the fill
/// position and the fill count advances only on a hit. Measured 1.12× faster than a branch
/// on a developed dam break (and 0.8× on the still-regular initial lattice).
#[inline]
fn scan(grid: &Grid, positions: &[Vec3], i: usize, h: f32, buf: &mut Vec<u32>) -> (f32, usize) {
    let xi = positions[i];
    let h2 = h * h;
    let mut sum = 0.0f32;
    let mut n = 0usize;
    grid.for_each_neighbour_row(xi, h, |range| {
        if buf.len() < n + range.len() {
            buf.resize((n + range.len()).next_power_of_two(), 0);
        }
        let start = range.start;
        for (k, &xj) in positions[range].iter().enumerate() {
            let r2 = (xi - xj).length_squared();
            // Self is a candidate too (r² = 0): it adds the self term h⁶ here.
            let q = (h2 - r2).max(0.0);
            sum += q * q * q;
            let j = start + k;
            // `buf` holds n + range.len() slots, so this store always lands; `get_mut`
            // keeps the bounds check off the panic path.
            if let Some(slot) = buf.get_mut(n) {
                *slot = j as u32;
            }
            n += ((r2 < h2) & (j != i)) as usize;
        }
    });
    (sum, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::sim::neighbours::naive_neighbours;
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
            density_pass(&grid, &pos, &Kernels::new(h), 1.0, &mut lists, &mut density);
            let naive = naive_neighbours(&pos, h);
            for (i, expected) in naive.iter().enumerate() {
                let mut got = lists.of(i).to_vec();
                got.sort_unstable();
                prop_assert_eq!(&got, expected, "particle {}", i);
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
        );
        let centre = Vec3::splat(5.5 * s);
        let i = (0..pos.len())
            .min_by(|&a, &b| pos[a].distance(centre).total_cmp(&pos[b].distance(centre)))
            .unwrap();
        // A poly6 sum over a coarse lattice (≈20 neighbours) is not exactly ρ0; within 15%.
        assert!((density[i] / rho0 - 1.0).abs() < 0.15, "ρ = {}", density[i]);
    }
}
