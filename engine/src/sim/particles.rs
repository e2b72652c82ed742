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
    /// The initial particles: `position` (metres) and `velocity` (m/s), of equal length,
    /// at density `density` (kg/m³), with ids in that order. Every array gets the capacity
    /// of `position`, which holds room for what the emitters will add.
    pub(crate) fn new(position: Vec<Vec3>, velocity: Vec<Vec3>, density: f32) -> Self {
        let (n, cap) = (position.len(), position.capacity());
        let mut p = Self {
            position,
            velocity,
            density: Vec::with_capacity(cap),
            id: Vec::with_capacity(cap),
        };
        p.density.resize(n, density);
        p.id.extend(0..n as u32);
        p
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}
