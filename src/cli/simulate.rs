//! `toonwater simulate SCENE --frames N`: run a scene offline, print health per frame and
//! a final timing table.

use anyhow::Context as _;
use serde::Serialize;
use std::time::Instant;
use toonwater_engine::scene::{Limits, SceneError};
use toonwater_engine::sim::Simulation;

/// Arguments of `simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A preset name (see `toonwater presets`) or a scene JSON file.
    scene: String,
    /// Frames to simulate.
    #[arg(long, default_value_t = 100)]
    frames: u64,
    /// Print a line every this many frames (the table is always printed).
    #[arg(long, default_value_t = 1)]
    every: u64,
    /// Write the final particle state as JSON to this file.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Write the scene's probe samples (its `probes`) as CSV to this file: `time_s`, then
    /// one column per probe named NAME_UNIT.
    #[arg(long)]
    probes_out: Option<std::path::PathBuf>,
    /// Break the state bytes per particle down by buffer.
    #[arg(long)]
    memory: bool,
    /// Most particles the scene may create.
    #[arg(long, default_value_t = Limits::default().max_particles)]
    max_particles: usize,
}

/// The final state written by `--out`.
#[derive(Serialize)]
struct State<'a> {
    frame: u64,
    time: f64,
    particles: usize,
    id: &'a [u32],
    position: &'a [glam::Vec3],
    velocity: &'a [glam::Vec3],
    density: &'a [f32],
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = super::load_scene(&args.scene)?;
    let limits = Limits {
        max_particles: args.max_particles,
        ..Limits::default()
    };
    let t0 = Instant::now();
    let mut sim = Simulation::from_scene(&scene, &limits).map_err(|e| {
        // Past the particle limit the flag that sets it is what the user can change.
        let context = match e {
            SceneError::TooManyParticles { .. } => {
                format!(
                    "scene {} with --max-particles {}",
                    args.scene, args.max_particles
                )
            }
            _ => format!("scene {}", args.scene),
        };
        anyhow::Error::new(e).context(context)
    })?;
    let setup = t0.elapsed();
    if args.probes_out.is_some() && sim.probes().is_none() {
        // Say so before the run, not after it: the file would be empty.
        anyhow::bail!(
            "--probes-out: scene {} has no probes (add a `probes` list, docs/scenes.md)",
            args.scene
        );
    }
    let fluid = *sim.fluid();
    println!(
        "scene {}: {} particles, spacing {:.4} m, h {:.4} m, mass {:.3e} kg, k {}, mu {}, expected neighbours {:.1}",
        scene.name.as_deref().unwrap_or(&args.scene),
        sim.particles().len(),
        fluid.spacing,
        fluid.kernel_radius,
        fluid.mass,
        fluid.stiffness,
        fluid.viscosity,
        fluid.expected_neighbours()
    );
    println!(
        "{:>6} {:>8} {:>9} {:>9} {:>9} {:>9} {:>7} {:>9} {:>12}",
        "frame",
        "time_s",
        "substeps",
        "vmax_m/s",
        "drho_mean",
        "drho_max",
        "neigh",
        "particles",
        "energy_J"
    );
    let (mut substeps, mut particle_steps, mut capped) = (0u64, 0u64, 0u64);
    let (mut blocked, mut compression, mut worst) = (0u64, 0.0f64, 0.0f32);
    let (mut density_iters, mut divergence_iters) = (0u64, 0u64);
    let t1 = Instant::now();
    for _ in 0..args.frames {
        let r = sim
            .step_frame()
            .with_context(|| format!("scene {}", args.scene))?;
        substeps += r.substeps as u64;
        capped += r.capped as u64;
        blocked += r.blocked as u64;
        compression += r.health.mean_density_deviation as f64;
        density_iters += r.density_iterations as u64;
        divergence_iters += r.divergence_iterations as u64;
        worst = worst.max(r.health.max_density_deviation);
        particle_steps += r.substeps as u64 * r.health.particles as u64;
        if r.frame % args.every == 0 || r.frame == args.frames {
            let h = &r.health;
            println!(
                "{:>6} {:>8.3} {:>8}{} {:>9.3} {:>8.3}% {:>8.2}% {:>7.1} {:>9} {:>12.6}",
                r.frame,
                r.time,
                r.substeps,
                if r.capped { "!" } else { " " },
                h.max_speed,
                100.0 * h.mean_density_deviation,
                100.0 * h.max_density_deviation,
                h.mean_neighbours,
                h.particles,
                h.total_energy()
            );
        }
        if r.health.escaped > 0 {
            anyhow::bail!(
                "scene {}: {} particles escaped the domain at frame {}",
                args.scene,
                r.health.escaped,
                r.frame
            );
        }
    }
    let wall = t1.elapsed().as_secs_f64();
    let n = sim.particles().len();
    println!();
    println!("{:<28} {}", "frames", args.frames);
    println!("{:<28} {}", "particles", n);
    println!("{:<28} {}", "total substeps", substeps);
    println!("{:<28} {}", "frames capped by max_substeps", capped);
    if blocked > 0 {
        // Emitters drop particles whose site is already full (dfsph), rather than crush
        // them into the fluid: say how many, so a missing jet is not a mystery.
        println!("{:<28} {}", "emitted particles dropped", blocked);
    }
    // Mean over frames of each frame's mean compression: the figure SPlisHSPlasH reports.
    println!(
        "{:<28} {:.4}%",
        "mean compression",
        100.0 * compression / args.frames.max(1) as f64
    );
    println!("{:<28} {:.2}%", "max compression", 100.0 * worst);
    if density_iters > 0 {
        let per = |n: u64| n as f64 / substeps.max(1) as f64;
        println!(
            "{:<28} {:.1} density, {:.1} divergence",
            "dfsph iterations per step",
            per(density_iters),
            per(divergence_iters)
        );
    }
    println!("{:<28} {:.3}", "setup s", setup.as_secs_f64());
    println!("{:<28} {:.3}", "wall s", wall);
    println!(
        "{:<28} {:.3}",
        "simulated s per wall s",
        sim.time() / wall.max(1e-9)
    );
    println!(
        "{:<28} {:.3e}",
        "particle-steps per s",
        particle_steps as f64 / wall.max(1e-9)
    );
    println!(
        "{:<28} {:.1}",
        "mean neighbours",
        sim.health().mean_neighbours
    );
    println!(
        "{:<28} {:.1}",
        "state bytes per particle",
        sim.heap_bytes() as f64 / n.max(1) as f64
    );
    if args.memory {
        for (part, bytes) in sim.memory() {
            println!("  {:<26} {:.1}", part, bytes as f64 / n.max(1) as f64);
        }
    }
    // Where the time went, so a slow scene says which stage to look at.
    let phases = sim.phase_times();
    println!("time per phase (s, share of stepping)");
    for (name, secs) in phases.entries() {
        if secs > 0.0 {
            println!(
                "  {:<34} {:>8.3} {:>5.1}%",
                name,
                secs,
                100.0 * secs / phases.total().max(1e-9)
            );
        }
    }
    if let (Some(path), Some(series)) = (&args.probes_out, sim.probes()) {
        std::fs::write(path, series.to_csv())
            .with_context(|| format!("cannot write --probes-out {}", path.display()))?;
        println!("wrote {} ({} samples)", path.display(), series.time.len());
    }
    if let Some(path) = args.out {
        let p = sim.particles();
        let state = State {
            frame: sim.frame(),
            time: sim.time(),
            particles: p.len(),
            id: &p.id,
            position: &p.position,
            velocity: &p.velocity,
            density: &p.density,
        };
        let json = serde_json::to_vec(&state).context("cannot encode the final state")?;
        std::fs::write(&path, json)
            .with_context(|| format!("cannot write --out {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
