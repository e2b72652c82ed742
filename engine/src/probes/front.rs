//! The front probe: the leading edge of the fluid along a direction, as the dam-break
//! validation measures it: the largest `direction · x` over particles with at least a
//! quarter of a resting particle's neighbours (within h), plus half a spacing, since a
//! particle stands for the cube of fluid around it; a droplet thrown ahead does not count.

use super::FluidView;
use crate::sim::neighbours::NeighbourLists;
use glam::Vec3;

/// Neighbours (self excluded) a particle needs to count for the front: a quarter of a
/// resting lattice particle's, `expected` counting itself.
pub(crate) fn min_neighbours(expected: f32) -> usize {
    (0.25 * (expected - 1.0)).round() as usize
}

/// The front along unit vector `dir`, metres, from the density pass's neighbour lists.
pub(crate) fn front(view: &FluidView, lists: &NeighbourLists, dir: Vec3) -> f32 {
    edge(view, dir, |i| lists.of(i).len())
}

/// The reference: neighbours counted over every pair.
#[cfg(test)]
pub(crate) fn front_naive(view: &FluidView, dir: Vec3) -> f32 {
    let h2 = view.kernel.h * view.kernel.h;
    let x = view.positions;
    edge(view, dir, |i| {
        (0..x.len())
            .filter(|&j| j != i && (x[i] - x[j]).length_squared() < h2)
            .count()
    })
}

fn edge(view: &FluidView, dir: Vec3, neighbours: impl Fn(usize) -> usize) -> f32 {
    let far = (0..view.positions.len())
        .filter(|&i| neighbours(i) >= view.front_neighbours)
        .map(|i| dir.dot(view.positions[i]))
        .fold(f32::NEG_INFINITY, f32::max);
    if far.is_finite() {
        far + 0.5 * view.spacing
    } else {
        f32::NAN
    }
}
