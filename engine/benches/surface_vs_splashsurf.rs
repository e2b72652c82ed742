//! Times our surface extraction against splashsurf on the same particles, in one run.
//!
//! `cargo run --release --example surface_vs_splashsurf -- SPLASHSURF OUT_DIR [RUNS]`
//! (or `benches/surface_vs_splashsurf.sh`). For each 100k-particle frame of
//! `benches/support/dam_break.rs` (simulated frame 30, and the lattice stand-in), writes the
//! particles as binary f32 `.xyz`, then times ours (field, marching cubes, normals, glb
//! encoding, file write) and splashsurf 0.14.1 with the same cube size (`-r` = spacing / 2,
//! `-c=1.0`, `-l=2.0`, `-t=0.6`, output written to PLY), all in this one process, each
//! round running every contestant once (ours isotropic and anisotropic). Prints the median
//! wall time and the triangle count of each.

#[path = "support/dam_break.rs"]
mod dam_break;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use toonwater_engine::export::encode_glb;
use toonwater_engine::surface::{SurfaceKernel, SurfaceParams, extract};

type Failure = Box<dyn std::error::Error>;

fn main() -> Result<(), Failure> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: surface_vs_splashsurf SPLASHSURF OUT_DIR [RUNS]";
    let (Some(splashsurf), Some(dir)) = (args.get(1), args.get(2)) else {
        return Err(usage.into());
    };
    let runs: usize = args.get(3).map_or(Ok(5), |r| r.parse())?;
    let dir = PathBuf::from(dir);
    std::fs::create_dir_all(&dir)?;
    let (simulated, spacing) = dam_break::simulated_frame(30);
    compare(
        "simulated dam break, frame 30",
        &simulated,
        spacing,
        splashsurf,
        &dir,
        runs,
    )?;
    let stand_in = dam_break::dam_break_frame(100_000, 0.025);
    compare("lattice stand-in", &stand_in, 0.025, splashsurf, &dir, runs)
}

fn compare(
    name: &str,
    positions: &[glam::Vec3],
    spacing: f32,
    splashsurf: &str,
    dir: &Path,
    runs: usize,
) -> Result<(), Failure> {
    let xyz = dir.join("particles.xyz");
    let bytes: Vec<u8> = positions
        .iter()
        .flat_map(|p| p.to_array())
        .flat_map(f32::to_le_bytes)
        .collect();
    std::fs::write(&xyz, bytes)?;
    println!(
        "{name}: {} particles, spacing {spacing} m, cell {} m, {runs} runs each",
        positions.len(),
        spacing / 2.0
    );
    let defaults = SurfaceParams::for_spacing(spacing);
    let ours = |kernel: SurfaceKernel, smoothing: u32| SurfaceParams {
        kernel,
        smoothing_iterations: smoothing,
        ..defaults.clone()
    };
    let smoothing = defaults.smoothing_iterations;
    let ours = [
        ("isotropic, smoothing 0", ours(SurfaceKernel::Isotropic, 0)),
        (
            "isotropic, smoothing 2",
            ours(SurfaceKernel::Isotropic, smoothing),
        ),
        ("anisotropic, smoothing 2", ours(defaults.kernel, smoothing)),
    ];
    // One round times every contestant once, so all of them see the machine alike.
    let (mut times, mut triangles) = (vec![Vec::new(); ours.len() + 2], vec![0; ours.len() + 2]);
    for _ in 0..runs.max(1) {
        for (k, (_, params)) in ours.iter().enumerate() {
            let start = Instant::now();
            triangles[k] = ours_once(positions, params, &dir.join("ours.glb"))?;
            times[k].push(start.elapsed().as_secs_f64());
        }
        for (k, normals) in ["off", "on"].into_iter().enumerate() {
            let out = dir.join("splashsurf.ply");
            let start = Instant::now();
            triangles[ours.len() + k] = splashsurf_once(splashsurf, &xyz, spacing, &out, normals)?;
            times[ours.len() + k].push(start.elapsed().as_secs_f64());
        }
    }
    let names = ours
        .iter()
        .map(|(name, _)| format!("toonwater ({name})"))
        .chain(["off", "on"].map(|n| format!("splashsurf 0.14.1 (normals {n})")));
    for (k, name) in names.enumerate() {
        let mut t = times[k].clone();
        t.sort_by(f64::total_cmp);
        println!(
            "  {name}: median {:.3} s, {} triangles",
            t[t.len() / 2],
            triangles[k]
        );
    }
    Ok(())
}

fn ours_once(
    positions: &[glam::Vec3],
    params: &SurfaceParams,
    out: &Path,
) -> Result<usize, Failure> {
    let mesh = extract(positions, None, params)?;
    std::fs::write(out, encode_glb(&mesh)?)?;
    Ok(mesh.triangle_count())
}

fn splashsurf_once(
    bin: &str,
    xyz: &Path,
    spacing: f32,
    out: &Path,
    normals: &str,
) -> Result<usize, Failure> {
    let status = Command::new(bin)
        .arg("reconstruct")
        .arg(xyz)
        .arg(format!("-r={}", spacing / 2.0))
        .args(["-l=2.0", "-c=1.0", "-t=0.6", "-q"])
        .arg(format!("--normals={normals}"))
        .arg("-o")
        .arg(out)
        .status()?;
    if !status.success() {
        return Err(format!("splashsurf failed: {status}").into());
    }
    ply_faces(out)
}

/// The face count from a PLY header.
fn ply_faces(path: &Path) -> Result<usize, Failure> {
    let data = std::fs::read(path)?;
    let end = data
        .windows(10)
        .position(|w| w == b"end_header")
        .unwrap_or(data.len());
    let header = String::from_utf8_lossy(&data[..end]);
    let faces = header
        .lines()
        .find_map(|l| l.strip_prefix("element face "))
        .ok_or("no face count in the PLY header")?;
    Ok(faces.trim().parse()?)
}
