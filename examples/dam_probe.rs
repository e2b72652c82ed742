//! Probe: one dam-break validation run, printed (development aid for the tradeoff numbers).
use toonwater::engine::scene::{Quality, SolverMethod};
use toonwater::engine::validation::{dam_break_scene, run_dam_break};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let method = if args[1] == "dfsph" { SolverMethod::Dfsph } else { SolverMethod::Muller2003 };
    let q = match args[2].as_str() { "draft" => Quality::Draft, "preview" => Quality::Preview, _ => Quality::Final };
    let mut s = dam_break_scene(method, q);
    if let Some(mu) = args.get(3) { s.fluid.viscosity = mu.parse().unwrap(); }
    let r = run_dam_break(&s).unwrap();
    for (t, z) in r.front.iter().step_by(5) { print!("({t:.2},{z:.2}) "); }
    println!();
    println!("n {} substeps {} wall {:.2}s err {:.4} dens {:.5} max {:.4} it {:.1} div {:.1}",
        r.particles, r.substeps, r.wall, r.front_error, r.mean_density_error, r.max_density_error, r.density_iterations, r.divergence_iterations);
}
