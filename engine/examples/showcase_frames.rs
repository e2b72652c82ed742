//! Showcase frames without re-simulating: `ckpt` simulates a preset once and writes a
//! checkpoint per frame; `draw` renders frames from those checkpoints, so a change to the
//! renderer is looked at in seconds instead of the minutes the simulation takes.
//!
//! ```sh
//! cargo run --release -p toonwater-engine --example showcase_frames -- ckpt breaking_wave 44 49 ckpt
//! cargo run --release -p toonwater-engine --example showcase_frames -- draw breaking_wave ckpt front 1920 1080 45,48 out
//! ```

use std::error::Error;
use std::path::Path;

use toonwater_engine::pipeline::{CameraSpec, FramePipeline, Outputs};
use toonwater_engine::render::NamedView;
use toonwater_engine::scene::{Limits, preset};
use toonwater_engine::sim::Simulation;

fn usage() -> ! {
    eprintln!(
        "usage: showcase_frames ckpt PRESET FIRST LAST DIR\n       \
         showcase_frames draw PRESET DIR VIEW WIDTH HEIGHT F1,F2,.. OUT"
    );
    std::process::exit(2)
}

fn checkpoint_path(dir: &str, name: &str, frame: u64) -> String {
    format!("{dir}/{name}_{frame:03}.ckpt")
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let limits = Limits::default();
    match args.first().map(String::as_str) {
        Some("ckpt") if args.len() == 5 => {
            let (name, dir) = (&args[1], &args[4]);
            let (first, last): (u64, u64) = (args[2].parse()?, args[3].parse()?);
            std::fs::create_dir_all(dir)?;
            let scene = preset(name).ok_or("no such preset")?;
            let mut sim = Simulation::from_scene(&scene, &limits)?;
            let t = std::time::Instant::now();
            while sim.frame() < last {
                sim.step_frame()?;
                eprintln!("{name} frame {} at {:?}", sim.frame(), t.elapsed());
                if sim.frame() >= first {
                    std::fs::write(checkpoint_path(dir, name, sim.frame()), sim.checkpoint()?)?;
                }
            }
            Ok(())
        }
        Some("draw") if args.len() == 8 => {
            let (name, dir, out) = (&args[1], &args[2], &args[7]);
            let view = match args[3].as_str() {
                "front" => NamedView::Front,
                "top" => NamedView::Top,
                "three_quarter" => NamedView::ThreeQuarter,
                _ => usage(),
            };
            let (width, height): (u32, u32) = (args[4].parse()?, args[5].parse()?);
            std::fs::create_dir_all(out)?;
            for f in args[6].split(',') {
                let frame: u64 = f.parse()?;
                let bytes = std::fs::read(checkpoint_path(dir, name, frame))?;
                let sim = Simulation::from_checkpoint(&bytes, &limits)?;
                let mut pipeline = FramePipeline::new(sim);
                pipeline.spec_mut().camera = CameraSpec::Named {
                    view,
                    width,
                    height,
                };
                let t = std::time::Instant::now();
                let png = pipeline.draw(Outputs::PNG)?.png.ok_or("no png")?;
                let file = Path::new(out).join(format!("{name}_{frame:03}_{width}.png"));
                std::fs::write(&file, png)?;
                eprintln!("{} in {:?}", file.display(), t.elapsed());
            }
            Ok(())
        }
        _ => usage(),
    }
}
