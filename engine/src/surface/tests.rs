//! Invariant tests of the whole extraction: closedness, volume, flatness, agreement with the
//! dense reference, determinism, limits.

use glam::{IVec3, Vec3};

use super::checks::{components, edge_report, enclosed_volume};
use super::dense_reference::dense_triangles;
use super::{
    AnisotropyParams, SurfaceError, SurfaceKernel, SurfaceParams, anisotropy, extract,
    extract_unskipped,
};
use crate::mesh::Mesh;

/// A repeatable pseudo-random number in [0, 1) for `i` (splitmix64).
fn unit(i: u64) -> f32 {
    let mut z = i.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
}

/// A jitter vector of up to ±`amount` on each axis, keyed by `i`.
fn jitter(i: u64, amount: f32) -> Vec3 {
    Vec3::new(unit(3 * i), unit(3 * i + 1), unit(3 * i + 2)) * 2.0 * amount - amount
}

/// Lattice sites within `radius` spacings of `centre`, jittered by `jit` spacings.
pub fn ball(centre: Vec3, radius: f32, spacing: f32, jit: f32) -> Vec<Vec3> {
    let r = radius.ceil() as i32;
    let mut out = Vec::new();
    for z in -r..=r {
        for y in -r..=r {
            for x in -r..=r {
                let site = IVec3::new(x, y, z).as_vec3();
                if site.length() <= radius {
                    let i = out.len() as u64;
                    out.push(centre + (site + jitter(i, jit)) * spacing);
                }
            }
        }
    }
    out
}

/// A box of `n` lattice sites, the first at `origin`, jittered by `jit` spacings.
pub fn block(origin: Vec3, n: IVec3, spacing: f32, jit: f32) -> Vec<Vec3> {
    let mut out = Vec::new();
    for z in 0..n.z {
        for y in 0..n.y {
            for x in 0..n.x {
                let i = out.len() as u64;
                let site = IVec3::new(x, y, z).as_vec3() + jitter(i, jit);
                out.push(origin + site * spacing);
            }
        }
    }
    out
}

fn assert_closed(mesh: &Mesh) {
    let report = edge_report(mesh);
    assert!(report.is_closed_manifold(), "{report:?}");
    assert!(report.edges > 0, "no surface at all");
}

#[test]
fn a_ball_gives_a_closed_outward_mesh_holding_its_particles_volume() {
    let spacing = 0.02;
    let centre = Vec3::new(0.31, -0.17, 0.52);
    let positions = ball(centre, 10.0, spacing, 0.0);
    let params = SurfaceParams::for_spacing(spacing);
    let mesh = extract(&positions, None, &params).expect("extract");
    assert_closed(&mesh);
    assert_eq!(components(&mesh), 1, "one ball, one piece");
    let carried = positions.len() as f64 * f64::from(spacing).powi(3);
    let volume = enclosed_volume(&mesh);
    let error = (volume - carried) / carried;
    eprintln!(
        "ball: {} particles, {} triangles, volume error {error:+.4}",
        positions.len(),
        mesh.triangle_count()
    );
    assert!(
        error.abs() < 0.03,
        "volume {volume:.6e} vs {carried:.6e}: {error:+.4}"
    );
    for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
        assert!((n.length() - 1.0).abs() < 1e-4, "normal {n} not unit");
        assert!(
            n.dot((*p - centre).normalize()) > 0.8,
            "normal {n} at {p} not outward"
        );
    }
}

#[test]
fn a_resting_layer_has_a_flat_top() {
    let spacing = 0.02;
    let n = IVec3::new(40, 40, 6);
    let positions = block(Vec3::new(-0.4, -0.4, 0.0), n, spacing, 0.1);
    let params = SurfaceParams {
        kernel: SurfaceKernel::Isotropic,
        ..SurfaceParams::for_spacing(spacing)
    };
    let mesh = extract(&positions, None, &params).expect("extract");
    assert_closed(&mesh);
    let rms = top_roughness(&mesh, 0.25);
    eprintln!("layer: top RMS {:.4} spacings", rms / spacing);
    assert!(
        rms < 0.1 * spacing,
        "top RMS {rms:.5} m vs spacing {spacing} m"
    );
    // And smoothing is what does part of it.
    let raw = extract(
        &positions,
        None,
        &SurfaceParams {
            smoothing_iterations: 0,
            ..params
        },
    )
    .expect("extract");
    let raw_rms = top_roughness(&raw, 0.25);
    eprintln!(
        "layer: unsmoothed top RMS {:.4} spacings",
        raw_rms / spacing
    );
    assert!(raw_rms > rms, "smoothing did not reduce the bumps");
}

/// Anisotropic kernels flatten a jittered layer's top more than isotropic ones, with or
/// without Taubin smoothing, and keep its volume.
#[test]
fn anisotropic_kernels_flatten_a_jittered_layer() {
    let spacing = 0.02;
    let n = IVec3::new(40, 40, 10);
    let positions = block(Vec3::new(-0.4, -0.4, 0.0), n, spacing, 0.25);
    for smoothing in [0, 2] {
        let aniso = SurfaceParams {
            smoothing_iterations: smoothing,
            ..SurfaceParams::for_spacing(spacing)
        };
        let iso = SurfaceParams {
            kernel: SurfaceKernel::Isotropic,
            ..aniso.clone()
        };
        let (a, i) = (
            extract(&positions, None, &aniso).expect("extract"),
            extract(&positions, None, &iso).expect("extract"),
        );
        assert_closed(&a);
        let (ra, ri) = (top_tilt_deg(&a, 0.25), top_tilt_deg(&i, 0.25));
        eprintln!(
            "jittered layer, smoothing {smoothing}: top normals {ra:.2}° (anisotropic) vs \
             {ri:.2}° (isotropic) RMS from vertical"
        );
        assert!(ra < 0.8 * ri, "anisotropic {ra}° vs isotropic {ri}°");
        let carried = positions.len() as f64 * f64::from(spacing).powi(3);
        let error = enclosed_volume(&a) / carried - 1.0;
        assert!(error.abs() < 0.03, "volume error {error:+.4}");
    }
}

/// With stretching off (every axis 1, no centre smoothing, sparse particles round), the
/// anisotropic path gives the isotropic mesh bit for bit.
#[test]
fn anisotropic_kernels_with_stretching_off_give_the_isotropic_mesh() {
    let spacing = 0.02;
    let mut positions = awkward_cloud(5, spacing);
    positions.extend(block(
        Vec3::new(0.2, 0.2, 0.0),
        IVec3::new(12, 9, 5),
        spacing,
        0.3,
    ));
    let velocities: Vec<Vec3> = (0..positions.len() as u64)
        .map(|i| jitter(i + 17, 1.0))
        .collect();
    let iso = SurfaceParams {
        kernel: SurfaceKernel::Isotropic,
        ..SurfaceParams::for_spacing(spacing)
    };
    let round = SurfaceParams {
        kernel: SurfaceKernel::Anisotropic(AnisotropyParams::round()),
        ..iso.clone()
    };
    let a = extract(&positions, Some(&velocities), &round).expect("extract");
    let i = extract(&positions, Some(&velocities), &iso).expect("extract");
    assert!(a.triangle_count() > 1000);
    assert_eq!(a, i);
    // And the default anisotropic mesh is not that one.
    let default = extract(
        &positions,
        Some(&velocities),
        &SurfaceParams::for_spacing(spacing),
    );
    assert_ne!(default.expect("extract"), i);
}

/// Skipping the covariance of deep particles (round kernels for every particle whose cells
/// within h are half full) against computing every one, on a jittered 12-layer slab (±0.2
/// spacings) with splashed droplets: the shortcut fires for over a third of the particles,
/// and every vertex of either mesh lies within 0.35 spacings of one of the other's (0.26
/// measured), the volumes within 0.1 % (0.07 %). Not identical: jitter makes the reference's
/// deep kernels noisy ellipsoids (up to the 4:1 stretch) whose tips reach the surface from
/// about h below it; the shortcut's round ones do not. On a settled tank, whose deep
/// kernels are close to round, the two meshes are closer (docs/benchmarks.md).
#[test]
fn skipping_deep_water_keeps_the_mesh() {
    let spacing = 0.02;
    let mut positions = block(Vec3::ZERO, IVec3::new(30, 30, 12), spacing, 0.2);
    positions.extend(awkward_cloud(3, spacing));
    let params = SurfaceParams::for_spacing(spacing);
    let SurfaceKernel::Anisotropic(a) = params.kernel else {
        unreachable!("anisotropic by default")
    };
    let (h, v) = (params.kernel_radius, params.particle_volume());
    let skipped = anisotropy::ellipsoids(&positions, h, v, &a);
    let full = anisotropy::ellipsoids_unskipped(&positions, h, v, &a);
    let shortcut = skipped
        .iter()
        .zip(&full)
        .filter(|(s, f)| s.round && !f.round)
        .count();
    assert!(
        shortcut * 3 > positions.len(),
        "the shortcut fired for {shortcut} of {} particles",
        positions.len()
    );
    let fast = extract(&positions, None, &params).expect("extract");
    let slow = extract_unskipped(&positions, None, &params).expect("extract");
    assert_closed(&fast);
    let worst = farthest_vertex(&fast, &slow, spacing).max(farthest_vertex(&slow, &fast, spacing));
    let (vf, vs) = (enclosed_volume(&fast), enclosed_volume(&slow));
    eprintln!(
        "deep-water shortcut on {shortcut} of {} particles: {} against {} vertices, each \
         within {:.4} spacings of the other mesh's; volume {:+.2e}",
        positions.len(),
        fast.positions.len(),
        slow.positions.len(),
        worst / spacing,
        vf / vs - 1.0
    );
    assert!(
        worst < 0.35 * spacing,
        "a vertex is {worst} m from the other mesh's"
    );
    assert!((vf / vs - 1.0).abs() < 1e-3, "volumes {vf} and {vs} m³");
}

/// The largest distance (m) from a vertex of `a` to the nearest vertex of `b`, capped at
/// `spacing` (a bucket grid of cells of `spacing`, the 27 around each vertex searched).
fn farthest_vertex(a: &Mesh, b: &Mesh, spacing: f32) -> f32 {
    let cell = |p: Vec3| (p / spacing).floor().as_ivec3();
    let mut grid: std::collections::HashMap<IVec3, Vec<Vec3>> = Default::default();
    for &q in &b.positions {
        grid.entry(cell(q)).or_default().push(q);
    }
    a.positions.iter().fold(0.0f32, |worst, &p| {
        let c = cell(p);
        let mut best = spacing;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    for q in grid
                        .get(&(c + IVec3::new(dx, dy, dz)))
                        .into_iter()
                        .flatten()
                    {
                        best = best.min(p.distance(*q));
                    }
                }
            }
        }
        worst.max(best)
    })
}

/// Lone particles get the sparse kernel (k_n = 0.5): each meshes as a small droplet, where
/// the isotropic field leaves them under the iso-level.
#[test]
fn anisotropic_kernels_mesh_lone_droplets() {
    let spacing = 0.02;
    let mut positions = ball(Vec3::new(0.1, 0.0, 0.0), 8.0, spacing, 0.0);
    positions.extend((0..5).map(|k| Vec3::new(-0.3, 0.1 * k as f32, 0.2)));
    let params = SurfaceParams::for_spacing(spacing);
    let mesh = extract(&positions, None, &params).expect("extract");
    assert_closed(&mesh);
    assert_eq!(components(&mesh), 6, "the ball and five droplets");
}

/// RMS height deviation, m, of the upward-facing vertices within `half` m of the layer's
/// centre axis (away from its rounded edges).
fn top_roughness(mesh: &Mesh, half: f32) -> f32 {
    let top: Vec<f32> = mesh
        .positions
        .iter()
        .zip(&mesh.normals)
        .filter(|(p, n)| n.z > 0.5 && p.x.abs() < half && p.y.abs() < half)
        .map(|(p, _)| p.z)
        .collect();
    assert!(top.len() > 100, "only {} top vertices", top.len());
    let mean = top.iter().sum::<f32>() / top.len() as f32;
    (top.iter().map(|z| (z - mean).powi(2)).sum::<f32>() / top.len() as f32).sqrt()
}

/// RMS angle from vertical, degrees, of the upward-facing vertex normals within `half` m of
/// the layer's centre axis.
fn top_tilt_deg(mesh: &Mesh, half: f32) -> f64 {
    let tilts: Vec<f64> = mesh
        .positions
        .iter()
        .zip(&mesh.normals)
        .filter(|(p, n)| n.z > 0.5 && p.x.abs() < half && p.y.abs() < half)
        .map(|(_, n)| f64::from(n.z.min(1.0)).acos().to_degrees())
        .collect();
    assert!(tilts.len() > 100, "only {} top vertices", tilts.len());
    (tilts.iter().map(|a| a * a).sum::<f64>() / tilts.len() as f64).sqrt()
}

/// A cloud that exercises block boundaries: two jittered balls straddling block faces and
/// edges, a few isolated droplets and a pair of touching droplets.
fn awkward_cloud(seed: u64, spacing: f32) -> Vec<Vec3> {
    let cell = spacing / 2.0;
    // A block boundary on every axis, as is minus it.
    let face = (super::field::BLOCK + super::field::BLOCK_ORIGIN) as f32 * cell;
    let mut positions = ball(Vec3::splat(face) + jitter(seed, cell), 4.0, spacing, 0.3);
    let second = Vec3::new(-face, face, 0.0) + jitter(seed + 1, 2.0 * cell);
    positions.extend(ball(second, 3.3, spacing, 0.45));
    for k in 0..6 {
        positions.push(jitter(seed * 31 + k, 1.2 * face));
    }
    positions.push(Vec3::new(0.0, -face, face));
    positions.push(Vec3::new(1.2 * spacing, -face, face));
    positions
}

/// Triangles as bit patterns, each rotated so its smallest vertex comes first (winding
/// kept), sorted: two meshes with the same triangles give the same list.
fn canonical(triangles: impl Iterator<Item = [Vec3; 3]>) -> Vec<[[u32; 3]; 3]> {
    let mut out: Vec<_> = triangles
        .map(|t| {
            let b = t.map(|v| v.to_array().map(f32::to_bits));
            let first = (0..3).min_by_key(|&i| b[i]).unwrap_or(0);
            [b[first], b[(first + 1) % 3], b[(first + 2) % 3]]
        })
        .collect();
    out.sort_unstable();
    out
}

#[test]
fn sparse_and_dense_marching_cubes_give_the_same_triangles() {
    let spacing = 0.02;
    for seed in 0..3 {
        let positions = awkward_cloud(seed, spacing);
        // The dense reference sums round kernels.
        let params = SurfaceParams {
            smoothing_iterations: 0,
            // One seed runs the spray boost through both paths too.
            min_particle_field: if seed == 2 { 0.6 } else { 0.0 },
            kernel: SurfaceKernel::Isotropic,
            ..SurfaceParams::for_spacing(spacing)
        };
        let mesh = extract(&positions, None, &params).expect("extract");
        let sparse = canonical(
            mesh.indices
                .iter()
                .map(|t| t.map(|i| mesh.positions[i as usize])),
        );
        let dense = canonical(dense_triangles(&positions, &params).into_iter());
        assert_eq!(sparse.len(), dense.len(), "seed {seed}: triangle counts");
        assert!(sparse == dense, "seed {seed}: triangles differ");
        // Shared vertices: no two vertices of the indexed mesh sit at the same place.
        let mut bits: Vec<_> = mesh
            .positions
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect();
        bits.sort_unstable();
        bits.dedup();
        assert_eq!(
            bits.len(),
            mesh.positions.len(),
            "seed {seed}: duplicate vertices"
        );
        assert_closed(&mesh);
    }
}

#[test]
fn random_clouds_give_closed_manifold_meshes() {
    let spacing = 0.02;
    for seed in 0..12 {
        let mut positions = awkward_cloud(seed + 100, spacing);
        // Sparse random particles make thin sheets, necks and ambiguous cubes.
        for k in 0..300 {
            positions.push(jitter(seed * 1000 + k, 6.0 * spacing));
        }
        let params = SurfaceParams {
            iso_level: 0.2 + 0.05 * seed as f32,
            ..SurfaceParams::for_spacing(spacing)
        };
        let mesh = extract(&positions, None, &params).expect("extract");
        let report = edge_report(&mesh);
        assert!(report.is_closed_manifold(), "seed {seed}: {report:?}");
        assert!(enclosed_volume(&mesh) > 0.0, "seed {seed}: inside out");
    }
}

#[test]
fn the_mesh_is_the_same_at_one_and_two_threads() {
    let spacing = 0.02;
    let positions = awkward_cloud(7, spacing);
    let velocities: Vec<Vec3> = (0..positions.len() as u64)
        .map(|i| jitter(i, 1.0))
        .collect();
    for kernel in [
        SurfaceKernel::Isotropic,
        SurfaceParams::for_spacing(spacing).kernel,
    ] {
        let params = SurfaceParams {
            kernel,
            ..SurfaceParams::for_spacing(spacing)
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool");
            pool.install(|| extract(&positions, Some(&velocities), &params))
                .expect("extract")
        };
        let one = run(1);
        assert!(one.triangle_count() > 100);
        for threads in [2, 3, 8] {
            assert_eq!(one, run(threads), "{} at {threads} threads", kernel.name());
        }
    }
}

#[test]
fn speeds_follow_the_particles_velocity() {
    let spacing = 0.02;
    let positions = ball(Vec3::ZERO, 5.0, spacing, 0.2);
    let velocities = vec![Vec3::new(0.0, 3.0, -4.0); positions.len()];
    let mesh = extract(
        &positions,
        Some(&velocities),
        &SurfaceParams::for_spacing(spacing),
    )
    .expect("extract");
    let speeds = mesh.speeds.as_ref().expect("speeds asked for");
    assert_eq!(speeds.len(), mesh.vertex_count());
    for s in speeds {
        assert!((s - 5.0).abs() < 0.05, "speed {s} for a uniform 5 m/s flow");
    }
}

#[test]
fn no_particles_give_an_empty_mesh() {
    let mesh = extract(&[], None, &SurfaceParams::for_spacing(0.02)).expect("extract");
    assert!(mesh.is_empty() && mesh.vertex_count() == 0);
}

#[test]
fn limits_and_bad_input_are_errors() {
    let spacing = 0.02;
    let positions = ball(Vec3::ZERO, 3.0, spacing, 0.0);
    let tight = SurfaceParams {
        max_cells: 1000,
        ..SurfaceParams::for_spacing(spacing)
    };
    let err = extract(&positions, None, &tight).expect_err("over the cell limit");
    assert!(
        matches!(err, SurfaceError::TooManyCells { max: 1000, .. }),
        "{err}"
    );
    let params = SurfaceParams::for_spacing(spacing);
    let err = extract(&positions, Some(&[Vec3::ZERO]), &params).expect_err("one velocity");
    assert!(matches!(
        err,
        SurfaceError::VelocityCount { velocities: 1, .. }
    ));
    for bad in [
        SurfaceParams {
            cell_size: 0.0,
            ..params.clone()
        },
        SurfaceParams {
            iso_level: 1.0,
            ..params.clone()
        },
        SurfaceParams {
            kernel_radius: f32::NAN,
            ..params.clone()
        },
        SurfaceParams {
            particle_spacing: -1.0,
            ..params.clone()
        },
    ] {
        assert!(matches!(
            extract(&positions, None, &bad),
            Err(SurfaceError::InvalidParams { .. })
        ));
    }
}

/// Two droplets 40 m apart: a dense grid over them would need 10¹⁵ cells; the sparse one
/// samples only the blocks around each, far under the default limit.
#[test]
fn cost_follows_the_fluid_not_the_space_between() {
    let spacing = 0.02;
    let mut positions = ball(Vec3::new(-20.0, 0.0, 1.0), 4.0, spacing, 0.0);
    positions.extend(ball(Vec3::new(20.0, 3.0, -2.0), 4.0, spacing, 0.0));
    let params = SurfaceParams {
        max_cells: 16 * (super::field::BLOCK as u64).pow(3),
        ..SurfaceParams::for_spacing(spacing)
    };
    let mesh = extract(&positions, None, &params).expect("16 blocks are enough");
    assert_closed(&mesh);
    assert_eq!(components(&mesh), 2);
}

#[test]
fn spray_boost_meshes_lone_droplets_and_leaves_bulk_water_alone() {
    let spacing = 0.02;
    let mut positions = ball(Vec3::new(0.1, 0.0, 0.0), 8.0, spacing, 0.0);
    let lone: Vec<Vec3> = (0..5)
        .map(|k| Vec3::new(-0.3, 0.1 * k as f32, 0.2))
        .collect();
    positions.extend(&lone);
    // Unsmoothed: Taubin shrinks a blob this small towards its centre. Isotropic: the
    // anisotropic kernels mesh lone droplets without the boost.
    let plain = SurfaceParams {
        smoothing_iterations: 0,
        kernel: SurfaceKernel::Isotropic,
        ..SurfaceParams::for_spacing(spacing)
    };
    let off = extract(&positions, None, &plain).expect("extract");
    assert_eq!(
        components(&off),
        1,
        "without the boost lone particles vanish"
    );
    for m in [0.6, 0.7] {
        let params = SurfaceParams {
            min_particle_field: m,
            ..plain.clone()
        };
        let on = extract(&positions, None, &params).expect("extract");
        assert_closed(&on);
        assert_eq!(components(&on), 6, "m {m}: the ball and five droplets");
        // A droplet's radius: where m (1 − r²/h²)³ = iso.
        let h = params.kernel_radius;
        let expected = h * (1.0 - (params.iso_level / m).cbrt()).sqrt();
        let radii: Vec<f32> = on
            .positions
            .iter()
            .filter_map(|p| lone.iter().map(|q| p.distance(*q)).find(|&d| d < spacing))
            .collect();
        let mean = radii.iter().sum::<f32>() / radii.len() as f32;
        assert!(
            (mean / expected - 1.0).abs() < 0.1,
            "m {m}: radius {mean} vs {expected}"
        );
        // The ball's surface barely moves: its particles are not sparse (the five
        // droplets add about 0.1% of the ball's volume).
        let ball = enclosed_volume(&off);
        let grown = enclosed_volume(&on) - ball;
        assert!(
            grown / ball < 0.02,
            "m {m}: the mesh grew by {:.4}",
            grown / ball
        );
    }
}
