//! SPH step throughput at about 10k, 100k and 1M particles: the paper's kernel radius,
//! mass and viscosity in a scaled dam break (k stiffened to 80 m²/s² so the column keeps
//! ≈20 neighbours; see `scaled_dam_break`). Frames are 0.5 ms, below every stability limit
//! of this flow, so each is exactly one substep (asserted on every iteration) and the
//! reported elements/s are particle-steps per second. Also prints state bytes per particle
//! and the mean neighbour count beside each figure.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use toonwater_engine::scene::{Limits, scaled_dam_break};
use toonwater_engine::sim::Simulation;

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("sph_step");
    for (label, n) in [("10k", 10_000), ("100k", 100_000), ("1M", 1_000_000)] {
        let mut scene = scaled_dam_break(n);
        scene.solver.frame_dt = 0.0005;
        let mut sim = Simulation::from_scene(&scene, &Limits::default()).expect("bench scene");
        // Let the column start to collapse so the benchmark measures a flow, not a lattice.
        for _ in 0..100 {
            sim.step_frame().expect("warm-up");
        }
        let r = sim.step_frame().expect("probe frame");
        assert_eq!(r.substeps, 1, "a bench frame must be one substep");
        eprintln!(
            "sph_step/{label}: {} particles, {:.1} mean neighbours, {:.1} state bytes per particle",
            sim.particles().len(),
            r.health.mean_neighbours,
            sim.heap_bytes() as f64 / sim.particles().len() as f64
        );
        group.throughput(Throughput::Elements(sim.particles().len() as u64));
        if n >= 1_000_000 {
            group.sample_size(10);
        } else {
            group.sample_size(20);
        }
        group.bench_function(label, |b| {
            b.iter(|| {
                let r = sim.step_frame().expect("bench frame");
                assert_eq!(r.substeps, 1, "a bench frame took {} substeps", r.substeps);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
