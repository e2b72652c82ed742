//! `toonwater validate spheric2 [--quality Q] [--solver S] [--walls W] --out DIR`: SPHERIC
//! benchmark test 2 against the MARIN measurements. Writes `spheric2_{solver}_{quality}.csv`
//! (`…_{quality}_mirror.csv` with mirror walls: the probe samples), `.png` (H1–H4 and P1,
//! P3, P5, P7 against the experiment) and `.md` (the scores table), and prints the table.

use anyhow::Context as _;
use std::fmt::Write as _;
use toonwater_engine::scene::{Quality, SolverMethod, WallModel};
use toonwater_engine::validation::spheric2::{self, Experiment, Run, Scores};

/// Arguments of `validate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The experiment: `spheric2`.
    experiment: String,
    /// `draft`, `preview` or `final` (the benchmark's 55/30 cm spacing).
    #[arg(long, default_value = "draft")]
    quality: String,
    /// `dfsph` or `muller2003`.
    #[arg(long, default_value = "dfsph")]
    solver: String,
    /// `dfsph`'s wall model: `akinci2012` (boundary points, the default) or `mirror`.
    #[arg(long, default_value = "akinci2012")]
    walls: String,
    /// Simulated seconds (the benchmark's 6 by default).
    #[arg(long, default_value_t = spheric2::SCORE_WINDOW.1)]
    duration: f64,
    /// Directory the CSV, plot and table go to (created if missing).
    #[arg(long)]
    out: std::path::PathBuf,
    /// Also write the outputs for the run so far every this many simulated seconds, so a
    /// long run that is stopped leaves its longest prefix (each write replaces the last).
    #[arg(long)]
    write_every: Option<f64>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.experiment != "spheric2" {
        anyhow::bail!("unknown experiment `{}`; known: spheric2", args.experiment);
    }
    let quality = Quality::ALL
        .into_iter()
        .find(|q| q.name() == args.quality)
        .with_context(|| format!("--quality `{}`: want draft, preview or final", args.quality))?;
    let method = match args.solver.as_str() {
        "dfsph" => SolverMethod::Dfsph,
        "muller2003" => SolverMethod::Muller2003,
        other => anyhow::bail!("--solver `{other}`: want dfsph or muller2003"),
    };
    let walls = match args.walls.as_str() {
        "akinci2012" => WallModel::Akinci2012,
        "mirror" if method == SolverMethod::Dfsph => WallModel::Mirror,
        "mirror" => anyhow::bail!("--walls mirror: only with --solver dfsph"),
        other => anyhow::bail!("--walls `{other}`: want akinci2012 or mirror"),
    };
    if !(args.duration > 0.0 && args.duration <= 10.0) {
        anyhow::bail!("--duration {}: want (0, 10] s", args.duration);
    }
    let every = args.write_every.unwrap_or(f64::INFINITY);
    if every.is_nan() || every <= 0.0 {
        anyhow::bail!("--write-every {every}: want a positive number of seconds");
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create --out {}", args.out.display()))?;
    let mut scene = spheric2::scene(method, quality);
    scene.solver.walls = walls;
    println!(
        "spheric2 {} {}, {} walls: spacing {:.4} m, {} s",
        args.solver,
        args.quality,
        walls.name(),
        spheric2::spacing(quality),
        args.duration
    );
    let exp = Experiment::marin();
    let (mut stem, mut label) = (
        format!("spheric2_{}_{}", args.solver, args.quality),
        format!("{} {}", args.solver, args.quality),
    );
    if walls == WallModel::Mirror {
        stem.push_str("_mirror");
        label.push_str(", mirror walls");
    }
    let run = spheric2::run_reporting(&scene, args.duration, every, |prefix| {
        // A failed prefix write is reported and the run goes on: the whole run's write
        // at the end reports its own failure.
        if let Err(e) = write_outputs(&args, &stem, &label, prefix, &exp, false) {
            eprintln!("warning: the outputs at {:.2} s: {e:#}", prefix.simulated);
        }
    })
    .with_context(|| format!("spheric2 {} {}", args.solver, args.quality))?;
    write_outputs(&args, &stem, &label, &run, &exp, true)
}

/// Scores `run`, prints its table and writes its CSV, table and plot under `--out`,
/// naming each file written when `verbose`.
fn write_outputs(
    args: &Args,
    stem: &str,
    label: &str,
    run: &Run,
    exp: &Experiment,
    verbose: bool,
) -> anyhow::Result<()> {
    let scores = spheric2::score(&run.series, exp);
    let table = table(label, run, &scores);
    print!("{table}");
    let write = |ext: &str, bytes: &[u8]| -> anyhow::Result<()> {
        let path = args.out.join(format!("{stem}.{ext}"));
        // Written beside and renamed over, so a run killed mid-write keeps the last prefix.
        let part = args.out.join(format!("{stem}.{ext}.part"));
        std::fs::write(&part, bytes).with_context(|| format!("cannot write {}", part.display()))?;
        std::fs::rename(&part, &path)
            .with_context(|| format!("cannot rename {} to {}", part.display(), path.display()))?;
        if verbose {
            println!("wrote {}", path.display());
        }
        Ok(())
    };
    write("csv", run.series.to_csv().as_bytes())?;
    write("md", table.as_bytes())?;
    let title = format!("SPHERIC test 2, {label}");
    let img = super::validate_plot::plot(&title, &run.series, exp);
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .context("cannot encode the plot")?;
    write("png", &png)
}

/// The scores as a Markdown table, with the run's cost.
fn table(label: &str, run: &Run, s: &Scores) -> String {
    let ms = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{:.0}", 1e3 * t));
    // A prefix that has not reached a probe's arrival yet says so, not "never".
    let sim_ms = |t: Option<f64>| {
        t.map_or(format!("none in {:.0} ms", 1e3 * run.simulated), |t| {
            format!("{:.0}", 1e3 * t)
        })
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "SPHERIC test 2, {label}: {} particles, {:.2} s simulated in {:.1} s wall \
         ({:.1} wall s per simulated s), {} substeps\n",
        run.particles,
        run.simulated,
        run.wall,
        run.wall / run.simulated.max(1e-9),
        run.substeps
    );
    let _ = writeln!(
        out,
        "| probe | arrival sim ms | arrival exp ms | Δ ms | mean abs ΔH cm, {:.2}–{:.2} s |",
        spheric2::SCORE_WINDOW.0,
        run.simulated.min(spheric2::SCORE_WINDOW.1)
    );
    let _ = writeln!(out, "|---|---|---|---|---|");
    for (name, dh) in &s.mean_abs_dh {
        let arrival = s.arrivals.iter().find(|a| a.0 == *name);
        let (sim, exp, delta) = match arrival {
            Some(&(_, a, b)) => (
                sim_ms(a),
                ms(b),
                match (a, b) {
                    (Some(a), Some(b)) => format!("{:+.0}", 1e3 * (a - b)),
                    _ => "—".into(),
                },
            ),
            None => ("—".into(), "—".into(), "—".into()),
        };
        let _ = writeln!(
            out,
            "| {name} | {sim} | {exp} | {delta} | {:.2} |",
            100.0 * dh
        );
    }
    let (p, t) = s.p1_peak;
    let (pe, te) = s.p1_peak_exp;
    if p.is_nan() {
        let _ = writeln!(
            out,
            "\nP1 impact peak: not reached (the run covers 0–{:.0} ms, the impact window \
             {:.0}–{:.0} ms; experiment {:.0} Pa at {:.0} ms)",
            1e3 * run.simulated,
            1e3 * spheric2::IMPACT_WINDOW.0,
            1e3 * spheric2::IMPACT_WINDOW.1,
            pe,
            1e3 * te
        );
        return out;
    }
    let _ = writeln!(
        out,
        "\nP1 impact peak: {:.0} Pa at {:.0} ms (experiment {:.0} Pa at {:.0} ms; {:+.0} %, {:+.0} ms)",
        p,
        1e3 * t,
        pe,
        1e3 * te,
        100.0 * (p / pe - 1.0),
        1e3 * (t - te)
    );
    out
}
