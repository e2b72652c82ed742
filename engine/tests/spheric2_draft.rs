//! SPHERIC benchmark test 2 at `draft` with `dfsph`, the full 6 s, scored against the MARIN
//! measurements (ignored: about 25 s of 2 loaded cores). The bounds are the figures of
//! docs/validation.md ("SPHERIC benchmark test 2") with a margin; a regression in the
//! release, the boundary or the probes moves them.

use toonwater_engine::scene::{Quality, Scene, SolverMethod, WallModel};
use toonwater_engine::validation::spheric2::{Experiment, run, scene, score};

#[test]
#[ignore = "heavy: 6 s of SPHERIC test 2 at draft, about 25 s"]
fn spheric2_draft_dfsph_tracks_the_marin_heights_and_impact() {
    // Measured: arrivals H3 +51 ms, H2 +22 ms, H1 +312 ms (H1 stands in the box's wake);
    // mean |ΔH| 3.62, 1.72, 2.10, 1.49 cm; P1 7.4 kPa at 473 ms against 11.2 kPa at
    // 415 ms (31.7 kPa at 465 ms before `solver.max_compression`: at 5.5 cm the front
    // hits the box as one coarse slab and the peak is a few particles' impact).
    check_against_marin(
        &scene(SolverMethod::Dfsph, Quality::Draft),
        [0.05, 0.022, 0.025, 0.017],
        50e3,
    );
}

/// The same with `solver.walls = "mirror"`: the smooth mirror walls keep the arrivals
/// but cost the heights (docs/validation.md, "Hydrostatics"); bounds on its own figures
/// so that the option's regressions show too.
#[test]
#[ignore = "heavy: 6 s of SPHERIC test 2 at draft, about 30 s"]
fn spheric2_draft_dfsph_with_mirror_walls_tracks_the_marin_heights_and_impact() {
    let mut scene = scene(SolverMethod::Dfsph, Quality::Draft);
    scene.solver.walls = WallModel::Mirror;
    // Measured: arrivals H3 +21 ms, H2 −3 ms, H1 −133 ms; mean |ΔH| 4.16, 3.07, 3.18,
    // 4.28 cm; P1 33.1 kPa at 410 ms. The heights after the impact move by up to 1.5 cm
    // with a small change to the solve (before `solver.max_compression`: 3.81, 2.87,
    // 3.02, 2.82 cm; with a 5 % bound H4 read 3.78 cm), so H4's bound has that margin.
    check_against_marin(&scene, [0.05, 0.036, 0.038, 0.048], 65e3);
}

/// Runs `scene` for 6 s and bounds its scores: arrivals at H3, H2, H1 within 80, 60 and
/// 500 ms, mean |ΔH| at H1–H4 under `dh_bounds` (m), the P1 peak between 5 kPa and
/// `p1_max` (Pa) at 0.38–0.52 s.
fn check_against_marin(scene: &Scene, dh_bounds: [f64; 4], p1_max: f64) {
    let r = run(scene, 6.0).unwrap();
    let s = score(&r.series, &Experiment::marin());
    eprintln!("{s:?}");
    for (name, bound) in [("H3", 0.08), ("H2", 0.06), ("H1", 0.5)] {
        let (_, sim, exp) = s.arrivals.iter().find(|a| a.0 == name).unwrap();
        let delta = sim.expect("reached") - exp.expect("reached");
        assert!(delta.abs() < bound, "{name} arrives {delta:+.3} s off");
    }
    for ((name, dh), bound) in s.mean_abs_dh.iter().zip(dh_bounds) {
        assert!(*dh < bound, "{name}: mean |ΔH| {dh} m");
    }
    let (p, t) = s.p1_peak;
    assert!((5e3..p1_max).contains(&p), "P1 peak {p} Pa");
    assert!((0.38..0.52).contains(&t), "P1 peak at {t} s");
}
