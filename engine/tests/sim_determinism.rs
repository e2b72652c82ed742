//! The same scene gives bit-identical particles at any thread count and across runs.

use toonwater_engine::scene::{Limits, preset};
use toonwater_engine::sim::Simulation;

fn run(preset_name: &str, frames: usize, threads: usize) -> Vec<u32> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim =
            Simulation::from_scene(&preset(preset_name).unwrap(), &Limits::default()).unwrap();
        for _ in 0..frames {
            sim.step_frame().unwrap();
        }
        let p = sim.particles();
        let mut bits = Vec::new();
        for i in 0..p.len() {
            bits.push(p.id[i]);
            bits.extend(p.position[i].to_array().map(f32::to_bits));
            bits.extend(p.velocity[i].to_array().map(f32::to_bits));
            bits.push(p.density[i].to_bits());
        }
        bits
    })
}

#[test]
fn bit_identical_at_one_and_two_threads() {
    for (name, frames) in [("dam_break", 40), ("fountain", 30), ("drop", 15)] {
        let one = run(name, frames, 1);
        let two = run(name, frames, 2);
        assert_eq!(one.len(), two.len(), "{name}");
        assert!(one == two, "{name}: state differs between 1 and 2 threads");
        assert!(
            run(name, frames, 2) == two,
            "{name}: state differs between runs"
        );
    }
}
