//! Showcase frames without re-simulating: `ckpt` simulates a preset once and writes a
//! checkpoint per frame; `draw` renders frames from those checkpoints, so a change to the
//! renderer is looked at in seconds instead of the minutes the simulation takes.
//!
//! ```sh
//! cargo run --release -p toonwater-engine --example showcase_frames -- ckpt breaking_wave 44 49 ckpt
//! cargo run --release -p toonwater-engine --example showcase_frames -- draw breaking_wave ckpt front 1920 1080 45,48 out
//! ```
//!
//! `crop` cuts a region out of a PNG (to look at strokes at full size) and `strip FACTOR`
//! puts frames side by side, each downscaled FACTOR times (the docs' strips).

use std::error::Error;
use std::path::Path;

use toonwater_engine::pipeline::{CameraSpec, FramePipeline, Outputs};
use toonwater_engine::render::{NamedView, RenderScene};
use toonwater_engine::scene::{Limits, preset, validate};
use toonwater_engine::sim::Simulation;

fn usage() -> ! {
    eprintln!(
        "usage: showcase_frames ckpt PRESET FIRST LAST DIR\n       \
         showcase_frames draw PRESET DIR VIEW|scene WIDTH HEIGHT F1,F2,.. OUT\n       \
         showcase_frames crop IN X Y W H OUT\n       \
         showcase_frames strip FACTOR OUT IN1 IN2 .."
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
            let (width, height): (u32, u32) = (args[4].parse()?, args[5].parse()?);
            // VIEW `scene`: the preset's own shot as it is now (the checkpoint keeps the
            // scene it was written with), resolved as a frame of the preset would be.
            let camera = if args[3] == "scene" {
                let scene = preset(name).unwrap_or_else(|| usage());
                let fluid = validate(&scene, &limits)?.fluid;
                let spec = CameraSpec::Scene { width, height };
                CameraSpec::Fixed(spec.resolve(&RenderScene::from_scene(&scene, &fluid, 0.0)))
            } else {
                let view = NamedView::parse(&args[3]).unwrap_or_else(|| usage());
                CameraSpec::Named {
                    view,
                    width,
                    height,
                }
            };
            std::fs::create_dir_all(out)?;
            for f in args[6].split(',') {
                let frame: u64 = f.parse()?;
                let bytes = std::fs::read(checkpoint_path(dir, name, frame))?;
                let sim = Simulation::from_checkpoint(&bytes, &limits)?;
                let mut pipeline = FramePipeline::new(sim);
                pipeline.spec_mut().camera = camera.clone();
                let t = std::time::Instant::now();
                let png = pipeline.draw(Outputs::PNG)?.png.ok_or("no png")?;
                let file = Path::new(out).join(format!("{name}_{frame:03}_{width}.png"));
                std::fs::write(&file, png)?;
                eprintln!("{} in {:?}", file.display(), t.elapsed());
            }
            Ok(())
        }
        Some("crop") if args.len() == 7 => {
            let nums: Vec<u32> = args[2..6]
                .iter()
                .map(|a| a.parse())
                .collect::<Result<_, _>>()?;
            let img = image::open(&args[1])?.to_rgb8();
            let part = image::imageops::crop_imm(&img, nums[0], nums[1], nums[2], nums[3]);
            part.to_image().save(&args[6])?;
            Ok(())
        }
        Some("strip") if args.len() >= 4 => {
            // strip FACTOR OUT IN1 IN2 ...: the frames downscaled by FACTOR, side by side.
            let factor: u32 = args[1].parse()?;
            let frames = args[3..]
                .iter()
                .map(|f| {
                    let img = image::open(f)?.to_rgb8();
                    let (w, h) = (img.width() / factor, img.height() / factor);
                    let filter = image::imageops::FilterType::Triangle;
                    Ok(image::imageops::resize(&img, w, h, filter))
                })
                .collect::<Result<Vec<_>, Box<dyn Error>>>()?;
            let (w, h) = (frames[0].width(), frames[0].height());
            let mut strip = image::RgbImage::new(w * frames.len() as u32, h);
            for (k, f) in frames.iter().enumerate() {
                image::imageops::replace(&mut strip, f, (w * k as u32).into(), 0);
            }
            std::fs::write(&args[2], toonwater_engine::render::encode_png(&strip)?)?;
            Ok(())
        }
        _ => usage(),
    }
}
