//! What a frame reports: substeps used and the simulation's health.

use serde::Serialize;

/// Health of the particle state after a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Health {
    /// Particles alive.
    pub particles: usize,
    /// Largest particle speed, m/s.
    pub max_speed: f32,
    /// Mean compression max(0, ρ/ρ0 − 1) over all particles, dimensionless. Surface
    /// particles lack neighbours and read below ρ0; they count as 0, not as negative.
    pub mean_density_deviation: f32,
    /// Largest compression ρ/ρ0 − 1, dimensionless.
    pub max_density_deviation: f32,
    /// Mean neighbours per particle within h (self excluded).
    pub mean_neighbours: f32,
    /// Particles outside the walls or inside an obstacle; always 0 unless there is a bug.
    pub escaped: usize,
    /// Kinetic energy Σ ½ m v², joules.
    pub kinetic_energy: f64,
    /// Gravitational potential energy Σ m (−g)·(x − domain.min), joules.
    pub potential_energy: f64,
    /// `muller2003`: elastic energy of the state equation p = k (ρ − ρ0), the work
    /// Σ m ∫ p/ρ² dρ = Σ m k (ln(ρ/ρ0) + ρ0/ρ − 1) over the particles whose pressure acts
    /// (ρ > ρ0 only when clamped), joules; 0 for `dfsph`, which is incompressible.
    pub internal_energy: f64,
}

impl Health {
    /// Kinetic plus potential plus internal energy, joules: with gravity the only outside
    /// force it can only fall (viscosity, collisions and artificial viscosity dissipate).
    pub fn total_energy(&self) -> f64 {
        self.kinetic_energy + self.potential_energy + self.internal_energy
    }
}

/// The outcome of one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FrameReport {
    /// Frame number after this frame (the first frame stepped is 1).
    pub frame: u64,
    /// Simulated time at the end of the frame, seconds.
    pub time: f64,
    /// Substeps the frame took.
    pub substeps: u32,
    /// True when `max_substeps` bound the frame: it ran with steps above the CFL limit.
    pub capped: bool,
    /// Smallest substep of the frame, seconds.
    pub min_dt: f32,
    /// Particles the emitters added during the frame.
    pub emitted: u32,
    /// `dfsph`: particles the emitters had due during the frame but did not place, because
    /// the fluid already there reads rest density at their site (an emitter firing into a
    /// full tank); they are dropped, not delayed. Always 0 for `muller2003`.
    pub blocked: u32,
    /// Health at the end of the frame.
    pub health: Health,
    /// `dfsph`: constant-density iterations summed over the frame's substeps.
    pub density_iterations: u32,
    /// `dfsph`: divergence-free iterations summed over the frame's substeps.
    pub divergence_iterations: u32,
    /// `dfsph`: mean predicted compression left by the last substep's density solve,
    /// dimensionless (0 for `muller2003`).
    pub solver_density_error: f32,
}
