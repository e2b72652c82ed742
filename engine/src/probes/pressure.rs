//! The pressure probe (a pressure sensor on a wall or an obstacle face).
//!
//! Adami, Hu & Adams 2012's wall pressure, taken off the face: with y = x + h n the point
//! one kernel radius into the fluid, the Shepard average of the pressures of the particles
//! within h of y, each carried to the sensor x hydrostatically,
//! p(x) = (Σ_j p_j W(y − x_j) + Σ_j ρ_j g·(x − x_j) W(y − x_j)) / Σ_j W(y − x_j).
//! The carry gives the weight of the water between the particles and the sensor, which a
//! plain average would miss; the offset keeps the layer touching the wall, whose pressure
//! the boundary models overstate, out of the average. No particle in reach: 0 Pa.

use super::FluidView;
use crate::neighbourhood::Grid;
use glam::Vec3;

/// The pressure at `x` on a face with unit normal `n` (into the fluid), Pa, over the
/// particles the grid finds near the sampling point.
pub(crate) fn pressure(view: &FluidView, grid: &Grid, x: Vec3, n: Vec3) -> f32 {
    let y = x + n * view.kernel.h;
    let mut ranges = Vec::with_capacity(9);
    grid.for_each_neighbour_row(y, view.kernel.h, |r| ranges.push(r));
    ranges.sort_by_key(|r| r.start);
    shepard(view, x, y, ranges.into_iter().flatten())
}

/// The reference: every particle in the sums.
#[cfg(test)]
pub(crate) fn pressure_naive(view: &FluidView, x: Vec3, n: Vec3) -> f32 {
    shepard(view, x, x + n * view.kernel.h, 0..view.positions.len())
}

fn shepard(view: &FluidView, x: Vec3, y: Vec3, particles: impl Iterator<Item = usize>) -> f32 {
    let (mut wsum, mut psum) = (0.0f64, 0.0f64);
    for j in particles {
        let d = x - view.positions[j];
        let w = view.kernel.w((y - view.positions[j]).length());
        if w > 0.0 {
            let p = (view.pressure)(j) + view.density[j] * view.gravity.dot(d);
            wsum += w as f64;
            psum += (p * w) as f64;
        }
    }
    if wsum > 0.0 {
        (psum / wsum) as f32
    } else {
        0.0
    }
}
