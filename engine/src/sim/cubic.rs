//! The cubic spline kernel (Monaghan 1992) that `dfsph` uses for density and pressure.
//!
//! Why not poly6/spiky as `muller2003` does: DFSPH's pressure solve predicts the density
//! change from the same kernel's gradient that moves the particles, so density and gradient
//! must come from one kernel; the cubic spline's gradient does not vanish near r = 0 (no
//! clumping under pressure), and it is what Bender & Koschier and SPlisHSPlasH use.

use crate::scene::{FillGrid, FillLattice};
use glam::Vec3;
use std::f32::consts::PI;

/// The cubic spline with support radius h (metres), W(q) with q = r / h.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CubicKernel {
    /// Support radius h, metres.
    pub(crate) h: f32,
    /// Normalisation 8 / (π h³), 1/m³.
    sigma: f32,
    /// Gradient factor 6 σ / h, 1/m⁴.
    grad_coef: f32,
}

impl CubicKernel {
    /// The kernel for support radius `h` > 0, metres.
    pub(crate) fn new(h: f32) -> Self {
        let sigma = 8.0 / (PI * h * h * h);
        Self {
            h,
            sigma,
            grad_coef: 6.0 * sigma / h,
        }
    }

    /// W(r), 1/m³: σ (6 (q³ − q²) + 1) for q ≤ ½, σ 2 (1 − q)³ for q ≤ 1, else 0.
    #[inline]
    pub(crate) fn w(&self, r: f32) -> f32 {
        let q = r / self.h;
        if q <= 0.5 {
            self.sigma * (6.0 * (q * q * q - q * q) + 1.0)
        } else if q <= 1.0 {
            let a = 1.0 - q;
            self.sigma * 2.0 * a * a * a
        } else {
            0.0
        }
    }

    /// ∇W at offset `d` = x_i − x_j with length `r`, 1/m⁴; zero at r = 0 and beyond h.
    #[inline]
    pub(crate) fn grad(&self, d: Vec3, r: f32) -> Vec3 {
        let q = r / self.h;
        if r <= 1e-9 * self.h || q > 1.0 {
            return Vec3::ZERO;
        }
        let dw = if q <= 0.5 {
            q * (3.0 * q - 2.0)
        } else {
            let a = 1.0 - q;
            -a * a
        };
        d * (self.grad_coef * dw / r)
    }

    /// s³ Σ W(|k| s) over the integer lattice of spacing `s` (metres): what a particle
    /// inside a resting lattice reads as ρ/ρ0. The discrete sum is not exactly 1 (≈1.01 at
    /// h = 2 s), and DFSPH would push the whole fluid apart by that much, so the solver
    /// divides its SPH sums by this factor.
    pub(crate) fn lattice_sum(&self, s: f32) -> f32 {
        let n = (self.h / s).ceil() as i32;
        let mut sum = 0.0f64;
        for x in -n..=n {
            for y in -n..=n {
                for z in -n..=n {
                    let r = Vec3::new(x as f32, y as f32, z as f32).length() * s;
                    sum += self.w(r) as f64;
                }
            }
        }
        (sum * (s as f64).powi(3)) as f32
    }

    /// What a particle inside the resting fill lattice reads as ρ/ρ0 with mass ρ0 s³: the
    /// point volume times Σ W over the lattice (for `cubic`, [`Self::lattice_sum`]).
    pub(crate) fn fill_sum(&self, grid: &FillGrid) -> f32 {
        match grid.kind {
            FillLattice::Cubic => self.lattice_sum(grid.pitch[0]),
            FillLattice::Fcc => {
                let sum: f64 = grid
                    .offsets_within(self.h)
                    .iter()
                    .map(|d| self.w(d.length()) as f64)
                    .sum();
                (sum * grid.cell_volume()) as f32
            }
        }
    }

    /// Σ |∇W|² over the resting fill lattice, 1/m⁸ (for `cubic`, [`Self::lattice_grad_sq`]).
    pub(crate) fn fill_grad_sq(&self, grid: &FillGrid) -> f32 {
        match grid.kind {
            FillLattice::Cubic => self.lattice_grad_sq(grid.pitch[0]),
            FillLattice::Fcc => grid
                .offsets_within(self.h)
                .iter()
                .map(|&d| self.grad(d, d.length()).length_squared() as f64)
                .sum::<f64>() as f32,
        }
    }

    /// Σ |∇W(k s)|² over the integer lattice of spacing `s` (metres), 1/m⁸: the scale of
    /// DFSPH's factor D for a resting particle (times the mass squared).
    pub(crate) fn lattice_grad_sq(&self, s: f32) -> f32 {
        let n = (self.h / s).ceil() as i32;
        let mut sum = 0.0f64;
        for x in -n..=n {
            for y in -n..=n {
                for z in -n..=n {
                    let d = Vec3::new(x as f32, y as f32, z as f32) * s;
                    sum += self.grad(d, d.length()).length_squared() as f64;
                }
            }
        }
        sum as f32
    }
}

/// The cubic spline's completeness under a flat free surface, tabulated: for a point a
/// distance δ ∈ [0, h] below the surface of a uniform continuum, the share of its kernel
/// inside the fluid C(δ) = 1 − ∫_{z>δ} W and the colour gradient's magnitude
/// g(δ) = ∫_{plane z=δ} W dA = 2π ∫_δ^h W(r) r dr, both as functions of δ/h (with g in
/// units of 1/h). C rises from ½ to 1 as g falls from g(0) to 0, so the gradient a
/// particle measures names the share of the kernel the fluid would fill if the surface
/// were flat.
///
/// The discrete sums of a lattice under its own top layer are not the continuum's (the
/// top layer of the face-centred fill reads 3.7 % more than C of its gradient), and a
/// bound below what the resting lattice reads pushes its surface off with nothing to
/// stop it without gravity. So, as the mass is calibrated on the lattice's bulk sum, C
/// is calibrated on its surface layers: times a factor, linear in g between the layers'
/// gradients, that makes each layer of the resting lattice under a flat top read
/// exactly its bound.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SurfaceCompletion {
    /// g h at the table's points, ascending (δ descending), dimensionless.
    g: Vec<f32>,
    /// C at the same points, descending.
    c: Vec<f32>,
    /// (g h, lattice sum / C) of the fill lattice's cut layers, by ascending g, starting
    /// at (0, 1): the bulk.
    calibration: Vec<(f32, f32)>,
}

impl SurfaceCompletion {
    /// Table points (and 16 integration steps between each two).
    const POINTS: usize = 257;

    /// The table for `kernel`, calibrated on the layers under a flat top of `grid` (see
    /// the type's docs).
    pub(crate) fn new(kernel: &CubicKernel, grid: &FillGrid) -> Self {
        let mut t = Self::continuum();
        let offsets = grid.offsets_within(kernel.h);
        let v = grid.cell_volume();
        let bulk = kernel.fill_sum(grid) as f64;
        let pz = grid.pitch[2];
        let mut calibration = vec![(0.0f32, 1.0f32)];
        // Layer k under the top misses the points more than k steps above it.
        for k in 0.. {
            let above = (k as f32 + 0.5) * pz;
            if offsets.iter().all(|d| d.z < above) {
                break;
            }
            let (mut w, mut g) = (0.0f64, Vec3::ZERO);
            for d in offsets.iter().filter(|d| d.z < above) {
                w += kernel.w(d.length()) as f64;
                g += kernel.grad(-*d, d.length());
            }
            let rho = (w * v / bulk) as f32;
            let g_h = (g.length() as f64 * v / bulk * kernel.h as f64) as f32;
            calibration.push((g_h, rho / t.continuum_completeness(g_h)));
        }
        calibration.sort_by(|a, b| a.0.total_cmp(&b.0));
        t.calibration = calibration;
        t
    }

    /// The continuum table, uncalibrated, by the midpoint rule in f64 (the integrands are
    /// polynomials in r).
    fn continuum() -> Self {
        let unit = CubicKernel::new(1.0);
        let sub = 16;
        let steps = (Self::POINTS - 1) * sub;
        let dr = 1.0 / steps as f64;
        // g at δ_k = k dr, k = steps down to 0: 2π ∫_δ^1 W r dr accumulated from r = 1.
        let mut g = vec![0.0f64; steps + 1];
        for k in (0..steps).rev() {
            let r = (k as f64 + 0.5) * dr;
            g[k] = g[k + 1] + 2.0 * std::f64::consts::PI * unit.w(r as f32) as f64 * r * dr;
        }
        // 1 − C(δ) = ∫_δ^1 g(z) dz, accumulated alike (trapezoids on the fine points).
        let mut missing = vec![0.0f64; steps + 1];
        for k in (0..steps).rev() {
            missing[k] = missing[k + 1] + 0.5 * (g[k] + g[k + 1]) * dr;
        }
        let (mut gt, mut ct) = (Vec::new(), Vec::new());
        for k in (0..=steps).rev().step_by(sub) {
            gt.push(g[k] as f32);
            ct.push((1.0 - missing[k]) as f32);
        }
        Self {
            g: gt,
            c: ct,
            calibration: vec![(0.0, 1.0)],
        }
    }

    /// The calibrated completeness for a colour gradient of magnitude `g_h` (its length
    /// times h, dimensionless): C times the lattice's factor, linear in g between the
    /// calibrated layers and the last layer's beyond them; at most 1.
    pub(crate) fn completeness(&self, g_h: f32) -> f32 {
        let cal = &self.calibration;
        let k = cal.partition_point(|&(g, _)| g <= g_h);
        let factor = if k >= cal.len() {
            cal[cal.len() - 1].1
        } else {
            let ((g0, f0), (g1, f1)) = (cal[k - 1], cal[k]);
            f0 + (g_h - g0) / (g1 - g0) * (f1 - f0)
        };
        (self.continuum_completeness(g_h) * factor).min(1.0)
    }

    /// C of the continuum for a colour gradient of magnitude `g_h` (its length times h,
    /// dimensionless): 1 at 0, ½ at and beyond g(0), linear between the table's points.
    fn continuum_completeness(&self, g_h: f32) -> f32 {
        let last = self.g.len() - 1;
        if g_h >= self.g[last] {
            return self.c[last];
        }
        let k = self.g.partition_point(|&x| x <= g_h).max(1);
        let (g0, g1) = (self.g[k - 1], self.g[k]);
        let f = (g_h - g0) / (g1 - g0);
        self.c[k - 1] + f * (self.c[k] - self.c[k - 1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_completion_table_matches_direct_integrals() {
        // Slow, obvious reference: both integrals by brute force over a box of points.
        let t = SurfaceCompletion::continuum();
        assert!((t.completeness(0.0) - 1.0).abs() < 1e-6);
        assert!(
            (t.completeness(1e3) - 0.5).abs() < 1e-4,
            "{}",
            t.completeness(1e3)
        );
        let k = CubicKernel::new(1.0);
        let n = 120;
        let d = 2.0 / n as f64;
        for delta in [0.1f64, 0.3, 0.55, 0.8] {
            // C: the kernel volume below z = δ; g: the kernel on the plane z = δ.
            let (mut c, mut g) = (0.0f64, 0.0f64);
            for i in 0..n {
                for j in 0..n {
                    let (x, y) = (-1.0 + (i as f64 + 0.5) * d, -1.0 + (j as f64 + 0.5) * d);
                    g += k.w((x * x + y * y + delta * delta).sqrt() as f32) as f64 * d * d;
                    for l in 0..n {
                        let z = -1.0 + (l as f64 + 0.5) * d;
                        if z < delta {
                            c += k.w((x * x + y * y + z * z).sqrt() as f32) as f64 * d * d * d;
                        }
                    }
                }
            }
            let got = t.completeness(g as f32);
            assert!(
                (got as f64 - c).abs() < 2e-3,
                "δ {delta}: C {got} vs {c} (g {g})"
            );
        }
    }

    #[test]
    fn under_a_lattice_surface_the_completion_reads_what_the_lattice_does() {
        // Each layer under the flat top of a half-space of either fill, summed here by
        // brute force over the lattice's points, reads its bound; in the continuum the
        // face-centred fill's layer under the top is within 0.1 % of C already, its top
        // layer 3.7 % above.
        let s = 0.01f32;
        let k = CubicKernel::new(2.0 * s);
        for grid in [
            crate::scene::FillGrid::cubic(s),
            crate::scene::FillGrid::fcc(s, [1.0, 1.0, 1.0]),
        ] {
            let t = SurfaceCompletion::new(&k, &grid);
            let bulk = k.fill_sum(&grid) as f64;
            let (p, n) = (grid.pitch, 6i64);
            for layer in 0..3i64 {
                let (mut w, mut g) = (0.0f64, Vec3::ZERO);
                for x in -n..=n {
                    for y in -n..=n {
                        for z in -n..=layer {
                            if !grid.holds([x, y, z]) {
                                continue;
                            }
                            let d = Vec3::new(x as f32 * p[0], y as f32 * p[1], z as f32 * p[2]);
                            w += k.w(d.length()) as f64;
                            g += k.grad(-d, d.length());
                        }
                    }
                }
                let rho = w * grid.cell_volume() / bulk;
                let g_h = g.length() * (grid.cell_volume() / bulk) as f32 * k.h;
                let c = t.completeness(g_h) as f64;
                assert!(
                    (rho / c - 1.0).abs() < 2e-4,
                    "{:?} layer {layer}: ρ/ρ0 {rho} vs C {c}",
                    grid.kind
                );
                if grid.kind == crate::scene::FillLattice::Fcc {
                    let raw = t.continuum_completeness(g_h) as f64;
                    let bound = [0.04, 0.001, 1e-4][layer as usize];
                    assert!(
                        (rho / raw - 1.0).abs() < bound,
                        "layer {layer}: {rho} vs {raw}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_kernel_integrates_to_one() {
        let k = CubicKernel::new(0.02);
        let n = 20_000;
        let dr = 0.02 / n as f64;
        let sum: f64 = (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                4.0 * std::f64::consts::PI * r * r * k.w(r as f32) as f64 * dr
            })
            .sum();
        assert!((sum - 1.0).abs() < 1e-5, "{sum}");
    }

    #[test]
    fn the_gradient_is_the_derivative_of_the_kernel() {
        let k = CubicKernel::new(0.01);
        for r in [0.001f32, 0.004, 0.0051, 0.008] {
            let e = 1e-6;
            let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
            let g = k.grad(Vec3::new(r, 0.0, 0.0), r).x;
            assert!((fd - g).abs() < 2e-3 * g.abs(), "r {r}: {fd} vs {g}");
        }
    }

    #[test]
    fn a_resting_lattice_reads_close_to_one() {
        let s = 0.01;
        let c = CubicKernel::new(2.0 * s).lattice_sum(s);
        assert!((c - 1.0).abs() < 0.03, "{c}");
    }
}
