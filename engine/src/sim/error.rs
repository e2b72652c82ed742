//! Errors the simulation stops with, with what was seen as data.

use crate::scene::SolverMethod;

/// Why a simulation cannot go on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The state blew up or left the physical regime (see [`Instability`] for each cause
    /// and its bound). The particles are left as they were when it was seen.
    #[error("unstable at frame {frame}, t = {time:.5} s: {reason}; {}", reason.remedy(*solver))]
    Unstable {
        /// Frame being computed when it happened.
        frame: u64,
        /// Simulated time of the last good substep, seconds.
        time: f64,
        /// What was seen.
        reason: Instability,
        /// The scene's solver, whose knobs the message names.
        solver: SolverMethod,
    },
}

/// What a substep or frame saw that made it stop.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Instability {
    /// A particle's acceleration or velocity is NaN or infinite.
    #[error("particle {particle} got a non-finite {quantity}")]
    NonFinite {
        /// The particle's stable id.
        particle: u32,
        /// What went non-finite: `acceleration` or `velocity`.
        quantity: &'static str,
    },
    /// The fastest kicked particle is past the blow-up bound.
    #[error("speed {speed:.3e} m/s exceeds the blow-up bound {bound:.1} m/s")]
    BlowUp {
        /// The fastest kicked speed, m/s.
        speed: f32,
        /// The bound, m/s.
        bound: f32,
    },
    /// The frame hit `solver.max_substeps` and its substeps are longer than the stability
    /// limit by more than `factor` (1 / `solver.cfl`: past Courant number 1).
    #[error(
        "the substep cap forced {dt:.3e} s substeps, {:.1}x the stability limit \
         {limit:.3e} s (more than the {factor:.1}x that reaches Courant number 1)",
        dt / limit
    )]
    SubstepCap {
        /// Substep length the cap forced, seconds.
        dt: f32,
        /// The stability limit (CFL, viscous and force limits), seconds.
        limit: f32,
        /// Largest dt / limit allowed, dimensionless.
        factor: f32,
    },
    /// The mean compression is past what the scene's pressures can cause.
    #[error("mean compression {mean:.2}% exceeds the bound {:.2}%", 100.0 * bound, mean = 100.0 * mean)]
    Compression {
        /// Mean compression max(0, ρ/ρ0 − 1), dimensionless.
        mean: f32,
        /// The bound, dimensionless.
        bound: f32,
    },
    /// Kinetic + potential + internal energy rose with no emitter or moving obstacle
    /// doing work.
    #[error(
        "energy rose to {energy:.4e} J from {reference:.4e} J, more than the {tolerance:.2e} J \
         the discretisation can account for, with no emitter or moving obstacle doing work"
    )]
    EnergyRise {
        /// Kinetic + potential + internal energy at the end of the frame, joules.
        energy: f64,
        /// The lowest energy since outside work last acted, joules.
        reference: f64,
        /// The rise allowed, joules.
        tolerance: f64,
    },
}

impl Instability {
    /// The scene knobs that address this cause with `solver`, as a sentence fragment.
    pub fn remedy(&self, solver: SolverMethod) -> &'static str {
        match (solver, self) {
            (SolverMethod::Muller2003, Self::NonFinite { .. } | Self::BlowUp { .. }) => {
                "try a smaller solver.cfl, a larger solver.max_substeps or a lower fluid.stiffness"
            }
            (SolverMethod::Muller2003, Self::SubstepCap { .. }) => {
                "try a larger solver.max_substeps, a lower fluid.stiffness, a lower \
                 fluid.viscosity or a coarser fluid.particle_spacing"
            }
            (SolverMethod::Muller2003, Self::Compression { .. }) => {
                "try a higher fluid.stiffness, a higher fluid.viscosity or \
                 fluid.artificial_viscosity, or a smaller solver.cfl"
            }
            (SolverMethod::Muller2003, Self::EnergyRise { .. }) => {
                "try fluid.artificial_viscosity (0.1, the default, or more), a higher \
                 fluid.viscosity, a fluid.stiffness of at least 20 g H (compression under 5 %, \
                 H the water's depth) with a larger solver.max_substeps, or a coarser \
                 fluid.particle_spacing"
            }
            // `dfsph` has no stiffness or artificial viscosity: its knobs are the step, the
            // solve's bounds and the kernel's reach (its cubic spline wants twice the
            // spacing; with fewer neighbours walls and corners go unstable).
            (SolverMethod::Dfsph, Self::NonFinite { .. } | Self::BlowUp { .. }) => {
                "try a smaller solver.cfl, a larger solver.max_substeps or a kernel radius \
                 of twice the spacing (fluid.kernel_ratio 2)"
            }
            (SolverMethod::Dfsph, Self::SubstepCap { .. }) => {
                "try a larger solver.max_substeps, a lower fluid.viscosity or a coarser \
                 fluid.particle_spacing"
            }
            (SolverMethod::Dfsph, Self::Compression { .. }) => {
                "try a lower solver.tolerance or solver.max_compression, a larger \
                 solver.max_iterations or a smaller solver.cfl"
            }
            (SolverMethod::Dfsph, Self::EnergyRise { .. }) => {
                "try a lower solver.max_compression or solver.tolerance, a smaller \
                 solver.cfl, a kernel radius of twice the spacing (fluid.kernel_ratio 2) or \
                 a higher fluid.viscosity"
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_solver_is_told_only_its_own_knobs() {
        let reasons = [
            Instability::NonFinite {
                particle: 0,
                quantity: "velocity",
            },
            Instability::BlowUp {
                speed: 1e3,
                bound: 10.0,
            },
            Instability::SubstepCap {
                dt: 0.01,
                limit: 0.001,
                factor: 2.5,
            },
            Instability::Compression {
                mean: 0.2,
                bound: 0.1,
            },
            Instability::EnergyRise {
                energy: 2.0,
                reference: 1.0,
                tolerance: 0.1,
            },
        ];
        for r in &reasons {
            let dfsph = r.remedy(SolverMethod::Dfsph);
            for unused in ["stiffness", "artificial_viscosity"] {
                assert!(!dfsph.contains(unused), "{r}: {dfsph}");
            }
            assert!(
                r.remedy(SolverMethod::Muller2003)
                    .contains("fluid.stiffness"),
                "{r}"
            );
        }
    }
}
