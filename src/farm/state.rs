//! Simulation state in the store (placeholder until the engine's checkpoint lands: the
//! scene and the frame; loading re-simulates).

use toonwater_engine::scene::{Limits, Scene};
use toonwater_engine::sim::Simulation;

/// The checkpoint of `sim` (between frames).
pub fn save(sim: &Simulation) -> Result<Vec<u8>, String> {
    serde_json::to_vec(&(sim.scene(), sim.frame())).map_err(|e| e.to_string())
}

/// The simulation a checkpoint holds.
pub fn load(bytes: &[u8], limits: &Limits) -> Result<Simulation, String> {
    let (scene, frame): (Scene, u64) = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
    let mut sim = Simulation::from_scene(&scene, limits).map_err(|e| e.to_string())?;
    while sim.frame() < frame {
        sim.step_frame().map_err(|e| e.to_string())?;
    }
    Ok(sim)
}
