//! The simulation: fixed frames outside, CFL-safe substeps inside.
//!
//! One substep: emit due particles → counting-sort by cell and reorder → density pass
//! (builds neighbour lists) → the solver's kick (kicked velocities) → drift with
//! collisions.
//! Every pass is a gather per particle over fixed chunks, so the state after N frames is
//! bit-identical at any thread count.
//!
//! A stop ([`Simulation::step_frame_or_stop`]) is asked before every substep and, chunk by
//! chunk, inside the density pass and the solver's passes. A substep stopped inside is
//! dropped whole: nothing it wrote is kept (the densities, `dfsph`'s warm start and, where
//! it is read before the sort, the grid are double-buffered, not copied; the sort is undone
//! by its inverse permutation, the emitters rewound), so it is taken again from the same
//! state when the frame goes on.

use super::boundary::Collisions;
use super::density::density_pass;
use super::emitter::EmitterState;
use super::error::{Instability, SimError};
use super::guard::Guard;
use super::kernels::Kernels;
use super::neighbours::{CHUNK, NeighbourLists};
use super::particles::Particles;
use super::phases::{PhaseTimes, lap};
use super::report::{FrameReport, Health};
use super::simd::Simd;
use super::skin::{SKIN_RATIO, SkinLists};
use super::solver::{Kick, Solver};
use super::stop::StopCheck;
use crate::neighbourhood::Grid;
use crate::probes::{ProbeSeries, Probes};
use crate::scene::{
    FluidParams, Limits, Scene, SceneError, SolverMethod, ValidScene, fill, validate,
};
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

/// A running SPH simulation of one validated scene.
///
/// The fields are visible to the `sim` module so that `checkpoint` can write and restore
/// them; docs/checkpoint.md says which are stored and which are rebuilt.
#[derive(Debug)]
pub struct Simulation {
    pub(super) valid: ValidScene,
    pub(super) particles: Particles,
    pub(super) grid: Grid,
    lists: NeighbourLists,
    /// `muller2003`'s lists kept across substeps (see `skin`); `None` where every
    /// substep sorts and searches afresh (`dfsph`, scenes with probes, or
    /// `TOONWATER_NEIGHBOURS=fresh`).
    skin: Option<SkinLists>,
    /// Whether the current substep sorted the particles (a stopped one then undoes it).
    sorted: bool,
    /// Sort permutation (`sorted[k] = old[perm[k]]`).
    perm: Vec<u32>,
    /// Reorder buffer, then the kicked velocities of the force pass.
    scratch: Vec<Vec3>,
    /// The densities as they were when the current substep began (kg/m³, the order
    /// before its sort): the substep writes its own into the other buffer, so a stopped
    /// one swaps these back.
    held_density: Vec<f32>,
    /// Each emitter's count of emitted particles when the current substep began.
    emitted_before: Vec<u64>,
    /// The grid as the last kept substep sorted it, where a substep reads the grid before
    /// its own sort (`dfsph`'s emission site check): the sort fills the other buffer, so a
    /// stopped substep swaps this one back. `None` where nothing reads the grid before
    /// the sort rebuilds it.
    held_grid: Option<Grid>,
    collisions: Collisions,
    pub(super) emitters: Vec<EmitterState>,
    /// Kernels of the density pass that builds the neighbour lists.
    kernels: Kernels,
    pub(super) solver: Solver,
    pub(super) frame: u64,
    /// Fastest initial particle, m/s: the blow-up and compression bounds derive from it.
    pub(super) initial_speed: f32,
    pub(super) last_max_speed: f32,
    pub(super) last_max_accel: f32,
    blowup_speed: f32,
    pub(super) guard: Guard,
    pub(super) health: Health,
    pub(super) failed: Option<SimError>,
    /// Wall-clock seconds per substep phase since the start.
    phases: PhaseTimes,
    /// Particles due from the emitters this substep, before the solver's site check.
    due: Vec<(Vec3, Vec3)>,
    /// Due particles the site check dropped since the frame began.
    blocked: u32,
    /// A frame stopped part-way by [`Simulation::step_frame_or_stop`]: where it got to.
    partial: Option<PartialFrame>,
    /// The scene's probes; `None` (and no probe code run) when it has none.
    probes: Option<Box<Probes>>,
}

/// What [`Simulation::undo_substep`] needs besides the held buffers.
#[derive(Clone, Copy, Debug)]
struct SubstepStart {
    /// Particles alive when the substep began.
    particles: usize,
    /// Due particles dropped by the site check this frame when the substep began.
    blocked: u32,
}

/// How far a stopped frame got: enough to go on with exactly the substeps it would have
/// taken, so stopping never changes the result.
#[derive(Clone, Debug)]
struct PartialFrame {
    /// Simulated time reached, seconds.
    t: f64,
    /// The frame's report so far.
    report: FrameReport,
    /// Particles alive when the frame began.
    before: usize,
}

impl Simulation {
    /// Validates `scene` against `limits` and builds its initial state.
    pub fn from_scene(scene: &Scene, limits: &Limits) -> Result<Self, SceneError> {
        Ok(Self::new(validate(scene, limits)?))
    }

    /// Builds the initial state of a validated scene.
    pub fn new(valid: ValidScene) -> Self {
        let (position, velocity) = fill(&valid);
        let particles = Particles::new(position, velocity, valid.fluid.rest_density);
        let initial_speed = particles
            .velocity
            .iter()
            .map(|v| v.length())
            .fold(0.0, f32::max);
        let mut sim = Self::assemble(valid, particles, initial_speed);
        if sim.solver.checks_emission_sites() && !sim.emitters.is_empty() {
            // The emitters' site check reads the grid: sort once now so the first substep
            // sees the initial fluid. The first substep's stable sort then keeps this
            // order, so the state is the same as without it.
            sim.sort_by_cell();
            let rho0 = sim.valid.fluid.rest_density;
            sim.particles.density.fill(rho0);
        }
        sim.health = sim.measure_health();
        sim
    }

    /// A simulation of `valid` at frame 0 holding `particles`, with every bound derived
    /// from the scene and `initial_speed` (the fastest initial particle, m/s), before any
    /// sort or health measurement. [`Simulation::new`] and a checkpoint's restore both
    /// start here, so the derived bounds are computed by one piece of code.
    pub(super) fn assemble(valid: ValidScene, particles: Particles, initial_speed: f32) -> Self {
        let scene = &valid.scene;
        let fluid = valid.fluid;
        let (min, max) = (
            Vec3::from_array(scene.domain.min),
            Vec3::from_array(scene.domain.max),
        );
        let emitters: Vec<_> = scene
            .emitters
            .iter()
            .map(|e| EmitterState::new(e, fluid.spacing))
            .collect();
        let gravity = Vec3::from_array(scene.gravity);
        let jet_speed = scene.emitters.iter().map(|e| e.speed).fold(0.0, f32::max);
        let obstacle_speed = scene
            .obstacles
            .iter()
            .filter_map(|o| o.motion().map(|m| m.top_speed()))
            .fold(0.0, f32::max);
        // No flow in this scene can be faster than ten times the sum of what it starts with,
        // what jets and moving obstacles give it, what gravity gives across the domain's
        // diagonal, and the speed of sound.
        let fall_speed = (2.0 * gravity.length() * (max - min).length()).sqrt();
        let blowup_speed = 10.0
            * (initial_speed + jet_speed + obstacle_speed + fall_speed + fluid.stiffness.sqrt());
        let guard = Guard::new(&valid, initial_speed);
        let solver = Solver::new(scene, &fluid);
        let probes = Probes::for_scene(&valid);
        let skin = (matches!(solver, Solver::Muller2003(_))
            && probes.is_none()
            && std::env::var("TOONWATER_NEIGHBOURS").as_deref() != Ok("fresh"))
        .then(|| SkinLists::new(SKIN_RATIO * fluid.kernel_radius));
        // The lists' build searches h + s: the grid's cells are that wide.
        let cell = skin
            .as_ref()
            .map_or(fluid.kernel_radius, |s| s.reach(fluid.kernel_radius));
        let grid = Grid::new(min, max, cell);
        let held_grid =
            (solver.checks_emission_sites() && !emitters.is_empty()).then(|| grid.clone());
        Self {
            guard,
            grid,
            held_grid,
            lists: NeighbourLists::default(),
            skin,
            sorted: false,
            perm: Vec::new(),
            scratch: Vec::new(),
            held_density: Vec::new(),
            emitted_before: Vec::new(),
            collisions: Collisions::new(min, max, scene.domain.open_top, &scene.obstacles),
            emitters,
            kernels: Kernels::new(fluid.kernel_radius),
            solver,
            frame: 0,
            initial_speed,
            last_max_speed: initial_speed,
            last_max_accel: gravity.length(),
            blowup_speed,
            health: Health::default(),
            failed: None,
            phases: PhaseTimes::default(),
            due: Vec::new(),
            blocked: 0,
            partial: None,
            probes,
            particles,
            valid,
        }
    }

    /// The scene being simulated.
    pub fn scene(&self) -> &Scene {
        &self.valid.scene
    }

    /// Resolved fluid parameters.
    pub fn fluid(&self) -> &FluidParams {
        &self.valid.fluid
    }

    /// The particles, in the current (cell-sorted) order.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// Frames stepped so far.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// Simulated time, seconds (frames × frame_dt).
    pub fn time(&self) -> f64 {
        self.frame as f64 * self.valid.scene.solver.frame_dt as f64
    }

    /// Wall-clock seconds spent in each substep phase since the simulation started.
    pub fn phase_times(&self) -> &PhaseTimes {
        &self.phases
    }

    /// Health after the last frame (or at creation).
    pub fn health(&self) -> &Health {
        &self.health
    }

    /// The mean compression past which [`Simulation::step_frame`] stops with
    /// [`Instability::Compression`], for the particles alive now, dimensionless (see
    /// docs/scenes.md for its derivation).
    pub fn compression_bound(&self) -> f32 {
        self.guard.compression_bound(self.particles.len())
    }

    /// The probe samples recorded so far (since the last [`Simulation::take_probes`]);
    /// `None` when the scene has no probes.
    pub fn probes(&self) -> Option<&ProbeSeries> {
        self.probes.as_deref().map(Probes::series)
    }

    /// Hands over the probe samples recorded so far, leaving an empty series behind;
    /// `None` when the scene has no probes.
    pub fn take_probes(&mut self) -> Option<ProbeSeries> {
        self.probes.as_deref_mut().map(Probes::take_series)
    }

    /// The error that stopped the simulation, if it is stopped.
    pub fn failure(&self) -> Option<&SimError> {
        self.failed.as_ref()
    }

    /// Neighbour lists of the last density pass (sorted particle order).
    pub(crate) fn neighbours(&self) -> &NeighbourLists {
        &self.lists
    }

    /// Bytes of heap the simulation state holds (particles, sort buffers, neighbour lists
    /// and grid).
    pub fn heap_bytes(&self) -> usize {
        self.memory().iter().map(|(_, b)| b).sum()
    }

    /// Heap bytes by part: (name, bytes), capacities included.
    pub fn memory(&self) -> Vec<(&'static str, usize)> {
        let p = &self.particles;
        let offsets: usize = self
            .lists
            .chunks
            .iter()
            .map(|c| c.offsets.capacity() * 4)
            .sum();
        vec![
            ("position", p.position.capacity() * 12),
            ("velocity", p.velocity.capacity() * 12),
            ("density", p.density.capacity() * 4),
            ("id", p.id.capacity() * 4),
            ("sort permutation", self.perm.capacity() * 4),
            ("scratch", self.scratch.capacity() * 12),
            ("held density", self.held_density.capacity() * 4),
            ("neighbour offsets", offsets),
            ("neighbour indices", self.lists.heap_bytes() - offsets),
            (
                "neighbour skin lists",
                self.skin.as_ref().map_or(0, SkinLists::heap_bytes),
            ),
            (
                "grid",
                self.grid.heap_bytes() + self.held_grid.as_ref().map_or(0, Grid::heap_bytes),
            ),
            ("solver", self.solver.heap_bytes()),
        ]
    }

    /// Largest stable substep for the current state, seconds: the CFL limit
    /// λ h / (v_max + c) with c = √k, the viscous limit 0.125 h² ρ0 / μ, and the force
    /// limit 0.25 √(h / a_max).
    ///
    /// `dfsph` has no speed of sound: its CFL limit is λ s / max(v_max, 1 m/s) with s the
    /// particle spacing (as in Bender & Koschier and SPlisHSPlasH), with the same viscous
    /// and force limits; see [`DFSPH_REFERENCE_SPEED`](crate::sim::DFSPH_REFERENCE_SPEED).
    pub fn dt_limit(&self) -> f32 {
        let f = &self.valid.fluid;
        let h = f.kernel_radius;
        let cfl = self.valid.scene.solver.cfl;
        // An obstacle moving during this frame counts as fluid as fast as it goes: it can
        // push fluid to its speed within a substep.
        let frame_dt = self.valid.scene.solver.frame_dt as f64;
        let (t0, t1) = (
            self.frame as f64 * frame_dt,
            (self.frame + 1) as f64 * frame_dt,
        );
        let speed = self
            .collisions
            .obstacles
            .iter()
            .filter_map(|o| o.motion())
            .filter(|m| (m.start as f64) < t1 && (m.stop as f64) > t0)
            .map(|m| m.top_speed())
            .fold(self.last_max_speed, f32::max);
        let mut dt = self.solver.cfl_limit(f, cfl, speed);
        if f.viscosity > 0.0 {
            dt = dt.min(0.125 * h * h * f.rest_density / f.viscosity);
        }
        if self.last_max_accel > 0.0 {
            dt = dt.min(0.25 * (h / self.last_max_accel).sqrt());
        }
        dt
    }

    /// Advances exactly one frame (`solver.frame_dt` seconds) in as many substeps as the
    /// stability limits need, up to `solver.max_substeps`.
    pub fn step_frame(&mut self) -> Result<FrameReport, SimError> {
        self.step_frame_with(&StopCheck::never())
            .map(|r| r.expect("a frame that is never stopped completes"))
    }

    /// Like [`Simulation::step_frame`], but asks `stop` before every substep and, inside
    /// a substep, from the density pass and the solver's passes about once per 2,048
    /// particles: once it answers true the frame is left part-way and `Ok(None)` is
    /// returned, with [`Simulation::frame`] and [`Simulation::time`] still those of the
    /// last whole frame (the particles are mid-frame, at the start of the substep that
    /// was stopped: one stopped inside is dropped whole). The next call goes on from that
    /// substep, so a frame stopped any number of times ends in the same state, bit for
    /// bit, as one never stopped.
    ///
    /// `stop` is how a caller bounds the time a frame may take (a frame can be
    /// `solver.max_substeps` substeps long, a substep of millions of particles a second);
    /// it is called from the thread pool's threads, so it must be `Sync` and cheap, e.g.
    /// an atomic load or a clock read. Once it has answered true it is not asked again
    /// in this call. docs/engine.md gives the measured stop latency.
    pub fn step_frame_or_stop(
        &mut self,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Option<FrameReport>, SimError> {
        self.step_frame_with(&StopCheck::new(stop))
    }

    /// [`Simulation::step_frame_or_stop`] with the stop already wrapped.
    fn step_frame_with(&mut self, stop: &StopCheck) -> Result<Option<FrameReport>, SimError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        let solver = &self.valid.scene.solver;
        let (frame_dt, max_substeps) = (solver.frame_dt as f64, solver.max_substeps);
        let t_end = (self.frame + 1) as f64 * frame_dt;
        let PartialFrame {
            mut t,
            mut report,
            before,
        } = match self.partial.take() {
            Some(p) => p,
            None => {
                self.blocked = 0;
                PartialFrame {
                    t: self.frame as f64 * frame_dt,
                    report: FrameReport {
                        frame: self.frame + 1,
                        time: t_end,
                        min_dt: f32::INFINITY,
                        ..Default::default()
                    },
                    before: self.particles.len(),
                }
            }
        };
        loop {
            if stop.now() {
                self.partial = Some(PartialFrame { t, report, before });
                return Ok(None);
            }
            let remaining = t_end - t;
            let left = max_substeps - report.substeps;
            let limit = self.dt_limit();
            let mut n = (remaining / limit as f64).ceil().max(1.0);
            if n > left as f64 {
                n = left as f64;
                report.capped = true;
            }
            let last = n <= 1.0;
            let dt = if last { remaining } else { remaining / n };
            if report.capped && dt as f32 > limit * self.guard.cap_factor {
                let e = self.unstable(
                    t,
                    Instability::SubstepCap {
                        dt: dt as f32,
                        limit,
                        factor: self.guard.cap_factor,
                    },
                );
                self.failed = Some(e.clone());
                return Err(e);
            }
            let kick = match self.substep(t, dt, report.substeps == 0, stop) {
                Ok(Some(kick)) => kick,
                Ok(None) => {
                    self.partial = Some(PartialFrame { t, report, before });
                    return Ok(None);
                }
                Err(e) => {
                    self.failed = Some(e.clone());
                    return Err(e);
                }
            };
            report.substeps += 1;
            report.density_iterations += kick.density_iterations;
            report.divergence_iterations += kick.divergence_iterations;
            report.solver_density_error = kick.density_error;
            report.min_dt = report.min_dt.min(dt as f32);
            t += dt;
            if last {
                break;
            }
        }
        report.emitted = (self.particles.len() - before) as u32;
        report.blocked = std::mem::take(&mut self.blocked);
        self.health = self.measure_health();
        report.health = self.health;
        let t0 = t_end - frame_dt;
        let obstacle_moved = self
            .collisions
            .obstacles
            .iter()
            .filter_map(|o| o.motion())
            .any(|m| (m.start as f64) < t_end && (m.stop as f64) > t0);
        if let Err(reason) = self
            .guard
            .check(&self.health, report.emitted > 0 || obstacle_moved)
        {
            let e = self.unstable(t_end, reason);
            self.failed = Some(e.clone());
            self.frame += 1;
            return Err(e);
        }
        self.frame += 1;
        Ok(Some(report))
    }

    /// Whether a frame was stopped part-way and not finished yet.
    pub fn mid_frame(&self) -> bool {
        self.partial.is_some()
    }

    fn unstable(&self, t: f64, reason: Instability) -> SimError {
        SimError::Unstable {
            frame: self.frame + 1,
            time: t,
            reason,
            solver: self.valid.scene.solver.method,
        }
    }

    /// One substep from `t` to `t + dt` (seconds), the first of its frame when
    /// `frame_start`; returns what the solver's kick did, or `None` when `stop` was seen
    /// before the drift: then the substep is undone ([`Simulation::undo_substep`]).
    fn substep(
        &mut self,
        t: f64,
        dt: f64,
        frame_start: bool,
        stop: &StopCheck,
    ) -> Result<Option<Kick>, SimError> {
        // Moving obstacles: the density sums see them where they are at t, the drift sweeps
        // them from there to t + dt. (Both are set from t alone: a substep taken again
        // sets them again.)
        self.collisions.set_substep(t, t + dt);
        self.solver.set_time(t);
        let mut clock = Instant::now();
        let undo = SubstepStart {
            particles: self.particles.len(),
            blocked: self.blocked,
        };
        self.emitted_before.clear();
        self.emitted_before
            .extend(self.emitters.iter().map(EmitterState::emitted));
        // The sort uses the density buffer as scratch and the passes rewrite it: they get
        // the other buffer, and these densities stay as they are until the substep is
        // kept.
        std::mem::swap(&mut self.particles.density, &mut self.held_density);
        self.emit(t, t + dt);
        let n = self.particles.len();
        self.sorted = self
            .skin
            .as_ref()
            .is_none_or(|s| s.must_rebuild(frame_start, n));
        if self.sorted {
            if let Some(held) = &mut self.held_grid {
                std::mem::swap(&mut self.grid, held);
            }
            self.sort_by_cell();
        } else {
            self.particles.density.resize(n, 0.0);
        }
        self.phases.sort += lap(&mut clock);
        if stop.now() {
            self.undo_substep(undo);
            return Ok(None);
        }
        let p = &mut self.particles;
        let mass = self.solver.density_mass(&self.valid.fluid);
        match &mut self.skin {
            None => density_pass(
                &self.grid,
                &p.position,
                &self.kernels,
                mass,
                &mut self.lists,
                &mut p.density,
                stop,
            ),
            Some(skin) if self.sorted => skin.build(
                Simd::detect(),
                &self.grid,
                &p.position,
                &self.kernels,
                mass,
                &mut self.lists,
                &mut p.density,
                stop,
            ),
            Some(skin) => skin.filter(
                Simd::detect(),
                &p.position,
                &self.kernels,
                mass,
                &mut self.lists,
                &mut p.density,
                stop,
            ),
        }
        self.scratch.resize(n, Vec3::ZERO);
        self.phases.neighbours += lap(&mut clock);
        if stop.seen() {
            self.undo_substep(undo);
            return Ok(None);
        }
        let kick = self.solver.kick(
            &mut self.particles,
            &self.lists,
            dt as f32,
            &mut self.scratch,
            &mut self.phases,
            stop,
        );
        if stop.seen() {
            self.undo_substep(undo);
            return Ok(None);
        }
        if let Some(probes) = self.probes.as_deref_mut() {
            // Before the drift: positions, grid, lists, densities and pressures all
            // belong to time t.
            let (p, solver) = (&self.particles, &self.solver);
            let d = &self.valid.scene.domain;
            probes.on_substep(
                frame_start,
                t,
                &p.position,
                &p.density,
                &|i| solver.pressure(i, &p.density),
                Vec3::from_array(self.valid.scene.gravity),
                self.valid.fluid.spacing,
                (d.min[2], d.max[2]),
                &self.grid,
                &self.lists,
            );
        }
        self.finish_substep(t, dt, &kick)?;
        Ok(Some(kick))
    }

    /// Puts back the state of the start of a substep that was stopped after its sort:
    /// the particles in their order before the sort (the sort's inverse permutation; the
    /// emitted ones, last in that order, dropped), the held densities, the solver's
    /// per-particle state, the emitters' counts and, where it is read before the sort,
    /// the grid. The neighbour lists, the grid's cells elsewhere and the solver's buffers
    /// are left as they are: every substep rebuilds them before reading them (skin lists
    /// a stopped build wrote are marked stale; a substep that did not sort wrote none).
    /// Costs a few passes over the particles, paid only when stopped.
    fn undo_substep(&mut self, start: SubstepStart) {
        if !self.sorted {
            // No sort, so no particle emitted either (one forces a build).
            debug_assert_eq!(self.particles.len(), start.particles);
            std::mem::swap(&mut self.particles.density, &mut self.held_density);
            self.rewind_emitters(start);
            return;
        }
        if let Some(skin) = &mut self.skin {
            skin.invalidate();
        }
        let n = self.particles.len();
        let mut inverse = vec![0u32; n];
        for (k, &old) in self.perm.iter().enumerate() {
            inverse[old as usize] = k as u32;
        }
        let inverse = &inverse[..start.particles];
        let p = &mut self.particles;
        for arr in [&mut p.position, &mut p.velocity] {
            self.scratch.resize(start.particles, Vec3::ZERO);
            self.scratch
                .par_iter_mut()
                .zip(inverse.par_iter())
                .for_each(|(s, &k)| *s = arr[k as usize]);
            std::mem::swap(arr, &mut self.scratch);
        }
        let ids: Vec<u32> = inverse.par_iter().map(|&k| p.id[k as usize]).collect();
        p.id.truncate(start.particles);
        p.id.copy_from_slice(&ids);
        std::mem::swap(&mut p.density, &mut self.held_density);
        if let Some(held) = &mut self.held_grid {
            std::mem::swap(&mut self.grid, held);
        }
        self.solver.unpermute();
        self.rewind_emitters(start);
    }

    /// The emitters' counts and the dropped count as they were when the substep began.
    fn rewind_emitters(&mut self, start: SubstepStart) {
        for (e, &k) in self.emitters.iter_mut().zip(&self.emitted_before) {
            e.set_emitted(k);
        }
        self.blocked = start.blocked;
    }

    /// The end every solver's substep shares: refuse a non-finite value or a kicked speed
    /// past the blow-up bound before anything moves, then drift with the kicked velocities
    /// in `scratch` and keep the speeds and accelerations for the next step's limit.
    fn finish_substep(&mut self, t: f64, dt: f64, kick: &Kick) -> Result<(), SimError> {
        if let Some(i) = kick.non_finite {
            return Err(self.unstable(
                t,
                Instability::NonFinite {
                    particle: self.particles.id[i],
                    quantity: kick.quantity,
                },
            ));
        }
        let kicked_speed = kick.max_speed2.sqrt();
        if kicked_speed > self.blowup_speed {
            return Err(self.unstable(
                t,
                Instability::BlowUp {
                    speed: kicked_speed,
                    bound: self.blowup_speed,
                },
            ));
        }
        self.last_max_accel = kick.max_accel2.sqrt();
        let clock = Instant::now();
        let (speed, moved2) = self.drift(dt as f32);
        self.last_max_speed = speed;
        if let Some(skin) = &mut self.skin {
            skin.note_moved(moved2);
        }
        self.phases.drift += clock.elapsed().as_secs_f64();
        Ok(())
    }

    /// Adds the particles the emitters have due in [t, t_end). A particle the solver
    /// refuses ([`Solver::blocks_site`], over the particles of the grid rows around it and
    /// those placed earlier in this substep) is dropped and counted in `blocked`: with
    /// `dfsph`, one whose site already reads more than rest density with it counted (the
    /// density solve would answer with speeds past the blow-up bound), as from a nozzle
    /// submerged in a full tank.
    fn emit(&mut self, t: f64, t_end: f64) {
        let mut due = std::mem::take(&mut self.due);
        due.clear();
        for e in &mut self.emitters {
            e.emit(t, t_end, |x, v| due.push((x, v)));
        }
        let rho0 = self.valid.fluid.rest_density;
        let h = self.valid.fluid.kernel_radius;
        let in_grid = self.particles.len();
        for &(x, v) in &due {
            let pos = &self.particles.position;
            let near = || {
                let mut near: Vec<Vec3> = pos[in_grid..].to_vec();
                self.grid
                    .for_each_neighbour_row(x, h, |r| near.extend(&pos[r]));
                near
            };
            if self.solver.blocks_site(x, rho0, near) {
                self.blocked += 1;
                continue;
            }
            let p = &mut self.particles;
            let id = p.id.len() as u32;
            p.position.push(x);
            p.velocity.push(v);
            p.density.push(rho0);
            p.id.push(id);
        }
        self.due = due;
    }

    /// Counting sort by cell, then gathers every per-particle array into sorted order.
    ///
    /// The density buffer doubles as the sort keys and then as the id gather buffer: the
    /// density pass rewrites it right after, and it saves 4 bytes per particle.
    fn sort_by_cell(&mut self) {
        let p = &mut self.particles;
        let n = p.len();
        p.density.resize(n, 0.0);
        let keys: &mut [u32] = bytemuck::cast_slice_mut(&mut p.density);
        self.grid.sort(&p.position, keys, &mut self.perm);
        let perm = &self.perm;
        self.solver.permute(perm);
        self.scratch.resize(n, Vec3::ZERO);
        for arr in [&mut p.position, &mut p.velocity] {
            self.scratch
                .par_iter_mut()
                .zip(perm.par_iter())
                .for_each(|(s, &k)| *s = arr[k as usize]);
            std::mem::swap(arr, &mut self.scratch);
        }
        keys.par_iter_mut()
            .zip(perm.par_iter())
            .for_each(|(s, &k)| *s = p.id[k as usize]);
        p.id.copy_from_slice(keys);
    }

    /// x += v' dt with v' the kicked velocity, then collisions; returns the largest speed
    /// (m/s) and, with skin lists, the largest squared distance of a particle from where
    /// their last build saw it (m², 0 without).
    fn drift(&mut self, dt: f32) -> (f32, f32) {
        let b = &self.collisions;
        let p = &mut self.particles;
        let reference = self.skin.as_ref().map_or(&[][..], SkinLists::reference);
        let (vmax2, moved2) = p
            .position
            .par_chunks_mut(CHUNK)
            .zip(p.velocity.par_chunks_mut(CHUNK))
            .zip(self.scratch.par_chunks(CHUNK))
            .enumerate()
            .map(|(c, ((xs, vs), kicked))| {
                let (mut vmax2, mut moved2) = (0.0f32, 0.0f32);
                let reference = reference.get(c * CHUNK..c * CHUNK + xs.len());
                for (k, ((x, v), &vk)) in xs.iter_mut().zip(vs.iter_mut()).zip(kicked).enumerate() {
                    let (x1, v1) = b.collide(*x, *x + vk * dt, vk);
                    *x = x1;
                    *v = v1;
                    vmax2 = vmax2.max(v1.length_squared());
                    if let Some(r) = reference {
                        // A NaN is kept (`max` would drop it): it must force a rebuild.
                        let d2 = (x1 - r[k]).length_squared();
                        moved2 = if d2 > moved2 || d2.is_nan() {
                            d2
                        } else {
                            moved2
                        };
                    }
                }
                (vmax2, moved2)
            })
            .reduce(
                || (0.0, 0.0),
                |a, b| {
                    (
                        a.0.max(b.0),
                        if b.1 > a.1 || b.1.is_nan() { b.1 } else { a.1 },
                    )
                },
            );
        (vmax2.sqrt(), moved2)
    }

    fn measure_health(&self) -> Health {
        let p = &self.particles;
        let f = &self.valid.fluid;
        let rho0 = f.rest_density;
        let mass = f.mass as f64;
        let gravity = Vec3::from_array(self.valid.scene.gravity);
        let origin = Vec3::from_array(self.valid.scene.domain.min);
        // Elastic energy per unit mass, ∫ p/ρ² dρ from ρ0 for p = k (ρ − ρ0):
        // k (ln(ρ/ρ0) + ρ0/ρ − 1), exact (a soft k compresses tens of per cent, where the
        // quadratic approximation overstates it by half). The paper's pressure force
        // (p_i + p_j)/(2 ρ_i ρ_j) is half the energy-conserving p_i/ρ_i² + p_j/ρ_j² for
        // ρ_i ≈ ρ_j, so the energy it stores is that of k/2 (docs/validation.md,
        // "Hydrostatics"). dfsph has no state equation.
        let stiffness = match self.valid.scene.solver.method {
            SolverMethod::Muller2003 => 0.5 * f.stiffness as f64,
            SolverMethod::Dfsph => 0.0,
        };
        let clamp = f.clamp_pressure;
        // Per-chunk partial sums added in chunk order: the same at any thread count.
        let parts: Vec<(f64, f32, f32, [f64; 3], usize)> = (0..p.len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let r = c * CHUNK..((c + 1) * CHUNK).min(p.len());
                let (mut dev_sum, mut dev_max, mut v2max, mut energy, mut escaped) =
                    (0.0f64, 0.0f32, 0.0f32, [0.0f64; 3], 0);
                for i in r {
                    let dev = (p.density[i] / rho0 - 1.0).max(0.0);
                    dev_sum += dev as f64;
                    dev_max = dev_max.max(dev);
                    let v2 = p.velocity[i].length_squared();
                    v2max = v2max.max(v2);
                    energy[0] += 0.5 * mass * v2 as f64;
                    energy[1] -= mass * gravity.dot(p.position[i] - origin) as f64;
                    let x = (p.density[i] / rho0) as f64;
                    if !clamp || x > 1.0 {
                        energy[2] += mass * stiffness * (x.ln() + 1.0 / x - 1.0);
                    }
                    escaped += self.collisions.is_escaped(p.position[i]) as usize;
                }
                (dev_sum, dev_max, v2max, energy, escaped)
            })
            .collect();
        let n = p.len().max(1) as f64;
        let mut h = Health {
            particles: p.len(),
            ..Default::default()
        };
        let mut dev_sum = 0.0;
        for (ds, dm, v2, e, esc) in parts {
            dev_sum += ds;
            h.max_density_deviation = h.max_density_deviation.max(dm);
            h.max_speed = h.max_speed.max(v2);
            h.kinetic_energy += e[0];
            h.potential_energy += e[1];
            h.internal_energy += e[2];
            h.escaped += esc;
        }
        h.max_speed = h.max_speed.sqrt();
        h.mean_density_deviation = (dev_sum / n) as f32;
        h.mean_neighbours = (self.lists.total() as f64 / n) as f32;
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::preset;

    fn dam_break() -> Simulation {
        Simulation::from_scene(&preset("dam_break").unwrap(), &Limits::default()).unwrap()
    }

    #[test]
    fn phase_times_account_for_the_stepping_and_name_only_the_solver_s_phases() {
        let mut s = preset("dam_break").unwrap();
        let muller_start = Instant::now();
        let mut m = Simulation::from_scene(&s, &Limits::default()).unwrap();
        for _ in 0..3 {
            m.step_frame().unwrap();
        }
        let muller_wall = muller_start.elapsed().as_secs_f64();
        let t = m.phase_times();
        assert!(
            t.neighbours > 0.0 && t.pressure > 0.0 && t.drift > 0.0,
            "{t:?}"
        );
        assert_eq!((t.factors, t.divergence, t.non_pressure), (0.0, 0.0, 0.0));
        assert!(
            t.total() <= muller_wall,
            "{} s of phases in {muller_wall} s",
            t.total()
        );

        s.solver.method = SolverMethod::Dfsph;
        s.fluid.kernel_ratio = Some(2.0);
        let mut d = Simulation::from_scene(&s, &Limits::default()).unwrap();
        d.step_frame().unwrap();
        let t = *d.phase_times();
        for (name, secs) in t.entries() {
            assert!(secs > 0.0, "{name}: {t:?}");
        }
        d.step_frame().unwrap();
        assert!(d.phase_times().pressure > t.pressure, "times accumulate");
    }

    /// Steps a tampered simulation: it must stop with an `unstable` error mentioning
    /// `what`, leave every other particle as it was, and stay stopped.
    fn assert_stops(mut sim: Simulation, what: &str) {
        let err = sim.step_frame().expect_err("the blow-up must be detected");
        assert!(err.to_string().contains(what), "{err}");
        assert_eq!(sim.frame(), 0);
        let bad = sim
            .particles()
            .velocity
            .iter()
            .filter(|v| !v.is_finite() || v.length() > 1e5)
            .count();
        assert_eq!(bad, 1, "only the tampered particle may be wild");
        assert!(sim.particles().position.iter().all(|x| x.is_finite()));
        assert_eq!(sim.step_frame().unwrap_err(), err);
        assert_eq!(sim.failure(), Some(&err));
    }

    #[test]
    fn a_non_finite_velocity_stops_the_simulation_before_it_spreads() {
        let mut sim = dam_break();
        sim.particles.velocity[0] = Vec3::new(f32::NAN, 0.0, 0.0);
        assert_stops(sim, "non-finite");
    }

    #[test]
    fn a_capped_frame_past_courant_number_one_stops_the_simulation() {
        // 120 m/s along the tank (below the 10× blow-up bound of ≈190 m/s) asks for a
        // substep of 0.4 h / (v + √k) ≈ 50 µs after the first substep: 63 substeps left
        // for the frame are 3× that, past the 1/cfl = 2.5× a capped frame may take.
        let mut sim = dam_break();
        sim.particles.velocity[0] = Vec3::new(120.0, 0.0, 0.0);
        let err = sim.step_frame().expect_err("the capped frame must stop");
        assert!(
            matches!(
                err,
                SimError::Unstable {
                    reason: Instability::SubstepCap { .. },
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("solver.max_substeps"), "{err}");
        assert_eq!(sim.step_frame().unwrap_err(), err);
    }

    /// Everything a substep changes that a later one or a caller reads: the particles
    /// (bits), the emitters' counts, the dropped count and the solver's warm start.
    fn substep_state(sim: &Simulation) -> Vec<u64> {
        let p = &sim.particles;
        let mut out: Vec<u64> = vec![p.len() as u64, sim.blocked as u64];
        for i in 0..p.len() {
            out.push(p.id[i] as u64);
            out.extend(p.position[i].to_array().map(|x| x.to_bits() as u64));
            out.extend(p.velocity[i].to_array().map(|x| x.to_bits() as u64));
            out.push(p.density[i].to_bits() as u64);
        }
        out.extend(sim.emitters.iter().map(EmitterState::emitted));
        if let Some((d, v)) = sim.solver.warm_start() {
            out.extend(d.iter().chain(v).map(|x| x.to_bits() as u64));
        }
        if sim.held_grid.is_some() {
            // The grid is read before the next sort only then (the emission site check).
            out.extend(
                sim.grid
                    .occupied()
                    .map(|(c, k)| ((c as u64) << 32) | k as u64),
            );
        }
        out
    }

    /// A substep stopped at its k-th ask, for every k it asks (after the sort, then in
    /// the density pass and the solver's passes and iterations), leaves the state exactly
    /// as it was; the substep then taken whole gives the bits of one never stopped.
    #[test]
    fn a_substep_stopped_at_any_of_its_asks_leaves_the_state_as_it_was() {
        let fountain = preset("fountain").unwrap();
        let mut dfsph_fountain = fountain.clone();
        dfsph_fountain.solver.method = SolverMethod::Dfsph;
        dfsph_fountain.fluid.kernel_ratio = Some(2.0);
        let mut dfsph_dam = crate::scene::scaled_dam_break(6000);
        dfsph_dam.solver.method = SolverMethod::Dfsph;
        let mut diffused = crate::scene::scaled_dam_break(6000);
        diffused.fluid.density_diffusion = Some(0.1);
        let dam = crate::scene::scaled_dam_break(6000);
        // The last case is a substep inside a frame that reuses the skin lists: no sort.
        for (name, scene, frame_start) in [
            ("fountain", fountain, true),
            ("fountain dfsph", dfsph_fountain, true),
            ("dam break dfsph", dfsph_dam, true),
            ("dam break δ-SPH", diffused, true),
            ("dam break, lists reused", dam, false),
        ] {
            let make = || {
                let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
                // Far enough in for the jets to run and the warm start to be set.
                for _ in 0..8 {
                    sim.step_frame().unwrap();
                }
                let mut t = sim.time();
                if !frame_start {
                    // The frame's first substep builds the lists the tested one reuses.
                    let dt = sim.dt_limit() as f64;
                    sim.substep(t, dt, true, &StopCheck::never())
                        .unwrap()
                        .unwrap();
                    t += dt;
                }
                (sim, t)
            };
            let ((mut plain, t), (mut stopped, _)) = (make(), make());
            if !frame_start {
                let skin = plain.skin.as_ref().expect("muller2003 keeps skin lists");
                assert!(!skin.must_rebuild(false, plain.particles.len()), "{name}");
            }
            let dt = plain.dt_limit() as f64;
            let asked = std::sync::atomic::AtomicU32::new(0);
            let count = || {
                asked.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                false
            };
            let kick = plain
                .substep(t, dt, frame_start, &StopCheck::new(&count))
                .unwrap()
                .expect("never stopped");
            let asks = asked.into_inner();
            assert!(asks > 4, "{name}: {asks} asks");
            let before = substep_state(&stopped);
            for k in 1..=asks {
                let asked = std::sync::atomic::AtomicU32::new(0);
                let stop = || asked.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1 >= k;
                let got = stopped
                    .substep(t, dt, frame_start, &StopCheck::new(&stop))
                    .unwrap();
                assert!(got.is_none(), "{name}: stopped at ask {k} of {asks}");
                assert!(
                    substep_state(&stopped) == before,
                    "{name}: a substep stopped at ask {k} of {asks} changed the state"
                );
            }
            assert_eq!(plain.sorted, frame_start, "{name}");
            let whole = stopped
                .substep(t, dt, frame_start, &StopCheck::never())
                .unwrap()
                .expect("never stopped");
            assert_eq!(whole, kick, "{name}");
            let after = substep_state(&plain);
            assert!(after != before, "{name}: the substep changes the state");
            assert!(
                substep_state(&stopped) == after,
                "{name}: the substep taken after the stops differs"
            );
        }
    }

    /// At every substep, reused or built, the skin lists are the naive search's lists of
    /// the positions the density pass saw; the run agrees with one that sorts and searches
    /// afresh every substep (other particle orders, so other orders of the same sums:
    /// equal to rounding).
    #[test]
    fn skin_lists_are_a_fresh_search_s_at_every_substep() {
        use crate::sim::neighbours::naive_neighbours;
        let scene = crate::scene::scaled_dam_break(3000);
        let mut sim = Simulation::from_scene(&scene, &Limits::default()).unwrap();
        let h = sim.valid.fluid.kernel_radius;
        let (mut t, mut built, mut reused) = (0.0, 0, 0);
        for k in 0..60 {
            let dt = sim.dt_limit() as f64;
            let before = sim.particles.position.clone();
            sim.substep(t, dt, k % 6 == 0, &StopCheck::never())
                .unwrap()
                .unwrap();
            let seen: Vec<Vec3> = if sim.sorted {
                built += 1;
                sim.perm.iter().map(|&p| before[p as usize]).collect()
            } else {
                reused += 1;
                before
            };
            let naive = naive_neighbours(&seen, h);
            for (i, expected) in naive.iter().enumerate() {
                assert_eq!(sim.lists.of(i), &expected[..], "substep {k}, particle {i}");
            }
            t += dt;
        }
        assert!(
            built >= 10 && reused >= 20,
            "{built} built, {reused} reused"
        );

        let mut skin = Simulation::from_scene(&scene, &Limits::default()).unwrap();
        let mut fresh = Simulation::from_scene(&scene, &Limits::default()).unwrap();
        fresh.skin = None;
        let by_id = |s: &Simulation| {
            let mut v = vec![Vec3::ZERO; s.particles.len()];
            for (i, &id) in s.particles.id.iter().enumerate() {
                v[id as usize] = s.particles.position[i];
            }
            v
        };
        // The two orders' rounding grows with the splash's chaos: compared while it is
        // still small against h, before the jet breaks up.
        for _ in 0..10 {
            let (a, b) = (skin.step_frame().unwrap(), fresh.step_frame().unwrap());
            assert_eq!(a.substeps, b.substeps);
        }
        let (a, b) = (by_id(&skin), by_id(&fresh));
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| x.distance(*y))
            .fold(0.0, f32::max);
        assert!(worst < 1e-4 * h, "{worst} m apart after 10 frames");
    }

    #[test]
    fn a_speed_past_the_blow_up_bound_stops_the_simulation() {
        let mut sim = dam_break();
        sim.particles.velocity[0] = Vec3::new(0.0, 0.0, 1e6);
        assert_stops(sim, "blow-up bound");
    }
}
