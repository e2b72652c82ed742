//! Divergence-free SPH after Bender & Koschier 2015 ("Divergence-free smoothed particle
//! hydrodynamics", SCA 2015), the incompressible solver beside `muller2003`.
//!
//! One substep, on the neighbour lists of the shared density pass:
//! 1. cubic-spline density ρ_i (fluid neighbours j and boundary points b) and the factor
//!    1/D_i with D_i = |Σ_j m ∇W_ij + Σ_b m ∇W_ib|² + Σ_j |m ∇W_ij|² (the paper's
//!    α_i = ρ_i / D_i);
//! 2. the divergence-free solve: κ_i/ρ_i = max(Dρ_i/Dt, 0) / (dt D_i) until the mean
//!    dt Dρ/Dt / ρ0 is within `divergence_tolerance` (at least one iteration);
//! 3. non-pressure accelerations (gravity, Müller's viscosity Laplacian) → v*;
//! 4. the constant-density solve: κ_i/ρ_i = max(ρ_i + dt Dρ_i/Dt − ρ0, 0) / (dt² D_i) until
//!    the mean predicted compression is within `tolerance` and no particle's is above
//!    `max_compression` (at least two iterations).
//!
//! Each iteration moves v_i −= dt (Σ_j m (κ_i/ρ_i + κ_j/ρ_j) ∇W_ij + κ_i/ρ_i Σ_b m ∇W_ib),
//! where near a wall ∇W_ij includes the images of j across it and Σ_b the particle's own
//! images and the obstacles' points (see the walls below).
//! The caller then drifts x += v dt. Both solves are warm-started with half of the last
//! substep's summed κ/ρ (carried through the cell sort), on the particles the solve finds
//! compressed (diverging) before the start only: the pressure field changes slowly, half
//! keeps an overshoot from one step from being repeated in the next, and a particle that
//! is no longer compressed needs no push.
//!
//! Energy: the pressure is only ever repulsive and the collision pass only removes
//! velocity, but the density solve stops at its mean tolerance, and the compression it
//! leaves is corrected in the next substep by an outward velocity that then stays in the
//! flow. So a frame can gain a little energy, in proportion to the tolerance (measured in
//! the dam break at 1 cm: at most +0.23% of the initial energy per frame at tolerance
//! 0.5%, +0.02% at 0.1%); tests/dfsph.rs bounds it. The mean alone is not enough in a
//! deep column: it can be met while the floor layer stays compressed by far more, and
//! that layer then springs back with energy the guard stops; so the solve also goes on
//! until no particle's predicted compression is above `max_compression`.
//!
//! Walls and obstacles enter as Σ_b m W_ib and Σ_b m ∇W_ib (a [`BoundaryModel`], Akinci
//! et al. 2012 boundary particles), the walls by default (`solver.walls = "akinci2012"`).
//! With `solver.walls = "mirror"` the domain's walls are mirrors ([`MirrorWalls`]) instead:
//! a particle within h of a wall counts its neighbours' images and its own across it, so
//! the solid there is the fluid's own continuation and moves with it; the pair gradients
//! carry the images, and the density rate their correction for the neighbour's velocity.
//! With the fixed points the floor pushes the floor layer with half a neighbour's strength
//! and the layer sinks into the wall's kernel; the mirrors hold it, but are smooth and
//! cost the SPHERIC test 2 heights (docs/validation.md, "Hydrostatics"). Only the
//! compression is corrected (κ ≥ 0), so free surfaces feel no pull; with
//! `solver.free_surface = "completed"` a particle is held to ρ0 C_i instead of ρ0, C_i
//! the share of its kernel the fluid would fill under a flat surface at the distance its
//! colour gradient names ([`SurfaceCompletion`]), so the layers under a resting surface
//! keep their spacing instead of pressing together until their cut sums read ρ0. Every pass is a
//! gather over fixed chunks and every residual is
//! summed chunk by chunk in order: the iteration counts, and so the state, are the same at
//! any thread count.
//!
//! Files: this one holds the solver's state, its density and factor pass and the
//! non-pressure forces; `solve` the two iterative solves.

mod solve;

use super::Kick;
use crate::scene::FreeSurface;
use crate::scene::{FluidParams, Scene, WallModel};
use crate::sim::boundary::{Akinci2012, BoundaryModel, MirrorWalls};
use crate::sim::cubic::{CubicKernel, SurfaceCompletion};
use crate::sim::kernels::Kernels;
use crate::sim::neighbours::{CHUNK, NeighbourLists};
use crate::sim::particles::Particles;
use crate::sim::phases::{PhaseTimes, lap};
use crate::sim::stop::StopCheck;
use glam::Vec3;
use rayon::prelude::*;
use solve::Solve;
use std::time::Instant;

/// Floor on the speed in `dfsph`'s CFL limit, m/s. The solves predict the density change
/// linearly; with steps of 10 ms a resting 10 cm tank at 1 cm spacing (v ≈ 0, so no CFL
/// bound) overshot that prediction and started to slosh at metres per second, while at
/// 4 ms it stayed at rest. The floor gives λ s / (1 m/s), 4 ms at 1 cm and λ = 0.4, the
/// same role as SPlisHSPlasH's 5 ms cap on its CFL step, scaled with the resolution.
pub const DFSPH_REFERENCE_SPEED: f32 = 1.0;

/// Constants of the solver.
#[derive(Clone, Debug)]
struct DfsphParams {
    /// Density and pressure kernel.
    kernel: CubicKernel,
    /// Kernels for the viscosity Laplacian (Müller's, as in `muller2003`).
    visc: Kernels,
    /// Mass in the SPH sums, kg: the particle mass over the resting lattice's kernel sum,
    /// so a resting lattice reads exactly ρ0.
    mass: f32,
    /// Rest density ρ0, kg/m³.
    rest_density: f32,
    /// Dynamic viscosity μ, Pa·s.
    viscosity: f32,
    /// Gravity, m/s².
    gravity: Vec3,
    /// Mean compression the density solve stops at, dimensionless.
    tolerance: f32,
    /// Mean per-step density change the divergence solve stops at, dimensionless.
    divergence_tolerance: f32,
    /// Largest predicted compression any particle may keep after the density solve,
    /// dimensionless.
    max_compression: f32,
    /// Most iterations of each solve per substep.
    max_iterations: u32,
    /// Smallest D a particle may be corrected with, (kg/m⁴)²: 1% of a resting particle's.
    /// A spray particle with one close partner has D → 0 while its predicted compression
    /// does not vanish, and 1/D would fling the pair apart at thousands of m/s; such a
    /// particle gets no pressure (the collision pass and its neighbours' pressures still
    /// act on it).
    min_factor: f32,
    /// `solver.free_surface: "completed"`: the kernel's completeness under a flat
    /// surface, which sets each particle's density bound ρ0 C; none: ρ0 for all.
    completion: Option<SurfaceCompletion>,
}

/// What one substep's solves did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct DfsphStats {
    /// Constant-density iterations.
    density_iterations: u32,
    /// Divergence-free iterations.
    divergence_iterations: u32,
    /// Mean predicted compression left after the density solve, dimensionless.
    density_error: f32,
    /// Largest non-pressure |a|², m²/s⁴.
    max_accel2: f32,
    /// Largest |v|² after the solves, m²/s².
    max_speed2: f32,
    /// A particle whose velocity became non-finite, if any.
    non_finite: Option<usize>,
    /// Wall-clock seconds of the density + factors pass, the divergence solve, gravity +
    /// viscosity, and the density solve.
    seconds: [f64; 4],
}

/// The density rate's image corrections of one chunk: for its k-th particle the pairs
/// `terms[offsets[k]..offsets[k + 1]]` of (neighbour j, m Σ_R (R G − G)), kg/m⁴, so that
/// Dρ_i/Dt gains −v_j · that (none for a particle away from the walls).
#[derive(Clone, Debug, Default)]
struct MirrorChunk {
    offsets: Vec<u32>,
    terms: Vec<(u32, Vec3)>,
}

impl MirrorChunk {
    /// The chunk's k-th particle's corrections.
    #[inline]
    fn of(&self, k: usize) -> &[(u32, Vec3)] {
        &self.terms[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }
}

/// Solver state: per-particle factors and the warm-start pressures.
#[derive(Clone, Debug)]
pub(crate) struct Dfsph {
    /// The constants.
    params: DfsphParams,
    /// The obstacles' boundary points, and the walls' unless they are `mirror`.
    walls: BoundaryModel,
    /// The domain's walls as mirrors (mirroring nothing unless `solver.walls` is `mirror`).
    mirror: MirrorWalls,
    /// The images' corrections to the density rate, chunk by chunk.
    mirror_terms: Vec<MirrorChunk>,
    /// 1 / D_i, m⁸/kg² (0 for a particle with nothing around it).
    inv_d: Vec<f32>,
    /// The density each particle's constant-density solve holds it to, kg/m³: ρ0 C_i
    /// with `completion`, else empty (ρ0 for all).
    target: Vec<f32>,
    /// Σ_b m ∇W_ib over the boundary points plus (mirror walls) m (I − R) ∇W of the
    /// particle's own images across the walls, kg/m⁴.
    wall_grad: Vec<Vec3>,
    /// Σ_b m v_b·∇W_ib, the moving solid's share of Dρ_i/Dt, kg/(m³ s); empty when no
    /// obstacle moves (then it is zero everywhere).
    wall_rate: Vec<f32>,
    /// κ_i / ρ_i of the current iteration, m²/s² / (kg/m³).
    kr: Vec<f32>,
    /// Summed κ/ρ of the last density and divergence solves, in sorted particle order.
    warm_density: Vec<f32>,
    warm_divergence: Vec<f32>,
    v_tmp: Vec<Vec3>,
    /// The warm-start pressures as they were before the last sort (density solve,
    /// divergence solve): put back by [`Dfsph::unpermute`] when a substep is stopped.
    held: [Vec<f32>; 2],
    /// m ∇W_ij for every neighbour pair, chunk by chunk in the order of the lists, kg/m⁴:
    /// computed once per substep, read by every solver iteration (12 bytes per pair
    /// instead of a square root and a kernel evaluation per pair and iteration).
    grads: Vec<Vec<Vec3>>,
}

impl Dfsph {
    /// The solver for a scene: SPH mass calibrated on the resting lattice, Akinci et al.
    /// 2012 boundary particles on the same lattice for the obstacles and, unless
    /// `solver.walls` is `mirror` (then mirror walls), for the walls.
    pub(crate) fn for_scene(scene: &Scene, fluid: &FluidParams, gravity: Vec3) -> Self {
        let kernel = CubicKernel::new(fluid.kernel_radius);
        let s = &scene.solver;
        let mass = fluid.mass / kernel.fill_sum(&fluid.lattice);
        let params = DfsphParams {
            kernel,
            visc: Kernels::new(fluid.kernel_radius),
            mass,
            min_factor: 0.01 * mass * mass * kernel.fill_grad_sq(&fluid.lattice),
            rest_density: fluid.rest_density,
            viscosity: fluid.viscosity,
            gravity,
            tolerance: s.tolerance,
            divergence_tolerance: s.divergence_tolerance,
            max_compression: s.max_compression.max(s.tolerance),
            max_iterations: s.max_iterations,
            completion: match s.free_surface {
                FreeSurface::Clamped => None,
                FreeSurface::Completed => Some(SurfaceCompletion::new(&kernel, &fluid.lattice)),
            },
        };
        let (min, max) = (
            Vec3::from_array(scene.domain.min),
            Vec3::from_array(scene.domain.max),
        );
        let open_top = scene.domain.open_top;
        let points = Akinci2012::new(min, max, open_top, &scene.obstacles, fluid.spacing, kernel);
        let mirror = MirrorWalls::new(min, max, open_top, kernel);
        let (walls, mirror) = match s.walls {
            WallModel::Akinci2012 => (points, mirror.off()),
            WallModel::Mirror => (points.without_walls(), mirror),
        };
        Self::new(params, BoundaryModel::Akinci2012(walls), mirror)
    }

    /// A solver for these constants and this solid geometry.
    fn new(params: DfsphParams, walls: BoundaryModel, mirror: MirrorWalls) -> Self {
        Self {
            params,
            walls,
            mirror,
            mirror_terms: Vec::new(),
            inv_d: Vec::new(),
            target: Vec::new(),
            wall_grad: Vec::new(),
            wall_rate: Vec::new(),
            kr: Vec::new(),
            warm_density: Vec::new(),
            warm_divergence: Vec::new(),
            v_tmp: Vec::new(),
            held: [Vec::new(), Vec::new()],
            grads: Vec::new(),
        }
    }

    /// The CFL limit λ s / max(v_max, [`DFSPH_REFERENCE_SPEED`]), seconds, for the largest
    /// speed `speed` (m/s), with s the particle spacing (as in Bender & Koschier and
    /// SPlisHSPlasH): `dfsph` has no speed of sound.
    pub(crate) fn cfl_limit(&self, fluid: &FluidParams, cfl: f32, speed: f32) -> f32 {
        cfl * fluid.spacing / speed.max(DFSPH_REFERENCE_SPEED)
    }

    /// Places moving obstacles where they are at time `t`, seconds (before a substep).
    pub(crate) fn set_time(&mut self, t: f64) {
        self.walls.set_time(t);
    }

    /// Reorders the warm-start pressures after the cell sort (`sorted[k] = old[perm[k]]`);
    /// particles emitted since the last substep start at zero. The arrays before the sort
    /// are kept untouched until the next sort, for [`Dfsph::unpermute`].
    pub(crate) fn permute(&mut self, perm: &[u32]) {
        let [held_density, held_divergence] = &mut self.held;
        for (arr, held) in [
            (&mut self.warm_density, held_density),
            (&mut self.warm_divergence, held_divergence),
        ] {
            held.clear();
            held.extend(
                perm.iter()
                    .map(|&k| arr.get(k as usize).copied().unwrap_or(0.0)),
            );
            std::mem::swap(arr, held);
        }
    }

    /// Puts back the warm-start pressures of before the last [`Dfsph::permute`], dropping
    /// what the stopped substep since then did to them. Once per permute.
    pub(crate) fn unpermute(&mut self) {
        let [held_density, held_divergence] = &mut self.held;
        std::mem::swap(&mut self.warm_density, held_density);
        std::mem::swap(&mut self.warm_divergence, held_divergence);
    }

    /// The warm-start pressures (density solve, divergence solve), sorted order: the only
    /// per-particle state a later substep reads before rewriting it.
    pub(crate) fn warm_start(&self) -> (&[f32], &[f32]) {
        (&self.warm_density, &self.warm_divergence)
    }

    /// Restores what [`Dfsph::warm_start`] gave (a checkpoint's).
    pub(crate) fn set_warm_start(&mut self, density: Vec<f32>, divergence: Vec<f32>) {
        self.warm_density = density;
        self.warm_divergence = divergence;
    }

    /// The density a particle placed at `x` would read, kg/m³: itself, the fluid particles
    /// at `near` (positions, metres; those beyond h add nothing) and the solid's share.
    pub(crate) fn density_at(&self, x: Vec3, near: impl IntoIterator<Item = Vec3>) -> f32 {
        let k = &self.params.kernel;
        let (refl, n) = self.mirror.reflections(x);
        let refl = &refl[..n];
        let fluid: f32 = near
            .into_iter()
            .map(|y| k.w((x - y).length()) + self.mirror.pair(x, y, refl).0)
            .sum();
        let own = self.mirror.own(x, refl).0;
        self.params.mass * (k.w(0.0) + own + fluid + self.walls.at(x).0)
    }

    /// Pressure of particle i in the last substep, Pa: p_i = ρ_i² Σ κ_i/ρ_i over both
    /// solves' iterations (the velocity update is the SPH pressure force with
    /// p_i/ρ_i² = κ_i/ρ_i). Read by probes only, between the kick and the next sort.
    pub(crate) fn pressure(&self, i: usize, density: &[f32]) -> f32 {
        let kr = self.warm_density.get(i).copied().unwrap_or(0.0)
            + self.warm_divergence.get(i).copied().unwrap_or(0.0);
        density[i] * density[i] * kr
    }

    /// Bytes of heap the solver holds.
    pub(crate) fn heap_bytes(&self) -> usize {
        4 * (self.inv_d.capacity()
            + self.wall_rate.capacity()
            + self.kr.capacity()
            + self.target.capacity()
            + self.warm_density.capacity()
            + self.warm_divergence.capacity()
            + self.held.iter().map(Vec::capacity).sum::<usize>())
            + 12 * (self.wall_grad.capacity() + self.v_tmp.capacity())
            + 12 * self.grads.iter().map(Vec::capacity).sum::<usize>()
            + self
                .mirror_terms
                .iter()
                .map(|c| 4 * c.offsets.capacity() + 16 * c.terms.capacity())
                .sum::<usize>()
    }

    /// The kick of one substep, on the neighbour lists of the density pass: rewrites the
    /// particles' density (kg/m³) and writes the divergence-free, density-corrected
    /// velocities to drift with into `kicked` (m/s), adding the solves' wall-clock seconds
    /// to `phases`. Once `stop` is seen the passes skip their remaining chunks and the
    /// solves their remaining iterations: the result is to be dropped.
    pub(crate) fn kick(
        &mut self,
        p: &mut Particles,
        lists: &NeighbourLists,
        dt: f32,
        kicked: &mut [Vec3],
        phases: &mut PhaseTimes,
        stop: &StopCheck,
    ) -> Kick {
        kicked.copy_from_slice(&p.velocity);
        let stats = self.substep(&p.position, kicked, &mut p.density, lists, dt, stop);
        let [factors, divergence, non_pressure, pressure] = stats.seconds;
        phases.factors += factors;
        phases.divergence += divergence;
        phases.non_pressure += non_pressure;
        phases.pressure += pressure;
        Kick {
            non_finite: stats.non_finite,
            quantity: "velocity",
            max_speed2: stats.max_speed2,
            max_accel2: stats.max_accel2,
            density_iterations: stats.density_iterations,
            divergence_iterations: stats.divergence_iterations,
            density_error: stats.density_error,
        }
    }

    /// One substep's solves: rewrites `density` (kg/m³) and turns `v` (m/s) into the
    /// divergence-free, density-corrected velocity to drift with.
    fn substep(
        &mut self,
        positions: &[Vec3],
        v: &mut [Vec3],
        density: &mut [f32],
        lists: &NeighbourLists,
        dt: f32,
        stop: &StopCheck,
    ) -> DfsphStats {
        let mut stats = DfsphStats::default();
        let mut clock = Instant::now();
        self.density_and_factors(positions, density, lists, stop);
        stats.seconds[0] = lap(&mut clock);
        if stop.seen() {
            return stats; // dropped by the caller
        }
        let div_tol = self.params.divergence_tolerance;
        (stats.divergence_iterations, _) = self.solve(
            Solve::Divergence,
            positions,
            v,
            density,
            lists,
            dt,
            div_tol,
            stop,
        );
        stats.seconds[1] = lap(&mut clock);
        stats.max_accel2 = self.non_pressure(positions, v, density, lists, dt, stop);
        stats.seconds[2] = lap(&mut clock);
        let tol = self.params.tolerance;
        (stats.density_iterations, stats.density_error) =
            self.solve(Solve::Density, positions, v, density, lists, dt, tol, stop);
        stats.seconds[3] = lap(&mut clock);
        if stop.seen() {
            return stats;
        }
        for (i, vi) in v.iter().enumerate() {
            let s2 = vi.length_squared();
            if !s2.is_finite() {
                stats.non_finite.get_or_insert(i);
            }
            stats.max_speed2 = stats.max_speed2.max(s2);
        }
        stats
    }

    fn density_and_factors(
        &mut self,
        x: &[Vec3],
        density: &mut [f32],
        lists: &NeighbourLists,
        stop: &StopCheck,
    ) {
        let n = x.len();
        self.inv_d.resize(n, 0.0);
        self.target.resize(
            if self.params.completion.is_some() {
                n
            } else {
                0
            },
            0.0,
        );
        self.wall_grad.resize(n, Vec3::ZERO);
        self.wall_rate
            .resize(if self.walls.has_moving() { n } else { 0 }, 0.0);
        self.grads.resize_with(lists.chunks.len(), Vec::new);
        self.mirror_terms
            .resize_with(lists.chunks.len(), MirrorChunk::default);
        let p = &self.params;
        let walls = &self.walls;
        let mirror = &self.mirror;
        // With nothing moving the rates stay empty, and so do the bounds of a clamped
        // surface.
        let rate_chunks = optional_chunks(&mut self.wall_rate, n);
        let target_chunks = optional_chunks(&mut self.target, n);
        density
            .par_chunks_mut(CHUNK)
            .zip(self.inv_d.par_chunks_mut(CHUNK))
            .zip(self.wall_grad.par_chunks_mut(CHUNK))
            .zip(rate_chunks.into_par_iter())
            .zip(target_chunks.into_par_iter())
            .zip(self.grads.par_iter_mut())
            .zip(self.mirror_terms.par_iter_mut())
            .zip(lists.chunks.par_iter())
            .enumerate()
            .for_each(
                |(c, (((((((rho, inv_d), wg), rates), targets), grads), images), list))| {
                    if stop.at_chunk(c) {
                        return;
                    }
                    grads.clear();
                    grads.reserve_exact(list.indices.len());
                    images.offsets.clear();
                    images.terms.clear();
                    images.offsets.push(0);
                    for k in 0..rho.len() {
                        let i = c * CHUNK + k;
                        let xi = x[i];
                        let (refl, n_refl) = mirror.reflections(xi);
                        let refl = &refl[..n_refl];
                        let (mut w_sum, mut g_sum, mut g2) = (p.kernel.w(0.0), Vec3::ZERO, 0.0f32);
                        for &j in list.of(k) {
                            let d = xi - x[j as usize];
                            let r = d.length();
                            w_sum += p.kernel.w(r);
                            let mut g = p.kernel.grad(d, r) * p.mass;
                            // ∂ρ_j/∂x_i and −∂ρ_i/∂x_j differ by the images' correction.
                            let mut g_j = g;
                            if !refl.is_empty() {
                                let (iw, ig, ic) = mirror.pair(xi, x[j as usize], refl);
                                w_sum += iw;
                                g += ig * p.mass;
                                g_j = g + ic * p.mass;
                                if ic != Vec3::ZERO {
                                    images.terms.push((j, ic * p.mass));
                                }
                            }
                            grads.push(g);
                            g_sum += g;
                            g2 += g_j.length_squared();
                        }
                        images.offsets.push(images.terms.len() as u32);
                        let (w_own, g_own) = mirror.own(xi, refl);
                        let (w_wall, grad_wall, rate) = walls.at(xi);
                        if let (Some(t), Some(completion)) = (targets.get_mut(k), &p.completion) {
                            // The colour gradient Σ (m/ρ0) ∇W of the still field: an own
                            // image counts as a still point there (half of g_own, which
                            // is the gradient of one that moves with the particle).
                            let colour = g_sum + (grad_wall + 0.5 * g_own) * p.mass;
                            let g_h = colour.length() * p.kernel.h / p.rest_density;
                            *t = p.rest_density * completion.completeness(g_h);
                        }
                        let (w_wall, grad_wall) = (w_wall + w_own, grad_wall + g_own);
                        let gw = grad_wall * p.mass;
                        rho[k] = p.mass * (w_sum + w_wall);
                        wg[k] = gw;
                        if let Some(r) = rates.get_mut(k) {
                            *r = rate * p.mass;
                        }
                        let d = (g_sum + gw).length_squared() + g2;
                        inv_d[k] = if d > p.min_factor { 1.0 / d } else { 0.0 };
                    }
                },
            );
    }

    /// v ← v + dt (g + μ/ρ_i Σ m (v_j − v_i)/ρ_j ∇²W); returns the largest |a|².
    fn non_pressure(
        &mut self,
        x: &[Vec3],
        v: &mut [Vec3],
        density: &[f32],
        lists: &NeighbourLists,
        dt: f32,
        stop: &StopCheck,
    ) -> f32 {
        let p = &self.params;
        self.v_tmp.resize(x.len(), Vec3::ZERO);
        let visc = p.viscosity * p.mass * p.visc.visc_lap_coef;
        let vs: &[Vec3] = v;
        let a2 = self
            .v_tmp
            .par_chunks_mut(CHUNK)
            .zip(lists.chunks.par_iter())
            .enumerate()
            .map(|(c, (out, list))| {
                let mut a2max = 0.0f32;
                if stop.at_chunk(c) {
                    return a2max;
                }
                for (k, o) in out.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let (xi, vi) = (x[i], vs[i]);
                    let mut f = Vec3::ZERO;
                    if visc > 0.0 {
                        for &j in list.of(k) {
                            let j = j as usize;
                            let r = (xi - x[j]).length();
                            f += (vs[j] - vi) * ((p.visc.h - r) / density[j]);
                        }
                    }
                    let a = f * (visc / density[i]) + p.gravity;
                    a2max = a2max.max(a.length_squared());
                    *o = vi + a * dt;
                }
                a2max
            })
            .collect::<Vec<_>>()
            .into_iter()
            .fold(0.0, f32::max);
        v.copy_from_slice(&self.v_tmp);
        a2
    }
}

/// `v` in chunks of [`CHUNK`], or, where the optional per-particle array `v` is empty,
/// one empty chunk per density chunk of `n` particles.
fn optional_chunks(v: &mut [f32], n: usize) -> Vec<&mut [f32]> {
    if v.is_empty() {
        (0..n.div_ceil(CHUNK))
            .map(|_| <&mut [f32]>::default())
            .collect()
    } else {
        v.chunks_mut(CHUNK).collect()
    }
}
