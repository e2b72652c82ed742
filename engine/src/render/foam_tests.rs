//! Issue 16: foam belongs to the water. Spray is drawn as small droplets near the water it
//! left, no disc is drawn far from any water, still water gets no stray foam, and solids
//! in the water get intersection foam.

use glam::Vec3;

use super::synthetic::{self, REST_DENSITY};
use super::*;

/// The foam discs of a calm tank (surface at z ≈ 0.22 m, spacing 0.02 m) with lone
/// particles at heights `dz` (metres) over the surface, moving at `speed` (m/s).
fn spray_discs(dz: &[f32], speed: f32) -> (Vec<draw::Disc>, f32) {
    let mut f = synthetic::calm_tank(160, 0.0);
    let n = dz.len();
    f.particles = crate::sim::Particles {
        position: dz
            .iter()
            .enumerate()
            .map(|(i, &d)| Vec3::new(0.2 + 0.15 * i as f32, 0.25, 0.222 + d))
            .collect(),
        velocity: vec![Vec3::new(speed, 0.0, 0.0); n],
        // Alone: only its own kernel weight.
        density: vec![0.2 * REST_DENSITY; n],
        id: (0..n as u32).collect(),
    };
    let cam = Camera::named(
        NamedView::Front,
        f.scene.domain_min,
        f.scene.domain_max,
        1280,
        720,
    );
    let style = Style::default();
    let (_, g) = render_passes(&f.mesh, &f.particles, &f.scene, &cam, &style, REST_DENSITY)
        .expect("renders");
    let mut discs = Vec::new();
    let sizes = (f.scene.particle_spacing, REST_DENSITY);
    let view = cam.view();
    foam::foam_discs(&f.particles, &g, &view, &style, sizes, &mut discs);
    (discs, view.focal_px)
}

#[test]
fn spray_is_a_small_droplet_near_the_water_and_nothing_far_from_it() {
    let s = 0.02;
    // Two droplets just over the surface, three far from it (mid-air).
    let (discs, focal_px) = spray_discs(&[0.5 * s, 1.0 * s, 6.0 * s, 10.0 * s, 20.0 * s], 1.5);
    assert_eq!(discs.len(), 2, "far spray drawn: {discs:?}");
    // A droplet, not a foam blob: under half a spacing across.
    for d in &discs {
        assert!(d.r > 0.5, "droplet not drawn: {d:?}");
        assert!(
            d.r < 0.45 * s * focal_px / d.depth,
            "droplet too big: {d:?}"
        );
    }
}

#[test]
fn isolated_particles_of_still_water_draw_no_foam() {
    // A lone particle resting on the surface (a resting tank's corner particle).
    assert!(spray_discs(&[0.0, 0.5 * 0.02], 0.0).0.is_empty());
}

#[test]
fn a_sphere_in_still_water_gets_intersection_foam() {
    let mut f = synthetic::calm_tank(160, 0.0);
    f.scene.obstacles.push(ObstacleShape::Sphere {
        center: Vec3::new(0.5, 0.25, 0.22),
        radius: 0.08,
    });
    let cam = Camera::named(
        NamedView::ThreeQuarter,
        f.scene.domain_min,
        f.scene.domain_max,
        640,
        360,
    );
    let style = Style::default();
    let (_, g) = render_passes(&f.mesh, &f.particles, &f.scene, &cam, &style, REST_DENSITY)
        .expect("renders");
    let view = cam.view();
    let s = f.scene.particle_spacing;
    let anchors = anchor::surface_anchors(&f.particles, &g, &view, SURFACE_TOLERANCE * s);
    let mut discs = Vec::new();
    foam::contact_discs(&anchors, &view, &style, &f.scene, &mut discs);
    let sphere = view.project(Vec3::new(0.5, 0.25, 0.22)).expect("visible").0;
    let around = discs
        .iter()
        .filter(|d| (d.c - sphere).length() < 0.12 * view.focal_px / d.depth)
        .count();
    assert!(
        around >= 4,
        "{around} foam discs around the sphere of {}",
        discs.len()
    );
}
