//! Errors the simulation stops with.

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
        reason: String,
    },
}
