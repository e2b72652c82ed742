//! Quickstart: load a preset, step it, and write its surface as `.glb` and a cartoon frame
//! as PNG, through the frame pipeline.
//!
//! `cargo run --release -p toonwater-engine --example quickstart -- [PRESET] [FRAMES] [OUT]`
//! (defaults: `dam_break`, 30 frames, the current folder).

use std::path::PathBuf;

use toonwater_engine::pipeline::{FramePipeline, Outputs};
use toonwater_engine::scene::{Limits, Scene};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "dam_break".into());
    let frames: u64 = args.next().map_or(Ok(30), |f| f.parse())?;
    let out = PathBuf::from(args.next().unwrap_or_else(|| ".".into()));

    let scene = Scene::load(&name)?;
    let mut pipeline = FramePipeline::from_scene(&scene, &Limits::default())?;
    for _ in 0..frames {
        pipeline.advance()?;
    }
    let frame = pipeline.draw(Outputs::GLB.and(Outputs::PNG))?;

    let (glb, png) = (frame.glb.unwrap_or_default(), frame.png.unwrap_or_default());
    std::fs::write(out.join(format!("{name}_{frames:03}.glb")), &glb)?;
    std::fs::write(out.join(format!("{name}_{frames:03}.png")), &png)?;
    println!(
        "{name} frame {frames}: {} particles, {} kB .glb, {} kB PNG in {}",
        pipeline.particles().len(),
        glb.len() / 1000,
        png.len() / 1000,
        out.display()
    );
    Ok(())
}
