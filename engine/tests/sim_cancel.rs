//! Stopping a frame part-way and going on gives the same bits as never stopping.

use std::cell::Cell;

use toonwater_engine::scene::{Limits, preset};
use toonwater_engine::sim::Simulation;

fn bits(sim: &Simulation) -> Vec<u32> {
    let p = sim.particles();
    let mut out = Vec::new();
    for i in 0..p.len() {
        out.push(p.id[i]);
        out.extend(p.position[i].to_array().map(f32::to_bits));
        out.extend(p.velocity[i].to_array().map(f32::to_bits));
        out.push(p.density[i].to_bits());
    }
    out
}

#[test]
fn a_frame_stopped_between_substeps_resumes_to_identical_bits() {
    for name in ["drop", "fountain"] {
        let scene = preset(name).unwrap();
        let mut plain = Simulation::from_scene(&scene, &Limits::default()).unwrap();
        let mut stopped = Simulation::from_scene(&scene, &Limits::default()).unwrap();
        let mut reports = Vec::new();
        for _ in 0..12 {
            reports.push(plain.step_frame().unwrap());
        }
        // Stop before every third substep: each frame takes several calls.
        let asked = Cell::new(0u32);
        let stop = || {
            asked.set(asked.get() + 1);
            asked.get().is_multiple_of(3)
        };
        let mut stops = 0;
        for want in &reports {
            let report = loop {
                match stopped.step_frame_or_stop(&stop).unwrap() {
                    Some(r) => break r,
                    None => {
                        stops += 1;
                        assert!(stopped.mid_frame());
                        assert_eq!(stopped.frame(), want.frame - 1, "{name}");
                    }
                }
            };
            assert!(!stopped.mid_frame());
            assert_eq!(report.substeps, want.substeps, "{name}");
            assert_eq!(report.emitted, want.emitted, "{name}");
        }
        assert!(stops > 12, "{name}: frames were stopped ({stops} times)");
        assert!(bits(&plain) == bits(&stopped), "{name}: the states differ");
    }
}

#[test]
fn a_stop_that_is_asked_at_once_changes_nothing() {
    let scene = preset("drop").unwrap();
    let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
    let before = bits(&sim);
    assert!(sim.step_frame_or_stop(&|| true).unwrap().is_none());
    assert_eq!(sim.frame(), 0);
    assert!(bits(&sim) == before, "no substep was taken");
}
