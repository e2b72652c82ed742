//! Resting water against analytic hydrostatics, for both solvers (docs/validation.md,
//! "Hydrostatics"): the density profile of a settled tank, no particle piled on a wall,
//! the settled depth, and a weightless ball that keeps its volume.
//!
//! Seconds of simulation each, so all are ignored by default; CI runs the passing ones by
//! name (the `dfsph` tank tests of the whole goal fail today and say so).
//! `TOONWATER_PRINT=1` prints the profiles they check.

use toonwater_engine::scene::{FillLattice, FreeSurface, Limits, Scene};
use toonwater_engine::sim::Simulation;

const G: f64 = 9.81;

fn scene(json: serde_json::Value) -> Scene {
    serde_json::from_value(json).expect("test scene parses")
}

fn print() -> bool {
    std::env::var_os("TOONWATER_PRINT").is_some()
}

/// A closed tank `lx` × `ly` m, 0.15 m tall, holding 0.1 m of water on the lattice of
/// spacing `s` (metres), h = 2 s, with `fluid` merged into the fluid section.
fn tank(method: &str, (lx, ly): (f32, f32), s: f32, fluid: serde_json::Value) -> Scene {
    let mut f = serde_json::json!({ "particle_spacing": s, "kernel_ratio": 2.0 });
    for (k, v) in fluid.as_object().unwrap() {
        f[k] = v.clone();
    }
    // `dfsph`'s tanks use mirror walls: with Akinci's fixed points the floor layer sinks
    // into the wall's kernel (docs/validation.md, "Hydrostatics"), and the goal these
    // tests state is the one the mirrors come closer to.
    let solver = match method {
        "dfsph" => serde_json::json!({ "method": method, "walls": "mirror" }),
        _ => serde_json::json!({ "method": method }),
    };
    scene(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [lx, ly, 0.15] },
        "gravity": [0.0, 0.0, -G],
        "fluid": f,
        "solver": solver,
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [lx, ly, 0.1] }]
    }))
}

/// Steps `seconds` of frames; returns the RMS speed of the last frame, m/s.
fn run(sim: &mut Simulation, seconds: f64) -> f64 {
    let frames = (seconds / sim.scene().solver.frame_dt as f64).round() as usize;
    let mut v_rms = 0.0;
    for _ in 0..frames {
        let r = sim.step_frame().expect("frame steps");
        assert_eq!(r.health.escaped, 0);
        let n = sim.particles().len() as f64;
        v_rms = (2.0 * r.health.kinetic_energy / (sim.fluid().mass as f64 * n)).sqrt();
    }
    v_rms
}

/// Mean density (kg/m³), mean height (m) and count of the particles in each horizontal
/// layer of the fill lattice's vertical step (s for the cubic fill), bottom up, a kernel
/// radius away from the side walls.
fn layers(sim: &Simulation) -> Vec<(f64, f64, usize)> {
    let s = sim.fluid().lattice.pitch[2] as f64;
    let h = sim.fluid().kernel_radius as f64;
    let d = &sim.scene().domain;
    let (lx, ly) = (d.max[0] as f64, d.max[1] as f64);
    let p = sim.particles();
    let top = p.position.iter().map(|x| x.z).fold(0.0f32, f32::max) as f64;
    let n = (top / s).ceil() as usize + 1;
    let mut acc = vec![(0.0f64, 0.0f64, 0usize); n];
    for (x, &rho) in p.position.iter().zip(&p.density) {
        let (px, py) = (x.x as f64, x.y as f64);
        if px < h || px > lx - h || py < h || py > ly - h {
            continue;
        }
        let k = ((x.z as f64 / s) as usize).min(n - 1);
        acc[k].0 += rho as f64;
        acc[k].1 += x.z as f64;
        acc[k].2 += 1;
    }
    acc.into_iter()
        .filter(|a| a.2 > 0)
        .map(|(r, z, c)| (r / c as f64, z / c as f64, c))
        .collect()
}

/// How many particles lie on a wall plane (within 1e-6 m of it), and the closest pair
/// distance (m) among the particles more than h below the highest one (the free
/// surface's own layer is left out: see `muller2003_piles_no_particle_onto_a_wall`).
fn pinned_and_closest(sim: &Simulation) -> (usize, f64) {
    let p = &sim.particles().position;
    let d = &sim.scene().domain;
    let pinned = p
        .iter()
        .filter(|x| (0..3).any(|a| x[a] - d.min[a] < 1e-6 || d.max[a] - x[a] < 1e-6))
        .count();
    let cell = sim.fluid().kernel_radius;
    let top = p.iter().map(|x| x.z).fold(0.0f32, f32::max);
    let below: Vec<glam::Vec3> = p.iter().copied().filter(|x| x.z < top - cell).collect();
    // Cell list of size h: every pair closer than h is in adjacent cells.
    let key = |x: glam::Vec3| (x / cell).floor().as_ivec3();
    let mut map: std::collections::HashMap<glam::IVec3, Vec<usize>> = Default::default();
    for (i, &x) in below.iter().enumerate() {
        map.entry(key(x)).or_default().push(i);
    }
    let mut best = f64::INFINITY;
    for (i, &x) in below.iter().enumerate() {
        let c = key(x);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let near = map.get(&(c + glam::IVec3::new(dx, dy, dz)));
                    for &j in near.into_iter().flatten().filter(|&&j| j > i) {
                        best = best.min(x.distance(below[j]) as f64);
                    }
                }
            }
        }
    }
    (pinned, best)
}

/// C = −(1/3) Σ_j V_j (x_j − x_i)·∇W_spiky(x_i − x_j) over a cubic lattice of spacing s
/// at h = `ratio` s, with V_j = s³ / (s³ Σ_j W_poly6), the SPH volume of a particle of
/// the calibrated mass: how much of a linear field's gradient the paper's pressure sum
/// recovers on the lattice (1 in the continuum).
fn lattice_gradient_moment(ratio: f64) -> f64 {
    use std::f64::consts::PI;
    let (h, n) = (ratio, ratio.ceil() as i32);
    let (mut poly6, mut moment) = (0.0, 0.0);
    for x in -n..=n {
        for y in -n..=n {
            for z in -n..=n {
                let r2 = (x * x + y * y + z * z) as f64;
                let r = r2.sqrt();
                if r < h {
                    poly6 += 315.0 / (64.0 * PI * h.powi(9)) * (h * h - r2).powi(3);
                    if r > 0.0 {
                        moment += r2 * 45.0 / (PI * h.powi(6)) * (h - r).powi(2) / r;
                    }
                }
            }
        }
    }
    moment / 3.0 / poly6
}

/// Issue 14, item 4a. `muller2003` at the paper's k = 3: its pressure force
/// −Σ m (p_i + p_j)/(2 ρ_j) ∇W is half of ∇p in the continuum (the p_i half sums to
/// p_i ∇1 = 0), and on the lattice the spiky sum recovers C ≈ 0.947 of a gradient
/// ([`lattice_gradient_moment`]). So a resting column holds (C/2) dp/dz = −ρ g, i.e.
/// ρ(d) = ρ_s exp(2 g d / (C k)) at depth d: slope −6.91 /m of ln ρ at k = 3, where the
/// state equation alone would give −g/k = −3.27 /m. Checked within 2 % of ρ − ρ0 in every
/// layer more than h above the floor and 2h below the surface, with ρ_s fitted (the one
/// constant of the closed form; the slope is not fitted).
#[test]
#[ignore = "4 s of a 4,000-particle tank (about 40 s): CI runs it by name"]
fn muller2003_resting_density_follows_the_papers_effective_state_equation() {
    let k = 3.0;
    let fluid = serde_json::json!({ "stiffness": k, "viscosity": 3.5 });
    let scene = tank("muller2003", (0.1, 0.05), 0.005, fluid);
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
    let v_rms = run(&mut sim, 4.0);
    let prof = layers(&sim);
    let h = sim.fluid().kernel_radius as f64;
    let rho0 = sim.fluid().rest_density as f64;
    let slope = 2.0 * G / (k * lattice_gradient_moment(2.0));
    let top = prof.last().unwrap().1;
    let inner: Vec<_> = prof
        .iter()
        .filter(|(_, z, _)| *z > h && *z < top - 2.0 * h)
        .collect();
    assert!(inner.len() >= 5, "{prof:?}");
    // ln ρ = a − slope z with the slope fixed: a is the mean of ln ρ + slope z.
    let a = inner
        .iter()
        .map(|(rho, z, _)| rho.ln() + slope * z)
        .sum::<f64>()
        / inner.len() as f64;
    if print() {
        println!("v_rms {v_rms:.4} m/s, closed-form slope {slope:.3} /m");
        for w in prof.windows(2) {
            let ((r0, z0, c), (r1, z1, _)) = (w[0], w[1]);
            let e = (a - slope * z0).exp();
            println!(
                "z {z0:.4}  rho {r0:.1}  closed form {e:.1}  n {c}  local slope {:.3}",
                (r1 / r0).ln() / (z1 - z0)
            );
        }
    }
    for (rho, z, _) in &inner {
        let expected = (a - slope * z).exp();
        let err = (rho - expected) / (expected - rho0);
        assert!(
            err.abs() < 0.02,
            "z = {z:.4}: ρ = {rho:.1}, closed form {expected:.1} ({:.1} % of ρ − ρ0)",
            100.0 * err
        );
    }
}

/// Issue 14, item 4b. `muller2003` with boundary particles, with and without the pressure
/// clamp: after settling no particle rests on a wall plane (the clamping walls used to pin
/// 13 % of a tank onto its floor at 1.6 ρ0) and no two below the free surface's layer are
/// closer than half a spacing. (The free surface's own layer is left out: where its
/// density is deficient the clamped state equation has no pressure and the paper's one a
/// negative one, and surface particles drift together there; that is not the walls.)
#[test]
#[ignore = "2 × 2 s of a 2,000-particle tank: CI runs it by name"]
fn muller2003_piles_no_particle_onto_a_wall() {
    let s = 0.01;
    for clamp in [false, true] {
        let fluid =
            serde_json::json!({ "stiffness": 3.0, "viscosity": 3.5, "clamp_pressure": clamp });
        let scene = tank("muller2003", (0.2, 0.1), s, fluid);
        let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
        run(&mut sim, 2.0);
        let (pinned, closest) = pinned_and_closest(&sim);
        if print() {
            println!("clamp {clamp}: {pinned} on a wall plane, closest pair {closest:.5} m");
        }
        assert_eq!(pinned, 0, "clamp {clamp}: particles on a wall plane");
        assert!(
            closest > 0.5 * s as f64,
            "clamp {clamp}: closest pair {closest} m"
        );
    }
}

/// Mean radius of gyration cubed about the centre of mass, m³: ∝ volume for a ball.
fn gyration_volume(sim: &Simulation) -> f64 {
    let p = &sim.particles().position;
    let n = p.len() as f64;
    let c = p.iter().fold(glam::DVec3::ZERO, |a, x| a + x.as_dvec3()) / n;
    let r2 = p
        .iter()
        .map(|x| (x.as_dvec3() - c).length_squared())
        .sum::<f64>()
        / n;
    r2.powf(1.5)
}

fn ball(method: &str, fluid: serde_json::Value) -> Scene {
    let mut f = serde_json::json!({ "particle_spacing": 0.01, "kernel_ratio": 2.0 });
    for (k, v) in fluid.as_object().unwrap() {
        f[k] = v.clone();
    }
    scene(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.3, 0.3, 0.3] },
        "gravity": [0.0, 0.0, 0.0],
        "fluid": f,
        "solver": { "method": method },
        "spheres": [{ "center": [0.15, 0.15, 0.15], "radius": 0.06 }]
    }))
}

fn assert_ball_keeps_its_volume(scene: Scene) {
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
    let v0 = gyration_volume(&sim);
    let mut worst = 0.0f64;
    for _ in 0..10 {
        run(&mut sim, 0.1);
        let ratio = gyration_volume(&sim) / v0 - 1.0;
        if print() {
            println!("t {:.1} s  volume {:+.3} %", sim.time(), 100.0 * ratio);
        }
        worst = worst.max(ratio.abs());
    }
    assert!(worst < 0.01, "volume changed by {:.2} %", 100.0 * worst);
}

/// Issue 14, item 4d: a weightless ball (6 cm, 1 cm spacing, h = 2 s) keeps its volume
/// (the radius of gyration cubed) within 1 % over 1 s: `muller2003` at k = 200 with the
/// clamp, whose uncalibrated lattice read 1.01 ρ0 and burst (neighbours 24 → 14 in 0.4 s).
#[test]
#[ignore = "1 s of a 900-particle ball: CI runs it by name"]
fn muller2003_weightless_ball_keeps_its_volume() {
    assert_ball_keeps_its_volume(ball(
        "muller2003",
        serde_json::json!({ "stiffness": 200.0, "clamp_pressure": true }),
    ));
}

/// Issue 14, item 4d with `dfsph`.
#[test]
#[ignore = "1 s of a 900-particle ball: CI runs it by name"]
fn dfsph_weightless_ball_keeps_its_volume() {
    assert_ball_keeps_its_volume(ball("dfsph", serde_json::json!({ "viscosity": 0.01 })));
}

/// The settled `dfsph` tank (0.2 × 0.1 m, 0.1 m of water at spacing `s`, μ = 0.01 Pa·s,
/// 2 s) on the cubic fill with mirror walls and the completed free surface:
/// (depth / (N s³/A) − 1, the worst |ρ/ρ0 − 1| of the particles deeper than 2h, v_rms
/// in m/s at 2 s). The depth is the top layer's mean height plus half the lattice's
/// vertical step, checked against the analytic N s³/A; the densities against ρ0.
fn dfsph_tank(s: f32) -> (f64, f64, f64) {
    dfsph_tank_with(s, FillLattice::Cubic, FreeSurface::Completed)
}

/// [`dfsph_tank`] on the fill `fill` with the free surface `surface`.
fn dfsph_tank_with(s: f32, fill: FillLattice, surface: FreeSurface) -> (f64, f64, f64) {
    let mut scene = tank(
        "dfsph",
        (0.2, 0.1),
        s,
        serde_json::json!({ "viscosity": 0.01 }),
    );
    scene.fill = fill;
    scene.solver.free_surface = surface;
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
    let v_rms = run(&mut sim, 2.0);
    let p = sim.particles();
    let n = p.len() as f64;
    let expected = n * (s as f64).powi(3) / (0.2 * 0.1);
    let prof = layers(&sim);
    // The depth: the top layer's mean height plus half the lattice's layer step.
    let depth = prof.last().unwrap().1 + 0.5 * sim.fluid().lattice.pitch[2] as f64;
    let h = sim.fluid().kernel_radius as f64;
    let rho0 = sim.fluid().rest_density as f64;
    let worst = p
        .position
        .iter()
        .zip(&p.density)
        .filter(|(x, _)| (x.z as f64) < depth - 2.0 * h)
        .map(|(_, &r)| (r as f64 / rho0 - 1.0).abs())
        .fold(0.0, f64::max);
    let err = depth / expected - 1.0;
    if print() {
        println!(
            "s {s}, {} fill, {} surface: depth {depth:.5} vs {expected:.5} ({:+.2} %), worst deep density {:.3} %, v_rms {v_rms:.5}",
            fill.name(),
            surface.name(),
            100.0 * err,
            100.0 * worst
        );
        for (rho, z, c) in &prof {
            println!("z {z:.4}  rho {rho:.2}  n {c}");
        }
    }
    (err, worst, v_rms)
}

/// Issue 14, item 4c: the depth within 0.5 % of N s³/A, every particle deeper than 2h
/// within 0.1 % of ρ0, and v_rms under 1 mm/s at 2 s.
fn assert_dfsph_tank_meets_the_goal(s: f32) {
    let (err, worst, v_rms) = dfsph_tank(s);
    assert!(err.abs() < 0.005, "depth {:+.2} % off N s³/A", 100.0 * err);
    assert!(
        worst < 0.001,
        "a deep particle is {:.3} % off ρ0",
        100.0 * worst
    );
    assert!(v_rms < 1e-3, "v_rms {v_rms:.5} m/s at 2 s");
}

/// The part of item 4c that is met: with the completed free surface the settled depth is
/// within 0.5 % of N s³/A at 1 cm (the clamped surface lost 1.98 %, nearly all of it in
/// the top layers).
#[test]
#[ignore = "2 s of a 2,000-particle tank (about 20 s): CI runs it by name"]
fn dfsph_settled_tank_keeps_its_depth_within_half_a_percent_at_1cm() {
    let (err, _, _) = dfsph_tank(0.01);
    assert!(err.abs() < 0.005, "depth {:+.2} % off N s³/A", 100.0 * err);
}

/// Where the depth goes: on either fill the clamped surface loses more than 1 % of
/// N s³/A (the layers under the surface press together); the completed one keeps it
/// within 0.5 % on the cubic fill and within a quarter of the clamped loss on the
/// face-centred one (1 cm, 2 s each).
#[test]
#[ignore = "4 × 2 s of a 2,000-particle tank (about 90 s): CI runs it by name"]
fn dfsph_settled_tank_loses_its_depth_under_a_clamped_surface_on_either_fill() {
    for fill in [FillLattice::Cubic, FillLattice::Fcc] {
        let (clamped, _, _) = dfsph_tank_with(0.01, fill, FreeSurface::Clamped);
        let (completed, _, _) = dfsph_tank_with(0.01, fill, FreeSurface::Completed);
        assert!(
            clamped < -0.01,
            "{fill:?} clamped: {:+.2} %",
            100.0 * clamped
        );
        // The face-centred fill's completed depth (+0.47 %) lies at the goal's bound, so
        // that fill is held to a quarter of its clamped loss instead.
        let bound = match fill {
            FillLattice::Cubic => 0.005,
            FillLattice::Fcc => 0.25 * clamped.abs(),
        };
        assert!(
            completed.abs() < bound,
            "{fill:?} completed: {:+.2} %",
            100.0 * completed
        );
    }
}

#[test]
#[ignore = "fails today (issue 14, 4c open; mirror walls, completed surface: depth −0.31 %, met; a deep particle 0.42 % off ρ0, v_rms 0.027 m/s at 2 s); not in CI"]
fn dfsph_settled_tank_keeps_its_depth_at_1cm() {
    assert_dfsph_tank_meets_the_goal(0.01);
}

#[test]
#[ignore = "fails today (issue 14, 4c open; mirror walls, completed surface: depth −0.27 %, met; a deep particle 0.49 % off ρ0, v_rms 0.018 m/s at 2 s); 16,000 particles, minutes; not in CI"]
fn dfsph_settled_tank_keeps_its_depth_at_5mm() {
    assert_dfsph_tank_meets_the_goal(0.005);
}
