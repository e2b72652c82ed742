//! Errors the simulation stops with, with what was seen as data.

/// Why a simulation cannot go on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The state blew up: a non-finite value or a speed past the blow-up bound. The
    /// particles are left as they were after the last good substep.
    #[error(
        "unstable at frame {frame}, t = {time:.5} s: {reason}; try a smaller solver.cfl, a \
         larger solver.max_substeps or a lower fluid.stiffness"
    )]
    Unstable {
        /// Frame being computed when it happened.
        frame: u64,
        /// Simulated time of the last good substep, seconds.
        time: f64,
        /// What was seen.
        reason: Instability,
    },
}

/// What a substep saw that made it stop.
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
}
