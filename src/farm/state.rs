//! Simulation state in the store: what a segment writes after a frame and what the next
//! segment and that frame's render read back, in the engine's checkpoint format
//! (docs/checkpoint.md): versioned, checksummed, the scene inside.

use toonwater_engine::scene::Limits;
use toonwater_engine::sim::Simulation;

/// The checkpoint of `sim` (between frames).
pub fn save(sim: &Simulation) -> Result<Vec<u8>, String> {
    sim.checkpoint().map_err(|e| e.to_string())
}

/// The simulation a checkpoint holds.
pub fn load(bytes: &[u8], limits: &Limits) -> Result<Simulation, String> {
    Simulation::from_checkpoint(bytes, limits).map_err(|e| format!("checkpoint: {e}"))
}
