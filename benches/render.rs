//! Renderer benchmark: a 1280×720 cartoon frame of a ~300k-triangle dam-break surface with
//! outlines, ripples, crests, foam and PNG encoding (target ≤ 40 ms median on 2 cores).
//!
//! `cargo bench --bench render`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use toonwater::engine::render::synthetic::{self, REST_DENSITY};
use toonwater::engine::render::{Camera, NamedView, Renderer, Style, encode_png, render_frame};

fn bench_render(c: &mut Criterion) {
    // 548 × 274 surface cells: 150k quads, 300k triangles on top.
    let f = synthetic::dam_break(548, 0.45);
    assert!(
        f.mesh.triangle_count() > 290_000,
        "{}",
        f.mesh.triangle_count()
    );
    let (lo, hi) = (f.scene.domain_min, f.scene.domain_max);
    let camera = Camera::named(NamedView::ThreeQuarter, lo, hi, 1280, 720);
    let style = Style::default();
    let frame = || {
        render_frame(
            &f.mesh,
            &f.particles,
            &f.scene,
            &camera,
            &style,
            REST_DENSITY,
        )
    };
    let image = frame().expect("renders");
    let mut group = c.benchmark_group("render");
    group.sample_size(30);
    // A session's renderer keeps its buffers from frame to frame.
    let mut renderer = Renderer::new();
    group.bench_function("dam_break_300k_tris_1280x720_png", |b| {
        b.iter(|| {
            let img = renderer.render(
                &f.mesh,
                &f.particles,
                &f.scene,
                &camera,
                &style,
                REST_DENSITY,
            );
            encode_png(&img.expect("renders")).expect("png")
        })
    });
    group.bench_function("one_shot_render_frame_png", |b| {
        b.iter(|| encode_png(&frame().expect("renders")).expect("png"))
    });
    group.bench_function("png_only_1280x720", |b| {
        b.iter(|| encode_png(black_box(&image)).expect("png"))
    });
    group.finish();
}

criterion_group!(benches, bench_render);
criterion_main!(benches);
