//! Emitters: nozzles that add particles at their rate, at deterministic positions.
//!
//! Particle k of an emitter is due at t_k = start + (k + ½)/rate. It enters at point
//! k mod N of a Vogel (golden-angle) spiral over the nozzle disc, with N the number of
//! lattice sites the disc holds, so consecutive layers reuse the same evenly spread sites;
//! at the default rate the layers are one spacing apart. Nothing depends on substep sizes
//! beyond which substep a particle is born in.

use crate::scene::{Emitter, natural_emitter_rate};
use glam::Vec3;

/// The running state of one emitter.
#[derive(Clone, Debug)]
pub(crate) struct EmitterState {
    origin: Vec3,
    direction: Vec3,
    speed: f32,
    rate: f64,
    start: f64,
    stop: f64,
    /// Disc offsets, metres, perpendicular to the direction.
    sites: Vec<Vec3>,
    /// Particles emitted so far.
    emitted: u64,
    /// Particles this emitter emits in all.
    total: u64,
}

impl EmitterState {
    /// The state of a validated emitter for particle spacing `spacing` (metres).
    pub(crate) fn new(e: &Emitter, spacing: f32) -> Self {
        let direction = Vec3::from_array(e.direction).normalize();
        let rate = e.rate.unwrap_or_else(|| natural_emitter_rate(e, spacing)) as f64;
        let n = ((std::f32::consts::PI * e.radius * e.radius) / (spacing * spacing))
            .round()
            .max(1.0) as usize;
        let (u, w) = direction.any_orthonormal_pair();
        let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
        let sites = (0..n)
            .map(|q| {
                let r = e.radius * ((q as f32 + 0.5) / n as f32).sqrt();
                let a = q as f32 * golden;
                (u * a.cos() + w * a.sin()) * r
            })
            .collect();
        let total = (rate * (e.stop - e.start) as f64).ceil() as u64;
        Self {
            origin: Vec3::from_array(e.position),
            direction,
            speed: e.speed,
            rate,
            start: e.start as f64,
            stop: e.stop as f64,
            sites,
            emitted: 0,
            total,
        }
    }

    /// Particles emitted so far (placed or dropped by the site check).
    pub(crate) fn emitted(&self) -> u64 {
        self.emitted
    }

    /// Particles this emitter emits in all.
    pub(crate) fn total(&self) -> u64 {
        self.total
    }

    /// Restores the count [`EmitterState::emitted`] gave (a checkpoint's); it must not
    /// exceed [`EmitterState::total`].
    pub(crate) fn set_emitted(&mut self, emitted: u64) {
        debug_assert!(emitted <= self.total);
        self.emitted = emitted;
    }

    /// Emits every particle due by `t_end` (seconds), given the step starts at `t`:
    /// calls `spawn(position, velocity)` for each in order.
    pub(crate) fn emit(&mut self, t: f64, t_end: f64, mut spawn: impl FnMut(Vec3, Vec3)) {
        if t_end <= self.start {
            return;
        }
        let until = t_end.min(self.stop) - self.start;
        let due = ((until * self.rate).floor() as u64).min(self.total);
        let velocity = self.direction * self.speed;
        while self.emitted < due {
            let k = self.emitted;
            let born = self.start + (k as f64 + 0.5) / self.rate;
            let travelled = (self.speed as f64 * (t - born).max(0.0)) as f32;
            let site = self.sites[(k % self.sites.len() as u64) as usize];
            spawn(self.origin + site + self.direction * travelled, velocity);
            self.emitted += 1;
        }
    }
}
