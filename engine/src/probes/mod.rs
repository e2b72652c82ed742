//! Probes: numbers read from the fluid while it runs, as engineers read an SPH code
//! (wave gauges, pressure sensors, a surge front), declared in the scene's `probes`.
//!
//! - `height`: free-surface height on a vertical line (a wave gauge).
//! - `pressure`: pressure on a wall or obstacle face (a pressure sensor).
//! - `front`: the leading edge of the fluid along a direction.
//! - `series`: the recorded samples ([`ProbeSeries`]), as CSV or JSON.
//!
//! The simulation samples at the start of a substep, after the density pass and the
//! solver's kick: the neighbour grid, the neighbour lists, the densities and the
//! pressures the solver used all belong to the positions of that instant. Each kind has a
//! naive sampler (every particle visited, obviously right) beside the one the simulation
//! runs, and tests that they agree. A scene without probes builds none of this.

mod front;
mod height;
mod pressure;
mod series;

pub use series::{MAX_PROBE_ROWS, ProbeSeries};

use crate::neighbourhood::Grid;
use crate::scene::{Probe, ValidScene};
use crate::sim::cubic::CubicKernel;
use crate::sim::neighbours::NeighbourLists;
use glam::Vec3;

/// The fluid as a sampler sees it at one instant (sorted particle order).
pub(crate) struct FluidView<'a> {
    /// Positions, metres.
    pub(crate) positions: &'a [Vec3],
    /// Densities of the last density pass, kg/m³.
    pub(crate) density: &'a [f32],
    /// Pressure of particle i as the solver used it, Pa.
    pub(crate) pressure: &'a dyn Fn(usize) -> f32,
    /// Gravity, m/s².
    pub(crate) gravity: Vec3,
    /// Interpolation kernel, support h = the fluid's kernel radius.
    pub(crate) kernel: CubicKernel,
    /// s³ Σ W over the resting lattice (what a full lattice reads), dimensionless.
    pub(crate) lattice_sum: f32,
    /// Particle spacing s, metres.
    pub(crate) spacing: f32,
    /// Floor (domain min z) and ceiling (domain max z), metres.
    pub(crate) floor: f32,
    /// Domain max z, metres.
    pub(crate) top: f32,
    /// Fewest neighbours a particle needs to count for a front.
    pub(crate) front_neighbours: usize,
}

impl FluidView<'_> {
    /// The kernel colour field's weight of a particle at `xj` seen from `p`, counting its
    /// mirror image in the floor, dimensionless (a full lattice sums to 1).
    #[inline]
    pub(crate) fn colour_weight(&self, p: Vec3, xj: Vec3) -> f32 {
        let below = Vec3::new(xj.x, xj.y, 2.0 * self.floor - xj.z);
        let w = self.kernel.w((p - xj).length()) + self.kernel.w((p - below).length());
        w * self.spacing.powi(3) / self.lattice_sum
    }
}

/// The scene's probes and what they recorded.
#[derive(Debug)]
pub(crate) struct Probes {
    probes: Vec<Probe>,
    /// Sample every this many substeps; `None`: at the start of every frame.
    every_substeps: Option<u32>,
    substeps: u64,
    series: ProbeSeries,
    kernel: CubicKernel,
    lattice_sum: f32,
    front_neighbours: usize,
    /// Column candidates of a height probe, reused between samples.
    scratch: Vec<u32>,
}

impl Probes {
    /// The probes of a valid scene, or `None` when it has none.
    pub(crate) fn for_scene(valid: &ValidScene) -> Option<Box<Probes>> {
        let scene = &valid.scene;
        if scene.probes.is_empty() {
            return None;
        }
        let f = &valid.fluid;
        let kernel = CubicKernel::new(f.kernel_radius);
        Some(Box::new(Probes {
            probes: scene.probes.clone(),
            every_substeps: scene.probe_every_substeps,
            substeps: 0,
            series: ProbeSeries::new(&scene.probes),
            kernel,
            lattice_sum: kernel.fill_sum(&f.lattice),
            front_neighbours: front::min_neighbours(f.expected_neighbours()),
            scratch: Vec::new(),
        }))
    }

    /// What was recorded.
    pub(crate) fn series(&self) -> &ProbeSeries {
        &self.series
    }

    /// Hands the recorded samples over, keeping the probes' columns.
    pub(crate) fn take_series(&mut self) -> ProbeSeries {
        let empty = ProbeSeries::new(&self.probes);
        std::mem::replace(&mut self.series, empty)
    }

    /// Called at every substep: samples when the schedule says so (`frame_start`: this
    /// substep starts a frame), at time `t`, seconds.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn on_substep(
        &mut self,
        frame_start: bool,
        t: f64,
        positions: &[Vec3],
        density: &[f32],
        pressure: &dyn Fn(usize) -> f32,
        gravity: Vec3,
        spacing: f32,
        (floor, top): (f32, f32),
        grid: &Grid,
        lists: &NeighbourLists,
    ) {
        let due = match self.every_substeps {
            None => frame_start,
            Some(n) => self.substeps.is_multiple_of(n as u64),
        };
        self.substeps += 1;
        if !due {
            return;
        }
        let view = FluidView {
            positions,
            density,
            pressure,
            gravity,
            kernel: self.kernel,
            lattice_sum: self.lattice_sum,
            spacing,
            floor,
            top,
            front_neighbours: self.front_neighbours,
        };
        let scratch = &mut self.scratch;
        let values: Vec<f32> = self
            .probes
            .iter()
            .map(|p| match p {
                Probe::Height { position, .. } => height::height(&view, grid, *position, scratch),
                Probe::Pressure {
                    position, normal, ..
                } => pressure::pressure(
                    &view,
                    grid,
                    Vec3::from_array(*position),
                    Vec3::from_array(*normal).normalize(),
                ),
                Probe::Front { direction, .. } => {
                    front::front(&view, lists, Vec3::from_array(*direction).normalize())
                }
            })
            .collect();
        self.series.push(t, &values);
    }
}

#[cfg(test)]
mod tests;
