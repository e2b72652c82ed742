//! The cubic spline kernel (Monaghan 1992) that `dfsph` uses for density and pressure, and
//! its integrals over a solid half-space, the walls' share of a particle's density.
//!
//! Why not poly6/spiky as `muller2003` does: DFSPH's pressure solve predicts the density
//! change from the same kernel's gradient that moves the particles, so density and gradient
//! must come from one kernel; the cubic spline's gradient does not vanish near r = 0 (no
//! clumping under pressure), and it is what Bender & Koschier and SPlisHSPlasH use.

use glam::Vec3;
use std::f32::consts::PI;

/// The cubic spline with support radius h (metres), W(q) with q = r / h.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicKernel {
    /// Support radius h, metres.
    pub h: f32,
    /// Normalisation 8 / (π h³), 1/m³.
    sigma: f32,
    /// Gradient factor 6 σ / h, 1/m⁴.
    grad_coef: f32,
}

impl CubicKernel {
    /// The kernel for support radius `h` > 0, metres.
    pub fn new(h: f32) -> Self {
        let sigma = 8.0 / (PI * h * h * h);
        Self {
            h,
            sigma,
            grad_coef: 6.0 * sigma / h,
        }
    }

    /// W(r), 1/m³: σ (6 (q³ − q²) + 1) for q ≤ ½, σ 2 (1 − q)³ for q ≤ 1, else 0.
    #[inline]
    pub fn w(&self, r: f32) -> f32 {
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
    pub fn grad(&self, d: Vec3, r: f32) -> Vec3 {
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
    pub fn lattice_sum(&self, s: f32) -> f32 {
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
}

/// Φ(d) = ∫ W over the solid half-space below a plane at distance d, and its derivative,
/// tabulated on [0, h]: a continuous stand-in for a wall of Akinci boundary particles (the
/// planar case of Koschier & Bender 2017's density maps). ρ0 Φ is the wall's density
/// contribution; ρ0 Φ'(d) n (n the wall normal into the fluid) its Σ_b m_b ∇W_ib.
#[derive(Clone, Debug, PartialEq)]
pub struct WallTable {
    h: f32,
    /// Samples of Φ at d = k h / (N − 1).
    phi: Vec<f32>,
    /// Samples of dΦ/dd (≤ 0), 1/m.
    dphi: Vec<f32>,
}

const SAMPLES: usize = 257;

impl WallTable {
    /// Integrates the kernel numerically: A(z) = 2π ∫_z^h W(r) r dr is the kernel's
    /// integral over a plane at height z, and Φ(d) = ∫_d^h A(z) dz, so Φ' = −A.
    pub fn new(kernel: &CubicKernel) -> Self {
        let h = kernel.h as f64;
        let fine = 64 * (SAMPLES - 1);
        let dz = h / fine as f64;
        // A on the fine grid, integrating inwards from h with the trapezoid rule.
        let mut area = vec![0.0f64; fine + 1];
        for k in (0..fine).rev() {
            let (r0, r1) = (k as f64 * dz, (k + 1) as f64 * dz);
            let f = |r: f64| kernel.w(r as f32) as f64 * r;
            area[k] = area[k + 1] + 2.0 * std::f64::consts::PI * 0.5 * (f(r0) + f(r1)) * dz;
        }
        let mut phi_fine = vec![0.0f64; fine + 1];
        for k in (0..fine).rev() {
            phi_fine[k] = phi_fine[k + 1] + 0.5 * (area[k] + area[k + 1]) * dz;
        }
        let step = fine / (SAMPLES - 1);
        Self {
            h: kernel.h,
            phi: (0..SAMPLES).map(|k| phi_fine[k * step] as f32).collect(),
            dphi: (0..SAMPLES).map(|k| -area[k * step] as f32).collect(),
        }
    }

    /// (Φ(d), Φ'(d)) for a particle `d` metres from the wall; d < 0 (inside) reads as 0.
    #[inline]
    pub fn eval(&self, d: f32) -> (f32, f32) {
        if d >= self.h {
            return (0.0, 0.0);
        }
        let u = d.max(0.0) / self.h * (SAMPLES - 1) as f32;
        let k = (u as usize).min(SAMPLES - 2);
        let t = u - k as f32;
        let lerp = |a: &[f32]| a[k] + (a[k + 1] - a[k]) * t;
        (lerp(&self.phi), lerp(&self.dphi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kernel_integrates_to_one_and_a_half_space_to_one_half() {
        let k = CubicKernel::new(0.02);
        let t = WallTable::new(&k);
        // Φ(0) is half of ∫ W over all space.
        assert!((t.eval(0.0).0 - 0.5).abs() < 1e-4, "{:?}", t.eval(0.0));
        assert_eq!(t.eval(0.02), (0.0, 0.0));
        // Φ' is the negative plane integral; check against a finite difference of Φ.
        let d = 0.007;
        let fd = (t.eval(d + 1e-4).0 - t.eval(d - 1e-4).0) / 2e-4;
        assert!((fd - t.eval(d).1).abs() < 1e-3 * fd.abs(), "{fd} vs {:?}", t.eval(d));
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
