//! End-to-end renderer tests on synthetic frames: determinism, coherence, strokes that
//! follow the flow and hide behind things, golden images, and the preview writer.

use glam::{Vec2, Vec3};
use image::RgbImage;

use super::synthetic::{self, REST_DENSITY, SyntheticFrame};
use super::*;
use crate::sim::Particles;

/// The repository's `docs/` folder, where the showcase writers put their images.
const DOCS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs");

fn camera(f: &SyntheticFrame, view: NamedView, w: u32, h: u32) -> Camera {
    Camera::named(view, f.scene.domain_min, f.scene.domain_max, w, h)
}

fn render(f: &SyntheticFrame, view: NamedView, w: u32, h: u32, style: &Style) -> RgbImage {
    let cam = camera(f, view, w, h);
    render_frame(&f.mesh, &f.particles, &f.scene, &cam, style, REST_DENSITY).expect("renders")
}

fn in_pool<T: Send>(threads: usize, job: impl FnOnce() -> T + Send) -> T {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
    pool.expect("thread pool").install(job)
}

/// Pixels whose largest channel difference exceeds `threshold`.
pub(super) fn differing(a: &RgbImage, b: &RgbImage, threshold: u8) -> Vec<(u32, u32)> {
    a.enumerate_pixels()
        .filter(|&(x, y, p)| {
            let q = b.get_pixel(x, y);
            (0..3).any(|c| p[c].abs_diff(q[c]) > threshold)
        })
        .map(|(x, y, _)| (x, y))
        .collect()
}

fn centroid(px: &[(u32, u32)]) -> Vec2 {
    let sum = px
        .iter()
        .fold(Vec2::ZERO, |s, &(x, y)| s + Vec2::new(x as f32, y as f32));
    sum / px.len().max(1) as f32
}

#[test]
fn png_is_byte_identical_at_1_and_2_threads_and_across_runs() {
    let f = synthetic::dam_break(120, 0.45);
    let style = Style::default();
    let png = |threads| {
        in_pool(threads, || {
            encode_png(&render(&f, NamedView::ThreeQuarter, 320, 180, &style))
        })
        .expect("png")
    };
    let one = png(1);
    assert!(one == png(2), "1 and 2 threads differ");
    // A renderer reusing its buffers across frames and sizes makes the same bytes.
    let mut renderer = Renderer::new();
    let cam = camera(&f, NamedView::ThreeQuarter, 320, 180);
    let small = camera(&f, NamedView::Front, 64, 48);
    for c in [&cam, &small, &cam] {
        let img = renderer.render(&f.mesh, &f.particles, &f.scene, c, &style, REST_DENSITY);
        let direct = render_frame(&f.mesh, &f.particles, &f.scene, c, &style, REST_DENSITY);
        assert!(
            img.expect("renders") == direct.expect("renders"),
            "reused buffers differ"
        );
    }
    assert!(one == png(2), "two runs on 2 threads differ");
    assert!(one == png(1), "two runs on 1 thread differ");
}

#[test]
fn image_sizes_outside_16_to_4096_are_refused_naming_the_field() {
    let f = synthetic::calm_tank(8, 0.0);
    let style = Style::default();
    for (w, h, field) in [(15, 64, "width"), (64, 4097, "height"), (5000, 64, "width")] {
        let cam = camera(&f, NamedView::Front, w, h);
        let err = render_frame(&f.mesh, &f.particles, &f.scene, &cam, &style, REST_DENSITY)
            .expect_err("size refused");
        assert!(matches!(err, RenderError::ImageSize { .. }), "{err}");
        assert!(err.to_string().contains(field), "{err}");
    }
}

#[test]
fn inconsistent_mesh_and_particles_are_refused() {
    let mut f = synthetic::calm_tank(8, 0.0);
    let cam = camera(&f, NamedView::Front, 64, 64);
    let style = Style::default();
    f.particles.id.pop();
    let err = render_frame(&f.mesh, &f.particles, &f.scene, &cam, &style, REST_DENSITY);
    assert!(matches!(err, Err(RenderError::Particles(_))));
    f.particles = Particles::default();
    f.mesh.indices.push([0, 1, u32::MAX]);
    let err = render_frame(&f.mesh, &f.particles, &f.scene, &cam, &style, REST_DENSITY);
    assert!(matches!(err, Err(RenderError::Mesh(_))));
}

#[test]
fn resting_tank_frames_1_60_s_apart_differ_in_under_half_a_percent_of_pixels() {
    let style = Style::default();
    let dt = 1.0 / 60.0;
    let a = synthetic::calm_tank(160, 0.0);
    // The next frame: the swell advanced a little, every particle moved by v·dt.
    let mut b = synthetic::calm_tank(160, 0.5 * dt);
    for (p, v) in b.particles.position.iter_mut().zip(&b.particles.velocity) {
        *p += *v * dt;
    }
    let (ia, ib) = (
        render(&a, NamedView::Front, 640, 360, &style),
        render(&b, NamedView::Front, 640, 360, &style),
    );
    let ripple_pixels = differing(
        &ia,
        &render(
            &a,
            NamedView::Front,
            640,
            360,
            &Style {
                ripples: false,
                ..style.clone()
            },
        ),
        8,
    );
    assert!(
        ripple_pixels.len() > 800,
        "the tank must show ripples: {}",
        ripple_pixels.len()
    );
    // "Differ" means visibly: a channel by more than 10% (anti-aliased edges of strokes
    // moving by a fraction of a pixel change by less).
    let changed = differing(&ia, &ib, 25).len() as f32 / (640.0 * 360.0);
    eprintln!("resting tank: {:.3}% of pixels changed", changed * 100.0);
    assert!(changed < 0.005, "{:.3}% of pixels changed", changed * 100.0);
}

/// A calm tank with one particle at `at`, moving at `velocity`.
fn one_anchor(at: Vec3, velocity: Vec3) -> SyntheticFrame {
    let mut f = synthetic::calm_tank(120, 0.0);
    f.particles = Particles {
        position: vec![at],
        velocity: vec![velocity],
        density: vec![REST_DENSITY],
        id: vec![7],
    };
    f
}

/// Screen displacement of the stroke on one anchor moved by `step`, and of its projection.
fn stroke_shift(style: &Style, at: Vec3, velocity: Vec3, step: Vec3) -> (Vec2, Vec2) {
    let bare = {
        let mut f = one_anchor(at, velocity);
        f.particles = Particles::default();
        render(&f, NamedView::Top, 400, 240, style)
    };
    let a = render(&one_anchor(at, velocity), NamedView::Top, 400, 240, style);
    let b = render(
        &one_anchor(at + step, velocity),
        NamedView::Top,
        400,
        240,
        style,
    );
    let (da, db) = (differing(&bare, &a, 8), differing(&bare, &b, 8));
    assert!(
        da.len() > 20 && db.len() > 20,
        "no stroke drawn: {} {}",
        da.len(),
        db.len()
    );
    let view = camera(&one_anchor(at, velocity), NamedView::Top, 400, 240).view();
    let (pa, _) = view.project(at).expect("visible");
    let (pb, _) = view.project(at + step).expect("visible");
    (centroid(&db) - centroid(&da), pb - pa)
}

#[test]
fn strokes_follow_their_anchor_particles() {
    let at = Vec3::new(0.45, 0.22, 0.21);
    let step = Vec3::new(0.06, -0.04, 0.0);
    let ripples = Style {
        ripple_density: 1e5,
        crests: false,
        foam: false,
        curls: false,
        ..Style::default()
    };
    let (moved, expected) = stroke_shift(&ripples, at, Vec3::ZERO, step);
    assert!(
        (moved - expected).length() < 1.5,
        "ripple moved {moved}, anchor {expected}"
    );
    let crests = Style {
        crest_density: 1e5,
        ripples: false,
        foam: false,
        curls: false,
        ..Style::default()
    };
    let (moved, expected) = stroke_shift(&crests, at, Vec3::new(2.0, 0.0, 0.5), step);
    assert!(
        (moved - expected).length() < 1.5,
        "crest moved {moved}, anchor {expected}"
    );
}

#[test]
fn strokes_are_hidden_behind_nearer_surfaces() {
    let style = Style {
        ripple_density: 1e5,
        crest_density: 1e5,
        foam: false,
        curls: false,
        ..Style::default()
    };
    let at = Vec3::new(0.45, 0.22, 0.21);
    let mut f = one_anchor(at, Vec3::new(2.0, 0.0, 0.0));
    // A sphere floating beside the anchor hides one end of its strokes from the top.
    f.scene.obstacles.push(ObstacleShape::Sphere {
        center: at + Vec3::new(0.04, 0.0, 0.12),
        radius: 0.025,
    });
    let cam = camera(&f, NamedView::Top, 400, 240);
    let frame = |f: &SyntheticFrame| {
        render_passes(&f.mesh, &f.particles, &f.scene, &cam, &style, REST_DENSITY).expect("renders")
    };
    let (with, g) = frame(&f);
    f.particles = Particles::default();
    let (without, _) = frame(&f);
    let mut changed = 0;
    for (i, (a, b)) in with.iter().zip(&without).enumerate() {
        if (0..3).any(|c| a[c].abs_diff(b[c]) > 5) {
            changed += 1;
            assert!(
                g.object[i] < raster::object::OBSTACLE,
                "stroke drawn over the sphere at pixel {i}"
            );
        }
    }
    assert!(
        changed > 50,
        "strokes must show around the sphere: {changed}"
    );
}

/// Golden image of a fixed frame. After an intended change, regenerate with
/// `TOONWATER_UPDATE_GOLDEN=1 cargo test --release -p toonwater-engine render::tests::golden`, look at the new
/// image, and commit it.
#[test]
fn golden_dam_break_three_quarter() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/golden/render_dam_break_three_quarter.png"
    );
    let img = render(
        &synthetic::dam_break(120, 0.45),
        NamedView::ThreeQuarter,
        320,
        180,
        &Style::default(),
    );
    if std::env::var_os("TOONWATER_UPDATE_GOLDEN").is_some() {
        std::fs::write(path, encode_png(&img).expect("png")).expect("write golden");
    }
    let golden = image::open(path)
        .expect("golden image (see the doc comment to create it)")
        .to_rgb8();
    assert_eq!(golden.dimensions(), img.dimensions());
    // Small tolerance: a few pixels may flip with float rounding across platforms.
    let off = differing(&golden, &img, 24).len() as f32 / (320.0 * 180.0);
    assert!(
        off < 0.002,
        "{:.3}% of pixels differ from the golden image",
        off * 100.0
    );
}

/// Writes preview frames to `out/` for looking at:
/// `cargo test --release -p toonwater-engine --lib render::tests::write_previews -- --ignored`.
#[test]
#[ignore]
fn write_previews() {
    std::fs::create_dir_all("out").expect("out dir");
    let style = Style::default();
    let frames = [
        ("calm", synthetic::calm_tank(200, 0.0)),
        ("dam", synthetic::dam_break(200, 0.45)),
        ("drop", synthetic::drop(200)),
    ];
    for (name, f) in &frames {
        for view in [NamedView::Front, NamedView::ThreeQuarter, NamedView::Top] {
            let img = render(f, view, 960, 540, &style);
            let png = encode_png(&img).expect("png");
            std::fs::write(format!("out/{name}_{view:?}.png"), png).expect("write");
        }
    }
    // The simulated resting tank and its marching-cubes surface.
    let sim = settled_tank(240);
    let scene = RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time());
    let cam = Camera::named(
        NamedView::ThreeQuarter,
        scene.domain_min,
        scene.domain_max,
        960,
        540,
    );
    let p = sim.particles();
    let img = render_frame(
        &resting_surface(p, &scene),
        p,
        &scene,
        &cam,
        &style,
        REST_DENSITY,
    );
    let img = img.expect("renders");
    std::fs::write("out/sim_resting_tank.png", encode_png(&img).expect("png")).expect("write");
    let crop = image::imageops::crop_imm(&img, 600, 340, 160, 90).to_image();
    let big = image::imageops::resize(&crop, 640, 360, image::imageops::FilterType::Nearest);
    std::fs::write(
        "out/sim_resting_tank_zoom.png",
        encode_png(&big).expect("png"),
    )
    .expect("write");
    // A close look at crests and foam: the middle of a large three-quarter frame.
    let img = render(&frames[1].1, NamedView::ThreeQuarter, 1920, 1080, &style);
    let crop = image::imageops::crop_imm(&img, 640, 360, 640, 360).to_image();
    std::fs::write("out/dam_crest_crop.png", encode_png(&crop).expect("png")).expect("write");
}

/// Prints the best time of each pass over 25 frames of the bench's 300k-triangle frame, on
/// 1 and 2 threads (a profiling aid, not a check):
/// `cargo test --release -p toonwater-engine --lib render::tests::stage_timings -- --ignored --nocapture`.
#[test]
#[ignore]
fn stage_timings() {
    use std::time::Instant;
    let f = synthetic::dam_break(548, 0.45);
    let style = Style::default();
    let cam = camera(&f, NamedView::ThreeQuarter, 1280, 720);
    let view = cam.view();
    for threads in [1, 2] {
        let mut best = [f64::INFINITY; 10];
        in_pool(threads, || {
            for _ in 0..25 {
                let mut ts = vec![Instant::now()];
                let scenery = scenery::build(&f.scene);
                let parts = [
                    setup::Part {
                        positions: &scenery.positions,
                        normals: &scenery.normals,
                        indices: &scenery.indices,
                        objects: &scenery.objects,
                        two_sided: false,
                        water: false,
                    },
                    setup::Part {
                        positions: &f.mesh.positions,
                        normals: &f.mesh.normals,
                        indices: &f.mesh.indices,
                        objects: &[1],
                        two_sided: true,
                        water: true,
                    },
                ];
                let tris = setup::setup(&view, &parts);
                ts.push(Instant::now());
                let g = raster::rasterize(&tris, 1280, 720);
                ts.push(Instant::now());
                let shader = shade::Shader::new(&style, 1.0);
                let mut colour = shade::shade(&g, &view, &shader);
                ts.push(Instant::now());
                let anchors = anchor::surface_anchors(&f.particles, &g, &view, 0.02);
                ts.push(Instant::now());
                let mut canvas = draw::Canvas {
                    colour: &mut colour,
                    g: &g,
                };
                ripples::draw_ripples(&mut canvas, &anchors, &view, &style, 1.0, 0.015);
                ts.push(Instant::now());
                outline::draw_outlines(
                    &g,
                    &mut colour,
                    &shader,
                    &outline::OutlineParams::new(&style, 720).expect("outlines on"),
                    None,
                );
                ts.push(Instant::now());
                let mut discs = Vec::new();
                let bulk = foam::Bulk::new(&f.particles, REST_DENSITY, 0.55, 0.015);
                crests::crest_discs(&anchors, &bulk, &view, &style, (1.0, 0.015), &mut discs);
                let sizes = (0.015, REST_DENSITY);
                foam::foam_discs(&f.particles, (&g, &bulk), &view, &style, sizes, &mut discs);
                let mut canvas = draw::Canvas {
                    colour: &mut colour,
                    g: &g,
                };
                draw::blobs(
                    &mut canvas,
                    &discs,
                    1.5,
                    Vec3::ONE,
                    Vec3::ZERO,
                    draw::DepthTest {
                        tolerance: 0.02,
                        water_only: false,
                    },
                );
                ts.push(Instant::now());
                let img = to_image(colour.into_flattened(), 1280, 720);
                ts.push(Instant::now());
                let _ = encode_png(&img);
                ts.push(Instant::now());
                for k in 1..ts.len() {
                    best[k - 1] = best[k - 1].min((ts[k] - ts[k - 1]).as_secs_f64() * 1e3);
                }
            }
        });
        eprintln!(
            "{threads} threads, best ms: setup {:.1} raster {:.1} shade {:.1} anchors {:.1} ripples {:.1} outline {:.1} blobs {:.1} image {:.1} png {:.1} | sum {:.1}",
            best[0],
            best[1],
            best[2],
            best[3],
            best[4],
            best[5],
            best[6],
            best[7],
            best[8],
            best[..9].iter().sum::<f64>()
        );
    }
}

/// Regenerates the synthetic showcase frames in `docs/`:
/// `cargo test --release -p toonwater-engine --lib render::tests::write_showcase -- --ignored`.
#[test]
#[ignore]
fn write_showcase() {
    let style = Style::default();
    let shots = [
        (
            "render_dam_break_synthetic.png",
            synthetic::dam_break(300, 0.45),
            NamedView::ThreeQuarter,
        ),
        (
            "render_calm_tank_synthetic.png",
            synthetic::calm_tank(200, 0.0),
            NamedView::Front,
        ),
        (
            "render_drop_synthetic.png",
            synthetic::drop(300),
            NamedView::ThreeQuarter,
        ),
    ];
    std::fs::create_dir_all(DOCS).expect("docs dir");
    for (name, f, view) in &shots {
        let png = encode_png(&render(f, *view, 640, 360, &style)).expect("png");
        std::fs::write(format!("{DOCS}/{name}"), png).expect("write");
    }
}

/// The resting tank of the simulation tests at 1/60 s frames, settled for `frames` frames.
pub(super) fn settled_tank(frames: u32) -> crate::sim::Simulation {
    let scene: crate::scene::Scene = serde_json::from_value(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.4, 0.4, 0.3], "open_top": true },
        "fluid": { "clamp_pressure": true },
        "solver": { "frame_dt": 1.0 / 60.0 },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.4, 0.4, 0.082] }]
    }))
    .expect("scene parses");
    let limits = crate::scene::Limits::default();
    let mut sim = crate::sim::Simulation::from_scene(&scene, &limits).expect("valid");
    for _ in 0..frames {
        sim.step_frame().expect("steps");
    }
    sim
}

/// The marching-cubes surface of a simulation's particles, with the surface stage's
/// defaults for its spacing.
pub(super) fn resting_surface(p: &Particles, scene: &RenderScene) -> crate::mesh::Mesh {
    let params = crate::surface::SurfaceParams::for_spacing(scene.particle_spacing);
    crate::surface::extract(&p.position, Some(&p.velocity), &params).expect("surface")
}

#[test]
fn simulated_resting_tank_frames_differ_in_under_half_a_percent_of_pixels() {
    let mut sim = settled_tank(240);
    let scene = RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time());
    let rest = sim.fluid().rest_density;
    let cam = Camera::named(
        NamedView::ThreeQuarter,
        scene.domain_min,
        scene.domain_max,
        640,
        360,
    );
    let style = Style::default();
    let frame = |sim: &crate::sim::Simulation| {
        let p = sim.particles();
        render_frame(&resting_surface(p, &scene), p, &scene, &cam, &style, rest).expect("renders")
    };
    let mut prev = frame(&sim);
    let bare = {
        let p = sim.particles();
        let plain = Style {
            ripples: false,
            crests: false,
            foam: false,
            curls: false,
            ..style.clone()
        };
        render_frame(&resting_surface(p, &scene), p, &scene, &cam, &plain, rest).expect("renders")
    };
    assert!(
        differing(&prev, &bare, 8).len() > 300,
        "the resting tank must show ripples"
    );
    for _ in 0..5 {
        sim.step_frame().expect("steps");
        let next = frame(&sim);
        let changed = differing(&prev, &next, 25).len() as f32 / (640.0 * 360.0);
        eprintln!(
            "simulated resting tank: {:.3}% of pixels changed",
            changed * 100.0
        );
        assert!(changed < 0.005, "{:.3}% of pixels changed", changed * 100.0);
        prev = next;
    }
}

#[test]
fn simulated_dam_break_frame_is_byte_identical_at_1_and_2_threads() {
    let scene = crate::scene::preset("dam_break").expect("preset");
    let limits = crate::scene::Limits::default();
    let mut sim = crate::sim::Simulation::from_scene(&scene, &limits).expect("valid");
    for _ in 0..30 {
        sim.step_frame().expect("steps");
    }
    let rs = RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time());
    let p = sim.particles();
    let mesh = resting_surface(p, &rs);
    assert!(
        mesh.triangle_count() > 1000,
        "{} triangles",
        mesh.triangle_count()
    );
    let cam = Camera::named(
        NamedView::ThreeQuarter,
        rs.domain_min,
        rs.domain_max,
        480,
        270,
    );
    let style = Style::default();
    let png = |threads| {
        in_pool(threads, || {
            let img = render_frame(&mesh, p, &rs, &cam, &style, sim.fluid().rest_density);
            encode_png(&img.expect("renders"))
        })
        .expect("png")
    };
    assert!(png(1) == png(2), "1 and 2 threads differ on a real frame");
}
