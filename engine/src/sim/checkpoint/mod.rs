//! Checkpoints: the whole simulation state between two frames as one self-contained,
//! versioned byte string, from which [`Simulation::from_checkpoint`] goes on bit for bit
//! as the original would have (every later frame's particles, `.glb` and PNG the same
//! bytes).
//!
//! The layout, what is stored and what is rebuilt, and the versioning policy are in
//! docs/checkpoint.md. Files: `format` the byte layout (sections, digest, bounded reads),
//! `write` and `read` the two directions, `error` what can go wrong.

mod error;
mod format;
mod read;
#[cfg(test)]
mod tests;
mod write;

pub use error::CheckpointError;

use super::Simulation;
use crate::scene::Limits;

/// Format version written into every checkpoint. A build reads only its own version:
/// anything else is [`CheckpointError::UnsupportedVersion`] (docs/checkpoint.md,
/// "Versioning").
///
/// 2: `muller2003` keeps its neighbour lists across substeps, so its grid has cells
/// h + s wide and a run goes on in another particle order than version 1's.
pub const CHECKPOINT_VERSION: u32 = 2;

impl Simulation {
    /// A self-contained snapshot between frames (the scene JSON is inside it): the
    /// particles in their current order, the solver's warm start, the emitters' counts,
    /// the clocks, the guard's energy reference and the last health. Its size is about
    /// 32 bytes per particle (40 with `dfsph`) plus the scene; docs/checkpoint.md has
    /// measurements.
    ///
    /// Errors: [`CheckpointError::MidFrame`] while a frame is partially stepped (see
    /// [`Simulation::mid_frame`]), [`CheckpointError::Stopped`] once the simulation has
    /// failed, and [`CheckpointError::SceneNotExact`] should the scene not survive JSON
    /// exactly (a bug).
    ///
    /// ```
    /// use toonwater_engine::scene::{Limits, preset};
    /// use toonwater_engine::sim::Simulation;
    ///
    /// let limits = Limits::default();
    /// let mut sim = Simulation::from_scene(&preset("dam_break").expect("a preset"), &limits)?;
    /// sim.step_frame()?;
    /// let bytes = sim.checkpoint()?;
    /// let mut resumed = Simulation::from_checkpoint(&bytes, &limits)?;
    /// assert_eq!(resumed.step_frame()?, sim.step_frame()?);
    /// assert_eq!(resumed.particles(), sim.particles());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn checkpoint(&self) -> Result<Vec<u8>, CheckpointError> {
        write::encode(self)
    }

    /// Rebuilds the simulation a checkpoint was taken of; `limits` as for
    /// [`Simulation::from_scene`] (the scene inside is validated against them). Stepping
    /// it gives the same bytes as stepping the original, at any thread count. Wall-clock
    /// phase times start again from zero, and the neighbour lists are empty until the
    /// first substep rebuilds them.
    ///
    /// Any input that is not an intact checkpoint of this version is an error, never a
    /// panic, and no allocation is larger than the input or the scene's validated limits
    /// allow.
    pub fn from_checkpoint(bytes: &[u8], limits: &Limits) -> Result<Simulation, CheckpointError> {
        read::decode(bytes, limits)
    }
}
