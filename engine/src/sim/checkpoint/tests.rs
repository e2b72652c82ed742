//! Checkpoints against uninterrupted runs (every preset, both solvers, emitters and moving
//! obstacles: same particle bytes every frame, same `.glb` and PNG at the end), the round
//! trip, and every kind of damaged input.

use super::format::{DIGEST, MAGIC};
use super::*;
use crate::pipeline::{CameraSpec, FramePipeline, Outputs};
use crate::render::NamedView;
use crate::scene::{PRESETS, Scene, SolverMethod, preset};
use crate::sim::{FrameReport, Particles};

fn sim(scene: &Scene) -> Simulation {
    Simulation::from_scene(scene, &Limits::default()).expect("a valid scene")
}

/// Every bit of the particle state, in order.
fn state_bytes(p: &Particles) -> Vec<u8> {
    let mut b = Vec::with_capacity(32 * p.len());
    for x in p.position.iter().chain(&p.velocity) {
        for c in x.to_array() {
            b.extend_from_slice(&c.to_bits().to_le_bytes());
        }
    }
    for d in &p.density {
        b.extend_from_slice(&d.to_bits().to_le_bytes());
    }
    for i in &p.id {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

/// The current frame's `.glb` and PNG bytes, drawn by a pipeline over `sim`.
fn draw(sim: Simulation) -> (Vec<u8>, Vec<u8>) {
    let mut p = FramePipeline::new(sim);
    p.spec_mut().camera = CameraSpec::Named {
        view: NamedView::Front,
        width: 96,
        height: 64,
    };
    let out = p.draw(Outputs::GLB.and(Outputs::PNG)).expect("draws");
    (out.glb.expect("asked for"), out.png.expect("asked for"))
}

/// Steps `sim` one frame: its report and particle bytes.
fn step(sim: &mut Simulation) -> (FrameReport, Vec<u8>) {
    let report = sim.step_frame().expect("a stable frame");
    (report, state_bytes(sim.particles()))
}

/// Runs `scene` `n` frames straight, and separately `k` frames, a checkpoint, a restore
/// and the other `n − k`: every frame's report and particle bytes and the last frame's
/// `.glb` and PNG must be the same, and the restored simulation's checkpoint the same
/// bytes as the one it came from. Returns the reports of the frames after the checkpoint.
fn assert_resume_is_exact(scene: &Scene, n: u64, k: u64) -> Vec<FrameReport> {
    let mut straight = sim(scene);
    let mut expected = Vec::new();
    for f in 0..n {
        let frame = step(&mut straight);
        if f >= k {
            expected.push(frame);
        }
    }
    let mut first = sim(scene);
    for _ in 0..k {
        first.step_frame().expect("a stable frame");
    }
    let bytes = first.checkpoint().expect("between frames");
    drop(first);
    let mut resumed = Simulation::from_checkpoint(&bytes, &Limits::default()).expect("restores");
    assert!(
        resumed.checkpoint().expect("between frames") == bytes,
        "the restored simulation's checkpoint differs"
    );
    assert_eq!(resumed.frame(), k);
    let mut reports = Vec::new();
    for (f, (report, state)) in (k + 1..).zip(expected) {
        let (r, s) = step(&mut resumed);
        assert_eq!(r, report, "frame {f}'s report");
        assert!(s == state, "frame {f}'s particles differ");
        reports.push(r);
    }
    let (glb, png) = draw(straight);
    let (glb2, png2) = draw(resumed);
    assert!(glb == glb2, "the last frame's .glb differs");
    assert!(png == png2, "the last frame's PNG differs");
    reports
}

/// `name` with the solver `method`.
fn preset_with(name: &str, method: SolverMethod) -> Scene {
    let mut s = preset(name).expect("a preset");
    s.solver.method = method;
    s
}

const BOTH: [SolverMethod; 2] = [SolverMethod::Muller2003, SolverMethod::Dfsph];

/// The presets the tests below cover, in listing order.
const COVERED: [&str; 9] = [
    "dam_break",
    "drop",
    "fountain",
    "splishsplash_dam_break",
    "spheric_test2",
    "breaking_wave",
    "ball_splash",
    "weir",
    "paper",
];

#[test]
fn every_preset_has_a_resume_test() {
    let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
    assert_eq!(names, COVERED, "add a resume test for each new preset");
}

#[test]
fn dam_break_resumes_exactly_with_both_solvers() {
    for m in BOTH {
        assert_resume_is_exact(&preset_with("dam_break", m), 4, 2);
    }
}

#[test]
fn drop_resumes_exactly_with_both_solvers() {
    for m in BOTH {
        assert_resume_is_exact(&preset_with("drop", m), 3, 1);
    }
}

#[test]
fn fountain_resumes_exactly_with_both_solvers() {
    // The emitter fires every frame; `dfsph` checks its sites on the grid of the last
    // sort, which only the checkpoint knows.
    for m in BOTH {
        assert_resume_is_exact(&preset_with("fountain", m), 4, 2);
    }
}

#[test]
fn paper_resumes_exactly_with_both_solvers() {
    for m in BOTH {
        assert_resume_is_exact(&preset_with("paper", m), 3, 1);
    }
}

#[test]
fn splishsplash_dam_break_resumes_exactly_with_both_solvers() {
    for m in BOTH {
        assert_resume_is_exact(&preset_with("splishsplash_dam_break", m), 2, 1);
    }
}

#[test]
fn spheric_test2_resumes_exactly_with_both_solvers() {
    for m in BOTH {
        assert_resume_is_exact(&preset_with("spheric_test2", m), 3, 1);
    }
}

/// A showcase preset at `draft` quality, with the solver it is tuned for (`dfsph` for the
/// ball and the weir, which set no stiffness; `muller2003` for the wave).
fn showcase_draft(name: &str) -> Scene {
    let mut s = preset(name).expect("a preset");
    s.quality = Some(crate::scene::Quality::Draft);
    s
}

#[test]
fn breaking_wave_resumes_exactly() {
    assert_resume_is_exact(&showcase_draft("breaking_wave"), 2, 1);
}

#[test]
fn ball_splash_resumes_exactly_while_the_ball_moves() {
    assert_resume_is_exact(&showcase_draft("ball_splash"), 2, 1);
}

#[test]
fn weir_resumes_exactly_while_its_emitter_pours() {
    let reports = assert_resume_is_exact(&showcase_draft("weir"), 2, 1);
    assert!(reports.iter().all(|r| r.emitted > 0));
}

/// A small tank with a nozzle firing into it, one submerged in it (whose particles `dfsph`
/// drops after reading the grid of the last sort) and a paddle moving through it, a few
/// hundred particles.
fn jet_and_paddle(method: SolverMethod) -> Scene {
    let mut s: Scene = serde_json::from_value(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.4, 0.12, 0.3] },
        "fluid": { "particle_spacing": 0.02, "kernel_ratio": 2.0, "viscosity": 0.05 },
        "solver": { "frame_dt": 0.01, "max_substeps": 128 },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.14, 0.12, 0.2] }],
        "emitters": [{
            "position": [0.3, 0.06, 0.2], "direction": [-1.0, 0.0, -1.0],
            "speed": 1.0, "radius": 0.03, "start": 0.0, "stop": 1.0
        }, {
            "position": [0.07, 0.06, 0.06], "direction": [0.0, 0.0, 1.0],
            "speed": 0.5, "radius": 0.03, "start": 0.0, "stop": 1.0
        }],
        "obstacles": [{
            "shape": "box", "min": [0.2, 0.0, 0.0], "max": [0.23, 0.12, 0.1],
            "motion": { "velocity": [0.5, 0.0, 0.0], "start": 0.01, "stop": 0.2 }
        }]
    }))
    .expect("a valid scene");
    s.solver.method = method;
    s
}

#[test]
fn a_jet_and_a_moving_obstacle_resume_exactly_at_every_frame() {
    for m in BOTH {
        for k in 0..4 {
            let reports = assert_resume_is_exact(&jet_and_paddle(m), 5, k);
            assert!(reports.iter().all(|r| r.emitted > 0));
            if m == SolverMethod::Dfsph {
                assert!(
                    reports.iter().any(|r| r.blocked > 0),
                    "no site check dropped"
                );
            }
        }
    }
}

#[test]
fn a_quality_preset_scene_resumes_exactly() {
    let mut s: Scene = serde_json::from_value(serde_json::json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.3, 0.1, 0.2] },
        "quality": "draft",
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.08, 0.1, 0.12] }]
    }))
    .expect("a valid scene");
    for m in BOTH {
        s.solver.method = m;
        assert_resume_is_exact(&s, 3, 1);
    }
}

#[test]
fn a_checkpoint_resumes_the_same_at_another_thread_count() {
    let scene = jet_and_paddle(SolverMethod::Dfsph);
    let pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a pool")
    };
    let bytes = pool(1).install(|| {
        let mut s = sim(&scene);
        s.step_frame().expect("a stable frame");
        s.checkpoint().expect("between frames")
    });
    let resumed = pool(3).install(|| {
        let mut s = Simulation::from_checkpoint(&bytes, &Limits::default()).expect("restores");
        s.step_frame().expect("a stable frame");
        s.step_frame().expect("a stable frame");
        state_bytes(s.particles())
    });
    let mut straight = sim(&scene);
    for _ in 0..3 {
        straight.step_frame().expect("a stable frame");
    }
    assert!(resumed == state_bytes(straight.particles()));
}

/// A checkpoint of the jet and paddle scene after two frames, a few hundred particles.
fn small_checkpoint(method: SolverMethod) -> Vec<u8> {
    let mut s = sim(&jet_and_paddle(method));
    s.step_frame().expect("a stable frame");
    s.step_frame().expect("a stable frame");
    s.checkpoint().expect("between frames")
}

/// Small limits, so that a damaged scene cannot ask for a long validation.
const SMALL: Limits = Limits {
    max_particles: 20_000,
    max_grid_cells: 1_000_000,
};

#[test]
fn every_truncation_is_an_error() {
    let bytes = small_checkpoint(SolverMethod::Dfsph);
    assert!(Simulation::from_checkpoint(&bytes, &SMALL).is_ok());
    for len in 0..bytes.len() {
        match Simulation::from_checkpoint(&bytes[..len], &SMALL) {
            Err(CheckpointError::Truncated { .. }) => {}
            other => panic!("cut at {len} of {}: {other:?}", bytes.len()),
        }
    }
}

#[test]
fn flipped_bits_are_errors() {
    let bytes = small_checkpoint(SolverMethod::Dfsph);
    // Every bit of the header and the first section header, then a spread of the rest.
    let positions = (0..24).chain((24..bytes.len()).step_by(37));
    let mut flips = 0;
    for at in positions {
        for bit in 0..8 {
            let mut b = bytes.clone();
            b[at] ^= 1 << bit;
            let r = Simulation::from_checkpoint(&b, &SMALL);
            assert!(r.is_err(), "bit {bit} of byte {at} flipped was accepted");
            flips += 1;
        }
    }
    assert!(flips > 1000, "{flips} flips");
}

#[test]
fn foreign_and_future_inputs_are_refused() {
    let bytes = small_checkpoint(SolverMethod::Muller2003);
    let read = |b: &[u8]| Simulation::from_checkpoint(b, &SMALL).map(|_| ());
    assert_eq!(
        read(b"\x89PNG\r\n\x1a\n...."),
        Err(CheckpointError::BadMagic)
    );
    assert_eq!(read(b"{\"domain\": {}}"), Err(CheckpointError::BadMagic));
    assert_eq!(
        read(b"TOON"),
        Err(CheckpointError::Truncated { section: "header" })
    );
    let mut future = bytes.clone();
    let next = CHECKPOINT_VERSION + 1;
    future[MAGIC.len()..MAGIC.len() + 4].copy_from_slice(&next.to_le_bytes());
    assert_eq!(
        read(&future),
        Err(CheckpointError::UnsupportedVersion {
            found: next,
            supported: CHECKPOINT_VERSION
        })
    );
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(
        read(&longer),
        Err(CheckpointError::TrailingBytes { count: 1 })
    );
    let mut damaged = bytes.clone();
    let at = damaged.len() / 2;
    damaged[at] ^= 0x10;
    assert!(matches!(
        read(&damaged),
        Err(CheckpointError::Corrupt { .. })
    ));
}

/// Recomputes the digest after an edit, as a crafted input would.
fn reseal(b: &mut [u8]) {
    let covered = b.len() - 4;
    let crc = crc32fast::hash(&b[..covered]);
    b[covered..].copy_from_slice(&crc.to_le_bytes());
}

/// The offset of section `tag`'s payload and its length.
fn find(b: &[u8], tag: &[u8; 4]) -> (usize, usize) {
    let mut at = MAGIC.len() + 4;
    loop {
        let len = u64::from_le_bytes(b[at + 4..at + 12].try_into().expect("8 bytes")) as usize;
        if &b[at..at + 4] == tag {
            return (at + 12, len);
        }
        assert_ne!(&b[at..at + 4], &DIGEST.tag, "no section {tag:?}");
        at += 12 + len;
    }
}

#[test]
fn crafted_inputs_with_a_valid_digest_are_errors_not_panics() {
    let bytes = small_checkpoint(SolverMethod::Dfsph);
    let edit = |tag: &[u8; 4], offset: usize, value: &[u8]| {
        let mut b = bytes.clone();
        let (at, _) = find(&b, tag);
        b[at + offset..at + offset + value.len()].copy_from_slice(value);
        reseal(&mut b);
        Simulation::from_checkpoint(&b, &SMALL).map(|_| ())
    };
    // More emitted than the emitter ever emits.
    assert!(matches!(
        edit(b"EMIT", 0, &u64::MAX.to_le_bytes()),
        Err(CheckpointError::OutOfRange {
            field: "emitted",
            ..
        })
    ));
    // A duplicated particle id.
    let (ids, _) = find(&bytes, b"PIDS");
    let first: [u8; 4] = bytes[ids..ids + 4].try_into().expect("4 bytes");
    assert!(matches!(
        edit(b"PIDS", 4, &first),
        Err(CheckpointError::Inconsistent { field: "ids", .. })
    ));
    // A grid cell past the grid, and more particles in the grid than there are.
    assert!(matches!(
        edit(b"GRID", 0, &u32::MAX.to_le_bytes()),
        Err(CheckpointError::Inconsistent {
            section: "grid",
            ..
        })
    ));
    assert!(matches!(
        edit(b"GRID", 4, &u32::MAX.to_le_bytes()),
        Err(CheckpointError::Inconsistent {
            section: "grid",
            ..
        })
    ));
    // A warm start longer than the particles, a health for another count, a bad flag.
    assert!(matches!(
        edit(b"WARM", 0, &u64::MAX.to_le_bytes()),
        Err(CheckpointError::OutOfRange {
            section: "warm_start",
            ..
        })
    ));
    assert!(matches!(
        edit(b"HLTH", 0, &1u64.to_le_bytes()),
        Err(CheckpointError::Inconsistent {
            section: "health",
            ..
        })
    ));
    assert!(matches!(
        edit(b"RUNS", 20, &[7]),
        Err(CheckpointError::Inconsistent { section: "run", .. })
    ));
    // A scene that is not JSON, and one past the limits.
    assert!(matches!(
        edit(b"SCNE", 0, b"["),
        Err(CheckpointError::Scene(_))
    ));
    let tight = Limits {
        max_particles: 10,
        ..SMALL
    };
    assert!(matches!(
        Simulation::from_checkpoint(&bytes, &tight),
        Err(CheckpointError::Scene(_))
    ));
}

#[test]
fn resealed_random_edits_never_panic() {
    let bytes = small_checkpoint(SolverMethod::Dfsph);
    // A fixed xorshift stream: the same edits every run.
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let mut restored = 0;
    for _ in 0..300 {
        let mut b = bytes.clone();
        let at = 12 + (next() as usize) % (b.len() - 16);
        b[at] = next() as u8;
        reseal(&mut b);
        if let Ok(mut s) = Simulation::from_checkpoint(&b, &SMALL) {
            restored += 1;
            // A damaged value may make the frame unstable, but never panic.
            let _ = s.step_frame();
        }
    }
    // Most edits land in particle floats, which restore (and step) as any value would.
    assert!(restored > 0, "no edit restored");
}

#[test]
fn a_checkpoint_mid_frame_is_refused_and_after_the_frame_is_taken() {
    let mut s = sim(&jet_and_paddle(SolverMethod::Muller2003));
    let asked = std::sync::atomic::AtomicU32::new(0);
    // Stop at the second ask (after the first substep's sort): the frame is left
    // part-way, at the start of that substep.
    let stop = || asked.fetch_add(1, std::sync::atomic::Ordering::Relaxed) >= 1;
    assert_eq!(s.step_frame_or_stop(&stop).expect("no failure"), None);
    assert!(s.mid_frame());
    assert_eq!(s.checkpoint(), Err(CheckpointError::MidFrame));
    s.step_frame_or_stop(&|| false)
        .expect("no failure")
        .expect("the frame completes");
    let bytes = s.checkpoint().expect("between frames");
    let r = Simulation::from_checkpoint(&bytes, &Limits::default()).expect("restores");
    assert!(state_bytes(r.particles()) == state_bytes(s.particles()));
}

#[test]
fn a_stopped_simulation_has_no_checkpoint() {
    let mut s = sim(&jet_and_paddle(SolverMethod::Muller2003));
    s.particles.velocity[0] = glam::Vec3::NAN;
    let e = s.step_frame().expect_err("the NaN is seen");
    assert_eq!(s.checkpoint(), Err(CheckpointError::Stopped(e)));
}
