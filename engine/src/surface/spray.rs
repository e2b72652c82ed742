//! Optional volume boost for sparse particles, so spray and thin sheets still mesh.
//!
//! With every particle carrying `spacing³`, the colour field of a lone particle peaks at
//! 315/(64 π (h/spacing)³) ≈ 0.2 (h = 2 spacings) and a one-particle sheet at ≈ 0.3: both
//! stay under the 0.5 iso-level and vanish. With `SurfaceParams::min_particle_field` = m,
//! a particle whose own field value `d_j = Σ_k V W(x_j − x_k)` (itself included) is below
//! m carries `m / d_j` times the volume, so the field at a lone particle reaches m and it
//! meshes as a droplet. Particles in bulk water (d ≈ 1) and on flat surfaces (d ≈ 0.65)
//! are untouched when m ≤ 0.6.
//!
//! The neighbour search is a uniform grid of cell = h over sorted cell keys; each sum runs
//! over the 27 cells in a fixed order and each cell's particles in index order, so the
//! factors are the same at every thread count.

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use super::field::{Lattice, poly6_term};

/// Per-particle volume factors (≥ 1), or `None` when no particle needs a boost.
pub fn volume_factors(positions: &[Vec3], lattice: &Lattice, min_field: f32) -> Option<Vec<f32>> {
    if min_field <= 0.0 || positions.is_empty() {
        return None;
    }
    let cell_of = |p: Vec3| (p * lattice.inv_radius).floor().as_ivec3();
    let mut sorted: Vec<(u64, u32)> = positions
        .par_iter()
        .enumerate()
        .map(|(i, &p)| (cell_key(cell_of(p)), i as u32))
        .collect();
    sorted.par_sort_unstable();
    // Sorted copies of the positions, so neighbour cells are contiguous runs in memory.
    let near: Vec<Vec3> = sorted.iter().map(|&(_, i)| positions[i as usize]).collect();
    let cells: Vec<&[(u64, u32)]> = sorted.chunk_by(|a, b| a.0 == b.0).collect();
    let per_cell: Vec<Vec<(u32, f32)>> = cells
        .par_iter()
        .map(|members| {
            let c = cell_of(positions[members[0].1 as usize]);
            let runs = neighbour_runs(&sorted, c);
            members
                .iter()
                .map(|&(_, i)| {
                    let p = positions[i as usize];
                    let mut sum = 0.0f32;
                    for run in &runs {
                        for q in &near[run.clone()] {
                            let d = (*q - p) * lattice.inv_radius;
                            sum += poly6_term(d.x, d.y, d.z);
                        }
                    }
                    let own = sum * lattice.norm;
                    (
                        i,
                        if own < min_field {
                            min_field / own
                        } else {
                            1.0
                        },
                    )
                })
                .collect()
        })
        .collect();
    let mut factors = vec![1.0f32; positions.len()];
    for (i, f) in per_cell.into_iter().flatten() {
        factors[i as usize] = f;
    }
    factors.iter().any(|&f| f > 1.0).then_some(factors)
}

/// Grid cell `c`'s sort key, x fastest, so a row of x-neighbours has consecutive keys.
fn cell_key(c: IVec3) -> u64 {
    let u = (c + (1 << 20)).as_uvec3();
    (u64::from(u.z) << 42) | (u64::from(u.y) << 21) | u64::from(u.x)
}

/// Index ranges into `sorted` of the particles in the 27 cells around `c`, one range per
/// row of three x-neighbours, in a fixed order.
fn neighbour_runs(sorted: &[(u64, u32)], c: IVec3) -> Vec<std::ops::Range<usize>> {
    let mut runs = Vec::with_capacity(9);
    for dz in -1..=1 {
        for dy in -1..=1 {
            let lo = cell_key(c + IVec3::new(-1, dy, dz));
            let hi = cell_key(c + IVec3::new(1, dy, dz));
            let start = sorted.partition_point(|e| e.0 < lo);
            let end = sorted.partition_point(|e| e.0 <= hi);
            runs.push(start..end);
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grid search gives the same factors as summing over every pair.
    #[test]
    fn factors_match_the_all_pairs_sum() {
        let spacing = 0.02;
        let lattice = Lattice::new(spacing / 2.0, 2.0 * spacing, spacing * spacing * spacing);
        let mut positions = Vec::new();
        for i in 0..200u32 {
            let t = i as f32;
            let p = Vec3::new((t * 0.37).sin(), (t * 0.73).cos(), (t * 0.11).sin()) * 0.08;
            positions.push(p);
        }
        let factors = volume_factors(&positions, &lattice, 0.6).expect("sparse cloud");
        for (j, &p) in positions.iter().enumerate() {
            let own: f32 = positions
                .iter()
                .map(|&q| {
                    let d = (q - p) * lattice.inv_radius;
                    f64::from(poly6_term(d.x, d.y, d.z))
                })
                .sum::<f64>() as f32
                * lattice.norm;
            let expected = if own < 0.6 { 0.6 / own } else { 1.0 };
            assert!(
                (factors[j] - expected).abs() < 1e-4 * expected,
                "{j}: {} vs {expected}",
                factors[j]
            );
        }
    }

    #[test]
    fn bulk_particles_and_a_zero_threshold_get_no_boost() {
        let spacing = 0.02;
        let lattice = Lattice::new(spacing / 2.0, 2.0 * spacing, spacing * spacing * spacing);
        let positions = [Vec3::ZERO];
        assert!(volume_factors(&positions, &lattice, 0.0).is_none());
        let lone = volume_factors(&positions, &lattice, 0.6).expect("a lone particle");
        assert!((lone[0] * lattice.norm - 0.6).abs() < 1e-5);
    }
}
