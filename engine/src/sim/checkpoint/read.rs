//! Reading a checkpoint back: every section checked against the scene and the others
//! before anything is built, so a damaged or crafted input is an error, never a panic or
//! an allocation its length does not pay for.

use super::error::CheckpointError;
use super::format::{
    self, Cursor, DENSITY, EMITTERS, GRID, HEALTH, ID, POSITION, RUN, SCENE, Section, VELOCITY,
    WARM, split,
};
use crate::scene::{Limits, Scene, ValidScene, validate};
use crate::sim::Simulation;
use crate::sim::particles::Particles;
use crate::sim::report::Health;
use glam::Vec3;

/// What the run section holds.
struct Run {
    frame: u64,
    initial_speed: f32,
    last_max_speed: f32,
    last_max_accel: f32,
    reference: Option<(f64, f64)>,
}

/// The simulation in `bytes` (see [`Simulation::from_checkpoint`]).
pub(super) fn decode(bytes: &[u8], limits: &Limits) -> Result<Simulation, CheckpointError> {
    let [
        scene,
        run,
        health,
        emitters,
        position,
        velocity,
        density,
        id,
        warm,
        grid,
    ] = split(bytes)?;
    let valid = read_scene(scene, limits)?;
    let run = read_run(run)?;
    let health = read_health(health)?;
    let emitted = read_emitters(emitters, valid.scene.emitters.len())?;

    let position = vectors(position, POSITION, None)?;
    let n = position.len();
    let velocity = vectors(velocity, VELOCITY, Some(n))?;
    let density = format::f32s(density)
        .filter(|d| d.len() == n)
        .ok_or_else(|| length(DENSITY, density.len(), 4 * n))?;
    let id = read_ids(id, n)?;
    if health.particles != n {
        return Err(inconsistent(HEALTH, "particles"));
    }
    let (warm_density, warm_divergence) = read_warm(warm, n)?;
    let cells = grid_cells(grid)?;

    let particles = Particles {
        position,
        velocity,
        density,
        id,
    };
    let mut sim = Simulation::assemble(valid, particles, run.initial_speed);
    if n < sim.valid.initial_particles {
        return Err(inconsistent(POSITION, "particles"));
    }
    let mut most = sim.valid.initial_particles as u64;
    for (e, &k) in sim.emitters.iter_mut().zip(&emitted) {
        if k > e.total() {
            return Err(out_of_range(EMITTERS, "emitted", k, e.total()));
        }
        e.set_emitted(k);
        most += k;
    }
    // Particles are never removed: every one is initial or emitted (some emitted are dropped).
    if n as u64 > most {
        return Err(out_of_range(POSITION, "particles", n as u64, most));
    }
    if sim.solver.warm_start().is_none() && !(warm_density.is_empty() && warm_divergence.is_empty())
    {
        return Err(inconsistent(WARM, "solver"));
    }
    sim.solver.set_warm_start(warm_density, warm_divergence);
    sim.grid
        .restore_occupied(&cells, n)
        .ok_or_else(|| inconsistent(GRID, "cells"))?;
    sim.frame = run.frame;
    sim.last_max_speed = run.last_max_speed;
    sim.last_max_accel = run.last_max_accel;
    sim.guard.set_reference(run.reference);
    sim.health = health;
    // Room for what the emitters will add, as a fresh simulation has (the scene's total
    // passed the limits).
    let room = sim.valid.max_particles.saturating_sub(n);
    let p = &mut sim.particles;
    p.position.reserve_exact(room);
    p.velocity.reserve_exact(room);
    p.density.reserve_exact(room);
    p.id.reserve_exact(room);
    Ok(sim)
}

/// The scene, validated against `limits`. The scene a simulation holds has its quality
/// preset applied already (its fields set) with the preset's name kept; validation would
/// refuse those fields beside the name, so it validates without the name and puts it back,
/// which gives the same [`ValidScene`] as the original.
fn read_scene(payload: &[u8], limits: &Limits) -> Result<ValidScene, CheckpointError> {
    let text = std::str::from_utf8(payload).map_err(|_| inconsistent(SCENE, "UTF-8"))?;
    let mut scene = Scene::from_json(text)?;
    let quality = scene.quality.take();
    let mut valid = validate(&scene, limits)?;
    valid.scene.quality = quality;
    Ok(valid)
}

fn read_run(payload: &[u8]) -> Result<Run, CheckpointError> {
    let mut c = Cursor::new(payload, RUN);
    let frame = c.u64();
    let initial_speed = c.f32();
    let last_max_speed = c.f32();
    let last_max_accel = c.f32();
    let flag = c.u8();
    let reference = (c.f64(), c.f64());
    c.finish()?;
    let reference = match flag {
        0 => None,
        1 => Some(reference),
        _ => return Err(inconsistent(RUN, "energy reference flag")),
    };
    Ok(Run {
        frame,
        initial_speed,
        last_max_speed,
        last_max_accel,
        reference,
    })
}

fn read_health(payload: &[u8]) -> Result<Health, CheckpointError> {
    let mut c = Cursor::new(payload, HEALTH);
    let particles = c.u64();
    let mut h = Health {
        max_speed: c.f32(),
        mean_density_deviation: c.f32(),
        max_density_deviation: c.f32(),
        mean_neighbours: c.f32(),
        ..Health::default()
    };
    let escaped = c.u64();
    h.kinetic_energy = c.f64();
    h.potential_energy = c.f64();
    h.internal_energy = c.f64();
    c.finish()?;
    // Past usize only on a 32-bit target, where no such checkpoint could be held anyway.
    h.particles = usize::try_from(particles).map_err(|_| inconsistent(HEALTH, "particles"))?;
    h.escaped = usize::try_from(escaped).map_err(|_| inconsistent(HEALTH, "escaped"))?;
    Ok(h)
}

fn read_emitters(payload: &[u8], emitters: usize) -> Result<Vec<u64>, CheckpointError> {
    let mut c = Cursor::new(payload, EMITTERS);
    let emitted = (0..emitters).map(|_| c.u64()).collect();
    c.finish()?;
    Ok(emitted)
}

/// Vectors of section `s`; exactly `n` of them when given.
fn vectors(payload: &[u8], s: Section, n: Option<usize>) -> Result<Vec<Vec3>, CheckpointError> {
    let expected = n.map_or(payload.len() / 12 * 12, |n| 12 * n);
    format::vec3s(payload)
        .filter(|v| 12 * v.len() == expected)
        .ok_or_else(|| length(s, payload.len(), expected))
}

/// The ids: a permutation of 0..n (creation order, never reused).
fn read_ids(payload: &[u8], n: usize) -> Result<Vec<u32>, CheckpointError> {
    let ids = format::u32s(payload)
        .filter(|ids| ids.len() == n)
        .ok_or_else(|| length(ID, payload.len(), 4 * n))?;
    let mut seen = vec![false; n];
    for &i in &ids {
        match seen.get_mut(i as usize) {
            Some(s) if !*s => *s = true,
            _ => return Err(inconsistent(ID, "ids")),
        }
    }
    Ok(ids)
}

/// The two warm-start arrays, each at most `n` long.
fn read_warm(payload: &[u8], n: usize) -> Result<(Vec<f32>, Vec<f32>), CheckpointError> {
    let mut c = Cursor::new(payload, WARM);
    let mut arrays = [Vec::new(), Vec::new()];
    for (a, field) in arrays.iter_mut().zip(["density count", "divergence count"]) {
        let len = c.u64();
        if len > n as u64 {
            return Err(out_of_range(WARM, field, len, n as u64));
        }
        *a = c.f32s(len);
    }
    c.finish()?;
    let [d, v] = arrays;
    Ok((d, v))
}

fn grid_cells(payload: &[u8]) -> Result<Vec<(u32, u32)>, CheckpointError> {
    let words = format::u32s(payload)
        .filter(|w| w.len().is_multiple_of(2))
        .ok_or_else(|| length(GRID, payload.len(), payload.len() / 8 * 8))?;
    Ok(words.chunks_exact(2).map(|w| (w[0], w[1])).collect())
}

fn length(s: Section, length: usize, expected: usize) -> CheckpointError {
    CheckpointError::Length {
        section: s.name,
        length: length as u64,
        expected: expected as u64,
    }
}

fn inconsistent(s: Section, field: &'static str) -> CheckpointError {
    CheckpointError::Inconsistent {
        section: s.name,
        field,
    }
}

fn out_of_range(s: Section, field: &'static str, value: u64, max: u64) -> CheckpointError {
    CheckpointError::OutOfRange {
        section: s.name,
        field,
        value,
        max,
    }
}
