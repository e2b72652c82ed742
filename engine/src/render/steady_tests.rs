//! Steadiness of strokes and outlines on still water, and how long strokes live on moving
//! water: strict pixel counts (any change in any channel) between consecutive frames.

use std::collections::BTreeSet;

use super::tests::{differing, resting_surface, settled_tank};
use super::*;
use crate::sim::Simulation;

/// Width and height of the steadiness frames, pixels.
const SIZE: (u32, u32) = (1280, 720);

fn scene_camera(sim: &Simulation) -> (RenderScene, Camera) {
    let scene = RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time());
    let cam = Camera::named(
        NamedView::ThreeQuarter,
        scene.domain_min,
        scene.domain_max,
        SIZE.0,
        SIZE.1,
    );
    (scene, cam)
}

/// Renders the current frame of `sim` at [`SIZE`], three-quarter view.
fn frame(sim: &Simulation, style: &Style) -> RgbImage {
    let (scene, cam) = scene_camera(sim);
    let p = sim.particles();
    let mesh = resting_surface(p, &scene);
    render_frame(&mesh, p, &scene, &cam, style, sim.fluid().rest_density).expect("renders")
}

/// Fraction of pixels that differ at all (any channel by any amount).
fn strictly_changed(a: &RgbImage, b: &RgbImage) -> f32 {
    differing(a, b, 0).len() as f32 / (a.width() * a.height()) as f32
}

/// Issue 16: a resting tank at 1280×720 changes under 0.2 % of its pixels between
/// consecutive frames on average, counting any change in any channel (it was about
/// 0.85 %, nearly all ripple strokes redrawn a few levels differently around jiggling
/// particles), and no pair of frames over 0.3 %. One pair's count depends on the tank's
/// leftover slosh at that instant: a change of rounding alone (another particle order)
/// moves single pairs across 0.2 %, so the bound is on the mean of 8.
#[test]
fn resting_tank_at_720p_changes_under_a_fifth_of_a_percent_of_pixels_strictly() {
    // 15 s: with boundary particles the floor no longer stops the water dead as the
    // clamping wall did, so the slosh of the initial slump takes longer to die out; the
    // anisotropic surface follows the last of it more closely than the isotropic one.
    let mut sim = settled_tank(900);
    let style = Style::default();
    let mut prev = frame(&sim, &style);
    let plain = Style {
        ripples: false,
        ..style.clone()
    };
    assert!(
        differing(&prev, &frame(&sim, &plain), 8).len() > 3000,
        "the resting tank must show ripples"
    );
    let (mut worst, mut sum) = (0f32, 0f32);
    const PAIRS: usize = 8;
    for _ in 0..PAIRS {
        sim.step_frame().expect("steps");
        let next = frame(&sim, &style);
        let changed = strictly_changed(&prev, &next);
        (worst, sum) = (worst.max(changed), sum + changed);
        prev = next;
    }
    let mean = sum / PAIRS as f32;
    eprintln!(
        "resting tank at 720p: {:.3}% of pixels changed on average, at most {:.3}%",
        mean * 100.0,
        worst * 100.0
    );
    assert!(
        mean < 0.002,
        "{:.3}% of pixels changed on average",
        mean * 100.0
    );
    assert!(worst < 0.003, "{:.3}% of pixels changed", worst * 100.0);
}

/// The ids of the ripples and of the crests drawn on the current frame of `sim`.
fn drawn_strokes(sim: &Simulation, style: &Style) -> (BTreeSet<u32>, BTreeSet<u32>) {
    let (scene, cam) = scene_camera(sim);
    let p = sim.particles();
    let mesh = resting_surface(p, &scene);
    let rest = sim.fluid().rest_density;
    let (_, g) = render_passes(&mesh, p, &scene, &cam, style, rest).expect("renders");
    let view = cam.view();
    let s = scene.particle_spacing;
    let anchors = anchor::surface_anchors(p, &g, &view, SURFACE_TOLERANCE * s);
    let e = scene.extent();
    let ripples = ripples::drawn_ripples(&anchors, style, e, s);
    let crests = crests::drawn_crests(&anchors, style, e, s);
    (
        ripples.map(|(a, _)| a.id).collect(),
        crests.map(|(a, _)| a.id).collect(),
    )
}

/// Of the strokes in `a`, the fraction also in `b`.
fn survival(a: &BTreeSet<u32>, b: &BTreeSet<u32>) -> f32 {
    a.intersection(b).count() as f32 / a.len().max(1) as f32
}

/// Prints the fraction of strokes (by particle id) drawn in one frame of the moving
/// `dam_break` preset that are drawn again in the next (a measurement):
/// `cargo test --release -p toonwater-engine --lib render::steady_tests::report_stroke_survival -- --ignored --nocapture`.
#[test]
#[ignore]
fn report_stroke_survival_on_a_dam_break() {
    let scene = crate::scene::preset("dam_break").expect("preset");
    let mut sim = Simulation::from_scene(&scene, &crate::scene::Limits::default()).expect("ok");
    let style = Style::default();
    let (mut r_all, mut c_all, mut r_kept, mut c_kept) = (0, 0, 0.0, 0.0);
    let mut prev = None;
    for frame in 0..90 {
        sim.step_frame().expect("steps");
        if frame < 20 {
            continue;
        }
        let now = drawn_strokes(&sim, &style);
        if let Some((r, c)) = &prev {
            let (sr, sc) = (survival(r, &now.0), survival(c, &now.1));
            eprintln!(
                "frame {frame}: ripples {} survive {sr:.3}, crests {} survive {sc:.3}",
                r.len(),
                c.len()
            );
            r_all += r.len();
            c_all += c.len();
            r_kept += sr * r.len() as f32;
            c_kept += sc * c.len() as f32;
        }
        prev = Some(now);
    }
    eprintln!(
        "over frames 20..90: ripples survive {:.3} of {r_all}, crests {:.3} of {c_all}",
        r_kept / r_all.max(1) as f32,
        c_kept / c_all.max(1) as f32
    );
}

/// Prints, per pass, the strict fraction of pixels a resting tank changes between
/// consecutive frames and writes the changed pixels in magenta to `out/` (a diagnostic):
/// `cargo test --release -p toonwater-engine --lib render::steady_tests::report_resting -- --ignored --nocapture`.
#[test]
#[ignore]
fn report_resting_tank_changes_by_pass() {
    let mut sim = settled_tank(240);
    let full = Style::default();
    let off = |f: fn(&mut Style)| {
        let mut s = full.clone();
        f(&mut s);
        s
    };
    let variants = [
        ("full", full.clone()),
        ("no ripples", off(|s| s.ripples = false)),
        ("no outlines", off(|s| s.outline_width = 0.0)),
        ("no foam", off(|s| s.foam = false)),
        (
            "bare",
            off(|s| {
                (s.ripples, s.foam, s.crests, s.outline_width) = (false, false, false, 0.0);
            }),
        ),
    ];
    let mut prev: Vec<RgbImage> = variants.iter().map(|(_, s)| frame(&sim, s)).collect();
    std::fs::create_dir_all("out").expect("out dir");
    prev[0].save("out/steady_0.png").expect("save");
    for k in 1..=4 {
        sim.step_frame().expect("steps");
        for (i, (name, s)) in variants.iter().enumerate() {
            let next = frame(&sim, s);
            eprintln!(
                "frame {k} {name}: {:.3}%",
                100.0 * strictly_changed(&prev[i], &next)
            );
            if i == 0 {
                let mut diff = next.clone();
                for (x, y) in differing(&prev[i], &next, 0) {
                    diff.put_pixel(x, y, image::Rgb([255, 0, 255]));
                }
                diff.save(format!("out/steady_diff_{k}.png")).expect("save");
            }
            prev[i] = next;
        }
    }
}
