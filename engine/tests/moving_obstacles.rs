//! Obstacles that move (`obstacles[i].motion`): a dam-break gate lifted out of the way and a
//! paddle pushed through a resting pool, with both solvers. They must hold the fluid while
//! still, let it go or push it as they move, and never let a particle inside them.

use toonwater_engine::scene::{Limits, Quality, Scene, SolverMethod};
use toonwater_engine::sim::Simulation;
use toonwater_engine::validation::{
    COLUMN_WIDTH, GATE_THICKNESS, dam_break_scene, dam_break_scene_with_gate,
};

fn sim(scene: &Scene) -> Simulation {
    Simulation::from_scene(scene, &Limits::default()).expect("test scene is valid")
}

/// Largest x of any particle, metres.
fn reach(sim: &Simulation) -> f32 {
    sim.particles()
        .position
        .iter()
        .map(|p| p.x)
        .fold(0.0, f32::max)
}

/// The gate lifted at 1 m/s holds the column above its rising bottom edge (no particle
/// above the edge is past the gate's face) and lets water through below it; once it is
/// gone the water runs on. No particle is ever inside it, none escapes, none is lost.
/// (What passes under the gate first is a jet driven by the full head: the gated front
/// leads the instantaneous release's early on.)
fn gate_holds_then_releases(method: SolverMethod) {
    let a = COLUMN_WIDTH as f32;
    let mut free = sim(&dam_break_scene(method, Quality::Draft));
    let mut gated = sim(&dam_break_scene_with_gate(method, Quality::Draft, 1.0));
    let n = gated.particles().len();
    assert_eq!(n, free.particles().len());
    for frame in 1..=60 {
        free.step_frame().unwrap();
        let r = gated.step_frame().unwrap();
        assert_eq!(
            r.health.escaped, 0,
            "frame {frame}: a particle is inside the gate"
        );
        assert_eq!(gated.particles().len(), n);
        let t = gated.time() as f32;
        let edge = 1.0 * t - GATE_THICKNESS;
        // Above the gate's bottom edge nothing may be past its face.
        for p in &gated.particles().position {
            if p.z > edge + 0.01 {
                assert!(
                    p.x <= a + 1e-4 || p.x >= a + GATE_THICKNESS,
                    "frame {frame}: particle at {p} in the gate"
                );
            }
        }
        if frame == 20 {
            // 100 ms: the edge is 9 cm up and the column above it is held, so the gated
            // water's centre of mass is higher than the freed column's (measured 0.4 mm
            // higher with muller2003, whose soft column mostly sags in place).
            let mean_z = |s: &Simulation| {
                let p = &s.particles().position;
                p.iter().map(|p| p.z as f64).sum::<f64>() / p.len() as f64
            };
            assert!(
                mean_z(&gated) > mean_z(&free) + 1e-4,
                "{method:?}: gated mean height {} vs free {}",
                mean_z(&gated),
                mean_z(&free)
            );
        }
    }
    // 0.3 s in: the gate (lifted 0.3 m) has cleared the 0.2 m column and the water has run
    // well past where it stood.
    assert!(
        reach(&gated) > 3.0 * a,
        "{method:?}: front {}",
        reach(&gated)
    );
}

#[test]
fn a_lifted_gate_holds_then_releases_the_column_dfsph() {
    gate_holds_then_releases(SolverMethod::Dfsph);
}

#[test]
fn a_lifted_gate_holds_then_releases_the_column_muller2003() {
    gate_holds_then_releases(SolverMethod::Muller2003);
}

/// A paddle pushed along x through a resting pool at 0.5 m/s for 0.2 s moves the water's
/// centre of mass the way it goes, and none of it ends up inside the paddle.
fn paddle_pushes_water(method: &str) {
    let scene: Scene = serde_json::from_value(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.6, 0.1, 0.3] },
        "fluid": { "particle_spacing": 0.01, "kernel_ratio": 2.0, "viscosity": 0.05 },
        "solver": { "method": method, "frame_dt": 0.005, "max_substeps": 256 },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.6, 0.1, 0.08] }],
        "obstacles": [{
            "shape": "box", "min": [0.05, 0.0, 0.0], "max": [0.07, 0.1, 0.3],
            "motion": { "velocity": [0.5, 0.0, 0.0], "start": 0.0, "stop": 0.2 }
        }]
    }))
    .unwrap();
    let mut s = sim(&scene);
    let mean_x = |s: &Simulation| {
        let p = &s.particles().position;
        p.iter().map(|p| p.x as f64).sum::<f64>() / p.len() as f64
    };
    let (x0, n) = (mean_x(&s), s.particles().len());
    for frame in 1..=60 {
        let r = s.step_frame().unwrap();
        assert_eq!(
            r.health.escaped, 0,
            "{method} frame {frame}: inside the paddle"
        );
        let t = s.time() as f32;
        let face = 0.07 + 0.5 * t.min(0.2);
        let behind = 0.05 + 0.5 * t.min(0.2);
        for p in &s.particles().position {
            assert!(
                !(p.x > behind + 1e-4 && p.x < face - 1e-4),
                "{method} frame {frame}: particle at {p} inside the paddle [{behind}, {face}]"
            );
        }
    }
    assert_eq!(s.particles().len(), n);
    let moved = mean_x(&s) - x0;
    assert!(moved > 0.01, "{method}: centre of mass moved {moved} m");
    let fastest = s.health().max_speed;
    assert!(
        fastest.is_finite() && fastest < 5.0,
        "{method}: {fastest} m/s"
    );
}

#[test]
fn a_paddle_pushes_a_pool_along_dfsph() {
    paddle_pushes_water("dfsph");
}

#[test]
fn a_paddle_pushes_a_pool_along_muller2003() {
    paddle_pushes_water("muller2003");
}
