//! Probe: per-frame solver trace of the dam break (development aid).
use toonwater::engine::scene::{Quality, SolverMethod};
use toonwater::engine::sim::Simulation;
use toonwater::engine::validation::dam_break_scene;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let q = match args[1].as_str() { "draft" => Quality::Draft, "preview" => Quality::Preview, _ => Quality::Final };
    let mut s = dam_break_scene(SolverMethod::Dfsph, q);
    if let Some(c) = args.get(2) { s.solver.cfl = c.parse().unwrap(); }
    if let Some(c) = args.get(3) { s.solver.tolerance = c.parse().unwrap(); }
    let mut sim = Simulation::from_scene(&s, &Default::default()).unwrap();
    sim.step_frame().unwrap();
    worst(&sim);
    for _ in 0..50 {
        match sim.step_frame() {
            Ok(r) => println!("f {} sub {} it {} div {} err {:.5} vmax {:.3} mean {:.5} max {:.4}", r.frame, r.substeps, r.density_iterations, r.divergence_iterations, r.solver_density_error, r.health.max_speed, r.health.mean_density_deviation, r.health.max_density_deviation),
            Err(e) => { println!("{e}"); break; }
        }
    }
}

#[allow(dead_code)]
fn worst(sim: &Simulation) {
    let p = sim.particles();
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| p.density[b].total_cmp(&p.density[a]));
    for &i in idx.iter().take(5) {
        println!("rho {:.2} at {:?} n {}", p.density[i], p.position[i], sim.neighbours().of(i).len());
    }
}
