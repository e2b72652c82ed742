//! Writing a checkpoint: the simulation's state between frames, section by section.

use super::error::CheckpointError;
use super::format::{
    DENSITY, EMITTERS, GRID, HEALTH, ID, POSITION, Put, RUN, SCENE, VELOCITY, WARM, Writer,
};
use crate::scene::Scene;
use crate::sim::Simulation;

/// The checkpoint of `sim` (see [`Simulation::checkpoint`]).
pub(super) fn encode(sim: &Simulation) -> Result<Vec<u8>, CheckpointError> {
    if sim.mid_frame() {
        return Err(CheckpointError::MidFrame);
    }
    if let Some(e) = sim.failure() {
        return Err(CheckpointError::Stopped(e.clone()));
    }
    let json = scene_json(&sim.valid.scene)?;
    let p = &sim.particles;
    let warm = sim.solver.warm_start();
    let (warm_density, warm_divergence) = warm.unwrap_or((&[], &[]));
    let grid: Vec<(u32, u32)> = sim.grid.occupied().collect();
    let size = 256
        + json.len()
        + 32 * p.len()
        + 4 * (warm_density.len() + warm_divergence.len())
        + 8 * (grid.len() + sim.emitters.len());
    let mut w = Writer::new(size);
    w.section(SCENE, |b| b.extend_from_slice(json.as_bytes()));
    w.section(RUN, |b| {
        b.u64(sim.frame);
        b.f32(sim.initial_speed);
        b.f32(sim.last_max_speed);
        b.f32(sim.last_max_accel);
        let reference = sim.guard.reference();
        b.u8(reference.is_some() as u8);
        let (energy, tolerance) = reference.unwrap_or((0.0, 0.0));
        b.f64(energy);
        b.f64(tolerance);
    });
    w.section(HEALTH, |b| {
        let h = &sim.health;
        b.u64(h.particles as u64);
        b.f32(h.max_speed);
        b.f32(h.mean_density_deviation);
        b.f32(h.max_density_deviation);
        b.f32(h.mean_neighbours);
        b.u64(h.escaped as u64);
        b.f64(h.kinetic_energy);
        b.f64(h.potential_energy);
        b.f64(h.internal_energy);
    });
    w.section(EMITTERS, |b| {
        for e in &sim.emitters {
            b.u64(e.emitted());
        }
    });
    w.section(POSITION, |b| b.vec3s(&p.position));
    w.section(VELOCITY, |b| b.vec3s(&p.velocity));
    w.section(DENSITY, |b| b.f32s(&p.density));
    w.section(ID, |b| {
        b.reserve(4 * p.id.len());
        for &i in &p.id {
            b.u32(i);
        }
    });
    w.section(WARM, |b| {
        b.u64(warm_density.len() as u64);
        b.f32s(warm_density);
        b.u64(warm_divergence.len() as u64);
        b.f32s(warm_divergence);
    });
    w.section(GRID, |b| {
        for &(cell, count) in &grid {
            b.u32(cell);
            b.u32(count);
        }
    });
    Ok(w.finish())
}

/// The scene as JSON, refused unless it reads back as the same bits: serde_json writes
/// the shortest text that round-trips each float, and this checks that it does, since a
/// restore from any other value would drift from the original.
fn scene_json(scene: &Scene) -> Result<String, CheckpointError> {
    let json = serde_json::to_string(scene).map_err(|_| CheckpointError::SceneNotExact)?;
    let back = Scene::from_json(&json).map_err(|_| CheckpointError::SceneNotExact)?;
    // Texts compare bits: equal floats with different bits (0 and -0) print differently.
    match serde_json::to_string(&back) {
        Ok(again) if again == json => Ok(json),
        _ => Err(CheckpointError::SceneNotExact),
    }
}
