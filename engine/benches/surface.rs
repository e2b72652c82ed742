//! Surface benchmark: 100k-particle dam-break frames (simulated, frame 30, and the
//! hand-made stand-in) at cell size = spacing / 2, field + marching cubes + normals
//! (+ smoothing) + glb encoding. Setup simulates 30 frames first (≈15 s).
//!
//! Also the two frames the speed targets name, with velocities and default parameters,
//! as `toonwater render` and the mesh stream extract them: the paper scene's frame 30
//! (≈9k particles, issue 4) and the drop's frame 30 (≈15k particles, issue 5). Each
//! scene is simulated only when a benchmark that needs it runs, so
//! `cargo bench --bench surface -- frame30` skips the 100k setup.
//!
//! `cargo bench --bench surface`. The side-by-side comparison with splashsurf is
//! `benches/surface_vs_splashsurf.sh`.

#[path = "support/dam_break.rs"]
mod dam_break;

use criterion::{Criterion, criterion_group, criterion_main};
use std::sync::OnceLock;

use glam::Vec3;
use toonwater_engine::export::encode_glb;
use toonwater_engine::scene::{Limits, Scene};
use toonwater_engine::sim::Simulation;
use toonwater_engine::surface::{SurfaceParams, extract};

/// Frame of the simulated dam break to mesh: 0.3 s, the front running along the floor.
const FRAME: u32 = 30;

fn extract_and_encode(c: &mut Criterion, name: &str, make: impl Fn() -> (Vec<Vec3>, f32)) {
    // Built on first use, so a filter that skips this group skips its setup too.
    let frame: OnceLock<(Vec<Vec3>, f32)> = OnceLock::new();
    let frame = || frame.get_or_init(&make);
    let mut group = c.benchmark_group(name);
    group.sample_size(10);
    for smoothing in [0, SurfaceParams::for_spacing(1.0).smoothing_iterations] {
        group.bench_function(format!("extract_and_glb_smooth{smoothing}"), |b| {
            let (positions, spacing) = frame();
            let params = SurfaceParams {
                smoothing_iterations: smoothing,
                ..SurfaceParams::for_spacing(*spacing)
            };
            b.iter(|| {
                let mesh = extract(positions, None, &params).expect("extract");
                encode_glb(&mesh).expect("encode").len()
            })
        });
    }
    group.bench_function("glb_only", |b| {
        let (positions, spacing) = frame();
        let mesh =
            extract(positions, None, &SurfaceParams::for_spacing(*spacing)).expect("extract");
        b.iter(|| encode_glb(&mesh).expect("encode").len())
    });
    group.finish();
}

/// Positions and velocities of preset `name` after `frames` frames, and its spacing.
fn preset_frame(name: &str, frames: u32) -> (Vec<Vec3>, Vec<Vec3>, f32) {
    let scene = Scene::load(name).expect("a preset");
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).expect("a valid scene");
    for _ in 0..frames {
        sim.step_frame().expect("the preset steps");
    }
    let p = sim.particles();
    (p.position.clone(), p.velocity.clone(), sim.fluid().spacing)
}

/// `extract` with speeds at the default parameters, the scene simulated on first use.
fn preset_extract(c: &mut Criterion, name: &'static str, frames: u32) {
    let frame: OnceLock<(Vec<Vec3>, Vec<Vec3>, f32)> = OnceLock::new();
    let mut group = c.benchmark_group(format!("surface_{name}_frame{frames}"));
    group.sample_size(20);
    group.bench_function("extract", |b| {
        let (positions, velocities, spacing) = frame.get_or_init(|| preset_frame(name, frames));
        let params = SurfaceParams::for_spacing(*spacing);
        b.iter(|| {
            extract(positions, Some(velocities), &params)
                .expect("extract")
                .triangle_count()
        })
    });
    group.finish();
}

fn surface(c: &mut Criterion) {
    preset_extract(c, "paper", FRAME);
    preset_extract(c, "drop", FRAME);
    extract_and_encode(c, "surface_dam_break_100k_frame30", || {
        dam_break::simulated_frame(FRAME)
    });
    extract_and_encode(c, "surface_lattice_stand_in_100k", || {
        (dam_break::dam_break_frame(100_000, 0.025), 0.025)
    });
}

criterion_group!(benches, surface);
criterion_main!(benches);
