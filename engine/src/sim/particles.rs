//! Particle storage: one array per attribute (structure of arrays).

use glam::Vec3;

/// The particles of a simulation, one array per attribute, all the same length.
///
/// The order changes every step (particles are sorted by grid cell for cache locality);
/// `id` is the stable identity of a particle across steps and frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// Positions, metres, engine frame (z up).
    pub position: Vec<Vec3>,
    /// Velocities, m/s.
    pub velocity: Vec<Vec3>,
    /// SPH density at the last density pass, kg/m³.
    pub density: Vec<f32>,
    /// Stable particle ids: creation order, never reused.
    pub id: Vec<u32>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}
