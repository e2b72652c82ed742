//! Writes sample `.glb` files for the glTF validator (`.ci/validate-glb.mjs`) until the CLI's
//! `mesh` subcommand makes them: an empty mesh, a droplet ball with speeds, the 100k-particle
//! dam-break stand-in of `benches/support/dam_break.rs`, and every preset after `FRAMES`
//! frames (with speeds).
//!
//! `cargo run --release --example sample_glbs -- OUT_DIR [FRAMES]`

#[path = "../benches/support/dam_break.rs"]
mod dam_break;

use glam::Vec3;
use toonwater::engine::export::encode_glb;
use toonwater::engine::mesh::Mesh;
use toonwater::engine::scene::{Limits, preset, preset_names};
use toonwater::engine::sim::Simulation;
use toonwater::engine::surface::{SurfaceParams, checks, extract};

type Failure = Box<dyn std::error::Error>;

fn main() -> Result<(), Failure> {
    let dir = std::env::args()
        .nth(1)
        .ok_or("usage: sample_glbs OUT_DIR [FRAMES]")?;
    let frames: u32 = std::env::args().nth(2).map_or(Ok(20), |f| f.parse())?;
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir)?;
    let spacing = 0.025;
    let params = SurfaceParams::for_spacing(spacing);
    let ball: Vec<Vec3> = dam_break::dam_break_frame(100_000, spacing)
        .into_iter()
        .filter(|p| p.distance(Vec3::new(0.3, 0.3, 0.3)) < 0.2)
        .collect();
    let swirl: Vec<Vec3> = ball.iter().map(|p| Vec3::new(-p.y, p.x, 0.5)).collect();
    let samples = [
        ("empty.glb", Mesh::default()),
        ("ball_speeds.glb", extract(&ball, Some(&swirl), &params)?),
        (
            "dam_break_100k.glb",
            extract(&dam_break::dam_break_frame(100_000, spacing), None, &params)?,
        ),
    ];
    let mut samples = Vec::from(samples.map(|(n, m)| (n.to_string(), m)));
    for name in preset_names() {
        let scene = preset(name).ok_or("a listed preset")?;
        let mut sim = Simulation::from_scene(&scene, &Limits::default())?;
        for _ in 0..frames {
            sim.step_frame()?;
        }
        let p = sim.particles();
        let params = SurfaceParams::for_spacing(sim.fluid().spacing);
        let mesh = extract(&p.position, Some(&p.velocity), &params)?;
        samples.push((format!("preset_{name}_frame{frames}.glb"), mesh));
    }
    for (name, mesh) in samples {
        let path = dir.join(name);
        std::fs::write(&path, encode_glb(&mesh)?)?;
        let closed = checks::edge_report(&mesh).is_closed_manifold() || mesh.is_empty();
        println!(
            "{}: {} vertices, {} triangles, closed manifold: {closed}",
            path.display(),
            mesh.vertex_count(),
            mesh.triangle_count()
        );
    }
    Ok(())
}
