//! Surface benchmark: a 100k-particle dam-break-like frame at cell size = spacing / 2,
//! field + marching cubes + normals (+ smoothing) + glb encoding.
//!
//! `cargo bench --bench surface`. The side-by-side comparison with splashsurf is
//! `benches/surface_vs_splashsurf.sh`.

#[path = "support/dam_break.rs"]
mod dam_break;

use criterion::{Criterion, criterion_group, criterion_main};
use toonwater::engine::export::encode_glb;
use toonwater::engine::surface::{SurfaceParams, extract};

const SPACING: f32 = 0.025;

fn surface(c: &mut Criterion) {
    let positions = dam_break::dam_break_frame(100_000, SPACING);
    let mut group = c.benchmark_group("surface_100k_dam_break");
    group.sample_size(10);
    for smoothing in [0, SurfaceParams::for_spacing(SPACING).smoothing_iterations] {
        let params = SurfaceParams {
            smoothing_iterations: smoothing,
            ..SurfaceParams::for_spacing(SPACING)
        };
        group.bench_function(format!("extract_and_glb_smooth{smoothing}"), |b| {
            b.iter(|| {
                let mesh = extract(&positions, None, &params).expect("extract");
                encode_glb(&mesh).expect("encode").len()
            })
        });
    }
    let params = SurfaceParams::for_spacing(SPACING);
    let mesh = extract(&positions, None, &params).expect("extract");
    group.bench_function("glb_only", |b| {
        b.iter(|| encode_glb(&mesh).expect("encode").len())
    });
    group.finish();
}

criterion_group!(benches, surface);
criterion_main!(benches);
