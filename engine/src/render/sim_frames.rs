//! Real frames: presets simulated, meshed by marching cubes and rendered. These write
//! images to look at and time the paper's scene; the checks on real frames live in
//! `tests.rs`.

use image::RgbImage;

use super::*;
use crate::scene::{Limits, preset};
use crate::sim::Simulation;
use crate::surface::{SurfaceParams, extract};

/// Frames `frames` (ascending) of preset `name`, rendered from `view` at `w × h`.
fn preset_frames(name: &str, frames: &[u64], view: NamedView, w: u32, h: u32) -> Vec<RgbImage> {
    let scene = preset(name).expect("preset exists");
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).expect("valid preset");
    let rs = RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time());
    let cam = Camera::named(view, rs.domain_min, rs.domain_max, w, h);
    let params = SurfaceParams::for_spacing(sim.fluid().spacing);
    let rest = sim.fluid().rest_density;
    let mut out = Vec::new();
    for &f in frames {
        while sim.frame() < f {
            sim.step_frame().expect("steps");
        }
        let p = sim.particles();
        let mesh = extract(&p.position, Some(&p.velocity), &params).expect("surface");
        out.push(render_frame(&mesh, p, &rs, &cam, &Style::default(), rest).expect("renders"));
    }
    out
}

/// Writes real preset frames to `out/` for looking at:
/// `cargo test --release render::sim_frames::write_sim_previews -- --ignored`.
#[test]
#[ignore]
fn write_sim_previews() {
    std::fs::create_dir_all("out").expect("out dir");
    let frames: Vec<u64> = std::env::var("TW_FRAMES")
        .map(|s| s.split(',').filter_map(|f| f.parse().ok()).collect())
        .unwrap_or_else(|_| vec![20, 40, 70, 120]);
    let frames = &frames[..];
    let names = std::env::var("TW_PRESETS").unwrap_or_else(|_| "dam_break,drop,fountain".into());
    for name in names.split(',') {
        for view in [NamedView::ThreeQuarter, NamedView::Front] {
            let t = std::time::Instant::now();
            let imgs = preset_frames(name, frames, view, 960, 540);
            eprintln!("{name} {view:?}: {:?}", t.elapsed());
            for (f, img) in frames.iter().zip(imgs) {
                let png = encode_png(&img).expect("png");
                std::fs::write(format!("out/sim_{name}_{view:?}_{f:03}.png"), png).expect("write");
            }
        }
    }
}

/// Real-frame showcase images at 640×360 into `docs/`, and a strip of consecutive frames.
#[test]
#[ignore]
fn write_sim_showcase() {
    std::fs::create_dir_all("docs").expect("docs dir");
    for (name, frame) in [("dam_break", 45u64), ("drop", 45), ("fountain", 80)] {
        let img = preset_frames(name, &[frame], NamedView::ThreeQuarter, 640, 360).remove(0);
        let png = encode_png(&img).expect("png");
        std::fs::write(format!("docs/render_{name}_{frame:03}.png"), png).expect("write");
    }
    // A strip of four consecutive dam-break frames, side by side at 320×180.
    let frames: Vec<RgbImage> =
        preset_frames("dam_break", &[40, 41, 42, 43], NamedView::Front, 320, 180);
    let mut strip = RgbImage::new(320 * 4, 180);
    for (k, f) in frames.iter().enumerate() {
        image::imageops::replace(&mut strip, f, 320 * k as i64, 0);
    }
    std::fs::write(
        "docs/render_dam_break_strip_040_043.png",
        encode_png(&strip).expect("png"),
    )
    .expect("write");
}

/// The paper's scene end to end: one frame's simulation + mesh + 1280×720 PNG, timed
/// (a measurement to print, not a check):
/// `cargo test --release render::sim_frames::paper_scene_end_to_end -- --ignored --nocapture`.
#[test]
#[ignore]
fn paper_scene_end_to_end() {
    let scene = preset("paper").expect("preset exists");
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).expect("valid preset");
    let rs = RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time());
    let cam = Camera::named(
        NamedView::ThreeQuarter,
        rs.domain_min,
        rs.domain_max,
        1280,
        720,
    );
    let params = SurfaceParams::for_spacing(sim.fluid().spacing);
    let rest = sim.fluid().rest_density;
    for _ in 0..30 {
        sim.step_frame().expect("steps");
    }
    let (mut t_sim, mut t_mesh, mut t_render) = (0.0, 0.0, 0.0);
    let n = 20;
    for _ in 0..n {
        let t = std::time::Instant::now();
        sim.step_frame().expect("steps");
        let t1 = t.elapsed().as_secs_f64();
        let p = sim.particles();
        let mesh = extract(&p.position, Some(&p.velocity), &params).expect("surface");
        let t2 = t.elapsed().as_secs_f64();
        let img = render_frame(&mesh, p, &rs, &cam, &Style::default(), rest).expect("renders");
        let png = encode_png(&img).expect("png");
        let t3 = t.elapsed().as_secs_f64();
        assert!(!png.is_empty());
        (t_sim, t_mesh, t_render) = (t_sim + t1, t_mesh + t2 - t1, t_render + t3 - t2);
    }
    let total = (t_sim + t_mesh + t_render) / n as f64;
    eprintln!(
        "paper scene, {} particles: sim {:.1} ms, mesh {:.1} ms, render+png {:.1} ms per frame: {:.1} frames/s",
        sim.particles().len(),
        t_sim / n as f64 * 1e3,
        t_mesh / n as f64 * 1e3,
        t_render / n as f64 * 1e3,
        1.0 / total
    );
}
