//! Akinci et al. 2012 boundary particles for `muller2003`: the walls and obstacles add
//! their share to the summed density (poly6) and push back with the pressure of the
//! particle they act on (spiky gradient), so water rests on a wall as on more water
//! instead of being clamped onto its plane.
//!
//! The boundary points continue the fluid's lattice (see `akinci2012`), each standing for
//! the volume V_b = m/ρ0 of one lattice cell, and mirror the particle they act on: the
//! solid there is fluid of the particle's own density ρ_i and pressure p_i. Akinci's mass
//! Ψ_b = ρ0 V_b is that mirror when ρ_i ≈ ρ0; under the paper's soft k = 3 the floor of a
//! 10 cm tank is 50 % compressed, a wall of mass ρ0 V_b then reads like half-empty fluid and
//! the compressed water sank onto the floor plane. So:
//! - density: ρ_i = ρ_f,i + ρ_i V_b Σ_b W_ib, i.e. ρ_i = ρ_f,i / (1 − V_b Σ_b W_ib) with
//!   ρ_f,i the fluid's sum; on a resting lattice this is exactly the bulk's ρ0;
//! - push: the paper's pressure force with p_b = p_i over V_b,
//!   a_i = −Σ_b V_b (p_i + p_b)/2 ∇W_ib / ρ_i = −p_i V_b/ρ_i Σ_b ∇W_ib. With it the fluid's
//!   and the wall's terms together are the bulk's pressure gradient (half of ∇p in the
//!   paper's form, see docs/validation.md), so the wall neither piles nor thins the fluid.
//!
//! - friction: the paper's viscosity against still boundary points (v_b = 0),
//!   a_i = −μ V_b/ρ_i Σ_b ∇²W_ib v_i, applied implicitly (v ← v / (1 + dt μ V_b/ρ_i
//!   Σ_b ∇²W_ib)) so no step can reverse a velocity. Without it a wall held the water off
//!   its plane but no longer took the energy the clamp's inelastic stops used to, and a
//!   resting tank kept shimmering. Moving obstacles are free-slip.

use super::akinci2012::{Akinci2012, BoundaryKernel};
use crate::scene::Scene;
use crate::sim::kernels::Kernels;
use crate::sim::neighbours::CHUNK;
use glam::Vec3;
use rayon::prelude::*;

/// Least share of a particle's support the fluid may fill in the density's mirror,
/// dimensionless: a particle pressed into a corner (where the solid's share nears 7/8)
/// reads at most this many times its fluid sum rather than an unbounded density.
const MIN_FLUID_SHARE: f32 = 0.1;

/// poly6 for W and the spiky gradient for ∇W: `muller2003`'s density and pressure
/// kernels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Poly6Spiky(pub(crate) Kernels);

impl BoundaryKernel for Poly6Spiky {
    #[inline]
    fn h(&self) -> f32 {
        self.0.h
    }
    #[inline]
    fn w(&self, r: f32) -> f32 {
        let w = self.0.h2 - r * r;
        if w > 0.0 {
            self.0.poly6_coef * w * w * w
        } else {
            0.0
        }
    }
    #[inline]
    fn grad(&self, d: Vec3, r: f32) -> Vec3 {
        self.0.spiky_grad(d, r)
    }
}

/// Müller's viscosity Laplacian 45/(π h⁶)(h − r) as the boundary's W, for the wall
/// friction (no gradient).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ViscosityLaplacian(Kernels);

impl BoundaryKernel for ViscosityLaplacian {
    #[inline]
    fn h(&self) -> f32 {
        self.0.h
    }
    #[inline]
    fn w(&self, r: f32) -> f32 {
        self.0.viscosity_laplacian(r)
    }
    #[inline]
    fn grad(&self, _d: Vec3, _r: f32) -> Vec3 {
        Vec3::ZERO
    }
}

/// The solid as `muller2003` sees it, and each particle's Σ_b ∇W_ib of this substep.
#[derive(Clone, Debug)]
pub(crate) struct MullerWalls {
    solid: Akinci2012<Poly6Spiky>,
    /// The still part of the solid, summed with the viscosity Laplacian.
    still: Akinci2012<ViscosityLaplacian>,
    /// The friction's kernel, for the one sweep that serves both sums when nothing moves.
    friction: ViscosityLaplacian,
    /// Σ_b ∇²W_visc(x_i − x_b), 1/m⁵, per particle, of the last
    /// [`MullerWalls::add_density`].
    lap: Vec<f32>,
    /// Σ_b ∇W_spiky(x_i − x_b), 1/m⁴, per particle (sorted order), of the last
    /// [`MullerWalls::add_density`].
    grad: Vec<Vec3>,
}

impl MullerWalls {
    /// The scene's walls and obstacles on its fluid lattice (spacing `spacing`, metres).
    pub(crate) fn new(scene: &Scene, spacing: f32, kernels: Kernels) -> Self {
        let d = &scene.domain;
        let (min, max) = (Vec3::from_array(d.min), Vec3::from_array(d.max));
        let still: Vec<_> = scene
            .obstacles
            .iter()
            .filter(|o| o.motion().is_none())
            .cloned()
            .collect();
        Self {
            solid: Akinci2012::new(
                min,
                max,
                d.open_top,
                &scene.obstacles,
                spacing,
                Poly6Spiky(kernels),
            ),
            still: Akinci2012::new(
                min,
                max,
                d.open_top,
                &still,
                spacing,
                ViscosityLaplacian(kernels),
            ),
            friction: ViscosityLaplacian(kernels),
            lap: Vec::new(),
            grad: Vec::new(),
        }
    }

    /// Places moving obstacles where they are at time `t`, seconds.
    pub(crate) fn set_time(&mut self, t: f64) {
        self.solid.set_time(t);
    }

    /// Bytes of heap held.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.grad.capacity() * 12 + self.lap.capacity() * 4
    }

    /// Adds the solid's share to each particle's `density` (kg/m³): the fluid sum ρ_f
    /// becomes ρ_f / (1 − V_b Σ_b W_ib) with V_b = `mass` / `rest_density` (kg, kg/m³);
    /// keeps Σ_b ∇W_ib for [`MullerWalls::push`].
    pub(crate) fn add_density(
        &mut self,
        positions: &[Vec3],
        density: &mut [f32],
        mass: f32,
        rest_density: f32,
    ) {
        self.grad.resize(positions.len(), Vec3::ZERO);
        self.lap.resize(positions.len(), 0.0);
        let (solid, still, friction) = (&self.solid, &self.still, &self.friction);
        // Without moving obstacles the still solid is the solid: one lattice sweep gives
        // both sums, with the bits of two.
        let one_sweep = !solid.has_moving();
        let volume = mass / rest_density;
        density
            .par_chunks_mut(CHUNK)
            .zip(self.grad.par_chunks_mut(CHUNK))
            .zip(self.lap.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, ((rho, g), lap))| {
                for (k, ((rho, g), lap)) in rho.iter_mut().zip(g).zip(lap).enumerate() {
                    let x = positions[c * CHUNK + k];
                    let (w, grad, friction_sum) = if one_sweep {
                        solid.still_at_with(x, friction)
                    } else {
                        let (w, grad, _) = solid.at_with_rate(x);
                        let f = if grad == Vec3::ZERO {
                            0.0
                        } else {
                            still.at_with_rate(x).0
                        };
                        (w, grad, f)
                    };
                    *rho /= (1.0 - volume * w).max(MIN_FLUID_SHARE);
                    *g = grad;
                    *lap = if grad == Vec3::ZERO {
                        0.0
                    } else {
                        friction_sum
                    };
                }
            });
    }

    /// Adds the walls' push −p_i V_b/ρ_i Σ_b ∇W_ib times `dt` to the kicked velocities
    /// (m/s), then their friction (module doc), with p_i = `pressure(i)` (Pa), ρ_i =
    /// `density[i]`, V_b = `volume` (m³) and μ = `viscosity` (Pa·s); returns the largest
    /// |v|² after it (m²/s²) and the largest push |a|² (m²/s⁴) of the particles it moved.
    pub(crate) fn push(
        &self,
        density: &[f32],
        pressure: impl Fn(usize) -> f32 + Sync,
        volume: f32,
        viscosity: f32,
        dt: f32,
        kicked: &mut [Vec3],
    ) -> (f32, f32) {
        kicked
            .par_chunks_mut(CHUNK)
            .zip(self.grad.par_chunks(CHUNK))
            .zip(self.lap.par_chunks(CHUNK))
            .enumerate()
            .map(|(c, ((v, g), lap))| {
                let (mut v2, mut a2) = (0.0f32, 0.0f32);
                for (k, ((v, g), lap)) in v.iter_mut().zip(g).zip(lap).enumerate() {
                    if *g == Vec3::ZERO {
                        continue;
                    }
                    let i = c * CHUNK + k;
                    let a = *g * (-volume * pressure(i) / density[i]);
                    *v = (*v + a * dt) / (1.0 + dt * viscosity * volume * lap / density[i]);
                    v2 = v2.max(v.length_squared());
                    a2 = a2.max(a.length_squared());
                }
                (v2, a2)
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)))
    }
}
