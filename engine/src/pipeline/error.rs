//! Why a frame could not be made: the error of the stage that failed, unchanged.

use crate::export::GlbError;
use crate::render::RenderError;
use crate::sim::SimError;
use crate::surface::SurfaceError;

/// The stage that failed and its error. Each variant shows its stage's message as it is,
/// so a caller that matched on a stage's error can match on the variant instead.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// Stepping the simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Surface extraction refused its parameters or the particles.
    #[error(transparent)]
    Surface(#[from] SurfaceError),
    /// The mesh could not be encoded as binary glTF.
    #[error(transparent)]
    Glb(#[from] GlbError),
    /// The renderer refused its inputs, or PNG encoding failed.
    #[error(transparent)]
    Render(#[from] RenderError),
}
