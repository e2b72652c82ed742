//! Times the `muller2003` step against the reference probe (an external plain SPH step)
//! at the same particle and neighbour counts, alternating the two in one run.
//!
//! `cargo run --release --example muller_vs_probe -- PROBE [ROUNDS] [SIZES]`
//! (or `benches/muller_vs_probe.sh PROBE_DIR`). PROBE is the probe's binary, run as
//! `PROBE bench NX NY NZ nlist STEPS` with `SPHPROBE_K=80 SPHPROBE_DT=0.001` so that its
//! block keeps the ≈20 neighbours of `scaled_dam_break:N` at k = 80 m²/s². SIZES is a
//! comma list of `100k` and `1M` (default `100k`); PROBE `-` runs the engine alone (for a
//! profiler). Each round runs the engine, then the probe, on the same size: 5 untimed
//! steps, then 30 (100k) or 6 (1M) timed ones, in each; the engine steps its scene's
//! frames (CFL substeps), as `toonwater simulate` does. The table holds the medians over
//! rounds and the ratio of the medians.

use std::process::Command;
use std::time::Instant;

use toonwater_engine::scene::{Limits, scaled_dam_break};
use toonwater_engine::sim::Simulation;

type Failure = Box<dyn std::error::Error>;

/// The probe's step, seconds (`SPHPROBE_DT`, as in the measurement).
const DT: f64 = 0.001;
/// Untimed steps before the timed ones, as the probe does.
const WARM_UP: usize = 5;

/// One size: the engine's target particle count, the probe's block and the timed steps.
struct Size {
    label: &'static str,
    particles: usize,
    block: [usize; 3],
    steps: usize,
}

const SIZES: [Size; 2] = [
    Size {
        label: "100k",
        particles: 100_000,
        block: [74, 37, 37],
        steps: 30,
    },
    Size {
        label: "1M",
        particles: 1_000_000,
        block: [158, 79, 79],
        steps: 6,
    },
];

/// What one side measured in one round.
#[derive(Clone, Copy, Debug)]
struct Run {
    particles: usize,
    ms_per_step: f64,
    neighbours: f64,
}

fn main() -> Result<(), Failure> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: muller_vs_probe PROBE [ROUNDS] [SIZES: 100k,1M]";
    let Some(probe) = args.get(1) else {
        return Err(usage.into());
    };
    let rounds: usize = args.get(2).map_or(Ok(5), |r| r.parse())?;
    let wanted = args.get(3).map_or("100k", String::as_str);
    println!(
        "| size | engine particles | engine neighbours | engine ms/step | engine M particle-steps/s \
         | probe particles | probe neighbours | probe ms/step | probe M particle-steps/s | ratio (probe time / engine time) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for size in SIZES
        .iter()
        .filter(|s| wanted.split(',').any(|w| w == s.label))
    {
        let (mut ours, mut theirs) = (Vec::new(), Vec::new());
        for round in 0..rounds {
            let e = engine(size)?;
            // `-` as the probe: the engine alone, for a profiler.
            let p = if probe == "-" {
                e
            } else {
                run_probe(probe, size)?
            };
            eprintln!(
                "{} round {round}: engine {:.2} ms/step ({:.1} neighbours), probe {:.2} ms/step ({:.1})",
                size.label, e.ms_per_step, e.neighbours, p.ms_per_step, p.neighbours
            );
            ours.push(e);
            theirs.push(p);
        }
        let (e, p) = (median(&ours), median(&theirs));
        let psps = |r: &Run| r.particles as f64 / r.ms_per_step * 1e-3;
        println!(
            "| {} | {} | {:.1} | {:.2} | {:.2} | {} | {:.1} | {:.2} | {:.2} | {:.2}× |",
            size.label,
            e.particles,
            e.neighbours,
            e.ms_per_step,
            psps(&e),
            p.particles,
            p.neighbours,
            p.ms_per_step,
            psps(&p),
            psps(&e) / psps(&p),
        );
    }
    Ok(())
}

/// The engine's scaled dam break as `toonwater simulate scaled_dam_break:N` runs it
/// (10 ms frames of CFL substeps, health measured once a frame): `WARM_UP` substeps, then
/// frames until at least `size.steps` substeps are timed; time per substep.
fn engine(size: &Size) -> Result<Run, Failure> {
    let scene = scaled_dam_break(size.particles);
    let mut sim = Simulation::from_scene(&scene, &Limits::default())?;
    let mut warm = 0;
    while warm < WARM_UP as u32 {
        warm += sim.step_frame()?.substeps;
    }
    let (mut substeps, mut neighbours) = (0u32, 0.0);
    let before = *sim.phase_times();
    let start = Instant::now();
    while (substeps as usize) < size.steps {
        let r = sim.step_frame()?;
        substeps += r.substeps;
        neighbours = f64::from(r.health.mean_neighbours);
    }
    let wall = start.elapsed().as_secs_f64();
    let shares: Vec<String> = sim
        .phase_times()
        .entries()
        .iter()
        .zip(before.entries())
        .filter(|(a, b)| a.1 > b.1)
        .map(|(a, b)| format!("{} {:.2} ms", a.0, 1e3 * (a.1 - b.1) / f64::from(substeps)))
        .collect();
    eprintln!("engine {} per step: {}", size.label, shares.join(", "));
    Ok(Run {
        particles: sim.particles().len(),
        ms_per_step: wall * 1e3 / f64::from(substeps),
        neighbours,
    })
}

/// One probe process on the block of `size`; parses its `RESULT` line.
fn run_probe(probe: &str, size: &Size) -> Result<Run, Failure> {
    let [nx, ny, nz] = size.block.map(|b| b.to_string());
    let out = Command::new(probe)
        .args(["bench", &nx, &ny, &nz, "nlist", &size.steps.to_string()])
        .env("SPHPROBE_K", "80")
        .env("SPHPROBE_DT", DT.to_string())
        .output()?;
    if !out.status.success() {
        return Err(format!("{probe} failed: {}", String::from_utf8_lossy(&out.stderr)).into());
    }
    let text = String::from_utf8(out.stdout)?;
    let line = text
        .lines()
        .find(|l| l.starts_with("RESULT"))
        .ok_or("the probe printed no RESULT line")?;
    let field = |name: &str| -> Result<f64, Failure> {
        let v = line
            .split_whitespace()
            .find_map(|kv| kv.strip_prefix(name)?.strip_prefix('='))
            .ok_or_else(|| format!("no {name} in {line}"))?;
        Ok(v.parse()?)
    };
    Ok(Run {
        particles: field("n")? as usize,
        ms_per_step: field("ms_per_step")?,
        neighbours: 0.5 * (field("nb_start")? + field("nb_end")?),
    })
}

/// The run of median step time (rounds are independent, so the other fields go with it).
fn median(runs: &[Run]) -> Run {
    let mut v = runs.to_vec();
    v.sort_by(|a, b| a.ms_per_step.total_cmp(&b.ms_per_step));
    v[v.len() / 2]
}
