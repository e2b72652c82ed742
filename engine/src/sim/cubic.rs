//! The cubic spline kernel (Monaghan 1992) that `dfsph` uses for density and pressure.
//!
//! Why not poly6/spiky as `muller2003` does: DFSPH's pressure solve predicts the density
//! change from the same kernel's gradient that moves the particles, so density and gradient
//! must come from one kernel; the cubic spline's gradient does not vanish near r = 0 (no
//! clumping under pressure), and it is what Bender & Koschier and SPlisHSPlasH use.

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

#[cfg(test)]
mod tests {
    use super::*;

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
