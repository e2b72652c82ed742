//! A simulated dam-break frame gives a closed, manifold, outward mesh that encodes to a
//! `.glb` the `gltf` crate reads back.

use toonwater_engine::export::encode_glb;
use toonwater_engine::scene::{Limits, preset};
use toonwater_engine::sim::Simulation;
use toonwater_engine::surface::checks::{edge_report, enclosed_volume};
use toonwater_engine::surface::{SurfaceParams, extract};

#[test]
fn a_dam_break_frame_gives_a_closed_mesh() {
    let scene = preset("dam_break").expect("dam_break preset");
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).expect("valid preset");
    // 0.25 s: the column is collapsing and its front runs along the floor.
    for _ in 0..25 {
        sim.step_frame().expect("frame");
    }
    let particles = sim.particles();
    let spacing = sim.fluid().spacing;
    let params = SurfaceParams::for_spacing(spacing);
    let mesh = extract(&particles.position, Some(&particles.velocity), &params).expect("extract");
    let report = edge_report(&mesh);
    assert!(report.is_closed_manifold(), "{report:?}");
    assert!(
        mesh.triangle_count() > 1000,
        "{} triangles",
        mesh.triangle_count()
    );
    // Wound outward, and holding roughly the particles' volume (the sim compresses a little).
    let carried = particles.len() as f64 * f64::from(spacing).powi(3);
    let volume = enclosed_volume(&mesh);
    eprintln!(
        "{} particles, {} triangles, volume / carried {:.3}",
        particles.len(),
        mesh.triangle_count(),
        volume / carried
    );
    assert!(
        volume > 0.8 * carried && volume < 1.2 * carried,
        "{volume} vs {carried}"
    );
    let bytes = encode_glb(&mesh).expect("encode");
    let file = gltf::Gltf::from_slice(&bytes).expect("gltf reads it");
    assert_eq!(file.document.meshes().count(), 1);
}
