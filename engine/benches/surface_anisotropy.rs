//! Isotropic against anisotropic (Yu & Turk 2013) surfaces on a resting tank: flatness of
//! the top face, volume held, and time.
//!
//! `cargo bench -p toonwater-engine --bench surface_anisotropy [-- FRAMES RUNS]` settles a
//! 40 × 40 × 12-particle tank (spacing 2 cm) for FRAMES frames (default 240), then extracts
//! its surface RUNS times (default 7) with each kernel, alternating, and prints a table: the
//! RMS angle of the top face's vertex normals from vertical, the enclosed volume against
//! N·s³, and the median extraction time with its ratio to the isotropic one.

use std::time::Instant;

use glam::Vec3;
use toonwater_engine::mesh::Mesh;
use toonwater_engine::scene::{Limits, Scene};
use toonwater_engine::sim::Simulation;
use toonwater_engine::surface::{
    AnisotropyParams, SurfaceError, SurfaceKernel, SurfaceParams, anisotropy, checks, extract,
    extract_unskipped,
};

type Failure = Box<dyn std::error::Error>;

/// An extraction: [`extract`], or its reference without the deep-water shortcut.
type Extract = fn(&[Vec3], Option<&[Vec3]>, &SurfaceParams) -> Result<Mesh, SurfaceError>;

/// Tank floor size and water depth, m, and particle spacing, m.
const TANK: (f32, f32, f32) = (0.8, 0.24, 0.02);

fn main() -> Result<(), Failure> {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let frames: u32 = args.first().map_or(Ok(240), |a| a.parse())?;
    let runs: usize = args.get(1).map_or(Ok(7), |a| a.parse())?;
    let (side, depth, spacing) = TANK;
    let scene: Scene = serde_json::from_value(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [side, side, 2.0 * depth], "open_top": true },
        "fluid": { "clamp_pressure": true, "particle_spacing": spacing, "kernel_ratio": 2.0 },
        "solver": { "method": "dfsph", "frame_dt": 1.0 / 60.0 },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [side, side, depth] }]
    }))?;
    let mut sim = Simulation::from_scene(&scene, &Limits::default())?;
    let t = Instant::now();
    for _ in 0..frames {
        sim.step_frame()?;
    }
    let positions = sim.particles().position.clone();
    let speed = sim
        .particles()
        .velocity
        .iter()
        .fold(0.0f32, |m, v| m.max(v.length()));
    println!(
        "resting tank: {} particles, spacing {spacing} m, settled {frames} frames in {:.1} s \
         (fastest particle {speed:.3} m/s), {runs} runs of each kernel, alternating",
        positions.len(),
        t.elapsed().as_secs_f64()
    );
    let variants = variants(spacing);
    let mut times = vec![Vec::new(); variants.len()];
    let mut meshes = vec![None; variants.len()];
    for _ in 0..runs {
        for (k, (_, params, extract)) in variants.iter().enumerate() {
            let t = Instant::now();
            let mesh = extract(&positions, None, params)?;
            times[k].push(t.elapsed().as_secs_f64());
            meshes[k] = Some(mesh);
        }
    }
    let kernel_pass = (0..runs)
        .map(|_| {
            let t = Instant::now();
            let k = anisotropy::ellipsoids(
                &positions,
                2.0 * spacing,
                spacing.powi(3),
                &AnisotropyParams::yu_turk(),
            );
            std::hint::black_box(k);
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    println!(
        "kernel shapes (covariance, eigen-decomposition) alone: {:.1} ms",
        kernel_pass * 1e3
    );
    let carried = positions.len() as f64 * f64::from(spacing).powi(3);
    let medians: Vec<f64> = times
        .into_iter()
        .map(|mut t| {
            t.sort_by(f64::total_cmp);
            t[t.len() / 2]
        })
        .collect();
    println!(
        "| kernel | top-face normals, RMS from vertical | volume / N·s³ | triangles | median time | × isotropic |"
    );
    println!("|---|---|---|---|---|---|");
    for (k, (name, _, _)) in variants.iter().enumerate() {
        let mesh = meshes[k].as_ref().ok_or("no runs")?;
        let rms = top_normal_rms_deg(mesh, side, spacing);
        let volume = checks::enclosed_volume(mesh) / carried;
        println!(
            "| {name} | {rms:.2}° | {volume:.4} | {} | {:.1} ms | {:.2} |",
            mesh.triangle_count(),
            medians[k] * 1e3,
            medians[k] / medians[0]
        );
    }
    let (fast, slow) = (meshes[1].as_ref(), meshes[2].as_ref());
    if let (Some(fast), Some(slow)) = (fast, slow) {
        if fast.indices == slow.indices {
            let moved = fast
                .positions
                .iter()
                .zip(&slow.positions)
                .fold(0.0f32, |m, (p, q)| m.max(p.distance(*q)));
            println!(
                "deep-water shortcut: same triangles as the reference, vertices within {:.4} \
                 spacings",
                moved / spacing
            );
        } else {
            println!("deep-water shortcut: the triangles differ from the reference's");
        }
    }
    Ok(())
}

/// The kernels compared: the isotropic reference, the default anisotropic one and its
/// reference without the deep-water shortcut (every covariance computed), two smaller
/// neighbourhoods (r = h and 1.25h, N_ε scaled by r³: cheaper sums, noisier shapes), with
/// the paper's centre smoothing (λ = 0.9), and at the paper's radius (r = 2h, N_ε = 25).
fn variants(spacing: f32) -> Vec<(String, SurfaceParams, Extract)> {
    let defaults = SurfaceParams::for_spacing(spacing);
    let SurfaceKernel::Anisotropic(yu_turk) = defaults.kernel else {
        unreachable!("anisotropic by default")
    };
    let with = |name: &str, a: AnisotropyParams| {
        let params = SurfaceParams {
            kernel: SurfaceKernel::Anisotropic(a),
            ..defaults.clone()
        };
        (name.to_string(), params, extract as Extract)
    };
    let knobs = |a: AnisotropyParams, r: f32, lambda: f32, n: u32| {
        let name = format!("anisotropic, r = {r} h, λ = {lambda}, N_ε = {n}");
        let a = AnisotropyParams {
            neighbour_scale: r,
            centre_smoothing: lambda,
            min_neighbours: n,
            ..a
        };
        Some((name, a))
    };
    [
        Some((
            "isotropic".to_string(),
            SurfaceParams {
                kernel: SurfaceKernel::Isotropic,
                ..defaults.clone()
            },
            extract as Extract,
        )),
        Some(with("anisotropic (default)", yu_turk)),
        Some(with(
            "anisotropic (default), no deep-water shortcut",
            yu_turk,
        ))
        .map(|(n, p, _)| (n, p, extract_unskipped as Extract)),
        knobs(yu_turk, 1.0, 0.0, 4).map(|(n, a)| with(&n, a)),
        knobs(yu_turk, 1.25, 0.0, 7).map(|(n, a)| with(&n, a)),
        knobs(yu_turk, 1.5, 0.9, 12).map(|(n, a)| with(&n, a)),
        knobs(yu_turk, 2.0, 0.0, 25).map(|(n, a)| with(&n, a)),
        knobs(yu_turk, 2.0, 0.9, 25).map(|(n, a)| with(&n, a)),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// RMS angle from vertical, degrees, of the vertex normals on the top face: vertices facing
/// up, more than 3 spacings from every wall (where the meniscus bends the surface).
fn top_normal_rms_deg(mesh: &Mesh, side: f32, spacing: f32) -> f64 {
    let margin = 3.0 * spacing;
    let inside = |p: Vec3| p.x.min(p.y) > margin && p.x.max(p.y) < side - margin;
    let (sum, n) = mesh
        .positions
        .iter()
        .zip(&mesh.normals)
        .filter(|(p, n)| inside(**p) && n.z > 0.5)
        .fold((0.0f64, 0usize), |(s, k), (_, n)| {
            let a = f64::from(n.z.clamp(-1.0, 1.0)).acos().to_degrees();
            (s + a * a, k + 1)
        });
    (sum / n.max(1) as f64).sqrt()
}
