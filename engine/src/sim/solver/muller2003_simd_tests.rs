//! The 16- and 8-particle sums ([`super::muller2003_simd`]) against the scalar loop: the
//! same kicked velocities, bit for bit, on a disordered flow, at every vector level this
//! CPU runs.

use super::*;
use crate::scene::{Limits, scaled_dam_break};
use crate::sim::Simulation;
use crate::sim::simd::Simd;
use crate::sim::stop::StopCheck;

#[test]
fn simd_sums_give_the_scalar_kick_s_bits() {
    let mut scene = scaled_dam_break(3000);
    scene.solver.frame_dt = 0.002;
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).expect("scene");
    for _ in 0..40 {
        sim.step_frame().expect("frame");
    }
    let gravity = Vec3::from_array(scene.gravity);
    let mut kicks = Vec::new();
    for &simd in Simd::supported() {
        // The kick adds the walls' share to the density: each side gets its own copy.
        let mut p = sim.particles().clone();
        let mut solver = Muller2003::new(&scene, sim.fluid(), gravity);
        solver.params.simd = simd;
        let mut kicked = vec![Vec3::ZERO; p.len()];
        let kick = solver.kick(
            &mut p,
            sim.neighbours(),
            0.001,
            &mut kicked,
            &mut PhaseTimes::default(),
            &StopCheck::never(),
        );
        let bits: Vec<[u32; 3]> = kicked
            .iter()
            .map(|v| v.to_array().map(f32::to_bits))
            .collect();
        kicks.push((bits, kick.max_accel2.to_bits(), kick.max_speed2.to_bits()));
    }
    assert!(kicks[0].0.iter().any(|v| *v != [0; 3]), "the flow moves");
    for (kick, level) in kicks.iter().zip(Simd::supported()).skip(1) {
        assert!(
            kick == &kicks[0],
            "the {level:?} sums differ from the scalar ones"
        );
    }
}
