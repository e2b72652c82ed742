//! What validation hands on: the configured [`Limits`] a scene is checked against, the
//! resolved [`FluidParams`] and the [`ValidScene`] itself. The lattice and the validator
//! both read these; neither owns them.

use super::schema::{FillLattice, Scene};
use glam::Vec3;

/// Configured maxima a scene is checked against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Most particles a scene may ever hold (initial plus everything its emitters add).
    pub max_particles: usize,
    /// Most neighbour-grid cells (domain volume / h³); each costs 4 bytes.
    pub max_grid_cells: usize,
}

impl Limits {
    /// The defaults: 2,000,000 particles and 16,000,000 neighbour-grid cells (64 MB of
    /// cell heads).
    pub const DEFAULT: Limits = Limits {
        max_particles: 2_000_000,
        max_grid_cells: 16_000_000,
    };
}

impl Default for Limits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Resolved fluid parameters, all SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidParams {
    /// Rest density ρ0, kg/m³.
    pub rest_density: f32,
    /// Particle mass, kg.
    pub mass: f32,
    /// Lattice spacing (ρ0 · s³ = mass), metres.
    pub spacing: f32,
    /// Support radius h, metres.
    pub kernel_radius: f32,
    /// Dynamic viscosity μ, Pa·s.
    pub viscosity: f32,
    /// Stiffness k, m²/s².
    pub stiffness: f32,
    /// Surface tension σ, N/m, when the scene asks for it.
    pub surface_tension: Option<f32>,
    /// Pressure is clamped at zero.
    pub clamp_pressure: bool,
    /// `muller2003`: Monaghan's artificial viscosity α, dimensionless (0: off).
    pub artificial_viscosity: f32,
    /// `muller2003`: δ-SPH density diffusion δ, dimensionless (0: off).
    pub density_diffusion: f32,
    /// The lattice the shapes were filled on; the solvers calibrate their SPH mass on it.
    pub lattice: FillGrid,
}

/// The fill lattice resolved for a scene: the points dmin + (k + ½) ∘ pitch of the
/// integer grid k, all of them (`cubic`) or those with k_x + k_y + k_z even (`fcc`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FillGrid {
    /// Which lattice.
    pub kind: FillLattice,
    /// Grid step per axis, metres: s on each for `cubic`.
    pub pitch: [f32; 3],
}

impl FillGrid {
    /// The simple cubic lattice of spacing `s`, metres.
    pub fn cubic(s: f32) -> Self {
        Self {
            kind: FillLattice::Cubic,
            pitch: [s; 3],
        }
    }

    /// The face-centred cubic lattice of number density 1/s³ (`s` metres) for a domain
    /// `extent` metres wide per axis: pitch s / 2^(1/3) fitted to a whole number of steps
    /// in x and y (so a mirror wall half a step beyond the last point continues the
    /// lattice there) and in z set to keep 2 p_x p_y p_z = s³.
    pub fn fcc(s: f32, extent: [f32; 3]) -> Self {
        let c = s as f64 / 2f64.cbrt();
        let fit = |l: f32| {
            let n = (l as f64 / c).round().max(1.0);
            l as f64 / n
        };
        let (px, py) = (fit(extent[0]), fit(extent[1]));
        let pz = (s as f64).powi(3) / (2.0 * px * py);
        Self {
            kind: FillLattice::Fcc,
            pitch: [px as f32, py as f32, pz as f32],
        }
    }

    /// Whether grid point `k` is a lattice point.
    #[inline]
    pub fn holds(&self, k: [i64; 3]) -> bool {
        self.kind == FillLattice::Cubic || (k[0] + k[1] + k[2]).rem_euclid(2) == 0
    }

    /// The offsets (metres) from a lattice point to every lattice point within `r` of it,
    /// itself included: the same from every point, since both lattices are Bravais ones.
    pub fn offsets_within(&self, r: f32) -> Vec<Vec3> {
        let n = [0, 1, 2].map(|a| (r / self.pitch[a]).ceil() as i64);
        let mut out = Vec::new();
        for z in -n[2]..=n[2] {
            for y in -n[1]..=n[1] {
                for x in -n[0]..=n[0] {
                    let d = Vec3::new(
                        x as f32 * self.pitch[0],
                        y as f32 * self.pitch[1],
                        z as f32 * self.pitch[2],
                    );
                    if self.holds([x, y, z]) && d.length() <= r {
                        out.push(d);
                    }
                }
            }
        }
        out
    }

    /// Volume per lattice point, m³ (s³ for either lattice, up to rounding).
    pub fn cell_volume(&self) -> f64 {
        let v: f64 = self.pitch.iter().map(|&p| p as f64).product();
        match self.kind {
            FillLattice::Cubic => v,
            FillLattice::Fcc => 2.0 * v,
        }
    }
}

impl FluidParams {
    /// Neighbours within h (self included) a particle on the initial lattice expects:
    /// (4/3) π (h/s)³.
    pub fn expected_neighbours(&self) -> f32 {
        let ratio = self.kernel_radius / self.spacing;
        4.0 / 3.0 * std::f32::consts::PI * ratio * ratio * ratio
    }
}

/// A scene that passed validation, with its resolved parameters and particle counts.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidScene {
    /// The scene as given.
    pub scene: Scene,
    /// Resolved fluid parameters.
    pub fluid: FluidParams,
    /// Particles created at t = 0.
    pub initial_particles: usize,
    /// Most particles the scene can ever hold (initial plus emitters' totals).
    pub max_particles: usize,
}
