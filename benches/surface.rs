//! Surface benchmark: 100k-particle dam-break frames (simulated, frame 30, and the
//! hand-made stand-in) at cell size = spacing / 2, field + marching cubes + normals
//! (+ smoothing) + glb encoding. Setup simulates 30 frames first (≈15 s).
//!
//! `cargo bench --bench surface`. The side-by-side comparison with splashsurf is
//! `benches/surface_vs_splashsurf.sh`.

#[path = "support/dam_break.rs"]
mod dam_break;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use toonwater::engine::export::encode_glb;
use toonwater::engine::surface::{SurfaceParams, extract};

/// Frame of the simulated dam break to mesh: 0.3 s, the front running along the floor.
const FRAME: u32 = 30;

fn extract_and_encode(c: &mut Criterion, name: &str, positions: &[Vec3], spacing: f32) {
    let mut group = c.benchmark_group(name);
    group.sample_size(10);
    let defaults = SurfaceParams::for_spacing(spacing);
    for smoothing in [0, defaults.smoothing_iterations] {
        let params = SurfaceParams {
            smoothing_iterations: smoothing,
            ..defaults.clone()
        };
        group.bench_function(format!("extract_and_glb_smooth{smoothing}"), |b| {
            b.iter(|| {
                let mesh = extract(positions, None, &params).expect("extract");
                encode_glb(&mesh).expect("encode").len()
            })
        });
    }
    let mesh = extract(positions, None, &defaults).expect("extract");
    group.bench_function("glb_only", |b| {
        b.iter(|| encode_glb(&mesh).expect("encode").len())
    });
    group.finish();
}

fn surface(c: &mut Criterion) {
    let (positions, spacing) = dam_break::simulated_frame(FRAME);
    extract_and_encode(c, "surface_dam_break_100k_frame30", &positions, spacing);
    let stand_in = dam_break::dam_break_frame(100_000, 0.025);
    extract_and_encode(c, "surface_lattice_stand_in_100k", &stand_in, 0.025);
}

criterion_group!(benches, surface);
criterion_main!(benches);
