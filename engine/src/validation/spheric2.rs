//! SPHERIC benchmark test 2 (Kleefsman et al. 2005, MARIN): a 0.55 m column of water,
//! released at t = 0 by a door pulled up "almost instantaneously", runs 3.22 m along a tank
//! into a box. Unlike Martin & Moyce the time origin is the release itself, and the
//! experiment has water heights (H1–H4) and pressures on the box (P1–P8), not only a front.
//!
//! The measured series is `data/spheric_test2_marin.csv` (every second row of the
//! benchmark's file; its height columns relabelled by probe position after checking them
//! against the arrival order, see the file's header). The scores: the arrival time at each
//! tank probe (first height above [`ARRIVAL_HEIGHT`]), the mean |ΔH| over [`SCORE_WINDOW`],
//! and the P1 impact peak (value and time) within [`IMPACT_WINDOW`].

use crate::probes::ProbeSeries;
use crate::scene::{Quality, Scene, SolverMethod, preset};
use crate::sim::{SimError, Simulation};
use std::time::Instant;

/// Height above which a probe counts as reached, metres.
pub const ARRIVAL_HEIGHT: f64 = 0.01;
/// Time window the mean |ΔH| is taken over, seconds (the benchmark's 6 s).
pub const SCORE_WINDOW: (f64, f64) = (0.0, 6.0);
/// The height probes, in the order of the geometry (H1 nearest the tank's far wall).
pub const HEIGHT_PROBES: [&str; 4] = ["H1", "H2", "H3", "H4"];
/// The tank probes an arrival time is scored at (H4 stands in the reservoir).
pub const TANK_PROBES: [&str; 3] = ["H1", "H2", "H3"];
/// The pressure sensors the benchmark asks to plot.
pub const PLOTTED_SENSORS: [&str; 4] = ["P1", "P3", "P5", "P7"];
/// Window the P1 impact peak is searched in, seconds: the first impact on the box
/// (measured at 0.415 s), apart from later spikes of a noisy pressure field.
pub const IMPACT_WINDOW: (f64, f64) = (0.3, 0.7);
/// The column's depth, metres.
pub const COLUMN_DEPTH: f32 = 0.55;

/// Particle spacing of a quality, metres: `final` is the benchmark's own discretisation
/// (55/30 cm, 30 layers, 108,540 particles); `preview` twice and `draft` three times as
/// coarse (15 and 10 layers). The tabletop spacings of [`Quality::settings`] would put
/// 0.66–5 million particles in this tank.
pub fn spacing(quality: Quality) -> f32 {
    let layers = match quality {
        Quality::Draft => 10.0,
        Quality::Preview => 15.0,
        Quality::Final => 30.0,
    };
    COLUMN_DEPTH / layers
}

/// The `spheric_test2` preset at a quality (its spacing from [`spacing`], CFL factor and
/// tolerances from [`Quality::settings`]) with a solver. `muller2003` gets the weakly
/// compressible literature's speed of sound, c = 10 √(g H) (k = c² ≈ 539 m²/s², a 1 %
/// density variation), clamped pressure and the default artificial viscosity.
pub fn scene(method: SolverMethod, quality: Quality) -> Scene {
    let mut s = preset("spheric_test2").expect("spheric_test2 preset exists");
    let q = quality.settings();
    s.fluid.particle_spacing = Some(spacing(quality));
    s.solver.cfl = q.cfl;
    s.solver.tolerance = q.tolerance;
    s.solver.divergence_tolerance = q.divergence_tolerance;
    s.solver.method = method;
    if method == SolverMethod::Muller2003 {
        let c2 = 100.0 * 9.8 * COLUMN_DEPTH;
        s.fluid.stiffness = c2;
        s.fluid.clamp_pressure = true;
    }
    s
}

/// The measured series: `time` (s) and one column per probe name, P in Pa, H in m.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// Sample times, seconds.
    pub time: Vec<f64>,
    /// (name, values) in the file's order: P1–P8, H1–H4.
    pub columns: Vec<(String, Vec<f64>)>,
}

impl Experiment {
    /// The MARIN measurements.
    pub fn marin() -> Experiment {
        let text = include_str!("../data/spheric_test2_marin.csv");
        let mut lines = text.lines().filter(|l| !l.starts_with('#'));
        let header: Vec<String> = lines
            .next()
            .expect("header")
            .split(',')
            .map(|h| h.rsplit_once('_').map_or(h, |(n, _)| n).to_string())
            .collect();
        let mut time = Vec::new();
        let mut columns: Vec<(String, Vec<f64>)> = header[1..]
            .iter()
            .map(|h| (h.clone(), Vec::new()))
            .collect();
        for l in lines {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
            time.push(v[0]);
            for (c, x) in columns.iter_mut().zip(&v[1..]) {
                c.1.push(*x);
            }
        }
        Experiment { time, columns }
    }

    /// The values of `name`, if measured.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| &v[..])
    }
}

/// What one run gave.
#[derive(Clone, Debug)]
pub struct Run {
    /// The probe samples.
    pub series: ProbeSeries,
    /// Fluid particles.
    pub particles: usize,
    /// Simulated time, seconds.
    pub simulated: f64,
    /// Wall-clock seconds of the stepping.
    pub wall: f64,
    /// Substeps taken.
    pub substeps: u64,
}

/// Simulates `scene` for `duration` seconds, recording its probes.
pub fn run(scene: &Scene, duration: f64) -> Result<Run, SimError> {
    run_reporting(scene, duration, f64::INFINITY, |_| {})
}

/// [`run`], handing `report` the run so far every `every` simulated seconds (rounded to
/// whole frames) before the end, so that a run stopped part way leaves its longest
/// prefix: a `final` run is an hour of 2 cores.
pub fn run_reporting(
    scene: &Scene,
    duration: f64,
    every: f64,
    mut report: impl FnMut(&Run),
) -> Result<Run, SimError> {
    let mut sim = Simulation::from_scene(scene, &crate::scene::Limits::default())
        .expect("the spheric_test2 scene is valid");
    let frame_dt = scene.solver.frame_dt as f64;
    let frames = (duration / frame_dt).round() as u64;
    let report_frames = (every / frame_dt).round().max(1.0);
    let started = Instant::now();
    let mut substeps = 0;
    let so_far = |sim: &Simulation, series: ProbeSeries, substeps| Run {
        series,
        particles: sim.particles().len(),
        simulated: sim.time(),
        wall: started.elapsed().as_secs_f64(),
        substeps,
    };
    for frame in 1..=frames {
        substeps += sim.step_frame()?.substeps as u64;
        if frame < frames && frame as f64 % report_frames == 0.0 {
            let series = sim.probes().expect("the preset has probes").clone();
            report(&so_far(&sim, series, substeps));
        }
    }
    let series = sim.take_probes().expect("the preset has probes");
    Ok(so_far(&sim, series, substeps))
}

/// The scores of one run against the experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Scores {
    /// Per tank probe: (name, simulated arrival s, measured arrival s); `None` if never.
    pub arrivals: Vec<(&'static str, Option<f64>, Option<f64>)>,
    /// Per height probe: (name, mean |H_sim − H_exp| over the window, metres).
    pub mean_abs_dh: Vec<(&'static str, f64)>,
    /// P1's largest simulated pressure within [`IMPACT_WINDOW`] (Pa) and its time (s).
    pub p1_peak: (f64, f64),
    /// P1's largest measured pressure within [`IMPACT_WINDOW`] (Pa) and its time (s).
    pub p1_peak_exp: (f64, f64),
}

/// First time a series exceeds `level`.
fn first_above(time: &[f64], v: impl IntoIterator<Item = f64>, level: f64) -> Option<f64> {
    time.iter()
        .zip(v)
        .find(|(_, x)| *x > level)
        .map(|(t, _)| *t)
}

/// The series' value at `t`, interpolated linearly (`time` ascending; clamped at the ends).
pub fn at(time: &[f64], v: &[f64], t: f64) -> f64 {
    let k = time.partition_point(|&x| x < t);
    if k == 0 {
        return v[0];
    }
    if k >= time.len() {
        return v[time.len() - 1];
    }
    let f = (t - time[k - 1]) / (time[k] - time[k - 1]);
    v[k - 1] + f * (v[k] - v[k - 1])
}

/// Scores a run: arrivals, mean |ΔH| at the experiment's sample times within the window
/// and the run's span, and the P1 peak.
pub fn score(series: &ProbeSeries, exp: &Experiment) -> Scores {
    let col = |name: &str| -> Vec<f64> {
        series
            .column(name)
            .expect("preset probe")
            .into_iter()
            .map(|v| v as f64)
            .collect()
    };
    let t = &series.time;
    let end = t.last().copied().unwrap_or(0.0).min(SCORE_WINDOW.1);
    let arrivals = TANK_PROBES
        .iter()
        .map(|&n| {
            let sim = first_above(t, col(n), ARRIVAL_HEIGHT);
            let measured = exp.column(n).expect("measured");
            let e = first_above(&exp.time, measured.iter().copied(), ARRIVAL_HEIGHT);
            (n, sim, e)
        })
        .collect();
    let mean_abs_dh = HEIGHT_PROBES
        .iter()
        .map(|&n| {
            let (sim, measured) = (col(n), exp.column(n).expect("measured"));
            let (mut sum, mut count) = (0.0, 0usize);
            for (&te, &he) in exp.time.iter().zip(measured) {
                if te >= SCORE_WINDOW.0 && te <= end {
                    sum += (at(t, &sim, te) - he).abs();
                    count += 1;
                }
            }
            (n, sum / count.max(1) as f64)
        })
        .collect();
    Scores {
        arrivals,
        mean_abs_dh,
        p1_peak: impact_peak(t, &col("P1")),
        p1_peak_exp: impact_peak(&exp.time, exp.column("P1").expect("measured")),
    }
}

/// The largest of `v` at a `time` within [`IMPACT_WINDOW`] and that time, (Pa, s); NaNs
/// when no sample falls in the window. Later spikes of a noisy pressure field, which can
/// exceed the impact, are not the impact.
fn impact_peak(time: &[f64], v: &[f64]) -> (f64, f64) {
    time.iter()
        .zip(v)
        .filter(|(t, _)| (IMPACT_WINDOW.0..=IMPACT_WINDOW.1).contains(*t))
        .fold((f64::NAN, f64::NAN), |best, (&t, &p)| {
            if best.0.is_nan() || p > best.0 {
                (p, t)
            } else {
                best
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Limits, validate};

    #[test]
    fn the_experiment_reads_back_with_its_labels_in_arrival_order() {
        let e = Experiment::marin();
        assert!(e.time.len() > 3600 && e.time[0] >= 0.0);
        let arrive = |n: &str| first_above(&e.time, e.column(n).unwrap().iter().copied(), 0.01);
        // The water reaches the probe nearest the reservoir first.
        let (h1, h2, h3) = (
            arrive("H1").unwrap(),
            arrive("H2").unwrap(),
            arrive("H3").unwrap(),
        );
        assert!(h3 < h2 && h2 < h1, "{h3} {h2} {h1}");
        assert!(
            (h3 - 0.194).abs() < 0.003 && (h2 - 0.358).abs() < 0.003,
            "{h3} {h2}"
        );
        assert!(
            e.column("H4").unwrap()[0] > 0.54,
            "H4 stands in the reservoir"
        );
        let p1 = e.column("P1").unwrap();
        let k = (0..p1.len()).fold(0, |b, i| if p1[i] > p1[b] { i } else { b });
        assert!((p1[k] - 11239.0).abs() < 1.0 && (e.time[k] - 0.415).abs() < 0.001);
    }

    #[test]
    fn the_impact_peak_is_searched_in_the_impact_window_only() {
        let time: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
        let mut p = vec![1000.0; time.len()];
        p[45] = 12_000.0; // the impact, 0.45 s
        p[150] = 20_000.0; // a later, larger spike, 1.5 s
        p[10] = 30_000.0; // before the water arrives, 0.1 s
        assert_eq!(impact_peak(&time, &p), (12_000.0, 0.45));
        let (v, t) = impact_peak(&time[100..], &p[100..]);
        assert!(v.is_nan() && t.is_nan(), "no sample in the window");
    }

    #[test]
    fn a_reported_run_hands_over_prefixes_of_the_whole_run() {
        let mut scene = scene(SolverMethod::Dfsph, Quality::Draft);
        scene.solver.frame_dt = 0.002;
        let mut prefixes = Vec::new();
        let whole = run_reporting(&scene, 0.008, 0.004, |r| prefixes.push(r.clone())).unwrap();
        assert_eq!(prefixes.len(), 1, "one report before the end, none at it");
        let p = &prefixes[0];
        assert!((p.simulated - 0.004).abs() < 1e-9 && p.substeps < whole.substeps);
        let rows = p.series.time.len();
        assert!(rows > 0 && rows < whole.series.time.len());
        assert_eq!(p.series.time[..], whole.series.time[..rows]);
        let bits =
            |v: &[Vec<f32>]| -> Vec<u32> { v.iter().flatten().map(|x| x.to_bits()).collect() };
        assert_eq!(bits(&p.series.values), bits(&whole.series.values[..rows]));
        let plain = run(&scene, 0.008).unwrap().series;
        assert_eq!(bits(&plain.values), bits(&whole.series.values));
    }

    #[test]
    fn the_qualities_fill_the_column_on_the_benchmark_s_lattice() {
        // The benchmark's 67 × 54 × 30 at final; our lattice fits 55 points across the
        // 1 m width (docs/validation.md).
        for (q, n) in [(Quality::Final, 67 * 55 * 30), (Quality::Draft, 4_140)] {
            let v = validate(&scene(SolverMethod::Dfsph, q), &Limits::default()).unwrap();
            assert_eq!(v.initial_particles, n, "{q:?}");
        }
    }
}
