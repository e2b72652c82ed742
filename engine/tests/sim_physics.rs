//! Physics checks of the muller2003 simulation: free fall against the integrator's closed
//! form, a resting tank settling, the dam break staying inside its walls, mass conservation.

use toonwater_engine::scene::{Limits, Scene, preset};
use toonwater_engine::sim::Simulation;

fn scene(json: serde_json::Value) -> Scene {
    serde_json::from_value(json).expect("test scene parses")
}

fn sim(scene: &Scene) -> Simulation {
    Simulation::from_scene(scene, &Limits::default()).expect("test scene is valid")
}

/// One particle dropped from z0 = 1 m with frame_dt = 1 ms: every frame is one substep, so
/// symplectic Euler gives exactly z_n = z0 − g dt² n(n+1)/2 and v_n = −g dt n.
#[test]
fn free_fall_matches_symplectic_euler_closed_form_and_the_parabola() {
    let s = scene(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.5, 0.5, 1.5] },
        "solver": { "frame_dt": 0.001 },
        // Shorter than one spacing (0.0272 m) on every axis: exactly one lattice point.
        "blocks": [{ "min": [0.25, 0.25, 1.0], "max": [0.277, 0.277, 1.027] }]
    }));
    let mut sim = sim(&s);
    assert_eq!(sim.particles().len(), 1);
    let z0 = sim.particles().position[0].z as f64;
    let (g, dt) = (9.8f64, 0.001f64);
    // Positions are f32 (relative resolution 6e-8): their round-off grows with the step
    // count and passes 1e-6 near step 300, so the fall is 200 steps (20 cm).
    for n in 1..=200u64 {
        let report = sim.step_frame().unwrap();
        assert_eq!(
            report.substeps, 1,
            "frame {n} was split: the closed form needs one dt"
        );
        let z = sim.particles().position[0].z as f64;
        let nf = n as f64;
        let exact = z0 - g * dt * dt * nf * (nf + 1.0) / 2.0;
        assert!(
            ((z - exact) / exact).abs() < 1e-6,
            "step {n}: z = {z}, closed form {exact}"
        );
        // The continuous parabola differs by the scheme's O(dt) error: g dt t / 2.
        let t = nf * dt;
        let parabola = z0 - g * t * t / 2.0;
        let bound = g * dt * t / 2.0 * 1.001 + 1e-6;
        assert!(
            (z - parabola).abs() <= bound,
            "step {n}: {z} vs parabola {parabola}"
        );
        let vz = sim.particles().velocity[0].z as f64;
        assert!((vz + g * dt * nf).abs() < 1e-5 * (g * dt * nf));
    }
}

fn resting_tank(clamp_pressure: bool) -> Scene {
    // The paper's parameters (k = 3) in a 8 cm layer: shallow enough for k = 3.
    scene(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.4, 0.4, 0.3] },
        "fluid": { "clamp_pressure": clamp_pressure },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.4, 0.4, 0.082] }]
    }))
}

/// Specific kinetic energy (J/kg = m²/s²) of every frame over 5 s.
fn settle(scene: &Scene) -> Vec<f64> {
    let mut sim = sim(scene);
    let mass = sim.fluid().mass as f64;
    let n = sim.particles().len() as f64;
    let energy: Vec<f64> = (0..500)
        .map(|_| {
            let r = sim.step_frame().unwrap();
            assert_eq!(r.health.escaped, 0);
            r.health.kinetic_energy / (mass * n)
        })
        .collect();
    if std::env::var_os("TOONWATER_PRINT").is_some() {
        for (k, e) in energy.iter().enumerate().step_by(25) {
            println!(
                "t = {:.2} s  specific KE {e:.3e} J/kg",
                (k + 1) as f64 * 0.01
            );
        }
    }
    energy
}

/// The initial lattice slumps under gravity, then the motion decays. Bounds are on the
/// last 2 s, as RMS speeds: v_rms = √(2 KE/m).
fn assert_settles(energy: &[f64], decay: f64, v_rms_bound: f64) {
    let peak = energy[..100].iter().cloned().fold(0.0, f64::max);
    let late = energy[300..].iter().cloned().fold(0.0, f64::max);
    assert!(peak > 0.0);
    let v_rms = (2.0 * late).sqrt();
    assert!(
        v_rms < v_rms_bound,
        "late RMS speed {v_rms:.4} m/s over {v_rms_bound}"
    );
    assert!(
        late < peak / decay,
        "late {late:.3e} vs peak {peak:.3e} J/kg"
    );
}

#[test]
fn a_resting_tank_settles_with_the_papers_state_equation() {
    // Unclamped p = k (ρ − ρ0) leaves a residual shimmer of surface particles pulled by
    // negative pressure (tensile instability): the RMS speed keeps flickering between
    // about 1 and 2.5 cm/s, so the bounds here are loose; the clamped test is the tight one.
    assert_settles(&settle(&resting_tank(false)), 25.0, 0.04);
}

#[test]
fn a_resting_tank_settles_calm_with_clamped_pressure() {
    // 1.5 cm/s: with boundary particles the floor no longer stops the water dead as the
    // clamping wall did, and the slump's slosh decays more slowly (1.2 cm/s over 3–5 s).
    assert_settles(&settle(&resting_tank(true)), 200.0, 0.015);
}

#[test]
fn the_dam_break_keeps_every_particle_inside_for_two_seconds() {
    let s = preset("dam_break").unwrap();
    let mut sim = sim(&s);
    let (lo, hi) = (s.domain.min, s.domain.max);
    for _ in 0..200 {
        let r = sim.step_frame().unwrap();
        assert_eq!(r.health.escaped, 0, "frame {}", r.frame);
        for x in &sim.particles().position {
            for a in 0..3 {
                assert!(
                    x[a] >= lo[a] && x[a] <= hi[a],
                    "particle at {x} outside at frame {}",
                    r.frame
                );
            }
        }
    }
}

#[test]
fn mass_is_conserved_exactly_and_ids_stay_a_permutation() {
    for name in ["dam_break", "fountain"] {
        let s = preset(name).unwrap();
        let mut sim = sim(&s);
        let m = sim.fluid().mass;
        let mut expected = sim.particles().len();
        for _ in 0..60 {
            let r = sim.step_frame().unwrap();
            expected += r.emitted as usize;
            let p = sim.particles();
            assert_eq!(p.len(), expected, "{name}: particles created or lost");
            let mut ids = p.id.clone();
            ids.sort_unstable();
            assert!(
                ids.iter().enumerate().all(|(k, &id)| id == k as u32),
                "{name}: ids broken"
            );
            // Every particle carries the same mass, so total mass is count × m, exactly.
            assert_eq!(p.len() as f32 * m, expected as f32 * m);
        }
    }
}

#[test]
fn an_emitter_adds_particles_at_its_rate() {
    let s = scene(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.5, 0.5, 0.5] },
        "fluid": { "particle_spacing": 0.012, "kernel_ratio": 1.7, "stiffness": 20.0, "viscosity": 0.5 },
        "emitters": [{ "position": [0.25, 0.25, 0.4], "direction": [0.0, 0.0, -1.0],
                       "speed": 1.0, "radius": 0.02, "rate": 1000.0, "start": 0.1, "stop": 0.3 }]
    }));
    let mut sim = sim(&s);
    assert_eq!(sim.particles().len(), 0);
    let mut counts = Vec::new();
    for _ in 0..40 {
        sim.step_frame().unwrap();
        counts.push(sim.particles().len());
    }
    // Nothing before start; rate × elapsed while on; exactly rate × (stop − start) after.
    assert_eq!(counts[8], 0, "emitted before start");
    assert!(
        (counts[19] as i64 - 100).abs() <= 1,
        "at t = 0.2 s: {}",
        counts[19]
    );
    assert_eq!(*counts.last().unwrap(), 200);
    let v = sim
        .particles()
        .velocity
        .iter()
        .map(|v| v.length())
        .fold(0.0, f32::max);
    assert!(v > 1.0, "jet particles fall faster than their exit speed");
}

#[test]
fn obstacles_hold_fluid_out_under_a_dam_break() {
    let s = scene(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.6, 0.1, 0.3] },
        "fluid": { "particle_spacing": 0.01, "kernel_ratio": 1.7, "stiffness": 200.0,
                   "viscosity": 2.0, "clamp_pressure": true },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.12, 0.1, 0.2] }],
        "obstacles": [
            { "shape": "box", "min": [0.3, 0.0, 0.0], "max": [0.305, 0.1, 0.04] },
            { "shape": "sphere", "center": [0.45, 0.05, 0.03], "radius": 0.03 }
        ]
    }));
    let mut sim = sim(&s);
    for _ in 0..80 {
        let r = sim.step_frame().unwrap();
        assert_eq!(
            r.health.escaped, 0,
            "a particle entered an obstacle at frame {}",
            r.frame
        );
    }
    let past = sim
        .particles()
        .position
        .iter()
        .filter(|x| x.x > 0.31)
        .count();
    assert!(past > 0, "the flow should go over the weir");
}

#[test]
fn a_fluid_too_stiff_for_its_substep_cap_is_refused_up_front() {
    let s = scene(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.3, 0.3, 0.3] },
        "fluid": { "particle_spacing": 0.01, "kernel_ratio": 1.7, "stiffness": 1e6 },
        "solver": { "max_substeps": 64 },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.1, 0.1, 0.1] }]
    }));
    let err = Simulation::from_scene(&s, &Limits::default()).unwrap_err();
    assert_eq!(err.field(), Some("solver.max_substeps"), "{err}");
}

/// Largest distance of any particle from the centroid, metres.
fn max_radius(sim: &Simulation) -> f32 {
    let p = &sim.particles().position;
    let c = p.iter().copied().sum::<glam::Vec3>() / p.len() as f32;
    p.iter().map(|x| x.distance(c)).fold(0.0, f32::max)
}

#[test]
fn surface_tension_pulls_a_weightless_cube_towards_a_ball() {
    let cube = |sigma: Option<f32>| {
        let mut fluid = serde_json::json!({ "particle_spacing": 0.01, "kernel_ratio": 1.7,
                                            "stiffness": 20.0, "viscosity": 0.2, "clamp_pressure": true });
        if let Some(s) = sigma {
            fluid["surface_tension"] = serde_json::json!(s);
        }
        scene(serde_json::json!({
            "gravity": [0.0, 0.0, 0.0],
            "domain": { "min": [0.0, 0.0, 0.0], "max": [0.3, 0.3, 0.3] },
            "fluid": fluid,
            "blocks": [{ "min": [0.1, 0.1, 0.1], "max": [0.2, 0.2, 0.2] }]
        }))
    };
    let run = |s: Scene| {
        let mut sim = sim(&s);
        let r0 = max_radius(&sim);
        for _ in 0..40 {
            sim.step_frame().unwrap();
        }
        (r0, max_radius(&sim))
    };
    let (r0, plain) = run(cube(None));
    let (_, tense) = run(cube(Some(0.0728)));
    // Water's σ = 0.0728 N/m. The corners of a 10 cm cube sit √3 × 4.5 cm out; a ball of
    // the same volume has a radius of 6.2 cm. Surface tension must pull the corners in,
    // markedly more than without it (weightless and clamped, the plain cube stays put).
    assert!(
        tense < plain - 0.004,
        "with tension {tense:.4} m, without {plain:.4} m (start {r0:.4} m)"
    );
    assert!(tense > 0.055, "collapsed below a ball: {tense:.4} m");
}
