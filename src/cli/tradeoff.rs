//! `toonwater tradeoff [--quick] [--out DIR] [--gate-speed V]`: the dam break across
//! solvers × quality presets, measured: particles, wall seconds per simulated second, front
//! error against Martin & Moyce 1952 (and, reported apart, the constant time shift that
//! would align the front best with the error left after it, and the error over the
//! experiment's held-out later points), density error, surface time per frame. Prints a
//! table and writes `tradeoff.csv`, `tradeoff_fronts.csv` (every run's front after every
//! frame, and the experiment's points) and `tradeoff.png` (front error against cost, and
//! the fronts against the experiment). `--gate-speed` adds each configuration again with
//! the column released by a lifted gate; `--viscosity` runs them at other viscosities
//! (a dissipation sweep: does a slower, more viscous flow fit the experiment's shape?);
//! `--repeat N` reports the median wall time of N runs.

use super::tradeoff_plot::{PlotPoint, plot};
use anyhow::Context as _;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;
use toonwater_engine::scene::{MAX_OBSTACLE_SPEED, Scene};
use toonwater_engine::scene::{Quality, SolverMethod};
use toonwater_engine::surface::{SurfaceParams, extract};
use toonwater_engine::validation::{
    DamBreakRun, VALIDATION_VISCOSITY, dam_break_scene, dam_break_scene_with_gate, martin_moyce,
    run_dam_break,
};

/// The largest viscosity `--viscosity` takes, Pa·s: 100,000 × water's, past where the
/// dam break stops being a surge (at 50 Pa·s the front already lags the experiment).
const MAX_SWEEP_VISCOSITY: f32 = 100.0;

/// Arguments of `tradeoff`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Only the `draft` and `preview` presets (about 15 s instead of a minute).
    #[arg(long)]
    quick: bool,
    /// Directory for `tradeoff.csv`, `tradeoff_fronts.csv` and `tradeoff.png` (created if
    /// missing).
    #[arg(long, default_value = "target/tradeoff")]
    out: PathBuf,
    /// Only this solver (`muller2003` or `dfsph`); both by default.
    #[arg(long)]
    solver: Option<String>,
    /// Only this quality preset (`draft`, `preview` or `final`); all (or, with `--quick`,
    /// the first two) by default.
    #[arg(long)]
    quality: Option<String>,
    /// Also run every configuration with the column held by a gate lifted at this speed
    /// (m/s) instead of released at once (a release model; rows marked `gate V m/s`).
    #[arg(long)]
    gate_speed: Option<f32>,
    /// Dynamic viscosities to run every configuration at, Pa·s, comma-separated (default
    /// the validation's 0.05); the plot shows the first.
    #[arg(long, value_delimiter = ',', default_values_t = [VALIDATION_VISCOSITY])]
    viscosity: Vec<f32>,
    /// Run each configuration this many times and report the median wall time (the
    /// simulation is deterministic, so every other figure is the same each time).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=9))]
    repeat: u32,
}

/// One configuration's measurements.
struct Row {
    solver: &'static str,
    quality: Quality,
    /// `instant`, or `gate V m/s`.
    release: String,
    /// Dynamic viscosity of the run, Pa·s.
    viscosity: f32,
    run: DamBreakRun,
    surface_ms: f64,
}

impl Row {
    fn wall_per_sim(&self) -> f64 {
        self.run.wall / self.run.simulated
    }
    fn particle_steps_per_s(&self) -> f64 {
        self.run.particles as f64 * self.run.substeps as f64 / self.run.wall
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let qualities: &[Quality] = if args.quick {
        &Quality::ALL[..2]
    } else {
        &Quality::ALL
    };
    if let Some(q) = &args.quality
        && !qualities.iter().any(|x| x.name() == q)
    {
        anyhow::bail!("--quality {q}: not one of the presets run");
    }
    let solvers = [
        ("muller2003", SolverMethod::Muller2003),
        ("dfsph", SolverMethod::Dfsph),
    ];
    if let Some(s) = &args.solver
        && !solvers.iter().any(|(name, _)| name == s)
    {
        anyhow::bail!("--solver {s}: not muller2003 or dfsph");
    }
    if let Some(v) = args.gate_speed
        && !(v.is_finite() && v > 0.0 && v <= MAX_OBSTACLE_SPEED)
    {
        anyhow::bail!("--gate-speed {v}: must be above 0 and at most {MAX_OBSTACLE_SPEED} m/s");
    }
    if let Some(mu) = args
        .viscosity
        .iter()
        .find(|mu| !(mu.is_finite() && (0.0..=MAX_SWEEP_VISCOSITY).contains(*mu)))
    {
        anyhow::bail!(
            "--viscosity {mu}: must be at least 0 and at most {MAX_SWEEP_VISCOSITY} Pa·s"
        );
    }
    let mut rows = Vec::new();
    for (solver, method) in solvers {
        if args.solver.as_ref().is_some_and(|s| s != solver) {
            continue;
        }
        for &quality in qualities {
            if args.quality.as_ref().is_some_and(|q| q != quality.name()) {
                continue;
            }
            let mut releases = vec![(String::from("instant"), None)];
            if let Some(v) = args.gate_speed {
                releases.push((format!("gate {v} m/s"), Some(v)));
            }
            for (release, gate) in releases {
                for &viscosity in &args.viscosity {
                    let mut scene = match gate {
                        None => dam_break_scene(method, quality),
                        Some(v) => dam_break_scene_with_gate(method, quality, v),
                    };
                    scene.fluid.viscosity = viscosity;
                    let run = median_run(&scene, args.repeat)
                        .with_context(|| format!("{solver} {quality:?} μ {viscosity}"))?;
                    let surface_ms = surface_ms(&run, quality)?;
                    let row = Row {
                        solver,
                        quality,
                        release: release.clone(),
                        viscosity,
                        run,
                        surface_ms,
                    };
                    eprintln!(
                        "{solver} {} ({}, μ {viscosity} Pa·s): {:.1} s wall, front error {:.1}%",
                        quality.name(),
                        row.release,
                        row.run.wall,
                        100.0 * row.run.front_error
                    );
                    rows.push(row);
                }
            }
        }
    }
    let table = table(&rows);
    print!("{table}");
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create --out {}", args.out.display()))?;
    let csv = args.out.join("tradeoff.csv");
    std::fs::write(&csv, csv_text(&rows))
        .with_context(|| format!("cannot write {}", csv.display()))?;
    let fronts = args.out.join("tradeoff_fronts.csv");
    std::fs::write(&fronts, fronts_text(&rows))
        .with_context(|| format!("cannot write {}", fronts.display()))?;
    let png = args.out.join("tradeoff.png");
    // The plot shows the instantaneous release at the first viscosity, the configurations
    // the table is about.
    let points: Vec<_> = rows
        .iter()
        .filter(|r| r.release == "instant" && r.viscosity == args.viscosity[0])
        .map(|r| PlotPoint {
            solver: r.solver,
            quality: r.quality,
            wall_per_sim: r.wall_per_sim(),
            front_error: r.run.front_error,
            front: r.run.front.clone(),
        })
        .collect();
    plot(&points, &martin_moyce())
        .save(&png)
        .with_context(|| format!("cannot write {}", png.display()))?;
    println!(
        "wrote {}, {} and {}",
        csv.display(),
        fronts.display(),
        png.display()
    );
    Ok(())
}

/// `scene` run `repeat` times: the first run's figures with the median wall time.
fn median_run(scene: &Scene, repeat: u32) -> anyhow::Result<DamBreakRun> {
    let mut run = run_dam_break(scene).map_err(anyhow::Error::msg)?;
    let mut walls = vec![run.wall];
    for _ in 1..repeat {
        let again = run_dam_break(scene).map_err(anyhow::Error::msg)?;
        // Deterministic: a repeat that differs is a bug, not noise.
        if again.front != run.front {
            anyhow::bail!("a repeated run gave a different front");
        }
        walls.push(again.wall);
    }
    walls.sort_by(f64::total_cmp);
    run.wall = walls[walls.len() / 2];
    Ok(run)
}

/// Mean time of three surface extractions of the final state, milliseconds, with the
/// quality's cell size.
fn surface_ms(run: &DamBreakRun, quality: Quality) -> anyhow::Result<f64> {
    let mut params = SurfaceParams::for_spacing(run.spacing);
    params.cell_size = run.spacing * quality.settings().surface_cell_ratio;
    let start = Instant::now();
    for _ in 0..3 {
        extract(&run.final_positions, None, &params)
            .with_context(|| format!("surface of the {} run", quality.name()))?;
    }
    Ok(start.elapsed().as_secs_f64() * 1000.0 / 3.0)
}

const HEADER: [&str; 17] = [
    "solver",
    "quality",
    "release",
    "viscosity_pa_s",
    "particles",
    "substeps",
    "wall_s_per_sim_s",
    "particle_steps_per_s",
    "front_error_pct",
    "front_shift_T",
    "front_error_after_shift_pct",
    "held_out_error_pct",
    "held_out_error_after_shift_pct",
    "mean_density_error_pct",
    "max_density_error_pct",
    "pressure_iters_per_step",
    "surface_ms_per_frame",
];

fn fields(r: &Row) -> [String; 17] {
    [
        r.solver.to_string(),
        r.quality.name().to_string(),
        r.release.clone(),
        r.viscosity.to_string(),
        r.run.particles.to_string(),
        r.run.substeps.to_string(),
        format!("{:.2}", r.wall_per_sim()),
        format!("{:.3e}", r.particle_steps_per_s()),
        format!("{:.2}", 100.0 * r.run.front_error),
        format!("{:.3}", r.run.time_shift.0),
        format!("{:.2}", 100.0 * r.run.time_shift.1),
        format!("{:.2}", 100.0 * r.run.held_out_error.0),
        format!("{:.2}", 100.0 * r.run.held_out_error.1),
        format!("{:.3}", 100.0 * r.run.mean_density_error),
        format!("{:.2}", 100.0 * r.run.max_density_error),
        format!("{:.1}", r.run.density_iterations),
        format!("{:.1}", r.surface_ms),
    ]
}

fn table(rows: &[Row]) -> String {
    let mut out = format!("| {} |\n", HEADER.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(HEADER.len()));
    for r in rows {
        let _ = writeln!(out, "| {} |", fields(r).join(" | "));
    }
    out
}

fn csv_text(rows: &[Row]) -> String {
    let mut out = HEADER.join(",") + "\n";
    for r in rows {
        out += &(fields(r).join(",") + "\n");
    }
    out
}

/// Every configuration's front after every frame (T, the scored Z, the farthest
/// particle's Z), then the experiment's points (solver `martin_moyce_1952`).
fn fronts_text(rows: &[Row]) -> String {
    let mut out = String::from("solver,quality,release,viscosity_pa_s,T,Z,Z_farthest\n");
    for r in rows {
        for (&(t, z), far) in r.run.front.iter().zip(&r.run.farthest) {
            let _ = writeln!(
                out,
                "{},{},{},{},{t:.4},{z:.4},{far:.4}",
                r.solver,
                r.quality.name(),
                r.release,
                r.viscosity
            );
        }
    }
    for (t, z) in martin_moyce() {
        let _ = writeln!(out, "martin_moyce_1952,,,,{t},{z},");
    }
    out
}
