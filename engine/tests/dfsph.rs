//! Physics checks of the `dfsph` solver: a resting tank stays at rest density within its
//! tolerance and loses energy, the dam break keeps mass and walls, the result does not
//! depend on the thread count, and the front against Martin & Moyce 1952.

use toonwater_engine::scene::{Limits, Quality, Scene, SolverMethod};
use toonwater_engine::sim::Simulation;
use toonwater_engine::validation::{dam_break_scene, run_dam_break};

fn scene(json: serde_json::Value) -> Scene {
    serde_json::from_value(json).expect("test scene parses")
}

fn sim(scene: &Scene) -> Simulation {
    Simulation::from_scene(scene, &Limits::default()).expect("test scene is valid")
}

/// A 10 cm deep layer at 1 cm spacing in a closed box.
fn resting_tank(tolerance: f32) -> Scene {
    scene(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.2, 0.2, 0.2] },
        "fluid": { "particle_spacing": 0.01, "kernel_ratio": 2.0, "viscosity": 0.05 },
        "solver": { "method": "dfsph", "frame_dt": 0.01, "tolerance": tolerance },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.2, 0.2, 0.1] }]
    }))
}

#[test]
fn a_resting_tank_keeps_rest_density_within_tolerance_and_its_energy_never_grows() {
    let mut sim = sim(&resting_tank(0.0005));
    let (mass, n) = (sim.fluid().mass as f64, sim.particles().len());
    let mut worst_mean = 0.0f32;
    let mut energy = Vec::new();
    for _ in 0..100 {
        let r = sim.step_frame().unwrap();
        assert_eq!(r.health.escaped, 0);
        assert!(!r.capped, "frame {} hit the substep cap", r.frame);
        worst_mean = worst_mean.max(r.health.mean_density_deviation);
        if std::env::var_os("TOONWATER_PRINT").is_some() {
            println!(
                "{} sub {} it {} div {} err {:.5} mean {:.5} max {:.5} v {:.4}",
                r.frame,
                r.substeps,
                r.density_iterations,
                r.divergence_iterations,
                r.solver_density_error,
                r.health.mean_density_deviation,
                r.health.max_density_deviation,
                r.health.max_speed
            );
        }
        energy.push(r.health.kinetic_energy / (mass * n as f64));
    }
    assert!(worst_mean <= 0.001, "mean compression {worst_mean}");
    // The lattice starts at rest and exactly at ρ0 but is not the solver's equilibrium
    // under gravity: the bottom fluid layer's own pressure does not push it off the floor
    // (its gradient sum over a full lattice neighbourhood, wall points included, is zero),
    // so every second layer sinks onto the one below in the first frame (the density
    // constraint cannot see that odd-even motion) and the tank repacks. Tolerance,
    // substep size and warm start do not change it; viscosity rings it down. Measured:
    // peak specific KE 4.9e-3 J/kg at frame 10 (v_rms ≈ 0.09 m/s, in the bulk as much
    // as at the surface and walls), 0.20 of that at 1 s. Bound the peak at twice that; it
    // must not grow (the last 20 frames stay below the peak of the first 80) and it must
    // decay: a start-up transient peaking early and at most 0.3 of its peak at 1 s, not
    // a shimmer the solves keep feeding.
    let peak = energy[..80].iter().cloned().fold(0.0, f64::max);
    assert!(peak < 1e-2, "peak specific KE {peak:.3e} J/kg");
    let late = energy[80..].iter().cloned().fold(0.0, f64::max);
    assert!(late <= peak, "{late} > {peak}");
    let (peak_frame, _) = energy
        .iter()
        .enumerate()
        .fold((0, 0.0), |b, (k, &e)| if e > b.1 { (k, e) } else { b });
    if std::env::var_os("TOONWATER_PRINT").is_some() {
        println!(
            "peak {peak:.3e} J/kg at frame {}, frame 100 {:.3e} ({:.3} of the peak)",
            peak_frame + 1,
            energy[99],
            energy[99] / peak
        );
    }
    assert!(peak_frame < 30, "KE peaked at frame {}", peak_frame + 1);
    assert!(
        energy[99] <= 0.3 * peak,
        "KE at 1 s is {:.3} of its peak",
        energy[99] / peak
    );
}

#[test]
fn the_dam_break_keeps_mass_exact_and_every_particle_inside() {
    let s = dam_break_scene(SolverMethod::Dfsph, Quality::Draft);
    let mut sim = sim(&s);
    let n = sim.particles().len();
    let (lo, hi) = (s.domain.min, s.domain.max);
    for _ in 0..60 {
        let r = sim.step_frame().unwrap();
        assert_eq!(r.health.escaped, 0, "frame {}", r.frame);
        assert!(
            r.density_iterations >= 2 * r.substeps,
            "two density iterations per substep"
        );
        let p = sim.particles();
        assert_eq!(p.len(), n);
        let mut ids = p.id.clone();
        ids.sort_unstable();
        assert!(ids.iter().enumerate().all(|(k, &id)| id == k as u32));
        for x in &p.position {
            assert!((0..3).all(|a| x[a] >= lo[a] && x[a] <= hi[a]), "{x}");
        }
    }
}

/// Total energy E = KE + m g z of the draft dam break (closed box, no inflow) over 60
/// frames of 5 ms: the largest gain of one frame as a fraction of the initial energy, and
/// the final energy over the initial.
fn dam_break_energy(scene: &Scene) -> (f64, f64) {
    let mut sim = sim(scene);
    let m = sim.fluid().mass as f64;
    let total = |sim: &Simulation| {
        let p = sim.particles();
        p.position
            .iter()
            .zip(&p.velocity)
            .map(|(x, v)| 0.5 * m * v.length_squared() as f64 + m * 9.8 * x.z as f64)
            .sum::<f64>()
    };
    let e0 = total(&sim);
    let (mut last, mut worst) = (e0, f64::NEG_INFINITY);
    for _ in 0..60 {
        sim.step_frame().unwrap();
        let e = total(&sim);
        if std::env::var_os("TOONWATER_PRINT").is_some() {
            println!("E {e:.5} ({:+.5})", (e - last) / e0);
        }
        worst = worst.max((e - last) / e0);
        last = e;
    }
    (worst, last / e0)
}

/// Energy must not grow. Not met strictly: the density solve stops at its mean tolerance
/// and the compression it leaves comes back as outward velocity (see `dfsph.rs`), so a
/// frame can gain in proportion to the tolerance. Measured: at draft's 0.5% at most
/// +0.23% of the initial energy in one frame, at 0.1% at most +0.02%. Bounded at about
/// twice those; overall the energy must fall.
#[test]
fn energy_falls_overall_and_a_frame_gains_at_most_in_proportion_to_the_tolerance() {
    let draft = dam_break_scene(SolverMethod::Dfsph, Quality::Draft);
    let (worst, end) = dam_break_energy(&draft);
    assert!(worst <= 5e-3, "a frame gained {:.3}%", 100.0 * worst);
    assert!(end < 1.0, "E/E0 = {end}");
    // The same run with the tolerance at 0.1% (the quality owns the tolerance, so its
    // other knobs are set by hand).
    let mut tight = draft.clone();
    let q = Quality::Draft.settings();
    tight.quality = None;
    tight.fluid.particle_spacing = Some(q.particle_spacing);
    tight.fluid.kernel_ratio = Some(q.kernel_ratio);
    tight.solver.cfl = q.cfl;
    tight.solver.tolerance = 0.001;
    tight.solver.divergence_tolerance = 0.002;
    let (worst_tight, end_tight) = dam_break_energy(&tight);
    assert!(
        worst_tight <= 5e-4,
        "a frame gained {:.3}%",
        100.0 * worst_tight
    );
    assert!(end_tight < 1.0, "E/E0 = {end_tight}");
}

#[test]
fn dfsph_is_bit_identical_at_one_and_two_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = sim(&dam_break_scene(SolverMethod::Dfsph, Quality::Draft));
            for _ in 0..20 {
                sim.step_frame().unwrap();
            }
            let p = sim.particles();
            let mut bits: Vec<u32> = p.id.clone();
            bits.extend(
                p.position
                    .iter()
                    .flat_map(|x| x.to_array().map(f32::to_bits)),
            );
            bits.extend(
                p.velocity
                    .iter()
                    .flat_map(|x| x.to_array().map(f32::to_bits)),
            );
            bits
        })
    };
    assert!(run(1) == run(2), "state differs between 1 and 2 threads");
}

#[test]
fn dfsph_at_draft_compresses_less_than_muller2003_in_the_dam_break() {
    let run = |m| {
        let mut sim = sim(&dam_break_scene(m, Quality::Draft));
        (0..30)
            .map(|_| sim.step_frame().unwrap().health.mean_density_deviation)
            .fold(0.0, f32::max)
    };
    let (d, m) = (run(SolverMethod::Dfsph), run(SolverMethod::Muller2003));
    // Draft's tolerance is 0.5% (predicted, so the drift can leave a little more):
    // measured 0.55% against muller2003's 0.88%.
    assert!(d < 0.006 && d < m, "dfsph {d}, muller2003 {m}");
}

/// A narrow 45-layer column at `draft` (mean tolerance 0.5 %), collapsing.
fn deep_column(max_compression: f32) -> Scene {
    scene(serde_json::json!({
        "quality": "draft",
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.6, 0.06, 0.6] },
        "fluid": { "viscosity": 0.01 },
        "solver": { "method": "dfsph", "max_substeps": 128, "max_compression": max_compression },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.1, 0.06, 0.45] }]
    }))
}

#[test]
fn the_density_solve_leaves_no_particle_of_a_deep_column_far_compressed() {
    // The largest density deviation of the first 50 ms, before the front meets a wall.
    let worst = |max_compression| {
        let mut sim = sim(&deep_column(max_compression));
        (0..5)
            .map(|_| sim.step_frame().unwrap().health.max_density_deviation)
            .fold(0.0, f32::max)
    };
    // The mean alone (a bound of 50 % never binds) lets the floor layer reach 6.7 %;
    // the default 3 % bound holds it at 3.05 % (the drift after the predicted solve
    // adds a little).
    let (capped, loose) = (worst(0.03), worst(0.5));
    assert!(capped <= 0.035, "with the default bound: {capped}");
    assert!(
        loose >= 0.05,
        "with the mean alone: {loose} (the case no longer shows it)"
    );
}

/// The `breaking_wave` showcase's 45 cm column with `dfsph` at `draft`: with the mean
/// tolerance alone its floor layer stayed 10–24 % compressed and sprang back, and the
/// energy guard stopped it at frame 5.
#[test]
#[ignore = "≈10 s of release-mode simulation (29k particles, 12 frames); run by .ci/run with --ignored"]
fn the_breaking_wave_runs_with_dfsph_at_draft_past_its_old_blow_up() {
    let preset = toonwater_engine::scene::preset("breaking_wave").unwrap();
    let mut doc = serde_json::to_value(preset).unwrap();
    doc["quality"] = "draft".into();
    doc["fluid"] = serde_json::json!({ "viscosity": 0.01 });
    doc["solver"] = serde_json::json!({ "method": "dfsph", "max_substeps": 128 });
    let mut sim = sim(&scene(doc));
    let energy: Vec<f64> = (0..12)
        .map(|_| {
            let r = sim.step_frame().unwrap_or_else(|e| panic!("{e}"));
            r.health.total_energy()
        })
        .collect();
    // Measured: the energy falls from frame 4 on (54.09 J at frame 4, 53.26 J at 20,
    // after 53.7 J at frame 1); with the mean alone the guard stopped it at frame 5.
    assert!(energy[11] <= 1.02 * energy[0], "{energy:?}");
}

/// The validation the issue asks for: `dfsph` at `final` (24k particles) against Martin &
/// Moyce. Achieved on this machine: front error 15.5% (the simulated front runs ahead of
/// the experiment; see docs/validation.md), mean density error 0.046–0.060%.
/// The target is 3% and is not met; this asserts what is achieved so a regression shows.
/// The lead is a constant time offset: delayed by the best ΔT ≈ 0.29 the front's mean error
/// is 0.54%, and the same delay, never fitted to them, brings the experiment's later points
/// (T ∈ [3.3, 6.4], held out) from 10.2% to 2.1% (reported apart, never folded into the
/// front error).
#[test]
#[ignore = "10-20 s of release-mode simulation (24k particles to T = 6.5); run by .ci/run with --ignored"]
fn dam_break_front_at_final_is_within_16_percent_of_martin_moyce_and_a_time_shift_predicts_the_held_out_points()
 {
    let r = run_dam_break(&dam_break_scene(SolverMethod::Dfsph, Quality::Final)).unwrap();
    assert!(r.particles >= 10_000);
    assert!(r.front_error <= 0.16, "front error {:.4}", r.front_error);
    let (shift, shifted) = r.time_shift;
    assert!((0.2..=0.35).contains(&shift), "time shift {shift}");
    assert!(shifted <= 0.01, "error after the shift {shifted:.4}");
    let (held_out, held_out_shifted) = r.held_out_error;
    assert!(
        held_out_shifted <= 0.03 && held_out_shifted < 0.5 * held_out,
        "held-out error {held_out:.4}, after the fitted shift {held_out_shifted:.4}"
    );
    assert!(
        r.mean_density_error <= 0.001,
        "mean density {}",
        r.mean_density_error
    );
}

/// Dissipation is not what the experiment's lag is: a more viscous `dfsph` dam break at
/// `draft` slows its front enough to score the four points of the window (3.3 % at
/// 20 Pa·s, 20,000 × water's viscosity) but then misses the held-out later points (15 %),
/// and the viscosity that fits the held-out points (5 Pa·s: 3.9 %) leaves the window at
/// 9 %. Measured, with the best of each sweep: no μ in [0.05, 50] Pa·s brings both
/// windows within 6 % (best 6.2 % at 10 Pa·s), while at the validation's 0.05 Pa·s one
/// constant delay brings both within 1.4 % at `draft` (0.59 % and 1.35 %; at `final`,
/// the test above, 0.54 % and 2.1 %).
#[test]
#[ignore = "≈10 s of release-mode simulation (nine draft dam breaks to T = 6.5); run by .ci/run with --ignored"]
fn no_viscosity_fits_both_the_scored_and_the_held_out_front_points_at_draft() {
    let mut best = (f64::INFINITY, 0.0f32);
    for mu in [0.05f32, 1.0, 2.0, 5.0, 7.0, 10.0, 14.0, 20.0, 50.0] {
        let mut scene = dam_break_scene(SolverMethod::Dfsph, Quality::Draft);
        scene.fluid.viscosity = mu;
        let r = run_dam_break(&scene).unwrap();
        let worse = r.front_error.max(r.held_out_error.0);
        if worse < best.0 {
            best = (worse, mu);
        }
    }
    assert!(
        best.0 > 0.05,
        "μ = {} Pa·s fits both windows within {:.4}",
        best.1,
        best.0
    );
}
