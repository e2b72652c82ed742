//! `toonwater mesh SCENE --frame N --out mesh.glb`: simulate to a frame, extract its surface
//! with marching cubes and write it as binary glTF.

use std::time::Instant;
use toonwater_engine::export::encode_glb;
use toonwater_engine::scene::{Limits, Scene};
use toonwater_engine::sim::Simulation;
use toonwater_engine::surface::{SurfaceOverrides, extract};

/// Arguments of `mesh`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A preset name (see `toonwater presets`) or a scene JSON file.
    scene: String,
    /// Frame to mesh (0 is the initial state).
    #[arg(long, default_value_t = 0)]
    frame: u64,
    /// Output `.glb` file.
    #[arg(long)]
    out: std::path::PathBuf,
    /// Marching-cubes cell size, metres (default: half the particle spacing).
    #[arg(long)]
    cell_size: Option<f32>,
    /// Taubin smoothing iterations (default 2; 0 turns smoothing off).
    #[arg(long)]
    smooth: Option<u32>,
    /// Iso-level of the colour field (default 0.5).
    #[arg(long)]
    iso_level: Option<f32>,
    /// Mesh lone droplets too: per-particle field floor, e.g. 0.6 (default off).
    #[arg(long)]
    spray: Option<f32>,
    /// Leave out the per-vertex `_SPEED` attribute.
    #[arg(long)]
    no_speed: bool,
}

pub fn run(args: Args) -> Result<(), String> {
    let scene = Scene::load(&args.scene).map_err(|e| e.to_string())?;
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).map_err(|e| e.to_string())?;
    let t0 = Instant::now();
    for _ in 0..args.frame {
        sim.step_frame().map_err(|e| e.to_string())?;
    }
    let sim_s = t0.elapsed().as_secs_f64();

    let params = SurfaceOverrides {
        cell_size: args.cell_size,
        iso_level: args.iso_level,
        smoothing_iterations: args.smooth,
        min_particle_field: args.spray,
        ..SurfaceOverrides::default()
    }
    .params(sim.fluid().spacing)
    .map_err(|e| e.to_string())?;
    let p = sim.particles();
    let velocities = (!args.no_speed).then_some(p.velocity.as_slice());
    let t1 = Instant::now();
    let mesh = extract(&p.position, velocities, &params).map_err(|e| e.to_string())?;
    let surface_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let glb = encode_glb(&mesh).map_err(|e| e.to_string())?;
    let encode_s = t2.elapsed().as_secs_f64();
    std::fs::write(&args.out, &glb)
        .map_err(|e| format!("cannot write {}: {e}", args.out.display()))?;

    println!("{:<22} {}", "frame", sim.frame());
    println!("{:<22} {}", "particles", p.len());
    println!("{:<22} {:.5}", "cell size m", params.cell_size);
    println!("{:<22} {}", "vertices", mesh.vertex_count());
    println!("{:<22} {}", "triangles", mesh.triangle_count());
    println!("{:<22} {:.3}", "simulate s", sim_s);
    println!("{:<22} {:.3}", "surface s", surface_s);
    println!("{:<22} {:.3}", "glb encode s", encode_s);
    println!("{:<22} {}", "glb bytes", glb.len());
    println!("wrote {}", args.out.display());
    Ok(())
}
