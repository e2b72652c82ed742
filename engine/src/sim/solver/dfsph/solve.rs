//! The two iterative solves of a `dfsph` substep, divergence-free and constant density,
//! and the passes each iteration repeats: the density rate, the residual with the next
//! κ/ρ, and the velocity update.

use super::{Dfsph, DfsphParams, MirrorChunk};
use crate::sim::neighbours::{CHUNK, NeighbourLists};
use crate::sim::stop::StopCheck;
use glam::Vec3;
use rayon::prelude::*;

/// Which solve a residual pass serves.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Solve {
    Divergence,
    Density,
}

impl Dfsph {
    /// Iterates one solve to `tol` (or the cap); returns (iterations, final mean error).
    /// Returns at once when `stop` is seen (the passes skip their chunks from then on).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn solve(
        &mut self,
        which: Solve,
        x: &[Vec3],
        v: &mut [Vec3],
        density: &[f32],
        lists: &NeighbourLists,
        dt: f32,
        tol: f32,
        stop: &StopCheck,
    ) -> (u32, f32) {
        let n = x.len();
        let min_iterations = if which == Solve::Density { 2 } else { 1 };
        let warm = match which {
            Solve::Density => &mut self.warm_density,
            Solve::Divergence => &mut self.warm_divergence,
        };
        warm.resize(n, 0.0);
        // Warm start only where the solve has work now (as SPlisHSPlasH does): half the
        // last pressure pushed on a particle that is no longer compressed (one leaving
        // the bulk, the tip of a splash) would push it apart for nothing.
        let _ = residual(
            &self.params,
            which,
            &self.grads,
            &self.mirror_terms,
            v,
            density,
            lists,
            &self.inv_d,
            &self.target,
            &self.wall_grad,
            &self.wall_rate,
            dt,
            &mut self.kr,
            stop,
        );
        let warm = match which {
            Solve::Density => &mut self.warm_density,
            Solve::Divergence => &mut self.warm_divergence,
        };
        for (w, &k) in warm.iter_mut().zip(&self.kr) {
            *w = if k > 0.0 { 0.5 * *w } else { 0.0 };
        }
        let warm: &[f32] = warm;
        apply(&self.grads, v, lists, warm, &self.wall_grad, dt, stop);
        let mut iterations = 0;
        loop {
            let (err, worst) = residual(
                &self.params,
                which,
                &self.grads,
                &self.mirror_terms,
                v,
                density,
                lists,
                &self.inv_d,
                &self.target,
                &self.wall_grad,
                &self.wall_rate,
                dt,
                &mut self.kr,
                stop,
            );
            let done = match which {
                Solve::Divergence => err <= tol,
                Solve::Density => err <= tol && worst <= self.params.max_compression,
            };
            if stop.seen()
                || (done && iterations >= min_iterations)
                || iterations >= self.params.max_iterations
                || n == 0
            {
                return (iterations, err);
            }
            apply(&self.grads, v, lists, &self.kr, &self.wall_grad, dt, stop);
            let warm = match which {
                Solve::Density => &mut self.warm_density,
                Solve::Divergence => &mut self.warm_divergence,
            };
            warm.iter_mut().zip(&self.kr).for_each(|(w, k)| *w += k);
            iterations += 1;
        }
    }
}

/// Dρ_i/Dt = Σ_j m (v_i − v_j)·∇W_ij + Σ_b m (v_i − v_b)·∇W_ib, kg/(m³ s), with `grads`
/// the stored m ∇W_ij of i's neighbours (their images included), `images` the images'
/// corrections (j, c) adding −v_j·c, `wall_grad` Σ_b m ∇W_ib (the obstacles' points and
/// i's own images) and `wall_rate` Σ_b m v_b·∇W_ib (zero for a solid at rest).
#[inline(always)]
fn density_rate(
    i: usize,
    neighbours: &[u32],
    grads: &[Vec3],
    images: &[(u32, Vec3)],
    v: &[Vec3],
    wall_grad: Vec3,
    wall_rate: f32,
) -> f32 {
    let vi = v[i];
    let mut acc = vi.dot(wall_grad) - wall_rate;
    for (&j, g) in neighbours.iter().zip(grads) {
        acc += (vi - v[j as usize]).dot(*g);
    }
    for &(j, c) in images {
        acc -= v[j as usize].dot(c);
    }
    acc
}

/// Writes κ_i/ρ_i for the next velocity update into `kr` and returns the mean error the
/// solve is measured by and the largest particle's, both over ρ0; the density solve holds
/// particle i to `target[i]` (ρ0 where `target` is empty).
#[allow(clippy::too_many_arguments)]
fn residual(
    p: &DfsphParams,
    which: Solve,
    grads: &[Vec<Vec3>],
    images: &[MirrorChunk],
    v: &[Vec3],
    density: &[f32],
    lists: &NeighbourLists,
    inv_d: &[f32],
    target: &[f32],
    wall_grad: &[Vec3],
    wall_rate: &[f32],
    dt: f32,
    kr: &mut Vec<f32>,
    stop: &StopCheck,
) -> (f32, f32) {
    kr.resize(v.len(), 0.0);
    let rho0 = p.rest_density;
    let (sum, worst) = kr
        .par_chunks_mut(CHUNK)
        .zip(lists.chunks.par_iter())
        .zip(grads.par_iter())
        .zip(images.par_iter())
        .enumerate()
        .map(|(c, (((out, list), g), img))| {
            let (mut s, mut worst) = (0.0f64, 0.0f32);
            if stop.at_chunk(c) {
                return (s, worst);
            }
            for (k, o) in out.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let range = list.offsets[k] as usize..list.offsets[k + 1] as usize;
                let moving = wall_rate.get(i).copied().unwrap_or(0.0);
                let rate =
                    density_rate(i, list.of(k), &g[range], img.of(k), v, wall_grad[i], moving);
                let (err, kappa) = match which {
                    Solve::Divergence => {
                        let e = rate.max(0.0);
                        (e * dt, e * inv_d[i] / dt)
                    }
                    Solve::Density => {
                        let bound = target.get(i).copied().unwrap_or(rho0);
                        let e = (density[i] + dt * rate - bound).max(0.0);
                        (e, e * inv_d[i] / (dt * dt))
                    }
                };
                *o = kappa;
                s += err as f64;
                // A particle the solve cannot push (1/D clamped to 0) must not hold it open.
                if inv_d[i] > 0.0 {
                    worst = worst.max(err);
                }
            }
            (s, worst)
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold((0.0f64, 0.0f32), |(s, w), (cs, cw)| (s + cs, w.max(cw)));
    (
        (sum / v.len().max(1) as f64 / rho0 as f64) as f32,
        worst / rho0,
    )
}

/// v_i −= dt (Σ_j m (κ_i/ρ_i + κ_j/ρ_j) ∇W_ij + κ_i/ρ_i Σ_b m ∇W_ib).
#[allow(clippy::too_many_arguments)]
fn apply(
    grads: &[Vec<Vec3>],
    v: &mut [Vec3],
    lists: &NeighbourLists,
    kr: &[f32],
    wall_grad: &[Vec3],
    dt: f32,
    stop: &StopCheck,
) {
    v.par_chunks_mut(CHUNK)
        .zip(lists.chunks.par_iter())
        .zip(grads.par_iter())
        .enumerate()
        .for_each(|(c, ((vs, list), g))| {
            if stop.at_chunk(c) {
                return;
            }
            for (k, vi) in vs.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let ki = kr[i];
                let range = list.offsets[k] as usize..list.offsets[k + 1] as usize;
                let mut acc = Vec3::ZERO;
                for (&j, gij) in list.of(k).iter().zip(&g[range]) {
                    acc += *gij * (ki + kr[j as usize]);
                }
                *vi -= (acc + wall_grad[i] * ki) * dt;
            }
        });
}
