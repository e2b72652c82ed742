//! The paper's solver: Müller, Charypar & Gross 2003 with the state equation p = k (ρ − ρ0).
//!
//! Forces per particle i, with m the particle mass and r = |x_i − x_j|:
//! - pressure: f = −Σ m (p_i + p_j) / (2 ρ_j) ∇W_spiky (symmetric, so momentum is conserved);
//! - viscosity: f = μ Σ m (v_j − v_i) / ρ_j ∇²W_visc;
//! - surface tension, only when the scene asks: Müller's colour-field force
//!   f = −σ ∇²c n/|n| where |n| exceeds a threshold;
//! - gravity, added to a = f / ρ_i.
//!
//! Two stabilising terms of the weakly compressible literature, each off at 0 (the paper's
//! solver, bit for bit):
//! - Monaghan's artificial viscosity (Monaghan 1992): a_i += Σ m Π_ij ∇W_spiky with
//!   Π_ij = −α c h_s μ_ij / ρ̄_ij, μ_ij = v_ij·x_ij / (r² + 0.01 h_s²), on approaching
//!   pairs only (v_ij·x_ij < 0), c = √k and h_s = h/2 the smoothing length of kernels whose
//!   support is 2 h_s, so α means what it means in the literature;
//! - δ-SPH density diffusion (Molteni & Colagrossi 2009, Antuono et al. 2010) with the
//!   hydrostatic correction of Fourtakas et al. 2019. The density here is a summation, not
//!   integrated, so a diffusion *rate* would be forgotten by the next substep and vanish as
//!   dt → 0. The operator is applied instead as a filter of the density the state equation
//!   reads, over the fixed diffusion time h_s / c:
//!   ρ̃_i = ρ_i + δ h_s² Σ_j 2 (ρ_j − ρ_i − ρ0 g·x_ji / c²) F_ij m / ρ_j with
//!   F_ij = −x_ij·∇W_poly6 / r² ≥ 0. The subtracted hydrostatic part keeps a resting
//!   column's pressure profile; the forces' 1/ρ and the reported health keep ρ.
//!
//! The pass writes the kicked velocity v + a dt into a separate buffer (neighbours still
//! read the old velocities) and reports the largest acceleration for the next step's limit.
//!
//! The SPH sums use the particle mass over the resting lattice's poly6 sum, so a resting
//! lattice reads exactly ρ0 (as `dfsph` does): with ρ0 s³ a lattice reads 0.96–1.01 ρ0
//! depending on h/s, and a weightless ball under a stiff k would burst or collapse by that
//! much. Walls and obstacles are boundary particles ([`MullerWalls`]): their share of the
//! density is added before the forces and their push after.

use super::Kick;
use super::muller2003_simd::{self, Record, SumConsts, SumFields};
use crate::scene::{FluidParams, Scene};
use crate::sim::boundary::MullerWalls;
use crate::sim::kernels::Kernels;
use crate::sim::neighbours::{CHUNK, ChunkNeighbours, NeighbourLists};
use crate::sim::particles::Particles;
use crate::sim::phases::PhaseTimes;
use crate::sim::simd::Simd;
use crate::sim::stop::StopCheck;
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

/// The solver: its constants and the filtered density buffer (rewritten every substep, so
/// nothing is kept between substeps).
#[derive(Clone, Debug)]
pub(crate) struct Muller2003 {
    params: ForceParams,
    /// The density the state equation reads when δ > 0, kg/m³; empty otherwise.
    filtered: Vec<f32>,
    /// The fields the AVX2 force sums read, one 32-byte record per particle (rewritten
    /// every substep; empty on other levels).
    records: Vec<Record>,
    /// The walls' and obstacles' boundary particles.
    walls: MullerWalls,
}

impl Muller2003 {
    /// The solver for a scene's walls and obstacles, its resolved fluid parameters and
    /// gravity (m/s²).
    pub(crate) fn new(scene: &Scene, fluid: &FluidParams, gravity: Vec3) -> Self {
        let kernels = Kernels::new(fluid.kernel_radius);
        let params = ForceParams {
            kernels,
            mass: fluid.mass / kernels.poly6_fill_sum(&fluid.lattice),
            rest_density: fluid.rest_density,
            stiffness: fluid.stiffness,
            viscosity: fluid.viscosity,
            gravity,
            surface_tension: fluid.surface_tension,
            pressure_floor: if fluid.clamp_pressure {
                0.0
            } else {
                f32::NEG_INFINITY
            },
            artificial_viscosity: fluid.artificial_viscosity,
            density_diffusion: fluid.density_diffusion,
            simd: Simd::detect(),
        };
        Self {
            params,
            filtered: Vec::new(),
            records: Vec::new(),
            walls: MullerWalls::new(scene, fluid.spacing, kernels),
        }
    }

    /// The mass in the SPH sums, kg (see the module doc): the density pass's.
    pub(crate) fn sph_mass(&self) -> f32 {
        self.params.mass
    }

    /// Places moving obstacles where they are at time `t`, seconds (before a substep).
    pub(crate) fn set_time(&mut self, t: f64) {
        self.walls.set_time(t);
    }

    /// Pressure of particle i in the last kick, Pa: the state equation on the density it
    /// read (`density`, or the filtered one when δ > 0). Read by probes only.
    pub(crate) fn pressure(&self, i: usize, density: &[f32]) -> f32 {
        let p = &self.params;
        let rho = self.filtered.get(i).copied().unwrap_or(density[i]);
        (p.stiffness * (rho - p.rest_density)).max(p.pressure_floor)
    }

    /// Bytes of heap the filtered density, the AVX2 records and the walls hold.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.filtered.capacity() * 4
            + self.records.capacity() * std::mem::size_of::<Record>()
            + self.walls.heap_bytes()
    }

    /// The CFL limit λ h / (v_max + c), seconds, for the largest speed `speed` (m/s), with
    /// c = √k the speed of sound of the state equation.
    pub(crate) fn cfl_limit(&self, fluid: &FluidParams, cfl: f32, speed: f32) -> f32 {
        cfl * fluid.kernel_radius / (speed + fluid.stiffness.sqrt())
    }

    /// The kick of one substep, on the density and neighbour lists of the density pass:
    /// adds the solid's share to the density, writes v + a dt into `kicked` (m/s) and adds
    /// the force pass's wall-clock seconds to `phases.pressure`. Once `stop` is seen the
    /// passes skip their remaining chunks and the result is to be dropped.
    pub(crate) fn kick(
        &mut self,
        p: &mut Particles,
        lists: &NeighbourLists,
        dt: f32,
        kicked: &mut [Vec3],
        phases: &mut PhaseTimes,
        stop: &StopCheck,
    ) -> Kick {
        let clock = Instant::now();
        let (mass, rho0) = (self.params.mass, self.params.rest_density);
        self.walls
            .add_density(&p.position, &mut p.density, mass, rho0);
        if stop.seen() {
            return Kick::default();
        }
        let eos_density = if self.params.density_diffusion > 0.0 {
            self.filtered.resize(p.len(), 0.0);
            diffuse_density(
                &self.params,
                &p.position,
                &p.density,
                lists,
                &mut self.filtered,
                stop,
            );
            &self.filtered[..]
        } else {
            &p.density[..]
        };
        let mut stats = force_pass(
            &self.params,
            &p.position,
            &p.velocity,
            &p.density,
            eos_density,
            lists,
            dt,
            kicked,
            &mut self.records,
            stop,
        );
        if stop.seen() {
            // The walls' pass would be wasted: the substep is dropped.
            return Kick::default();
        }
        let (v2, a2) = self.walls.push(
            &p.density,
            |i| self.params.pressure(eos_density[i]),
            mass / rho0,
            self.params.viscosity,
            dt,
            kicked,
        );
        stats.max_speed2 = stats.max_speed2.max(v2);
        stats.max_accel2 = stats.max_accel2.max(a2);
        phases.pressure += clock.elapsed().as_secs_f64();
        Kick {
            non_finite: stats.non_finite,
            quantity: "acceleration",
            max_speed2: stats.max_speed2,
            max_accel2: stats.max_accel2,
            ..Kick::default()
        }
    }
}

/// Constants of the force pass.
#[derive(Clone, Copy, Debug)]
struct ForceParams {
    /// Kernels for the support radius.
    kernels: Kernels,
    /// Particle mass, kg.
    mass: f32,
    /// Rest density ρ0, kg/m³.
    rest_density: f32,
    /// Stiffness k, m²/s².
    stiffness: f32,
    /// Dynamic viscosity μ, Pa·s.
    viscosity: f32,
    /// Gravity, m/s².
    gravity: Vec3,
    /// Surface tension σ, N/m.
    surface_tension: Option<f32>,
    /// Lowest pressure, Pa: 0 when clamped, −∞ for the paper's state equation.
    pressure_floor: f32,
    /// Monaghan's α, dimensionless (0: off).
    artificial_viscosity: f32,
    /// δ of the density filter, dimensionless (0: off).
    density_diffusion: f32,
    /// The vector level of the paper's sums ([`muller2003_simd`]: 16 or 8 particles at a
    /// time; [`Simd::Scalar`]: [`neighbour_sums`]).
    simd: Simd,
}

impl ForceParams {
    /// The state equation, Pa, at density `rho` (kg/m³).
    fn pressure(&self, rho: f32) -> f32 {
        (self.stiffness * (rho - self.rest_density)).max(self.pressure_floor)
    }
}

/// Writes the δ-SPH filtered density ρ̃ (see the module doc) into `out`, kg/m³.
fn diffuse_density(
    params: &ForceParams,
    positions: &[Vec3],
    density: &[f32],
    lists: &NeighbourLists,
    out: &mut [f32],
    stop: &StopCheck,
) {
    let k = &params.kernels;
    let hs = 0.5 * k.h;
    let scale = params.density_diffusion * hs * hs * 2.0 * params.mass * k.poly6_grad_coef;
    // ρ0 g / c²: the hydrostatic density gradient, kg/m⁴, subtracted so that a resting
    // column is not diffused towards uniform density.
    let hydro = params.gravity * (params.rest_density / params.stiffness);
    out.par_chunks_mut(CHUNK)
        .zip(lists.chunks.par_iter())
        .enumerate()
        .for_each(|(c, (out, list))| {
            if stop.at_chunk(c) {
                return;
            }
            for (kk, o) in out.iter_mut().enumerate() {
                let i = c * CHUNK + kk;
                let (xi, rho_i) = (positions[i], density[i]);
                let mut sum = 0.0f32;
                for &j in list.of(kk) {
                    let j = j as usize;
                    let d = xi - positions[j];
                    let w = k.h2 - d.length_squared();
                    if w > 0.0 {
                        sum += (density[j] - rho_i + hydro.dot(d)) * w * w / density[j];
                    }
                }
                *o = rho_i + scale * sum;
            }
        });
}

/// What the force pass saw.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct ForceStats {
    /// Largest |a|², m²/s⁴.
    max_accel2: f32,
    /// Largest |v + a dt|², m²/s², before any collision.
    max_speed2: f32,
    /// A particle whose acceleration or new velocity was not finite, if any.
    non_finite: Option<usize>,
}

impl ForceStats {
    fn merge(a: Self, b: Self) -> Self {
        Self {
            max_accel2: a.max_accel2.max(b.max_accel2),
            max_speed2: a.max_speed2.max(b.max_speed2),
            non_finite: match (a.non_finite, b.non_finite) {
                (Some(x), Some(y)) => Some(x.min(y)),
                (x, y) => x.or(y),
            },
        }
    }
}

/// Computes every particle's acceleration and writes `v + a dt` into `v_out` (m/s);
/// `records` is the AVX2 sums' buffer.
#[allow(clippy::too_many_arguments)]
fn force_pass(
    params: &ForceParams,
    positions: &[Vec3],
    velocities: &[Vec3],
    density: &[f32],
    eos_density: &[f32],
    lists: &NeighbourLists,
    dt: f32,
    v_out: &mut [Vec3],
    records: &mut Vec<Record>,
    stop: &StopCheck,
) -> ForceStats {
    let f = Fields {
        positions,
        velocities,
        density,
        eos_density,
    };
    // Monomorphised so a scene without surface tension or artificial viscosity runs no
    // code for it (and the paper's solver keeps its exact arithmetic).
    let av = params.artificial_viscosity > 0.0;
    if params.simd == Simd::Avx2 && params.surface_tension.is_none() && !av {
        muller2003_simd::pack(&f.sum_fields(), records);
    } else {
        records.clear();
    }
    let records = &records[..];
    match (params.surface_tension, av) {
        (Some(s), true) => run::<true, true>(params, s, &f, records, lists, dt, v_out, stop),
        (Some(s), false) => run::<true, false>(params, s, &f, records, lists, dt, v_out, stop),
        (None, true) => run::<false, true>(params, 0.0, &f, records, lists, dt, v_out, stop),
        (None, false) => run::<false, false>(params, 0.0, &f, records, lists, dt, v_out, stop),
    }
}

/// The per-particle arrays the force pass reads.
#[derive(Clone, Copy)]
struct Fields<'a> {
    /// Positions, metres.
    positions: &'a [Vec3],
    /// Velocities, m/s.
    velocities: &'a [Vec3],
    /// Summation density, kg/m³.
    density: &'a [f32],
    /// Density the state equation reads (filtered when δ > 0), kg/m³.
    eos_density: &'a [f32],
}

impl Fields<'_> {
    /// The same arrays as the vector sums take them.
    fn sum_fields(&self) -> SumFields<'_> {
        SumFields {
            positions: self.positions,
            velocities: self.velocities,
            density: self.density,
            eos_density: self.eos_density,
        }
    }
}

/// Scalars of the force pass, copied into one place so the hot loop keeps them in
/// registers.
#[derive(Clone, Copy)]
struct Consts {
    kernels: Kernels,
    mass: f32,
    rest_density: f32,
    stiffness: f32,
    floor: f32,
    /// α c h_s, m²/s: Π_ij = −(α c h_s) μ_ij / ρ̄_ij.
    av_scale: f32,
    /// (0.1 h_s)², m²: keeps μ_ij finite for near-coincident pairs.
    av_eta2: f32,
}

impl Consts {
    #[inline(always)]
    fn pressure(&self, rho: f32) -> f32 {
        (self.stiffness * (rho - self.rest_density)).max(self.floor)
    }
}

/// The neighbour sums of one particle.
struct Sums {
    /// Σ (p_i + p_j)/ρ_j (h − r)² d/r (pressure), Pa·m³/kg.
    fp: Vec3,
    /// Σ (v_j − v_i)(h − r)/ρ_j (viscosity).
    fv: Vec3,
    /// Colour-field gradient (surface tension), 1/m.
    normal: Vec3,
    /// Colour-field Laplacian (surface tension), 1/m².
    lap: f32,
    /// Σ Π_ij (h − r)² d/r over approaching pairs (artificial viscosity).
    fa: Vec3,
}

/// The neighbour sums of one particle (see [`Sums`]); constant factors are applied by the
/// caller.
#[inline(always)]
fn neighbour_sums<const TENSION: bool, const AV: bool>(
    c: &Consts,
    i: usize,
    p_i: f32,
    neighbours: &[u32],
    f: &Fields,
) -> Sums {
    let k = &c.kernels;
    let (xi, vi, rho_i) = (f.positions[i], f.velocities[i], f.density[i]);
    let (mut fp, mut fv, mut fa) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
    let (mut normal, mut lap) = (Vec3::ZERO, 0.0f32);
    for &j in neighbours {
        let j = j as usize;
        let d = xi - f.positions[j];
        let r2 = d.length_squared();
        let r = r2.sqrt();
        let rho_j = f.density[j];
        let inv_rho_j = 1.0 / rho_j;
        let q = k.h - r;
        // Coincident particles have no pressure direction; viscosity still acts.
        if r > 0.0 {
            let p_j = c.pressure(f.eos_density[j]);
            fp += d * ((p_i + p_j) * inv_rho_j * q * q / r);
        }
        let vj = f.velocities[j];
        fv += (vj - vi) * (q * inv_rho_j);
        if AV {
            let vd = (vi - vj).dot(d);
            if vd < 0.0 && r > 0.0 {
                let mu = vd / (r2 + c.av_eta2);
                let pi = -c.av_scale * mu * 2.0 / (rho_i + rho_j);
                fa += d * (pi * q * q / r);
            }
        }
        if TENSION {
            normal += k.poly6_grad(d, r2) * (c.mass * inv_rho_j);
            lap += k.poly6_laplacian(r2) * (c.mass * inv_rho_j);
        }
    }
    Sums {
        fp,
        fv,
        normal,
        lap,
        fa,
    }
}

impl Sums {
    /// Sums with only the pressure and viscosity terms.
    fn pressure_viscosity((fp, fv): (Vec3, Vec3)) -> Self {
        Self {
            fp,
            fv,
            normal: Vec3::ZERO,
            lap: 0.0,
            fa: Vec3::ZERO,
        }
    }
}

/// The chunk's (pressure, viscosity) sums from [`muller2003_simd`], for the paper's
/// solver where the CPU runs it; `None` where [`neighbour_sums`] does the work.
fn simd_sums<const TENSION: bool, const AV: bool>(
    params: &ForceParams,
    f: &Fields,
    records: &[Record],
    first: usize,
    list: &ChunkNeighbours,
) -> Option<Vec<(Vec3, Vec3)>> {
    if TENSION || AV || params.simd == Simd::Scalar {
        return None;
    }
    let consts = SumConsts {
        h: params.kernels.h,
        stiffness: params.stiffness,
        rest_density: params.rest_density,
        floor: params.pressure_floor,
    };
    let mut out = vec![(Vec3::ZERO, Vec3::ZERO); list.offsets.len() - 1];
    let fields = f.sum_fields();
    muller2003_simd::chunk_sums(
        params.simd,
        &consts,
        &fields,
        records,
        first,
        list,
        &mut out,
    );
    Some(out)
}

#[allow(clippy::too_many_arguments)]
fn run<const TENSION: bool, const AV: bool>(
    params: &ForceParams,
    sigma: f32,
    f: &Fields,
    records: &[Record],
    lists: &NeighbourLists,
    dt: f32,
    v_out: &mut [Vec3],
    stop: &StopCheck,
) -> ForceStats {
    let k = &params.kernels;
    let hs = 0.5 * k.h;
    let consts = Consts {
        kernels: *k,
        mass: params.mass,
        rest_density: params.rest_density,
        stiffness: params.stiffness,
        floor: params.pressure_floor,
        av_scale: params.artificial_viscosity * params.stiffness.sqrt() * hs,
        av_eta2: 0.01 * hs * hs,
    };
    let m = params.mass;
    let pressure_scale = m * k.spiky_grad_coef * 0.5;
    let visc_scale = m * params.viscosity * k.visc_lap_coef;
    // a = −Σ m Π ∇W with ∇W_spiky = −(45/(π h⁶)) (h − r)² d/r.
    let av_accel_scale = m * k.spiky_grad_coef;
    // Kelager's threshold |n| > 7.065 m⁻¹ at h = 0.0457 m, scaled with 1/h.
    let tension_threshold = 7.065 * 0.0457 / k.h;
    v_out
        .par_chunks_mut(CHUNK)
        .zip(lists.chunks.par_iter())
        .enumerate()
        .map(|(c, (out, list))| {
            let mut stats = ForceStats::default();
            if stop.at_chunk(c) {
                return stats;
            }
            let simd_sums = simd_sums::<TENSION, AV>(params, f, records, c * CHUNK, list);
            for (kk, vo) in out.iter_mut().enumerate() {
                let i = c * CHUNK + kk;
                let (vi, rho_i) = (f.velocities[i], f.density[i]);
                let p_i = consts.pressure(f.eos_density[i]);
                let Sums {
                    fp,
                    fv,
                    normal,
                    mut lap,
                    fa,
                } = match &simd_sums {
                    Some(s) => Sums::pressure_viscosity(s[kk]),
                    None => neighbour_sums::<TENSION, AV>(&consts, i, p_i, list.of(kk), f),
                };
                let mut force = fp * pressure_scale + fv * visc_scale;
                if TENSION {
                    lap += k.poly6_laplacian(0.0) * (m / rho_i);
                    let len = normal.length();
                    if len > tension_threshold {
                        force -= normal * (sigma * lap / len);
                    }
                }
                let mut a = force / rho_i + params.gravity;
                if AV {
                    a += fa * av_accel_scale;
                }
                let v_new = vi + a * dt;
                let a2 = a.length_squared();
                if !(a2.is_finite() && v_new.is_finite()) && stats.non_finite.is_none() {
                    stats.non_finite = Some(i);
                }
                stats.max_accel2 = stats.max_accel2.max(a2);
                stats.max_speed2 = stats.max_speed2.max(v_new.length_squared());
                *vo = v_new;
            }
            stats
        })
        .reduce(ForceStats::default, ForceStats::merge)
}

#[cfg(test)]
#[path = "muller2003_simd_tests.rs"]
mod simd_tests;
