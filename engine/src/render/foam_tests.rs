//! Issue 16: foam belongs to the water. Spray is drawn as small droplets near the water it
//! left, no disc is drawn far from any water, still water gets no stray foam, and solids
//! in the water get intersection foam.

use glam::Vec3;

use super::synthetic::{self, REST_DENSITY};
use super::*;

/// The foam discs of a calm tank (surface at z ≈ 0.22 m, spacing 0.02 m, its particles
/// at the rest density) with lone particles at `at` (metres) moving at `speed` (m/s) at
/// `rel` times the rest density, and
/// `blobs` (centre, radius, metres) meshed as water beside the tank's surface, seen from
/// the front at 1280×720.
fn lone_discs(
    at: &[Vec3],
    (speed, rel): (f32, f32),
    blobs: &[(Vec3, f32)],
) -> (Vec<draw::Disc>, f32) {
    let mut f = synthetic::calm_tank(160, 0.0);
    for &(c, r) in blobs {
        let blob = synthetic::icosphere(c, r, 2);
        let base = f.mesh.positions.len() as u32;
        f.mesh.positions.extend(blob.positions);
        f.mesh.normals.extend(blob.normals);
        f.mesh
            .indices
            .extend(blob.indices.iter().map(|t| t.map(|i| i + base)));
    }
    let p = &mut f.particles;
    let first = p.id.iter().max().map_or(0, |m| m + 1);
    for (k, &q) in at.iter().enumerate() {
        p.position.push(q);
        p.velocity.push(Vec3::new(speed, 0.0, 0.0));
        p.density.push(rel * REST_DENSITY);
        p.id.push(first + k as u32);
    }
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
    let s = f.scene.particle_spacing;
    let bulk = foam::Bulk::new(&f.particles, REST_DENSITY, style.foam_density_ratio, s);
    let first = discs.len();
    foam::foam_discs(&f.particles, (&g, &bulk), &view, &style, sizes, &mut discs);
    // Only the added particles are isolated; the tank's own are at the rest density.
    assert!(discs.len() - first <= at.len());
    (discs, view.focal_px)
}

/// [`lone_discs`] for lone particles at heights `dz` (metres) over the surface, spread
/// along x, with no blobs.
fn spray_discs(dz: &[f32], speed: f32) -> (Vec<draw::Disc>, f32) {
    let at: Vec<Vec3> = dz
        .iter()
        .enumerate()
        .map(|(i, &d)| Vec3::new(0.2 + 0.15 * i as f32, 0.25, 0.222 + d))
        .collect();
    // Alone: only its own kernel weight.
    lone_discs(&at, (speed, 0.2), &[])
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

#[test]
fn spray_on_its_own_tiny_blob_far_over_the_water_is_a_small_droplet() {
    let s = 0.02;
    // A cluster of spray meshed as a blob of its own 12 spacings over the surface: the
    // image shows water right around it, but no bulk water is near. Half-isolated (some
    // neighbours), so near the bulk it would be a full foam blob.
    let high = Vec3::new(0.5, 0.25, 0.222 + 12.0 * s);
    let (discs, _) = lone_discs(&[high], (1.5, 0.45), &[(high, 1.2 * s)]);
    assert_eq!(discs.len(), 1, "{discs:?}");
    let far = discs[0];
    // The same particle at the surface is a foam blob: the flying droplet is smaller.
    let low = Vec3::new(0.5, 0.25, 0.222 + 0.5 * s);
    let (discs, _) = lone_discs(&[low], (1.5, 0.45), &[]);
    let near = discs[0];
    assert!(
        far.r / far.depth < 0.85 * near.r / near.depth,
        "far droplet {far:?} against foam {near:?}"
    );
    // Without a blob of its own (unmeshed spray) it goes.
    assert!(lone_discs(&[high], (1.5, 0.45), &[]).0.is_empty());
}

#[test]
fn isolated_particles_under_the_water_draw_no_foam_through_the_cutaway() {
    let s = 0.02;
    // Particles short of neighbours near the floor under fast water (a bore's floor layer),
    // at the front face the cutaway shows: under 10 spacings of water, not foam.
    let at: Vec<Vec3> = (0..4)
        .map(|i| Vec3::new(0.2 + 0.2 * i as f32, 0.5 * s, 0.02))
        .collect();
    let (discs, _) = lone_discs(&at, (1.5, 0.2), &[]);
    assert!(discs.is_empty(), "foam under the water drawn: {discs:?}");
    // The same particles floating at the surface are foam.
    let top: Vec<Vec3> = at.iter().map(|p| p.with_z(0.222 + 0.3 * s)).collect();
    assert_eq!(lone_discs(&top, (1.5, 0.2), &[]).0.len(), 4);
}
