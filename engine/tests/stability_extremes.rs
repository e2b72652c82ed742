//! Stability at the extremes: each scene either runs stably (no NaN/∞, no escapes,
//! bounded energy, substeps within the cap) or is refused up front with an error naming
//! the limit. The outcome is in each test's name; docs/validation.md's table lists them.

use serde_json::{Value, json};
use toonwater_engine::scene::{Limits, Scene, validate};
use toonwater_engine::sim::Simulation;

/// A 6 cm cube of fluid (1 cm spacing, 216 particles) in a 20 cm box, with overrides.
fn cube(method: &str, patch: impl FnOnce(&mut Value)) -> Scene {
    let mut v = json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.2, 0.2, 0.2] },
        "fluid": { "particle_spacing": 0.01, "kernel_ratio": 2.0, "viscosity": 0.05,
                   "stiffness": 100.0, "clamp_pressure": true },
        "solver": { "method": method, "frame_dt": 0.01, "max_substeps": 64 },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.06, 0.06, 0.06] }]
    });
    patch(&mut v);
    serde_json::from_value(v).expect("test scene parses")
}

/// Runs `frames` frames and checks every stability condition; returns the simulation.
fn assert_runs_stably(scene: &Scene, frames: usize) -> Simulation {
    run_checked(scene, frames, true).0
}

/// Runs and checks; `energy` also bounds the kinetic energy. Returns the simulation and
/// the largest kinetic energy seen, joules.
fn run_checked(scene: &Scene, frames: usize, energy: bool) -> (Simulation, f64) {
    let mut sim = Simulation::from_scene(scene, &Limits::default()).expect("scene is valid");
    let m = sim.fluid().mass as f64;
    let g = 9.8f64;
    let height = (scene.domain.max[2] - scene.domain.min[2]) as f64;
    // Energy bound: what the scene starts with plus a fall through the whole domain for
    // every particle it can ever hold (emitters add their jets' energy too).
    let v0 = scene
        .blocks
        .iter()
        .map(|b| b.velocity.iter().map(|c| c * c).sum::<f32>())
        .chain(scene.emitters.iter().map(|e| e.speed * e.speed))
        // A moving obstacle can throw the water it meets at up to twice its own speed (an
        // elastic rebound off a moving wall; the soft muller2003 fluid is a spring).
        .chain(
            scene
                .obstacles
                .iter()
                .filter_map(|o| o.motion())
                .map(|m| 4.0 * m.top_speed() * m.top_speed()),
        )
        .fold(0.0f32, f32::max) as f64;
    let most = validate(scene, &Limits::default()).unwrap().max_particles as f64;
    let bound = most * m * (0.5 * v0 + g * height) * 1.01 + 1e-12;
    let mut peak = 0.0f64;
    for _ in 0..frames {
        let r = sim.step_frame().unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.health.escaped, 0, "frame {}: escapes", r.frame);
        assert!(!r.capped, "frame {} hit the substep cap", r.frame);
        peak = peak.max(r.health.kinetic_energy);
        assert!(
            !energy || r.health.kinetic_energy <= bound,
            "frame {}: KE {} over {bound}",
            r.frame,
            r.health.kinetic_energy
        );
        let p = sim.particles();
        assert!(
            p.position.iter().chain(&p.velocity).all(|x| x.is_finite()),
            "frame {}: non-finite state",
            r.frame
        );
    }
    (sim, peak)
}

fn assert_refused(scene: &Scene, field: &str) {
    let Err(err) = Simulation::from_scene(scene, &Limits::default()) else {
        panic!("the scene was accepted; expected a refusal naming {field}");
    };
    assert_eq!(err.field(), Some(field), "{err}");
}

fn both(f: impl Fn(&str)) {
    for method in ["muller2003", "dfsph"] {
        f(method);
    }
}

#[test]
fn frame_dt_0_0001_runs_stably_with_both_solvers() {
    both(|m| {
        assert_runs_stably(&cube(m, |v| v["solver"]["frame_dt"] = json!(0.0001)), 50);
    });
}

#[test]
fn frame_dt_0_1_with_muller2003_is_refused_naming_max_substeps() {
    assert_refused(
        &cube("muller2003", |v| v["solver"]["frame_dt"] = json!(0.1)),
        "solver.max_substeps",
    );
}

#[test]
fn frame_dt_0_1_with_dfsph_runs_stably() {
    let s = cube("dfsph", |v| v["solver"]["frame_dt"] = json!(0.1));
    assert_runs_stably(&s, 5);
}

#[test]
fn viscosity_zero_runs_stably_with_both_solvers() {
    both(|m| {
        assert_runs_stably(&cube(m, |v| v["fluid"]["viscosity"] = json!(0.0)), 40);
    });
}

#[test]
fn viscosity_1000x_nominal_is_refused_naming_max_substeps() {
    // 1000 × the paper's 3.5 Pa·s: the viscous limit 0.125 h² ρ0 / μ is 1.4 µs.
    both(|m| {
        assert_refused(
            &cube(m, |v| v["fluid"]["viscosity"] = json!(3500.0)),
            "solver.max_substeps",
        );
    });
}

#[test]
fn viscosity_1000x_nominal_runs_stably_when_the_substep_cap_allows() {
    let s = cube("muller2003", |v| {
        v["fluid"]["viscosity"] = json!(3500.0);
        v["solver"]["frame_dt"] = json!(0.0001);
        v["solver"]["max_substeps"] = json!(100);
    });
    assert_runs_stably(&s, 3);
}

#[test]
fn stiffness_tiny_runs_stably_as_a_soft_gas() {
    // k = 0.01 m²/s²: the cube slumps and compresses; muller2003 only (dfsph ignores k).
    let sim = assert_runs_stably(
        &cube("muller2003", |v| v["fluid"]["stiffness"] = json!(0.01)),
        40,
    );
    assert!(sim.health().max_density_deviation > 0.05);
}

#[test]
fn stiffness_huge_is_refused_naming_max_substeps() {
    assert_refused(
        &cube("muller2003", |v| v["fluid"]["stiffness"] = json!(1e9)),
        "solver.max_substeps",
    );
}

#[test]
fn one_particle_falls_stably_with_both_solvers() {
    both(|m| {
        let s = cube(m, |v| v["blocks"][0]["max"] = json!([0.01, 0.01, 0.01]));
        let sim = assert_runs_stably(&s, 40);
        assert_eq!(sim.particles().len(), 1);
    });
}

#[test]
fn eight_particles_run_stably_with_both_solvers() {
    both(|m| {
        let s = cube(m, |v| v["blocks"][0]["max"] = json!([0.02, 0.02, 0.02]));
        let sim = assert_runs_stably(&s, 40);
        assert_eq!(sim.particles().len(), 8);
    });
}

/// A 1M-particle block at 5 mm spacing: validated and counted without allocating.
fn million() -> Scene {
    cube("muller2003", |v| {
        v["domain"]["max"] = json!([0.6, 0.6, 0.6]);
        v["fluid"]["particle_spacing"] = json!(0.005);
        v["blocks"][0]["max"] = json!([0.5, 0.5, 0.5]);
    })
}

#[test]
fn a_dense_million_particle_block_is_accepted_and_counted() {
    let v = validate(&million(), &Limits::default()).unwrap();
    assert_eq!(v.initial_particles, 1_000_000);
}

#[test]
fn a_block_past_the_particle_limit_is_refused_naming_it() {
    let s = cube("dfsph", |v| {
        v["domain"]["max"] = json!([2.0, 2.0, 2.0]);
        v["blocks"][0]["max"] = json!([2.0, 2.0, 1.0]);
    });
    assert_refused(&s, "blocks[0]");
}

#[test]
#[ignore = "one frame of 1M particles (several seconds); run by .ci/run with --ignored"]
fn a_dense_million_particle_block_steps_stably() {
    assert_runs_stably(&million(), 1);
}

#[test]
fn nearly_overlapping_particles_from_maximal_jitter_run_stably() {
    both(|m| {
        assert_runs_stably(&cube(m, |v| v["jitter"] = json!(0.49)), 30);
    });
}

#[test]
fn a_block_through_an_obstacle_fills_around_it_and_runs_stably() {
    both(|m| {
        let s = cube(m, |v| {
            v["obstacles"] =
                json!([{ "shape": "box", "min": [0.02, 0.02, 0.0], "max": [0.04, 0.04, 0.1] }]);
        });
        let sim = assert_runs_stably(&s, 30);
        assert_eq!(sim.particles().len(), 216 - 2 * 2 * 6);
    });
}

#[test]
fn a_block_outside_the_walls_is_refused_naming_it() {
    let s = cube("dfsph", |v| {
        v["blocks"][0]["min"] = json!([-0.05, 0.0, 0.0])
    });
    assert_refused(&s, "blocks[0]");
}

#[test]
fn initial_speed_50_m_s_is_refused_naming_max_substeps() {
    both(|m| {
        let s = cube(m, |v| v["blocks"][0]["velocity"] = json!([50.0, 0.0, 0.0]));
        assert_refused(&s, "solver.max_substeps");
    });
}

#[test]
fn initial_speed_50_m_s_runs_stably_with_enough_substeps() {
    both(|m| {
        let s = cube(m, |v| {
            v["blocks"][0]["velocity"] = json!([50.0, 0.0, 0.0]);
            v["solver"]["max_substeps"] = json!(2000);
        });
        assert_runs_stably(&s, 10);
    });
}

/// A plate across the box, moving along x at the 140 m/s limit for 1 ms (14 cm) through
/// the cube of water from its back face.
fn plate_at_the_speed_limit(method: &str, max_substeps: u32) -> Scene {
    cube(method, |v| {
        v["solver"]["frame_dt"] = json!(0.001);
        v["solver"]["max_substeps"] = json!(max_substeps);
        v["obstacles"] = json!([{
            "shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.01, 0.2, 0.2],
            "motion": { "velocity": [140.0, 0.0, 0.0], "start": 0.0, "stop": 0.001 }
        }]);
    })
}

#[test]
fn an_obstacle_at_the_140_m_s_limit_is_refused_naming_max_substeps() {
    both(|m| assert_refused(&plate_at_the_speed_limit(m, 10), "solver.max_substeps"));
}

#[test]
fn an_obstacle_at_the_140_m_s_limit_runs_stably_with_enough_substeps() {
    both(|m| {
        let s = plate_at_the_speed_limit(m, 200);
        let sim = assert_runs_stably(&s, 20);
        // The plate swept the water ahead of it: nothing is left behind its end place.
        let behind = sim
            .particles()
            .position
            .iter()
            .filter(|p| p.x < 0.14)
            .count();
        assert!(
            behind < sim.particles().len() / 10,
            "{m}: {behind} left behind"
        );
    });
}

fn full_box_with_jet(method: &str) -> Scene {
    cube(method, |v| {
        v["domain"]["max"] = json!([0.1, 0.1, 0.1]);
        v["blocks"][0]["max"] = json!([0.1, 0.1, 0.1]);
        v["emitters"] = json!([{ "position": [0.05, 0.05, 0.05], "direction": [0, 0, -1],
                                 "speed": 1.0, "radius": 0.01, "rate": 2000, "stop": 0.1 }]);
        v["solver"]["max_substeps"] = json!(1000);
    })
}

/// The jet forces particles into a box that is already full. muller2003 stays finite,
/// inside and within the substep cap, but the compression the emitter forces in comes
/// back as kinetic energy beyond the jet's own (peak ≈ 1.4 J against a 1.0 J bound), so
/// the energy bound of the other cases is not claimed here.
#[test]
fn an_emitter_firing_into_a_full_box_runs_muller2003_without_nan_or_escapes_but_gains_energy() {
    let (sim, peak) = run_checked(&full_box_with_jet("muller2003"), 20, false);
    assert!(sim.particles().len() > 1000);
    assert!(peak > 0.0);
}

/// With dfsph an emitter places a particle only where the fluid does not already read
/// rest density ([`Simulation`]'s emitter site check): into a full box it places none, and
/// the box runs stably. (Without the check the jet's particles landed on resting ones, the
/// density solve answered with speeds past the blow-up bound, and frame 3 stopped.)
#[test]
fn an_emitter_firing_into_a_full_box_runs_dfsph_stably_and_drops_what_it_cannot_place() {
    let scene = full_box_with_jet("dfsph");
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
    let n = sim.particles().len();
    let (mut emitted, mut blocked) = (0, 0);
    for _ in 0..20 {
        let r = sim.step_frame().unwrap_or_else(|e| panic!("{e}"));
        emitted += r.emitted;
        blocked += r.blocked;
    }
    // 2000 particles/s for 0.1 s are due; the box is full, so every one is dropped.
    assert_eq!(emitted, 0);
    assert_eq!(blocked, 200);
    assert_eq!(sim.particles().len(), n);
    assert_runs_stably(&scene, 20);
}

/// The same jet into a half-full box: the nozzle, at mid-height, starts above the water,
/// so the jet's particles are placed until the rising level reaches it.
#[test]
fn an_emitter_into_a_half_full_box_places_particles_with_dfsph_until_the_level_reaches_it() {
    let mut scene = full_box_with_jet("dfsph");
    scene.blocks[0].max[2] = 0.03;
    scene.emitters[0].position[2] = 0.08;
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
    let (mut emitted, mut blocked) = (0, 0);
    for _ in 0..20 {
        let r = sim.step_frame().unwrap_or_else(|e| panic!("{e}"));
        emitted += r.emitted;
        blocked += r.blocked;
    }
    assert!(emitted > 0, "emitted {emitted}, blocked {blocked}");
    assert_eq!(emitted + blocked, 200);
    assert_runs_stably(&scene, 20);
}

/// The site check must not cost a jet in open air anything: at its natural rate (layers one
/// spacing apart) every due particle is placed.
#[test]
fn an_emitter_into_an_empty_box_places_every_particle_with_dfsph() {
    let scene = cube("dfsph", |v| {
        v["blocks"] = json!([]);
        v["emitters"] = json!([{ "position": [0.1, 0.1, 0.15], "direction": [0, 0, -1],
                                 "speed": 1.0, "radius": 0.02, "stop": 0.1 }]);
    });
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
    let (mut emitted, mut blocked) = (0, 0);
    for _ in 0..12 {
        let r = sim.step_frame().unwrap_or_else(|e| panic!("{e}"));
        emitted += r.emitted;
        blocked += r.blocked;
    }
    assert_eq!(blocked, 0);
    assert!(emitted > 100, "emitted {emitted}");
    assert_eq!(sim.particles().len(), emitted as usize);
}

#[test]
fn kernel_ratio_at_its_minimum_1_34_runs_stably_with_both_solvers() {
    both(|m| {
        assert_runs_stably(&cube(m, |v| v["fluid"]["kernel_ratio"] = json!(1.34)), 30);
    });
}

#[test]
fn kernel_ratio_at_its_maximum_3_6_runs_stably_with_both_solvers() {
    both(|m| {
        assert_runs_stably(&cube(m, |v| v["fluid"]["kernel_ratio"] = json!(3.6)), 20);
    });
}

#[test]
fn kernel_ratio_past_either_end_is_refused_naming_it() {
    for r in [1.3, 3.7] {
        assert_refused(
            &cube("dfsph", |v| v["fluid"]["kernel_ratio"] = json!(r)),
            "fluid.kernel_ratio",
        );
    }
}

/// The sloshing tank of issue 18: 0.4 × 0.05 m with 0.1 m of water and a 1.5 cm step of
/// extra water over its left half, 5 mm spacing (17,200 particles).
fn slosh(method: &str, viscosity: f32, stiffness: f32, ratio: f32) -> Scene {
    serde_json::from_value(json!({
        "domain": { "min": [0, 0, 0], "max": [0.4, 0.05, 0.2] },
        "fluid": { "rest_density": 1000.0, "particle_spacing": 0.005, "kernel_ratio": ratio,
                   "viscosity": viscosity, "stiffness": stiffness, "clamp_pressure": true },
        "solver": { "method": method, "frame_dt": 0.01 },
        "blocks": [{ "min": [0, 0, 0], "max": [0.4, 0.05, 0.1] },
                   { "min": [0, 0, 0.1], "max": [0.2, 0.05, 0.115] }]
    }))
    .expect("test scene parses")
}

/// The `dam_break` preset's tank and column (1 cm spacing, 3,000 particles) with the
/// stabilising terms at their defaults rather than the preset's pinned zeros.
fn dam(method: &str, viscosity: f32, stiffness: f32, ratio: f32) -> Scene {
    serde_json::from_value(json!({
        "domain": { "min": [0, 0, 0], "max": [1.0, 0.15, 0.4] },
        "fluid": { "particle_spacing": 0.01, "kernel_ratio": ratio, "viscosity": viscosity,
                   "stiffness": stiffness, "clamp_pressure": true },
        "solver": { "method": method, "frame_dt": 0.01 },
        "blocks": [{ "min": [0, 0, 0], "max": [0.1, 0.15, 0.2] }]
    }))
    .expect("test scene parses")
}

/// Simulated time each grid cell runs, seconds: a third of a period of the tank's first
/// sloshing mode (0.88 s), twice the longest a blow-up took to show.
const GRID_TIME: f64 = 0.3;

/// How long a cell may stay out of the physical regime before it must have stopped with
/// `unstable`, seconds.
const GRACE: f64 = 0.1;

/// Runs one cell: each frame is physical when the fastest particle is below 2√(2 g H)
/// (H the domain's height), the mean compression is below the simulation's bound and
/// the energy has not risen by more than the documented tolerance (N m g s + λ (KE + U)
/// at its lowest point) over its lowest value. Returns the cell's outcome for the table;
/// panics when it stays unphysical for more than [`GRACE`] without stopping, or stops for
/// a reason other than `unstable`.
fn grid_cell(scene: &Scene) -> String {
    let mut sim = Simulation::from_scene(scene, &Limits::default()).expect("scene is valid");
    let g = 9.8f64;
    let height = (scene.domain.max[2] - scene.domain.min[2]) as f64;
    let speed_bound = 2.0 * (2.0 * g * height).sqrt();
    let (m, s) = (sim.fluid().mass as f64, sim.fluid().spacing as f64);
    let cfl = scene.solver.cfl as f64;
    let frames = (GRID_TIME / scene.solver.frame_dt as f64).round() as usize;
    let (mut lowest, mut tolerance) = (f64::INFINITY, 0.0);
    let (mut left_at, mut why) = (None::<f64>, String::new());
    let (mut vmax, mut cmax) = (0.0f32, 0.0f32);
    for frame in 1..=frames {
        let result = sim.step_frame();
        let h = *sim.health();
        let t = frame as f64 * scene.solver.frame_dt as f64;
        assert_eq!(h.escaped, 0, "frame {frame}: escapes");
        vmax = vmax.max(h.max_speed);
        cmax = cmax.max(h.mean_density_deviation);
        let energy = h.total_energy();
        let physical = if h.max_speed as f64 >= speed_bound {
            Some(format!("speed {:.2} m/s", h.max_speed))
        } else if h.mean_density_deviation >= sim.compression_bound() {
            Some(format!(
                "compression {:.2}%",
                100.0 * h.mean_density_deviation
            ))
        } else if frame > 1 && energy > lowest + tolerance {
            Some(format!("energy +{:.3} J", energy - lowest))
        } else {
            None
        };
        if frame == 1 || energy < lowest {
            lowest = energy;
            tolerance =
                h.particles as f64 * m * g * s + cfl * (h.kinetic_energy + h.internal_energy);
        }
        if let Some(w) = physical
            && left_at.is_none()
        {
            left_at = Some(t);
            why = w;
        }
        match result {
            Ok(_) => {}
            Err(e) => {
                let text = e.to_string();
                assert!(text.starts_with("unstable"), "{text}");
                let cause = text.split(": ").nth(1).unwrap_or("");
                let cause = cause.split([',', ';']).next().unwrap_or(cause);
                return match left_at {
                    Some(l) => format!(
                        "unstable at {t:.2} s ({cause}); left the regime at {l:.2} s ({why})"
                    ),
                    None => format!("unstable at {t:.2} s ({cause}), still physical"),
                };
            }
        }
        if let Some(l) = left_at {
            assert!(
                t < l + GRACE + 1e-9,
                "left the regime at {l:.2} s ({why}) and still running at {t:.2} s"
            );
        }
    }
    format!(
        "physical: max speed {vmax:.2} m/s, max mean compression {:.2}%",
        100.0 * cmax
    )
}

/// The grid of issue 18: each solver × viscosity × stiffness (muller2003; dfsph ignores
/// k) × kernel ratio, on the sloshing tank and the dam break. Every cell runs physically
/// or stops with `unstable` within [`GRACE`] of leaving the physical regime. Prints a
/// markdown table of the outcomes (docs/validation.md holds the last one).
#[test]
#[ignore = "96 cells of up to 0.3 s on 17,200 and 3,000 particles (minutes on 2 cores); .ci/run runs it by name"]
fn low_viscosity_grid_runs_physically_or_stops_unstable() {
    type Make = fn(&str, f32, f32, f32) -> Scene;
    let scenes: [(&str, Make); 2] = [("slosh", slosh), ("dam break", dam)];
    println!("| scene | solver | μ (Pa·s) | k (m²/s²) | h/s | outcome |");
    println!("|---|---|---|---|---|---|");
    for (name, make) in scenes {
        for method in ["muller2003", "dfsph"] {
            let stiffness: &[f32] = if method == "muller2003" {
                &[3.0, 20.0, 200.0]
            } else {
                &[200.0]
            };
            for &mu in &[0.0, 1e-3, 1e-2, 0.1, 1.0, 3.5] {
                for &k in stiffness {
                    for ratio in [1.7, 2.0] {
                        let outcome = grid_cell(&make(method, mu, k, ratio));
                        let k = if method == "dfsph" {
                            "–".to_string()
                        } else {
                            format!("{k}")
                        };
                        println!("| {name} | {method} | {mu} | {k} | {ratio} | {outcome} |");
                    }
                }
            }
        }
    }
}

/// The issue's scene as the paper's exact solver (no artificial viscosity, no density
/// diffusion) at 1 cm spacing: its energy rises within a fifth of a second and it stops with
/// `unstable` naming the cause and the knobs, long before speeds of metres per second.
#[test]
fn the_paper_solver_at_water_viscosity_stops_unstable_naming_the_knobs() {
    let mut scene = slosh("muller2003", 1e-3, 200.0, 2.0);
    scene.fluid.particle_spacing = Some(0.01);
    scene.fluid.artificial_viscosity = Some(0.0);
    scene.fluid.density_diffusion = Some(0.0);
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
    let err = (0..30)
        .find_map(|_| sim.step_frame().err())
        .expect("the paper's solver blows up at water's viscosity");
    let text = err.to_string();
    assert!(text.contains("energy rose"), "{text}");
    for knob in [
        "artificial_viscosity",
        "viscosity",
        "max_substeps",
        "particle_spacing",
    ] {
        assert!(text.contains(knob), "{knob} missing from: {text}");
    }
    assert!(sim.time() <= 0.2, "stopped at {} s", sim.time());
    assert!(sim.health().max_speed < 4.0, "{:?}", sim.health());
    assert_eq!(sim.step_frame().unwrap_err(), err, "it stays stopped");
}

/// The same scene with the stabilising terms at their defaults runs physically.
#[test]
fn the_issue_scene_with_default_stabilisation_sloshes_physically() {
    let mut scene = slosh("muller2003", 1e-3, 200.0, 2.0);
    scene.fluid.particle_spacing = Some(0.01);
    let outcome = grid_cell(&scene);
    assert!(outcome.starts_with("physical"), "{outcome}");
}
