//! Renderer benchmark: a 1280×720 cartoon frame of a ~300k-triangle dam-break surface with
//! outlines, ripples, crests, foam and PNG encoding (target ≤ 40 ms median on 2 cores).
//!
//! Two surfaces: a real one (the engine's scaled dam break simulated for
//! [`SIM_FRAMES`] frames and meshed by marching cubes, once, in the setup; its particles
//! anchor the strokes and make the foam) and the synthetic heightfield of
//! `render::synthetic::dam_break` (smooth, made in no time).
//!
//! `cargo bench --bench render`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use toonwater_engine::mesh::Mesh;
use toonwater_engine::render::synthetic::{self, REST_DENSITY};
use toonwater_engine::render::{
    Camera, NamedView, RenderScene, Renderer, Style, encode_png, render_frame,
};
use toonwater_engine::scene::{Limits, scaled_dam_break};
use toonwater_engine::sim::{Particles, Simulation};
use toonwater_engine::surface::{SurfaceParams, extract};

/// Particles of the simulated dam break: its marching-cubes surface has about 300k
/// triangles a quarter of a second in (100k particles gave 200k).
const SIM_PARTICLES: usize = 180_000;
/// Frames (10 ms each) simulated before meshing: the column has collapsed into a surge.
const SIM_FRAMES: u32 = 25;

/// One frame to render: surface, particles, scenery and rest density (kg/m³).
struct Frame {
    mesh: Mesh,
    particles: Particles,
    scene: RenderScene,
    rest_density: f32,
}

/// The simulated dam break, meshed.
fn simulated() -> Frame {
    let t = std::time::Instant::now();
    let scene = scaled_dam_break(SIM_PARTICLES);
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).expect("a valid scene");
    for _ in 0..SIM_FRAMES {
        sim.step_frame().expect("the dam break steps");
    }
    let p = sim.particles();
    let params = SurfaceParams::for_spacing(sim.fluid().spacing);
    let mesh = extract(&p.position, Some(&p.velocity), &params).expect("a surface");
    eprintln!("simulated and meshed the dam break in {:.1?}", t.elapsed());
    Frame {
        mesh,
        particles: p.clone(),
        scene: RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time()),
        rest_density: sim.fluid().rest_density,
    }
}

/// The synthetic heightfield dam break: 548 × 274 surface cells, 300k triangles on top.
fn synthetic() -> Frame {
    let f = synthetic::dam_break(548, 0.45);
    Frame {
        mesh: f.mesh,
        particles: f.particles,
        scene: f.scene,
        rest_density: REST_DENSITY,
    }
}

fn bench_render(c: &mut Criterion) {
    let style = Style::default();
    let mut group = c.benchmark_group("render");
    group.sample_size(30);
    for (name, f) in [("simulated", simulated()), ("synthetic", synthetic())] {
        let tris = f.mesh.triangle_count();
        // Loose: the surface stage's settings may move the count a little.
        assert!(tris > 200_000, "{name}: only {tris} triangles");
        eprintln!(
            "{name} dam break: {tris} triangles, {} particles",
            f.particles.len()
        );
        let (lo, hi) = (f.scene.domain_min, f.scene.domain_max);
        let camera = Camera::named(NamedView::ThreeQuarter, lo, hi, 1280, 720);
        let frame = || {
            render_frame(
                &f.mesh,
                &f.particles,
                &f.scene,
                &camera,
                &style,
                f.rest_density,
            )
        };
        // A session's renderer keeps its buffers and scenery layer from frame to frame.
        let mut renderer = Renderer::new();
        group.bench_function(format!("dam_break_{name}_1280x720_png"), |b| {
            b.iter(|| {
                let img = renderer.render(
                    &f.mesh,
                    &f.particles,
                    &f.scene,
                    &camera,
                    &style,
                    f.rest_density,
                );
                encode_png(&img.expect("renders")).expect("png")
            })
        });
        group.bench_function(format!("one_shot_render_frame_{name}_png"), |b| {
            b.iter(|| encode_png(&frame().expect("renders")).expect("png"))
        });
        if name == "synthetic" {
            let image = frame().expect("renders");
            group.bench_function("png_only_1280x720", |b| {
                b.iter(|| encode_png(black_box(&image)).expect("png"))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_render);
criterion_main!(benches);
