//! The 100k-particle dam-break frames shared by `benches/surface.rs` and
//! `benches/surface_vs_splashsurf.rs`: a simulated one, and a hand-made stand-in.
//!
//! - [`simulated_frame`]: the engine's `scaled_dam_break(100_000)` scene (muller2003, the
//!   paper's mass and kernel radius, k = 80) stepped `frames` frames of 10 ms.
//! - [`dam_break_frame`]: a jittered lattice block standing on the floor at one end of a
//!   tank, its front collapsing into a sloped tongue along +x, plus a spray of droplets:
//!   the same mix of flat water, a curved front and isolated blobs, in no time, at any
//!   spacing (the splashsurf anchor figures use 0.025 m).

#![allow(dead_code)] // each including target uses some of these

use glam::Vec3;
use toonwater_engine::scene::{Limits, scaled_dam_break};
use toonwater_engine::sim::Simulation;

/// Positions (m) of the simulated 100k dam break after `frames` frames, and the particle
/// spacing (m).
pub fn simulated_frame(frames: u32) -> (Vec<Vec3>, f32) {
    let scene = scaled_dam_break(100_000);
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).expect("a valid scene");
    for _ in 0..frames {
        sim.step_frame().expect("the dam break steps");
    }
    (sim.particles().position.clone(), sim.fluid().spacing)
}

/// Height of the water column in lattice sites at lattice column `i` along x.
fn column_height(i: i32) -> i32 {
    match i {
        ..30 => 50,
        30..72 => (50.0 - (i - 30) as f32 * 1.1) as i32,
        _ => 4,
    }
}

/// A repeatable pseudo-random number in [0, 1) for `i` (splitmix64).
fn unit(i: u64) -> f32 {
    let mut z = i.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
}

fn jitter(i: u64, amount: f32) -> Vec3 {
    Vec3::new(unit(3 * i), unit(3 * i + 1), unit(3 * i + 2)) * 2.0 * amount - amount
}

/// `count` particle positions (m, z up) spaced `spacing` m apart, jittered by ±0.1 spacing.
pub fn dam_break_frame(count: usize, spacing: f32) -> Vec<Vec3> {
    const DROPLETS: usize = 200;
    const LENGTH: i32 = 80;
    let per_slab: usize = (0..LENGTH).map(|i| column_height(i) as usize).sum();
    let depth = (count - DROPLETS).div_ceil(per_slab) as i32;
    let mut out = Vec::with_capacity(count);
    'fill: for y in 0..depth {
        for i in 0..LENGTH {
            for z in 0..column_height(i) {
                if out.len() == count - DROPLETS {
                    break 'fill;
                }
                let site = Vec3::new(i as f32, y as f32, z as f32) + 0.5;
                out.push((site + jitter(out.len() as u64, 0.1)) * spacing);
            }
        }
    }
    // Spray: droplets over the front, each a single particle.
    for k in 0..DROPLETS as u64 {
        let r = Vec3::new(unit(7 * k + 1), unit(7 * k + 2), unit(7 * k + 3));
        let site = Vec3::new(40.0 + 35.0 * r.x, depth as f32 * r.y, 20.0 + 25.0 * r.z);
        out.push(site * spacing);
    }
    out
}
