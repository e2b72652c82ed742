//! Crest curls: where fast water runs out over air (the lip of a steepening or breaking
//! wave) an ink curl is drawn along the crest edge, the line a cartoonist draws to say
//! "this wave is breaking".
//!
//! The curl is a prolate cycloid, `x = Aθ + B sin θ`, `y = B cos θ` with `B > A` (the
//! paper's crest cycloid with its rolling circle's arm longer than the radius, so the cusp
//! opens into a loop): it rises from behind, runs over the crest and down its face; there
//! the circle stops rolling and its arm shrinks, so the line curls back in as a spiral. It is drawn as a dark line (the outline colour) over a
//! white one, so it reads on blue water and on foam alike, with white circles along the
//! rise (the paper's circles on the skeleton). The loop's size is the style's
//! `curl_size` (domain units) kept between [`SIZE_OF_HEIGHT`] of the image height, and
//! its width is `curl_width` scaled with the image height, so the curl reads the same at
//! any image size.
//!
//! A crest edge is found on the z-buffer: a visible surface particle of fast water with
//! air over it and ahead of it (the way the water moves) and water behind it. One curl is
//! drawn per grid cell of about five curl sizes, on the qualifying particle furthest
//! forward and up (the crest's corner or lip), so a crest carries a row of curls that
//! ride on it.

use std::collections::BTreeMap;
use std::f32::consts::PI;

use glam::{Vec2, Vec3};

use super::RenderScene;
use super::anchor::Anchor;
use super::camera::View;
use super::draw::{Disc, StrokePoint};
use super::foam::Bulk;
use super::hash::{range, smoothstep};
use super::raster::GBuffer;
use super::style::Style;

/// Draw index of a curl's choice hash; its circles use the next ones.
const SALT: u32 = 0x2400;
/// Points along one curl line.
pub(crate) const POINTS: usize = 41;
/// The curl's θ range: from the rise behind the crest (−π/2) once round the loop.
const THETA: (f32, f32) = (-0.5 * PI, 2.0 * PI);
/// The loop's arm shrinks to this fraction over its last turn, so it spirals in.
const INWARD: f32 = 0.5;
/// The cycloid's `A / B`: under 1/π the loop closes on itself.
const A_OVER_B: f32 = 0.25;
/// The curl's θ at the crest edge particle: the loop hangs ahead of it and under it.
const THETA_AT_EDGE: f32 = 0.3 * PI;
/// Curl radius `B` kept between these fractions of the image height.
pub(crate) const SIZE_OF_HEIGHT: (f32, f32) = (0.012, 0.05);
/// One curl per grid cell of this many curl radii.
const CELL_RADII: f32 = 5.0;
/// White circles along the rise.
const CIRCLES: u32 = 4;
/// A crest edge's water runs out forward: its horizontal speed is at least this fraction
/// of its speed (at most 35° below the horizontal). A breaking crest's lip is thrown
/// forward; water falling more steeply is a sheet over a weir or a jet, whose outer face
/// passes every air test at each height and would stack curls down the fall.
const MIN_FORWARD: f32 = 0.82;

/// Point at `theta` of a curl of radius `b`, y up, facing +x: the prolate cycloid up to
/// the loop's foremost point (θ = π/2); past it the circle stops rolling and its arm
/// shrinks, so the end spirals in.
pub(crate) fn curl_point(b: f32, theta: f32) -> Vec2 {
    let arm = b * (1.0 - (1.0 - INWARD) * smoothstep(0.5 * PI, THETA.1, theta));
    let rolled = theta.min(0.5 * PI);
    Vec2::new(A_OVER_B * b * rolled + arm * theta.sin(), arm * theta.cos())
}

/// Whether world point `q` is seen to be in air: nearer than everything the pixel it
/// projects to shows, by more than `tolerance` metres (off the image counts as air).
fn is_air(g: &GBuffer, view: &View, q: Vec3, tolerance: f32) -> bool {
    let Some((s, w)) = view.project(q) else {
        return false;
    };
    if !(s.x >= 0.0 && s.y >= 0.0 && s.x < view.width && s.y < view.height) {
        return true;
    }
    w < g.depth(s.y as usize * g.width + s.x as usize) - tolerance
}

/// A curl to draw: its line (screen points, y down) and circles.
#[derive(Clone, Debug)]
pub(crate) struct Curl {
    /// The line, [`POINTS`] points with their half widths for a unit-width line.
    pub line: Vec<StrokePoint>,
    /// White circles along the rise.
    pub circles: Vec<Disc>,
}

/// The curls of the crest edges among `anchors` (in id order) of a frame of `scene`, in
/// id order; `bulk` says where water lies over a particle (a cutaway face deep in the
/// water is no crest).
pub(crate) fn crest_curls(
    anchors: &[Anchor],
    (g, bulk, scene): (&GBuffer, &Bulk, &RenderScene),
    view: &View,
    style: &Style,
) -> Vec<Curl> {
    let (extent, spacing) = (scene.extent(), scene.particle_spacing);
    let domain = (scene.domain_min, scene.domain_max);
    let mut chosen: BTreeMap<[i32; 3], ((f32, u32), usize)> = BTreeMap::new();
    for (i, a) in anchors.iter().enumerate() {
        let speed = a.velocity.length();
        let fast = a.visibility * smoothstep(style.crest_speed, 1.5 * style.crest_speed, speed);
        let ahead = a.velocity.with_z(0.0);
        if fast < 0.5 || ahead.length() < MIN_FORWARD * speed {
            continue;
        }
        let ahead = ahead.normalize();
        // Probes reach past the surface's roughness and the air test's tolerance, a curl's
        // size in the domain (not the drawn size, which the image height bounds): what is a
        // crest edge does not depend on how near the camera is.
        let d = (style.curl_size * extent).max(3.0 * spacing);
        let tol = 0.5 * spacing;
        let air = |q: Vec3| is_air(g, view, q, tol);
        // Water running into the tank's end is no crest, whatever the image shows there,
        // and a flying droplet (far from the bulk) is none either.
        let inside = |q: Vec3| q.cmpge(domain.0).all() && q.cmple(domain.1).all();
        // Air over it, ahead of it and somewhere steeply down ahead (a gentle slope down
        // the back of a wave is no crest edge; under a lip that overhangs, the air is lower
        // down), water behind it.
        let drop = |k: f32| {
            let q = a.surface + (ahead - k * Vec3::Z) * d;
            inside(q) && air(q)
        };
        let edge = inside(a.surface + ahead * d)
            && air(a.surface + Vec3::Z * (0.5 * d))
            && air(a.surface + Vec3::Z * d)
            && air(a.surface + ahead * d)
            && (drop(1.5) || drop(3.0))
            && inside(a.surface - ahead * (2.0 * d))
            && !air(a.surface - ahead * (2.0 * d))
            && bulk.distance(a.position, d) <= d
            && !bulk.buried(a.position);
        if !edge {
            continue;
        }
        // The edge particle of its cell furthest forward and up (the crest's corner, or the
        // lip of one that overhangs): the curl hangs there.
        let key = (a.position / (CELL_RADII * d))
            .floor()
            .as_ivec3()
            .to_array();
        let rank = (a.position.dot(ahead) + a.position.z, u32::MAX - a.id);
        let e = chosen.entry(key).or_insert((rank, i));
        if rank > e.0 {
            *e = (rank, i);
        }
    }
    let mut picked: Vec<usize> = chosen.values().map(|&(_, i)| i).collect();
    picked.sort_unstable();
    picked
        .into_iter()
        .filter_map(|i| curl_shape(&anchors[i], view, style, extent))
        .collect()
}

/// The curl on crest-edge anchor `a`, facing the way its water moves on screen.
fn curl_shape(a: &Anchor, view: &View, style: &Style, extent: f32) -> Option<Curl> {
    let h = view.height;
    let px_per_m = view.focal_px / a.depth;
    let b_px = (style.curl_size * extent * px_per_m)
        .clamp(SIZE_OF_HEIGHT.0 * h, SIZE_OF_HEIGHT.1 * h)
        * range(style.seed, a.id, SALT + 1, 0.85, 1.15);
    let b = b_px / px_per_m;
    let dx = view
        .project(a.surface + a.velocity.with_z(0.0).normalize_or_zero() * b)?
        .0
        .x
        - a.screen.x;
    let facing = if dx < 0.0 { -1.0 } else { 1.0 };
    let origin = curl_point(b_px, THETA_AT_EDGE);
    let to_screen = |p: Vec2| a.screen + Vec2::new(facing * (p.x - origin.x), origin.y - p.y);
    // Lifted towards the eye by three curl sizes, so neither the water it hangs on nor
    // the crest's nearer face cuts the line into pieces (a broken curl reads as noise).
    let depth = a.depth - 3.0 * b;
    let line = (0..POINTS)
        .map(|k| {
            let u = k as f32 / (POINTS - 1) as f32;
            let theta = THETA.0 + (THETA.1 - THETA.0) * u;
            // Brush taper: a thin start, full over the crest, thinning into the curl.
            let half = 0.5 * (0.25 + 0.75 * (PI * u.powf(0.7)).sin().max(0.0));
            StrokePoint {
                s: to_screen(curl_point(b_px, theta)),
                depth,
                half,
            }
        })
        .collect();
    let circles = (0..CIRCLES)
        .map(|k| {
            let theta = THETA.0 + (THETA_AT_EDGE - THETA.0) * (k as f32 + 0.5) / CIRCLES as f32;
            // Just outside the line, on the crest's air side.
            let p = curl_point(1.25 * b_px, theta);
            Disc {
                c: to_screen(p),
                r: b_px * range(style.seed, a.id, SALT + 2 + k, 0.1, 0.2),
                depth,
                alpha: 1.0,
            }
        })
        .collect();
    Some(Curl { line, circles })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_curl_rises_over_the_crest_and_loops_back_under_it() {
        let b = 10.0;
        let at = |t: f32| curl_point(b, t);
        // The top of the loop at θ = 0, the foremost point a quarter turn on, the bottom
        // at θ = π, then back in: behind the foremost point and rising.
        assert!((at(0.0) - Vec2::new(0.0, b)).length() < 1e-4);
        let fore = at(0.5 * PI);
        assert!((fore.x - (A_OVER_B * 0.5 * PI * b + b)).abs() < 1e-4 && fore.y.abs() < 1e-4);
        assert!(at(PI).y < -0.8 * b);
        let end = at(THETA.1);
        assert!(end.x < fore.x - 0.3 * b && end.y > 0.0, "{end}");
        // Spiralling in: the end is nearer the loop's middle than the loop is wide.
        let middle = 0.5 * (at(0.0) + at(PI));
        assert!((end - middle).length() < 0.8 * b, "{end} {middle}");
        // It starts behind the loop and never crosses its own start.
        assert!(at(THETA.0).x < at(1.5 * PI).x - b);
    }
}

/// Issue 16: a curl on a synthetic overturning crest, none on still, gentle or flat water.
#[cfg(test)]
mod crest_tests {
    use glam::{Vec2, Vec3};

    use super::super::synthetic::{self, REST_DENSITY};
    use super::super::*;

    /// A bore: 0.3 m of water up to x = 0.5 m, falling to 0.06 m over `fall` metres ahead
    /// of it, its water moving at `speed` m/s along +x.
    fn bore(fall: f32, speed: f32) -> synthetic::SyntheticFrame {
        bore_moving(fall, Vec3::new(speed, 0.0, 0.0))
    }

    /// The bore's shape with its water moving at `velocity` (m/s).
    fn bore_moving(fall: f32, velocity: Vec3) -> synthetic::SyntheticFrame {
        let h = move |x: f32, _y: f32| 0.06 + 0.24 / (1.0 + ((x - 0.5) / fall).exp());
        let mut f = synthetic::calm_tank(200, 0.0);
        f.mesh = synthetic::heightfield_slab(Vec2::ZERO, Vec2::new(1.0, 0.5), 0.0, 400, 100, h);
        f.particles = synthetic::lattice_particles(
            Vec3::ZERO,
            Vec3::new(1.0, 0.5, 0.4),
            0.02,
            REST_DENSITY,
            h,
            |_| velocity,
        );
        f
    }

    fn camera(f: &synthetic::SyntheticFrame) -> Camera {
        camera_at(f, 720)
    }

    fn camera_at(f: &synthetic::SyntheticFrame, h: u32) -> Camera {
        let (lo, hi) = (f.scene.domain_min, f.scene.domain_max);
        Camera::named(NamedView::Front, lo, hi, h * 16 / 9, h)
    }

    #[test]
    fn the_curl_scales_with_the_image_height() {
        let f = bore(0.01, 2.0);
        let ink = |h: u32| {
            let cam = camera_at(&f, h);
            let draw = |curls: bool| {
                let style = Style {
                    curls,
                    ..Style::default()
                };
                render_frame(&f.mesh, &f.particles, &f.scene, &cam, &style, REST_DENSITY)
                    .expect("renders")
            };
            crate::render::scale_tests::inked(&draw(true), &draw(false))
        };
        let v = [ink(360), ink(1080), ink(2160)];
        eprintln!("curl ink / image area at 360, 1080, 2160 rows: {v:?}");
        let (lo, hi) = (
            v.iter().copied().fold(f32::MAX, f32::min),
            v.iter().copied().fold(0.0, f32::max),
        );
        assert!(lo > 0.0 && hi / lo < 1.25, "{v:?}");
    }

    /// The curls of frame `f` from the front.
    fn curls_of(f: &synthetic::SyntheticFrame) -> Vec<curls::Curl> {
        curls_seen(f, &camera(f))
    }

    /// The curls of frame `f` seen by `cam`.
    fn curls_seen(f: &synthetic::SyntheticFrame, cam: &Camera) -> Vec<curls::Curl> {
        let style = Style::default();
        let (_, g) = render_passes(&f.mesh, &f.particles, &f.scene, cam, &style, REST_DENSITY)
            .expect("renders");
        let view = cam.view();
        let s = f.scene.particle_spacing;
        let anchors = anchor::surface_anchors(&f.particles, &g, &view, SURFACE_TOLERANCE * s);
        let bulk = foam::Bulk::new(&f.particles, REST_DENSITY, style.foam_density_ratio, s);
        curls::crest_curls(&anchors, (&g, &bulk, &f.scene), &view, &style)
    }

    #[test]
    fn a_fast_steep_crest_carries_a_curl_at_its_edge() {
        let f = bore(0.01, 2.0);
        let curls = curls_of(&f);
        assert!(!curls.is_empty(), "no curl on the bore's crest");
        let view = camera(&f).view();
        // The bore's shoulder on the face the cutaway shows, where the top layer of
        // particles turns down the front.
        let edge = view.project(Vec3::new(0.47, 0.0, 0.27)).expect("visible").0;
        let h = view.height;
        for c in &curls {
            let near = c
                .line
                .iter()
                .map(|p| (p.s - edge).length())
                .fold(f32::MAX, f32::min);
            assert!(near < 0.06 * h, "a curl {near} px from the crest edge");
        }
        // Drawn: the frame with curls has ink the frame without has not, around the edge.
        let draw = |curls: bool| {
            let style = Style {
                curls,
                ..Style::default()
            };
            let cam = camera(&f);
            render_frame(&f.mesh, &f.particles, &f.scene, &cam, &style, REST_DENSITY)
                .expect("renders")
        };
        let (with, without) = (draw(true), draw(false));
        if let Ok(dir) = std::env::var("TW_LOOK_OUT") {
            with.save(format!("{dir}/curl_bore.png")).expect("writes");
        }
        let r = (0.1 * h) as i64;
        let inked = with
            .enumerate_pixels()
            .filter(|(x, y, p)| {
                let d = (*x as i64 - edge.x as i64)
                    .abs()
                    .max((*y as i64 - edge.y as i64).abs());
                d < r && *p != without.get_pixel(*x, *y)
            })
            .count();
        assert!(inked > 200, "{inked} pixels of curl ink");
    }

    /// A shot framing the crest closely (a scene's `camera.frame`) finds the crest edge the
    /// whole-tank shot finds: what is a crest does not depend on how near the camera is,
    /// only the curl's drawn size does (bounded by the image height).
    #[test]
    fn a_close_up_of_the_crest_still_curls() {
        let f = bore(0.01, 2.0);
        let wide = curls_of(&f).len();
        let near = Camera::named(
            NamedView::Front,
            Vec3::new(0.3, f.scene.domain_min.y, 0.1),
            Vec3::new(0.65, f.scene.domain_max.y, 0.35),
            1280,
            720,
        );
        let close = curls_seen(&f, &near).len();
        assert!(wide > 0, "no curl from the whole tank");
        assert!(close > 0, "{wide} curls from the whole tank, none close up");
    }

    #[test]
    fn water_falling_steeply_over_the_edge_carries_no_curl() {
        // The same crest edge at the same speed, its water thrown forward 20° down (a
        // plunging lip: curled) and falling 50° down (a sheet over a weir: not curled).
        let at = |degrees: f32| {
            let a = degrees.to_radians();
            bore_moving(0.01, 2.0 * Vec3::new(a.cos(), 0.0, -a.sin()))
        };
        assert!(
            !curls_of(&at(20.0)).is_empty(),
            "a lip 20° down carries no curl"
        );
        assert!(
            curls_of(&at(50.0)).is_empty(),
            "water falling 50° down curled"
        );
    }

    #[test]
    fn still_gentle_or_flat_water_carries_no_curl() {
        assert!(curls_of(&bore(0.01, 0.0)).is_empty(), "still water curled");
        // A slope 0.24 m down over about 0.4 m, running fast: the back of a wave.
        assert!(
            curls_of(&bore(0.08, 2.0)).is_empty(),
            "a gentle slope curled"
        );
        let mut flat = synthetic::calm_tank(160, 0.0);
        flat.particles
            .velocity
            .iter_mut()
            .for_each(|v| *v = Vec3::X * 2.0);
        assert!(curls_of(&flat).is_empty(), "flat fast water curled");
    }
}
