//! The frame-level blow-up checks: what a substep's non-finite and speed checks do not see
//! until long after the state has stopped being physical. Each bound is derived from the
//! scene (docs/scenes.md, "Blow-up detection"):
//! - a frame that hit `solver.max_substeps` may not take substeps longer than 1/λ times
//!   the stability limit (λ = `solver.cfl`): past that the step is past Courant number 1,
//!   where explicit integration diverges, rather than inside the safety margin λ;
//! - `muller2003`: the mean compression may not exceed what the state equation gives for
//!   the largest pressure the scene can hold, ρ0 (5 g H + ½ v_s²) with H the
//!   domain's height along gravity (hydrostatic head plus the stagnation pressure of a
//!   flow at 2√(2 g H)) and v_s the fastest initial, jet or (doubled) obstacle speed,
//!   divided by k, plus the f32 round-off of the calibrated rest lattice's ρ0. `dfsph` holds it to `solver.tolerance`: the
//!   bound is 100 × that, a failed solve rather than a lagging one. Emitted particles add
//!   their count over the initial count (what forcing them into the initial volume can
//!   compress);
//! - kinetic + potential + internal energy may not rise above its lowest value since
//!   outside work last acted by more than N m |g| s (every particle falling one lattice
//!   spacing, what the lattice's settling into its rest density can release) plus λ times
//!   the kinetic and internal energy at that lowest point (symplectic Euler's energy error
//!   is of order ω dt ≤ λ of the energy in motion) plus N m k ε (f32 round-off, what
//!   a weightless fluid at rest has left). Frames in which an emitter emits or an
//!   obstacle moves reset the reference.
//!
//! Surface tension turns the compression and energy checks off: Müller's colour-field
//! force derives from no energy tracked here and is no pressure, so it compresses a drop
//! past any Laplace pressure 2σ/R (docs/scenes.md).

use super::error::Instability;
use super::report::Health;
use crate::scene::{SolverMethod, ValidScene};
use glam::Vec3;

/// Factor over `solver.tolerance` of the `dfsph` compression bound, dimensionless.
const DFSPH_TOLERANCE_FACTOR: f32 = 100.0;

/// The frame-level checks' bounds and the energy reference.
#[derive(Clone, Debug)]
pub(crate) struct Guard {
    /// Largest substep over stability limit a capped frame may take, dimensionless.
    pub(crate) cap_factor: f32,
    /// Compression bound before the emitted particles' share, dimensionless.
    compression_base: f32,
    /// Particles at t = 0.
    initial_particles: usize,
    /// m |g| s, joules: one particle falling one lattice spacing.
    settle_energy: f64,
    /// m k ε with ε the f32 epsilon, joules: one particle's share of the energy's
    /// round-off, the whole tolerance of a weightless fluid at rest.
    round_off_energy: f64,
    /// λ = `solver.cfl`, dimensionless.
    cfl: f64,
    /// False with surface tension, whose force neither the energy nor the compression
    /// bound accounts for.
    checks_on: bool,
    /// Lowest energy since outside work last acted and the rise allowed over it, joules.
    reference: Option<(f64, f64)>,
}

impl Guard {
    /// The bounds for `valid`, with `initial_speed` (m/s) the fastest initial particle.
    pub(crate) fn new(valid: &ValidScene, initial_speed: f32) -> Self {
        let scene = &valid.scene;
        let f = &valid.fluid;
        let gravity = Vec3::from_array(scene.gravity);
        let extent = Vec3::from_array(scene.domain.max) - Vec3::from_array(scene.domain.min);
        // g H: gravity's work per unit mass across the domain.
        let gh = gravity.abs().dot(extent);
        let jet = scene.emitters.iter().map(|e| e.speed).fold(0.0, f32::max);
        let obstacle = scene
            .obstacles
            .iter()
            .filter_map(|o| o.motion().map(|m| 2.0 * m.top_speed()))
            .fold(0.0, f32::max);
        let vs = initial_speed.max(jet).max(obstacle);
        let compression_base = match scene.solver.method {
            SolverMethod::Muller2003 => {
                LATTICE_COMPRESSION + (5.0 * gh + 0.5 * vs * vs) / f.stiffness
            }
            SolverMethod::Dfsph => DFSPH_TOLERANCE_FACTOR * scene.solver.tolerance,
        };
        Self {
            cap_factor: 1.0 / scene.solver.cfl,
            compression_base,
            initial_particles: valid.initial_particles,
            settle_energy: (f.mass * gravity.length() * f.spacing) as f64,
            round_off_energy: (f.mass * f.stiffness) as f64 * f32::EPSILON as f64,
            cfl: scene.solver.cfl as f64,
            checks_on: f.surface_tension.is_none(),
            reference: None,
        }
    }

    /// The energy reference: the lowest energy since outside work last acted and the rise
    /// allowed over it, joules; `None` before the first frame.
    pub(crate) fn reference(&self) -> Option<(f64, f64)> {
        self.reference
    }

    /// Restores the energy reference [`Guard::reference`] gave (a checkpoint's).
    pub(crate) fn set_reference(&mut self, reference: Option<(f64, f64)>) {
        self.reference = reference;
    }

    /// The mean compression bound with `particles` alive, dimensionless.
    pub(crate) fn compression_bound(&self, particles: usize) -> f32 {
        let emitted = particles.saturating_sub(self.initial_particles) as f32;
        self.compression_base + emitted / self.initial_particles.max(1) as f32
    }

    /// Checks the health after a frame; `worked` is true when an emitter or a moving
    /// obstacle did work during it.
    pub(crate) fn check(&mut self, h: &Health, worked: bool) -> Result<(), Instability> {
        if !self.checks_on {
            return Ok(());
        }
        let bound = self.compression_bound(h.particles);
        if h.mean_density_deviation > bound {
            return Err(Instability::Compression {
                mean: h.mean_density_deviation,
                bound,
            });
        }
        let energy = h.total_energy();
        match self.reference {
            Some((reference, tolerance)) if !worked => {
                if energy > reference + tolerance {
                    return Err(Instability::EnergyRise {
                        energy,
                        reference,
                        tolerance,
                    });
                }
                if energy < reference {
                    self.reference = Some((energy, tolerance_now(self, h)));
                }
            }
            // The first frame's density pass is the first to read the lattice: its
            // energy, not the creation's rest densities, is the first reference.
            _ => self.reference = Some((energy, tolerance_now(self, h))),
        }
        Ok(())
    }
}

/// The rise allowed over the state `h`, joules.
fn tolerance_now(g: &Guard, h: &Health) -> f64 {
    h.particles as f64 * (g.settle_energy + g.round_off_energy)
        + g.cfl * (h.kinetic_energy + h.internal_energy)
}

/// The compression a resting lattice reads, dimensionless: `muller2003` sums with the
/// lattice-calibrated mass, so only the f32 round-off of its poly6 sums is left.
const LATTICE_COMPRESSION: f32 = 1e-5;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Limits, preset, validate};

    fn dam_break_guard() -> (Guard, ValidScene) {
        let valid = validate(&preset("dam_break").unwrap(), &Limits::default()).unwrap();
        (Guard::new(&valid, 0.0), valid)
    }

    fn health(particles: usize, compression: f32, kinetic: f64, potential: f64) -> Health {
        Health {
            particles,
            mean_density_deviation: compression,
            kinetic_energy: kinetic,
            potential_energy: potential,
            ..Default::default()
        }
    }

    #[test]
    fn the_compression_bound_is_the_head_and_stagnation_pressure_over_k() {
        let (g, v) = dam_break_guard();
        // The dam_break preset: k = 200 m²/s², a 0.4 m tall domain, nothing moving.
        let expected = LATTICE_COMPRESSION + 5.0 * 9.8 * 0.4 / 200.0;
        let n = v.initial_particles;
        assert!((g.compression_bound(n) - expected).abs() < 1e-6);
        // Emitted particles widen it by their share of the initial count.
        assert!((g.compression_bound(2 * n) - expected - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_compression_past_the_bound_is_unstable() {
        let (mut g, v) = dam_break_guard();
        let n = v.initial_particles;
        let bound = g.compression_bound(n);
        assert!(g.check(&health(n, 0.99 * bound, 0.0, 1.0), false).is_ok());
        assert!(matches!(
            g.check(&health(n, 1.01 * bound, 0.0, 1.0), false),
            Err(Instability::Compression { .. })
        ));
    }

    #[test]
    fn energy_may_fall_but_not_rise_past_the_tolerance_unless_outside_work_acted() {
        let (mut g, v) = dam_break_guard();
        let n = v.initial_particles;
        let settle = n as f64 * (v.fluid.mass * 9.8 * v.fluid.spacing) as f64;
        g.check(&health(n, 0.0, 0.0, 10.0), false).unwrap();
        // Falling lowers the reference; a rise back within N m g s is allowed.
        g.check(&health(n, 0.0, 0.0, 9.0), false).unwrap();
        g.check(&health(n, 0.0, 0.0, 9.0 + 0.99 * settle), false)
            .unwrap();
        let rise = health(n, 0.0, 0.0, 9.0 + 1.01 * settle);
        assert!(matches!(
            g.check(&rise, false),
            Err(Instability::EnergyRise { reference, .. }) if reference == 9.0
        ));
        // An emitter or a moving obstacle doing work resets the reference instead.
        g.check(&rise, true).unwrap();
        g.check(&health(n, 0.0, 0.0, 9.0 + 1.5 * settle), false)
            .unwrap();
    }
}
