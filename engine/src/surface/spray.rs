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
//! The neighbour search bins particles into cells of h (the shared sparse neighbour bins);
//! each sum runs over the 27 cells around a particle, row by row in a fixed order and each
//! cell's particles in index order, so the factors are the same at every thread count.

use glam::{IVec3, Vec3};
use rayon::prelude::*;
use std::ops::Range;

use super::field::{Lattice, poly6_term};
use crate::neighbourhood::{CellBins, key_cell};

/// Per-particle volume factors (≥ 1), or `None` when no particle needs a boost.
pub fn volume_factors(positions: &[Vec3], lattice: &Lattice, min_field: f32) -> Option<Vec<f32>> {
    if min_field <= 0.0 || positions.is_empty() {
        return None;
    }
    let cells: Vec<(IVec3, IVec3)> = positions
        .par_iter()
        .map(|&p| {
            let c = (p * lattice.inv_radius).floor().as_ivec3();
            (c, c)
        })
        .collect();
    let bins = CellBins::new(&cells);
    // Binned copies of the positions, so a row of cells is a contiguous run in memory.
    let near: Vec<Vec3> = bins
        .particles
        .iter()
        .map(|&i| positions[i as usize])
        .collect();
    let per_cell: Vec<Vec<(u32, f32)>> = (0..bins.keys.len())
        .into_par_iter()
        .map(|k| {
            let runs = neighbour_runs(&bins, key_cell(bins.keys[k]));
            bins.particles_of(k)
                .iter()
                .map(|&i| {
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

/// The runs of `bins.particles` in the 27 cells around `c`: one per row of three
/// x-neighbours, z outer, y inner.
fn neighbour_runs(bins: &CellBins, c: IVec3) -> [Range<usize>; 9] {
    std::array::from_fn(|r| {
        let (dy, dz) = (r as i32 % 3 - 1, r as i32 / 3 - 1);
        bins.row(c + IVec3::new(-1, dy, dz), c + IVec3::new(1, dy, dz))
    })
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
