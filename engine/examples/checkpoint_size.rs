//! Measures checkpoint sizes: `cargo run --release -p toonwater-engine --example
//! checkpoint_size -- [SCENE] [FRAMES] [SOLVER]` steps a preset, `scaled_dam_break:N` or
//! scene file (default `dam_break`) for FRAMES frames (default 10) with SOLVER
//! (`muller2003` or `dfsph`; default the scene's), then prints the checkpoint's size,
//! each section's share and the bytes per particle. docs/checkpoint.md quotes its output.

use std::time::Instant;
use toonwater_engine::scene::{Limits, Scene, SolverMethod};
use toonwater_engine::sim::Simulation;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("dam_break", String::as_str);
    let frames: u64 = args.get(1).map_or(Ok(10), |f| f.parse())?;
    let mut scene = Scene::load(name)?;
    match args.get(2).map(String::as_str) {
        Some("muller2003") => scene.solver.method = SolverMethod::Muller2003,
        Some("dfsph") => scene.solver.method = SolverMethod::Dfsph,
        Some(other) => return Err(format!("unknown solver {other}").into()),
        None => {}
    }
    let mut sim = Simulation::from_scene(&scene, &Limits::default())?;
    for _ in 0..frames {
        sim.step_frame()?;
    }
    let t = Instant::now();
    let bytes = sim.checkpoint()?;
    let write = t.elapsed();
    let t = Instant::now();
    let back = Simulation::from_checkpoint(&bytes, &Limits::default())?;
    let read = t.elapsed();
    assert_eq!(back.particles(), sim.particles());
    let n = sim.particles().len();
    println!(
        "{name}, {:?}, frame {frames}: {n} particles, {} bytes, {:.2} bytes/particle \
         (write {write:.2?}, read {read:.2?})",
        scene.solver.method,
        bytes.len(),
        bytes.len() as f64 / n as f64
    );
    // Walk the sections for their sizes: magic (8) and version (4), then tag + u64 length.
    let mut at = 12;
    while at + 12 <= bytes.len() {
        let tag = String::from_utf8_lossy(&bytes[at..at + 4]).into_owned();
        let mut len = [0; 8];
        len.copy_from_slice(&bytes[at + 4..at + 12]);
        let len = u64::from_le_bytes(len) as usize;
        println!(
            "  {tag}: {len} bytes ({:.2} per particle)",
            len as f64 / n as f64
        );
        at += 12 + len;
    }
    Ok(())
}
