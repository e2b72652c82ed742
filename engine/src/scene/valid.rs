//! What validation hands on: the configured [`Limits`] a scene is checked against, the
//! resolved [`FluidParams`] and the [`ValidScene`] itself. The lattice and the validator
//! both read these; neither owns them.

use super::schema::Scene;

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
