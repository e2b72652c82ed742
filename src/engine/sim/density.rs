//! The density pass: poly6 density of every particle, building the neighbour lists that
//! the force pass then reuses.

use super::grid::Grid;
use super::kernels::Kernels;
use super::neighbours::{CHUNK, NeighbourLists, for_each_candidate};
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
    let h2 = kernels.h2;
    let self_term = h2 * h2 * h2;
    let scale = mass * kernels.poly6_coef;
    lists.resize_for(positions.len());
    density
        .par_chunks_mut(CHUNK)
        .zip(lists.chunks.par_iter_mut())
        .enumerate()
        .for_each(|(c, (dens, list))| {
            list.begin(dens.len());
            for (k, rho) in dens.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                // Σ (h² − r²)³; the constant factor is applied once at the end. A
                // branch-free variant (write every candidate, advance on hits) was measured
                // 1.2–1.45× slower here: the hit branch predicts better than it seems.
                let mut sum = 0.0f32;
                list.reserve_particle();
                for_each_candidate(grid, positions, i, h2, |j, _, r2| {
                    list.indices.push(j as u32);
                    let q = h2 - r2;
                    sum += q * q * q;
                });
                list.end_particle();
                *rho = scale * (sum + self_term);
            }
        });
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
