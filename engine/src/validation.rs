//! The dam-break validation against Martin & Moyce 1952 (their table is copied in
//! `data/martin_moyce_1952.csv`):
//! a column of width a and height 2a (n² = 2) collapses along a dry floor; the surge front
//! Z = x/a is compared with the experiment at T = t √(2g/a).
//!
//! The front is the leading edge of the particles with at least a quarter of a resting
//! particle's neighbours (within h), so a lone droplet thrown ahead does not count: the
//! largest x among them plus half a spacing, since a particle stands for the cube of fluid
//! around it (a resting column then reads Z = 1 exactly, as the experiment's does). The
//! error is the mean of |Z_sim − Z_exp| / Z_exp over the experiment's points with
//! T ∈ [0.8, 3.3], Z_sim interpolated linearly between frames.
//!
//! Reported beside it, never folded in: the constant time shift ΔT that best aligns the
//! simulated front with the experiment's and the error left after it ([`best_time_shift`]).
//! A front that is right in shape but early by a fixed ΔT points at the start (the
//! experiment's release of the column takes time; ours is instantaneous), one that needs
//! no shift but still misses points at the flow itself. The experiment's later points
//! ([`T_HELD_OUT`]) are never scored or fitted to: they test, out of sample, whether the ΔT
//! fitted on [`T_WINDOW`] is a time offset (it then predicts them) or a fit to four points.
//! [`dam_break_scene_with_gate`] replaces the instantaneous release by a lifted gate, one
//! release model that can be tested against the same data.

pub mod spheric2;

use crate::scene::{Motion, Obstacle, Quality, Scene, SolverMethod, preset};
use crate::sim::{SimError, Simulation};
use std::time::Instant;

/// The experiment's (T, Z) points, from the CSV in `data/`.
pub fn martin_moyce() -> Vec<(f64, f64)> {
    include_str!("data/martin_moyce_1952.csv")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('T'))
        .filter_map(|l| {
            let (t, z) = l.split_once(',')?;
            Some((t.trim().parse().ok()?, z.trim().parse().ok()?))
        })
        .collect()
}

/// The window of T the error is taken over.
pub const T_WINDOW: (f64, f64) = (0.8, 3.3);
/// The experiment's later points, never scored and never fitted to: a time shift (or a
/// release model) chosen on [`T_WINDOW`] is tested here, out of sample. It ends before the
/// front (Z ≈ 9 at T = 6.3) reaches the preset's far wall at Z = 10.
pub const T_HELD_OUT: (f64, f64) = (3.3, 6.4);
/// How long a validation run simulates, dimensionless time: past [`T_HELD_OUT`].
pub const T_END: f64 = 6.5;
/// Column width a of the dam-break preset, metres.
pub const COLUMN_WIDTH: f64 = 0.1;
/// Dynamic viscosity of the validation runs, Pa·s: far above water's 0.001 (which SPH at
/// these resolutions cannot resolve) but 40× below the preset's artificial 2.0, whose
/// drag makes the `muller2003` front lag the experiment (at `draft` its error goes from
/// 2.6 % to 10.1 %, best ΔT from −0.05 to −0.19; `tradeoff --viscosity 0.05,2`). `dfsph`
/// barely notices viscosity below a few Pa·s.
pub const VALIDATION_VISCOSITY: f32 = 0.05;

/// The dam-break preset with a solver and a quality preset applied, frames of 5 ms (so
/// the front is sampled every ΔT = 0.07), with the default artificial viscosity rather
/// than the preset's pinned 0.
pub fn dam_break_scene(method: SolverMethod, quality: Quality) -> Scene {
    let mut s = preset("dam_break").expect("dam_break preset exists");
    s.fluid.particle_spacing = None;
    s.fluid.kernel_ratio = None;
    s.fluid.viscosity = VALIDATION_VISCOSITY;
    // At the low validation viscosity the paper's solver (α = 0) gains energy until it
    // stops `unstable` at `draft` (docs/validation.md).
    s.fluid.artificial_viscosity = None;
    s.quality = Some(quality);
    s.solver.method = method;
    s.solver.frame_dt = 0.005;
    s.solver.max_substeps = 256;
    s
}

/// Thickness of the validation gate, metres (two spacings at `final`, one at `draft`).
pub const GATE_THICKNESS: f32 = 0.01;

/// [`dam_break_scene`] with the column held by a gate — a plate across the tank at x = a,
/// from just below the floor to the ceiling — lifted at `lift_speed` m/s from t = 0 until
/// it is clear of the tank, instead of released all at once. Real dam-break columns are released this way
/// (a gate pulled up, a diaphragm pulled away), and the time it takes delays the front.
pub fn dam_break_scene_with_gate(method: SolverMethod, quality: Quality, lift_speed: f32) -> Scene {
    let mut s = dam_break_scene(method, quality);
    let a = COLUMN_WIDTH as f32;
    let (dmin, dmax) = (s.domain.min, s.domain.max);
    s.obstacles.push(Obstacle::Box {
        // Its bottom starts below the floor, so a particle on the floor meets its face.
        min: [a, dmin[1], dmin[2] - GATE_THICKNESS],
        max: [a + GATE_THICKNESS, dmax[1], dmax[2]],
        motion: Some(Motion {
            velocity: [0.0, 0.0, lift_speed],
            start: 0.0,
            stop: (dmax[2] - dmin[2] + GATE_THICKNESS) / lift_speed,
        }),
    });
    s
}

/// The front position x (metres) of a simulation: the leading edge (centre + half a
/// spacing) of the farthest particle with at least a quarter of the resting lattice's
/// neighbour count.
pub fn front_position(sim: &Simulation) -> f32 {
    let min = (0.25 * (sim.fluid().expected_neighbours() - 1.0)).round() as usize;
    let lists = sim.neighbours();
    let p = sim.particles();
    (0..p.len())
        .filter(|&i| lists.of(i).len() >= min)
        .map(|i| p.position[i].x)
        .fold(0.0, f32::max)
        + 0.5 * sim.fluid().spacing
}

/// What one validation run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct DamBreakRun {
    /// Fluid particles.
    pub particles: usize,
    /// Substeps taken in all.
    pub substeps: u64,
    /// Simulated time, seconds.
    pub simulated: f64,
    /// Wall-clock time of the stepping, seconds.
    pub wall: f64,
    /// (T, Z) after every frame.
    pub front: Vec<(f64, f64)>,
    /// Z of the leading edge of the farthest particle of all after every frame (same T as
    /// `front`): how far spray and the thinnest sheet run ahead of the front that is scored.
    pub farthest: Vec<f64>,
    /// Mean |Z_sim − Z_exp| / Z_exp over the experiment's points in [`T_WINDOW`].
    pub front_error: f64,
    /// The delay ΔT (dimensionless time) of the simulated front that fits the experiment
    /// best, and the error left after it ([`best_time_shift`]); reported, never scored.
    pub time_shift: (f64, f64),
    /// Mean relative error over the held-out points ([`T_HELD_OUT`]): as simulated, and
    /// with the front delayed by the ΔT fitted on [`T_WINDOW`] (`time_shift.0`).
    pub held_out_error: (f64, f64),
    /// Mean over frames of the mean compression max(0, ρ/ρ0 − 1), dimensionless.
    pub mean_density_error: f64,
    /// Largest compression seen in any frame, dimensionless.
    pub max_density_error: f64,
    /// Mean pressure (constant-density) iterations per substep (`dfsph`; 0 otherwise).
    pub density_iterations: f64,
    /// Mean divergence iterations per substep (`dfsph`; 0 otherwise).
    pub divergence_iterations: f64,
    /// Particle positions at the end, metres (for surface timings).
    pub final_positions: Vec<glam::Vec3>,
    /// Particle spacing of the run, metres.
    pub spacing: f32,
}

/// Runs `scene` (a dam break with its column against x = min) until T = [`T_END`] and
/// compares its front with the experiment.
pub fn run_dam_break(scene: &Scene) -> Result<DamBreakRun, String> {
    let mut sim = Simulation::from_scene(scene, &Default::default()).map_err(|e| e.to_string())?;
    let g = 9.8f64;
    let t_scale = (2.0 * g / COLUMN_WIDTH).sqrt();
    let t_end = T_END / t_scale;
    let mut run = DamBreakRun {
        particles: sim.particles().len(),
        substeps: 0,
        simulated: 0.0,
        wall: 0.0,
        // No neighbour lists before the first step; the column starts at Z = 1.
        front: vec![(0.0, 1.0)],
        farthest: vec![1.0],
        front_error: 0.0,
        time_shift: (0.0, 0.0),
        held_out_error: (0.0, 0.0),
        mean_density_error: 0.0,
        max_density_error: 0.0,
        density_iterations: 0.0,
        divergence_iterations: 0.0,
        final_positions: Vec::new(),
        spacing: sim.fluid().spacing,
    };
    let (mut dens_sum, mut iters, mut div_iters) = (0.0f64, 0u64, 0u64);
    let start = Instant::now();
    while sim.time() < t_end {
        let r = sim.step_frame().map_err(|e: SimError| e.to_string())?;
        if r.health.escaped != 0 {
            return Err(format!("{} particles escaped", r.health.escaped));
        }
        run.substeps += r.substeps as u64;
        iters += r.density_iterations as u64;
        div_iters += r.divergence_iterations as u64;
        dens_sum += r.health.mean_density_deviation as f64;
        run.max_density_error = run
            .max_density_error
            .max(r.health.max_density_deviation as f64);
        let x = front_position(&sim) as f64;
        run.front.push((sim.time() * t_scale, x / COLUMN_WIDTH));
        let p = sim.particles();
        let far = p.position.iter().map(|p| p.x).fold(0.0, f32::max) + 0.5 * run.spacing;
        run.farthest.push(far as f64 / COLUMN_WIDTH);
    }
    run.wall = start.elapsed().as_secs_f64();
    run.simulated = sim.time();
    let frames = (run.front.len() - 1).max(1) as f64;
    run.mean_density_error = dens_sum / frames;
    run.density_iterations = iters as f64 / run.substeps.max(1) as f64;
    run.divergence_iterations = div_iters as f64 / run.substeps.max(1) as f64;
    run.front_error = front_error(&run.front);
    run.time_shift = best_time_shift(&run.front);
    let delayed: Vec<_> = run
        .front
        .iter()
        .map(|&(t, z)| (t + run.time_shift.0, z))
        .collect();
    run.held_out_error = (
        window_error(&run.front, T_HELD_OUT),
        window_error(&delayed, T_HELD_OUT),
    );
    run.final_positions = sim.particles().position.clone();
    Ok(run)
}

/// Mean relative front error against the experiment over [`T_WINDOW`].
pub fn front_error(front: &[(f64, f64)]) -> f64 {
    window_error(front, T_WINDOW)
}

/// Mean of |Z_sim − Z_exp| / Z_exp over the experiment's points with T in `window`
/// (closed; T_HELD_OUT's lower end 3.3 holds no point, so the windows share none).
pub fn window_error(front: &[(f64, f64)], window: (f64, f64)) -> f64 {
    let points: Vec<_> = martin_moyce()
        .into_iter()
        .filter(|&(t, _)| (window.0..=window.1).contains(&t))
        .collect();
    let sum: f64 = points
        .iter()
        .map(|&(t, z)| (interpolate(front, t) - z).abs() / z)
        .sum();
    sum / points.len() as f64
}

/// The literature's fixed correction of Martin & Moyce's time origin, dimensionless T:
/// their gate took time to open, and other solvers compare Z(T + 0.175) with the
/// experiment (Lethe's dam-break example applies it as `time_correction`). Stated, never
/// fitted: reported beside the raw error and the best-fit ΔT.
pub const LITERATURE_TIME_CORRECTION: f64 = 0.175;

/// [`front_error`] of the front delayed by [`LITERATURE_TIME_CORRECTION`].
pub fn corrected_front_error(front: &[(f64, f64)]) -> f64 {
    let dt = LITERATURE_TIME_CORRECTION;
    let delayed: Vec<_> = front.iter().map(|&(t, z)| (t + dt, z)).collect();
    front_error(&delayed)
}

/// The delay ΔT ∈ [−1, 1] (steps of 0.001) that minimises the error of the front
/// delayed by it, Z(T − ΔT) (held at its first value before the start), against the
/// experiment, with that error. ΔT > 0: the experiment's front lags the simulated one by
/// a constant time, as a release that is not instantaneous would make it.
pub fn best_time_shift(front: &[(f64, f64)]) -> (f64, f64) {
    (-1000..=1000)
        .map(|k| {
            let dt = k as f64 * 1e-3;
            let delayed: Vec<_> = front.iter().map(|&(t, z)| (t + dt, z)).collect();
            (dt, front_error(&delayed))
        })
        .fold(
            (0.0, f64::INFINITY),
            |best, c| if c.1 < best.1 { c } else { best },
        )
}

fn interpolate(series: &[(f64, f64)], t: f64) -> f64 {
    let k = series.partition_point(|&(ts, _)| ts < t);
    if k == 0 {
        return series[0].1;
    }
    if k >= series.len() {
        return series[series.len() - 1].1;
    }
    let ((t0, z0), (t1, z1)) = (series[k - 1], series[k]);
    z0 + (z1 - z0) * (t - t0) / (t1 - t0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_experiment_has_four_points_in_the_window() {
        let d = martin_moyce();
        assert_eq!(d.len(), 15);
        assert_eq!(d[0], (0.832, 1.217));
        let n = d
            .iter()
            .filter(|&&(t, _)| (T_WINDOW.0..=T_WINDOW.1).contains(&t))
            .count();
        assert_eq!(n, 4);
    }

    #[test]
    fn the_experiment_itself_scores_zero_and_a_10_percent_lead_scores_10_percent() {
        let d = martin_moyce();
        assert!(front_error(&d) < 1e-12);
        let ahead: Vec<_> = d.iter().map(|&(t, z)| (t, z * 1.1)).collect();
        assert!((front_error(&ahead) - 0.1).abs() < 1e-9);
    }

    #[test]
    fn the_literature_correction_is_a_fixed_delay_of_0_175() {
        let d = martin_moyce();
        let early: Vec<_> = d
            .iter()
            .map(|&(t, z)| (t - LITERATURE_TIME_CORRECTION, z))
            .collect();
        assert!(corrected_front_error(&early) < 1e-9);
        assert!(front_error(&early) > 0.05);
    }

    #[test]
    fn a_front_early_by_a_fixed_time_is_found_with_its_shift() {
        // A front that follows a straight line through the data, then the same 0.2 earlier.
        let line: Vec<_> = (0..=60)
            .map(|k| {
                let t = k as f64 * 0.07;
                (t, 1.0 + 0.9 * t)
            })
            .collect();
        let early: Vec<_> = line.iter().map(|&(t, z)| (t - 0.2, z)).collect();
        let (dt0, e0) = best_time_shift(&line);
        let (dt, e) = best_time_shift(&early);
        assert!((dt - dt0 - 0.2).abs() < 2e-3, "{dt} vs {dt0} + 0.2");
        assert!((e - e0).abs() < 1e-3, "{e} vs {e0}");
        assert!(front_error(&early) > e + 0.05);
    }
}
