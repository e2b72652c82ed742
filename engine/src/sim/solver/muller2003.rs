//! The paper's solver: Müller, Charypar & Gross 2003 with the state equation p = k (ρ − ρ0).
//!
//! Forces per particle i, with m the particle mass and r = |x_i − x_j|:
//! - pressure: f = −Σ m (p_i + p_j) / (2 ρ_j) ∇W_spiky (symmetric, so momentum is conserved);
//! - viscosity: f = μ Σ m (v_j − v_i) / ρ_j ∇²W_visc;
//! - surface tension, only when the scene asks: Müller's colour-field force
//!   f = −σ ∇²c n/|n| where |n| exceeds a threshold;
//! - gravity, added to a = f / ρ_i.
//!
//! The pass writes the kicked velocity v + a dt into a separate buffer (neighbours still
//! read the old velocities) and reports the largest acceleration for the next step's limit.

use super::Kick;
use crate::scene::FluidParams;
use crate::sim::kernels::Kernels;
use crate::sim::neighbours::{CHUNK, NeighbourLists};
use crate::sim::particles::Particles;
use crate::sim::phases::PhaseTimes;
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

/// The solver: its constants only, as the force pass keeps nothing between substeps.
#[derive(Clone, Debug)]
pub(crate) struct Muller2003 {
    params: ForceParams,
}

impl Muller2003 {
    /// The solver for resolved fluid parameters and gravity (m/s²).
    pub(crate) fn new(fluid: &FluidParams, gravity: Vec3) -> Self {
        let params = ForceParams {
            kernels: Kernels::new(fluid.kernel_radius),
            mass: fluid.mass,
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
        };
        Self { params }
    }

    /// The CFL limit λ h / (v_max + c), seconds, for the largest speed `speed` (m/s), with
    /// c = √k the speed of sound of the state equation.
    pub(crate) fn cfl_limit(&self, fluid: &FluidParams, cfl: f32, speed: f32) -> f32 {
        cfl * fluid.kernel_radius / (speed + fluid.stiffness.sqrt())
    }

    /// The kick of one substep, on the density and neighbour lists of the density pass:
    /// writes v + a dt into `kicked` (m/s) and adds the force pass's wall-clock seconds to
    /// `phases.pressure`.
    pub(crate) fn kick(
        &self,
        p: &Particles,
        lists: &NeighbourLists,
        dt: f32,
        kicked: &mut [Vec3],
        phases: &mut PhaseTimes,
    ) -> Kick {
        let clock = Instant::now();
        let stats = force_pass(
            &self.params,
            &p.position,
            &p.velocity,
            &p.density,
            lists,
            dt,
            kicked,
        );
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

/// Computes every particle's acceleration and writes `v + a dt` into `v_out` (m/s).
fn force_pass(
    params: &ForceParams,
    positions: &[Vec3],
    velocities: &[Vec3],
    density: &[f32],
    lists: &NeighbourLists,
    dt: f32,
    v_out: &mut [Vec3],
) -> ForceStats {
    // Monomorphised so a scene without surface tension runs no code for it.
    match params.surface_tension {
        Some(sigma) => run::<true>(
            params, sigma, positions, velocities, density, lists, dt, v_out,
        ),
        None => run::<false>(
            params, 0.0, positions, velocities, density, lists, dt, v_out,
        ),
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
}

impl Consts {
    #[inline(always)]
    fn pressure(&self, rho: f32) -> f32 {
        (self.stiffness * (rho - self.rest_density)).max(self.floor)
    }
}

/// The neighbour sums of one particle: Σ (p_i + p_j)/ρ_j (h − r)² d/r (pressure),
/// Σ (v_j − v_i)(h − r)/ρ_j (viscosity), and for surface tension the colour-field
/// gradient and Laplacian. Constant factors are applied by the caller.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn neighbour_sums<const TENSION: bool>(
    c: &Consts,
    xi: Vec3,
    vi: Vec3,
    p_i: f32,
    neighbours: &[u32],
    positions: &[Vec3],
    velocities: &[Vec3],
    density: &[f32],
) -> (Vec3, Vec3, Vec3, f32) {
    let k = &c.kernels;
    let (mut fp, mut fv) = (Vec3::ZERO, Vec3::ZERO);
    let (mut normal, mut lap) = (Vec3::ZERO, 0.0f32);
    for &j in neighbours {
        let j = j as usize;
        let d = xi - positions[j];
        let r2 = d.length_squared();
        let r = r2.sqrt();
        let rho_j = density[j];
        let inv_rho_j = 1.0 / rho_j;
        let q = k.h - r;
        // Coincident particles have no pressure direction; viscosity still acts.
        if r > 0.0 {
            let p_j = c.pressure(rho_j);
            fp += d * ((p_i + p_j) * inv_rho_j * q * q / r);
        }
        fv += (velocities[j] - vi) * (q * inv_rho_j);
        if TENSION {
            normal += k.poly6_grad(d, r2) * (c.mass * inv_rho_j);
            lap += k.poly6_laplacian(r2) * (c.mass * inv_rho_j);
        }
    }
    (fp, fv, normal, lap)
}

#[allow(clippy::too_many_arguments)]
fn run<const TENSION: bool>(
    params: &ForceParams,
    sigma: f32,
    positions: &[Vec3],
    velocities: &[Vec3],
    density: &[f32],
    lists: &NeighbourLists,
    dt: f32,
    v_out: &mut [Vec3],
) -> ForceStats {
    let k = &params.kernels;
    let consts = Consts {
        kernels: *k,
        mass: params.mass,
        rest_density: params.rest_density,
        stiffness: params.stiffness,
        floor: params.pressure_floor,
    };
    let m = params.mass;
    let pressure_scale = m * k.spiky_grad_coef * 0.5;
    let visc_scale = m * params.viscosity * k.visc_lap_coef;
    // Kelager's threshold |n| > 7.065 m⁻¹ at h = 0.0457 m, scaled with 1/h.
    let tension_threshold = 7.065 * 0.0457 / k.h;
    v_out
        .par_chunks_mut(CHUNK)
        .zip(lists.chunks.par_iter())
        .enumerate()
        .map(|(c, (out, list))| {
            let mut stats = ForceStats::default();
            for (kk, vo) in out.iter_mut().enumerate() {
                let i = c * CHUNK + kk;
                let (xi, vi, rho_i) = (positions[i], velocities[i], density[i]);
                let p_i = consts.pressure(rho_i);
                let (fp, fv, normal, mut lap) = neighbour_sums::<TENSION>(
                    &consts,
                    xi,
                    vi,
                    p_i,
                    list.of(kk),
                    positions,
                    velocities,
                    density,
                );
                let mut force = fp * pressure_scale + fv * visc_scale;
                if TENSION {
                    lap += k.poly6_laplacian(0.0) * (m / rho_i);
                    let len = normal.length();
                    if len > tension_threshold {
                        force -= normal * (sigma * lap / len);
                    }
                }
                let a = force / rho_i + params.gravity;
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
