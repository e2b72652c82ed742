//! The pipeline against the stages called one by one (same bytes, frame after frame, with
//! the overlapped step and on a copied-out snapshot), and real preset frames written to
//! look at and timed (ignored: they are for people, not checks).

use image::RgbImage;

use super::*;
use crate::export::encode_glb;
use crate::mesh::Mesh;
use crate::render::{NamedView, RenderScene, Style, encode_png, render_frame};
use crate::scene::preset;
use crate::surface::{SurfaceParams, extract};

/// The repository's `docs/` folder, where the showcase writers put their images.
const DOCS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs");

/// Every output at once.
const ALL: Outputs = Outputs {
    particles: true,
    mesh: true,
    glb: true,
    image: true,
    png: true,
};

/// A small dam break with a paddle moving through it (so the scenery changes from frame
/// to frame), a few hundred particles.
fn small_scene() -> Scene {
    serde_json::from_value(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.4, 0.12, 0.3] },
        "fluid": { "particle_spacing": 0.02, "kernel_ratio": 2.0, "viscosity": 0.05 },
        "solver": { "method": "muller2003", "frame_dt": 0.01, "max_substeps": 128 },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.14, 0.12, 0.2] }],
        "obstacles": [{
            "shape": "box", "min": [0.2, 0.0, 0.0], "max": [0.23, 0.12, 0.1],
            "motion": { "velocity": [0.5, 0.0, 0.0], "start": 0.0, "stop": 0.2 }
        }]
    }))
    .expect("a valid scene")
}

fn small_pipeline() -> FramePipeline {
    let mut p = FramePipeline::from_scene(&small_scene(), &Limits::default()).expect("valid");
    p.spec_mut().camera = CameraSpec::Named {
        view: NamedView::Front,
        width: 96,
        height: 64,
    };
    p
}

/// The current frame of `sim` through each stage by hand, with fresh buffers:
/// (mesh, glb, image, png).
fn by_hand(sim: &Simulation, spec: &FrameSpec) -> (Mesh, Vec<u8>, RgbImage, Vec<u8>) {
    let p = sim.particles();
    let velocities = spec.speeds.then_some(p.velocity.as_slice());
    let mesh = extract(&p.position, velocities, &spec.surface).expect("surface");
    let glb = encode_glb(&mesh).expect("glb");
    let rs = RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time());
    let cam = spec.camera.resolve(&rs);
    let rest = sim.fluid().rest_density;
    let image = render_frame(&mesh, p, &rs, &cam, &spec.style, rest).expect("renders");
    let png = encode_png(&image).expect("png");
    (mesh, glb, image, png)
}

#[test]
fn every_output_is_the_bytes_of_the_stages_called_by_hand() {
    let mut pipeline = small_pipeline();
    for _ in 0..4 {
        let out = pipeline.draw(ALL).expect("draws");
        let (mesh, glb, image, png) = by_hand(pipeline.simulation(), pipeline.spec());
        assert!(!mesh.is_empty());
        assert_eq!(out.particles.as_ref(), Some(pipeline.particles()));
        assert_eq!(out.mesh, Some(mesh));
        assert_eq!(out.glb, Some(glb));
        assert_eq!(out.image, Some(image));
        assert_eq!(out.png, Some(png));
        // An image alone is drawn from a mesh made without speeds (the image reads none):
        // the same bytes as with them.
        let alone = pipeline.draw(Outputs::PNG).expect("draws");
        assert_eq!(alone.png, out.png);
        pipeline.recycle(out.image.expect("asked for"));
        pipeline.advance().expect("steps");
    }
}

#[test]
fn drawing_while_the_next_frame_steps_changes_no_byte() {
    let (mut plain, mut overlapped) = (small_pipeline(), small_pipeline());
    for frame in 0..4 {
        let more = frame < 3;
        let a = plain.draw(ALL).expect("draws");
        if more {
            plain.advance().expect("steps");
        }
        let (b, step) = overlapped
            .draw_and_advance(ALL, more)
            .expect("draws and steps");
        if !more {
            assert!(step.is_zero(), "no step, no step time");
        }
        assert_eq!(a.particles, b.particles);
        assert_eq!(a.glb, b.glb);
        assert_eq!(a.png, b.png);
        assert_eq!(plain.frame(), overlapped.frame());
        assert_eq!(plain.particles(), overlapped.particles());
    }
}

#[test]
fn a_frame_renderer_draws_a_copied_snapshot_like_the_pipeline() {
    let mut pipeline = small_pipeline();
    let mut renderer = FrameRenderer::new();
    for _ in 0..3 {
        pipeline.advance().expect("steps");
        let sim = pipeline.simulation();
        let snapshot = sim.particles().clone();
        let input = FrameInput::new(&snapshot, sim.scene(), sim.fluid(), sim.time());
        let spec = pipeline.spec().clone();
        let mine = renderer.draw(&input, &spec, Outputs::PNG).expect("draws");
        let theirs = pipeline.draw(Outputs::PNG).expect("draws");
        assert!(mine.png.is_some());
        assert_eq!(mine.png, theirs.png);
    }
}

#[test]
fn only_what_was_asked_for_is_made() {
    let mut pipeline = small_pipeline();
    let none = pipeline.draw(Outputs::NONE).expect("nothing to do");
    assert!(none.particles.is_none() && none.mesh.is_none() && none.png.is_none());
    assert_eq!(none.times, StageTimes::default());
    let glb = pipeline.draw(Outputs::GLB).expect("draws");
    assert!(glb.glb.is_some() && glb.mesh.is_none() && glb.image.is_none());
    assert!(glb.png.is_none() && glb.times.render.is_zero());
    pipeline.spec_mut().speeds = false;
    let mesh = pipeline.draw(Outputs::MESH).expect("draws").mesh;
    assert_eq!(mesh.expect("asked for").speeds, None);
}

#[test]
fn stage_errors_come_through_unchanged() {
    let mut pipeline = small_pipeline();
    pipeline.spec_mut().camera = CameraSpec::Named {
        view: NamedView::Front,
        width: 8,
        height: 64,
    };
    let err = pipeline.draw(Outputs::PNG).expect_err("8 px is too narrow");
    assert!(matches!(
        err,
        PipelineError::Render(crate::render::RenderError::ImageSize { field: "width", .. })
    ));
    pipeline.spec_mut().surface.cell_size = -1.0;
    let err = pipeline.draw(Outputs::GLB).expect_err("a negative cell");
    assert!(matches!(err, PipelineError::Surface(_)), "{err}");
    assert!(err.to_string().contains("cell_size"), "{err}");
}

/// Frames `frames` (ascending) of preset `name`, rendered from `view` at `w × h`.
fn preset_frames(name: &str, frames: &[u64], view: NamedView, w: u32, h: u32) -> Vec<RgbImage> {
    let scene = preset(name).expect("preset exists");
    let mut pipeline = FramePipeline::from_scene(&scene, &Limits::default()).expect("valid");
    pipeline.spec_mut().camera = CameraSpec::Named {
        view,
        width: w,
        height: h,
    };
    let mut out = Vec::new();
    for &f in frames {
        pipeline.advance_to(f).expect("steps");
        let image = pipeline.draw(Outputs::IMAGE).expect("renders").image;
        out.push(image.expect("asked for"));
    }
    out
}

/// Writes real preset frames to `out/` for looking at:
/// `cargo test --release -p toonwater-engine --lib pipeline::tests::write_sim_previews -- --ignored`.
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
    std::fs::create_dir_all(DOCS).expect("docs dir");
    for (name, frame) in [("dam_break", 45u64), ("drop", 45), ("fountain", 80)] {
        let img = preset_frames(name, &[frame], NamedView::ThreeQuarter, 640, 360).remove(0);
        let png = encode_png(&img).expect("png");
        std::fs::write(format!("{DOCS}/render_{name}_{frame:03}.png"), png).expect("write");
    }
    // A strip of four consecutive dam-break frames, side by side at 320×180.
    let frames: Vec<RgbImage> =
        preset_frames("dam_break", &[40, 41, 42, 43], NamedView::Front, 320, 180);
    let mut strip = RgbImage::new(320 * 4, 180);
    for (k, f) in frames.iter().enumerate() {
        image::imageops::replace(&mut strip, f, 320 * k as i64, 0);
    }
    std::fs::write(
        format!("{DOCS}/render_dam_break_strip_040_043.png"),
        encode_png(&strip).expect("png"),
    )
    .expect("write");
}

/// The paper's scene end to end: one frame's simulation + mesh + 1280×720 PNG, timed
/// (a measurement to print, not a check):
/// `cargo test --release -p toonwater-engine --lib pipeline::tests::paper_scene_end_to_end -- --ignored --nocapture`.
#[test]
#[ignore]
fn paper_scene_end_to_end() {
    let scene = preset("paper").expect("preset exists");
    let mut pipeline = FramePipeline::from_scene(&scene, &Limits::default()).expect("valid");
    pipeline.advance_to(30).expect("steps");
    let (mut t_sim, mut t_mesh, mut t_render) = (0.0, 0.0, 0.0);
    let n = 20;
    for _ in 0..n {
        let t = std::time::Instant::now();
        pipeline.advance().expect("steps");
        t_sim += t.elapsed().as_secs_f64();
        let out = pipeline.draw(Outputs::PNG).expect("renders");
        assert!(!out.png.expect("asked for").is_empty());
        t_mesh += out.times.surface.as_secs_f64();
        t_render += (out.times.render + out.times.png).as_secs_f64();
    }
    let total = (t_sim + t_mesh + t_render) / n as f64;
    eprintln!(
        "paper scene, {} particles: sim {:.1} ms, mesh {:.1} ms, render+png {:.1} ms per frame: {:.1} frames/s",
        pipeline.particles().len(),
        t_sim / n as f64 * 1e3,
        t_mesh / n as f64 * 1e3,
        t_render / n as f64 * 1e3,
        1.0 / total
    );
}

/// The default spec is the surface's documented defaults with speeds on.
#[test]
fn the_default_spec_is_the_stages_defaults() {
    let spec = FrameSpec::for_spacing(0.02);
    assert_eq!(spec.surface, SurfaceParams::for_spacing(0.02));
    assert!(spec.speeds);
    assert_eq!(spec.style, Style::default());
    assert_eq!(spec.camera, CameraSpec::default());
}
