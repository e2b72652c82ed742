//! SPH smoothing kernels after Müller, Charypar & Gross 2003.
//!
//! Each kernel is precomputed for one support radius `h` (metres) so the hot loops only do
//! polynomial arithmetic. Density uses poly6, pressure the spiky gradient (it does not vanish
//! at r → 0, so particles never clump under pressure), viscosity the Laplacian of Müller's
//! viscosity kernel, which is positive everywhere inside the support. The paper (Jiang &
//! Jiang 2010) names the spiky kernel for viscosity too; its Laplacian changes sign inside
//! the support and can accelerate particles apart, so we follow Müller instead.
//!
//! The passes apply the coefficients inline; the closed forms `Kernels::poly6`,
//! `spiky_grad` and `viscosity_laplacian` are what the tests integrate and differentiate.
//! [`poly6_cube`] is the engine's one poly6: the density pass sums it in m², the surface's
//! colour field and spray boost in units of h, and each scales the sum by its own
//! normalisation.

use glam::Vec3;
use std::f32::consts::PI;

/// The poly6 polynomial w³ of w = h² − r² (m², or 1 − r²/h² in units of h), zero outside
/// the support (w ≤ 0); the normalisation 315/(64 π h⁹) is the caller's. A comparison
/// rather than `max`, so loops over it vectorise; for the finite w here they give the same
/// bits.
#[inline(always)]
pub(crate) fn poly6_cube(w: f32) -> f32 {
    let w = if w > 0.0 { w } else { 0.0 };
    w * w * w
}

/// Kernel constants for one support radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Kernels {
    /// Support radius h, metres.
    pub(crate) h: f32,
    /// h², m².
    pub(crate) h2: f32,
    /// poly6 normalisation 315 / (64 π h⁹), 1/m⁹.
    pub(crate) poly6_coef: f32,
    /// Spiky gradient magnitude factor 45 / (π h⁶), 1/m⁶.
    pub(crate) spiky_grad_coef: f32,
    /// Viscosity Laplacian factor 45 / (π h⁶), 1/m⁶.
    pub(crate) visc_lap_coef: f32,
    /// poly6 gradient and Laplacian factor 945 / (32 π h⁹), 1/m⁹.
    pub(crate) poly6_grad_coef: f32,
}

impl Kernels {
    /// Kernels for support radius `h` in metres (must be positive).
    pub(crate) fn new(h: f32) -> Self {
        let h2 = h * h;
        let h6 = h2 * h2 * h2;
        let h9 = h6 * h2 * h;
        Self {
            h,
            h2,
            poly6_coef: 315.0 / (64.0 * PI * h9),
            spiky_grad_coef: 45.0 / (PI * h6),
            visc_lap_coef: 45.0 / (PI * h6),
            poly6_grad_coef: 945.0 / (32.0 * PI * h9),
        }
    }

    /// poly6 kernel W(r) = 315/(64 π h⁹) (h² − r²)³ for r² < h², else 0; 1/m³.
    #[cfg(test)]
    pub(crate) fn poly6(&self, r2: f32) -> f32 {
        self.poly6_coef * poly6_cube(self.h2 - r2)
    }

    /// Gradient of the spiky kernel W = 15/(π h⁶)(h − r)³ at offset `d` = x_i − x_j with
    /// length `r` > 0: −45/(π h⁶) (h − r)² d/r; 1/m⁴. Zero at and beyond h.
    #[inline]
    pub(crate) fn spiky_grad(&self, d: Vec3, r: f32) -> Vec3 {
        if r >= self.h || r <= 0.0 {
            return Vec3::ZERO;
        }
        let q = self.h - r;
        d * (-self.spiky_grad_coef * q * q / r)
    }

    /// Laplacian of Müller's viscosity kernel: 45/(π h⁶) (h − r) for r < h, else 0; 1/m⁵.
    #[inline]
    pub(crate) fn viscosity_laplacian(&self, r: f32) -> f32 {
        if r >= self.h {
            return 0.0;
        }
        self.visc_lap_coef * (self.h - r)
    }

    /// Gradient of poly6 at offset `d` with |d|² = `r2`: −945/(32 π h⁹) (h² − r²)² d; 1/m⁴.
    #[inline]
    pub(crate) fn poly6_grad(&self, d: Vec3, r2: f32) -> Vec3 {
        if r2 >= self.h2 {
            return Vec3::ZERO;
        }
        let q = self.h2 - r2;
        d * (-self.poly6_grad_coef * q * q)
    }

    /// Laplacian of poly6: −945/(32 π h⁹) (h² − r²)(3h² − 7r²); 1/m⁵.
    #[inline]
    pub(crate) fn poly6_laplacian(&self, r2: f32) -> f32 {
        if r2 >= self.h2 {
            return 0.0;
        }
        -self.poly6_grad_coef * (self.h2 - r2) * (3.0 * self.h2 - 7.0 * r2)
    }

    /// What a particle inside the resting fill lattice reads as ρ/ρ0 with poly6 and mass
    /// ρ0 s³ (for `cubic`, [`Self::poly6_lattice_sum`]).
    pub(crate) fn poly6_fill_sum(&self, grid: &crate::scene::FillGrid) -> f32 {
        match grid.kind {
            crate::scene::FillLattice::Cubic => self.poly6_lattice_sum(grid.pitch[0]),
            crate::scene::FillLattice::Fcc => {
                let sum: f64 = grid
                    .offsets_within(self.h)
                    .iter()
                    .map(|d| poly6_cube(self.h2 - d.length_squared()) as f64)
                    .sum();
                (sum * self.poly6_coef as f64 * grid.cell_volume()) as f32
            }
        }
    }

    /// s³ Σ W_poly6(|k| s) over the integer lattice of spacing `s` (metres): what a particle
    /// inside a resting lattice reads as ρ/ρ0 with mass ρ0 s³ (≈0.96 at h = 1.68 s, ≈1.01
    /// at h = 2 s).
    pub(crate) fn poly6_lattice_sum(&self, s: f32) -> f32 {
        let n = (self.h / s).ceil() as i32;
        let mut sum = 0.0f64;
        for x in -n..=n {
            for y in -n..=n {
                for z in -n..=n {
                    let r2 = (x * x + y * y + z * z) as f32 * s * s;
                    sum += poly6_cube(self.h2 - r2) as f64;
                }
            }
        }
        (sum * self.poly6_coef as f64 * (s as f64).powi(3)) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f32 = 0.0457;

    /// ∫ f(|x|) dV over the ball of radius h, by the radial integral 4π ∫ f(r) r² dr
    /// (midpoint rule in f64, fine enough for 1e-6).
    fn radial_integral(f: impl Fn(f64) -> f64, h: f64) -> f64 {
        let n = 200_000;
        let dr = h / n as f64;
        (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                4.0 * std::f64::consts::PI * f(r) * r * r * dr
            })
            .sum()
    }

    #[test]
    fn poly6_integrates_to_one() {
        let k = Kernels::new(H);
        let total = radial_integral(|r| k.poly6((r * r) as f32) as f64, H as f64);
        assert!((total - 1.0).abs() < 1e-4, "∫poly6 dV = {total}");
    }

    #[test]
    fn spiky_integrates_to_one() {
        // The spiky kernel itself (not stored: only its gradient is used) must be normalised
        // for its gradient to be the gradient of a unit kernel.
        let h = H as f64;
        let coef = 15.0 / (std::f64::consts::PI * h.powi(6));
        let total = radial_integral(|r| coef * (h - r).powi(3), h);
        assert!((total - 1.0).abs() < 1e-4, "∫spiky dV = {total}");
    }

    #[test]
    fn viscosity_kernel_integrates_to_one() {
        let h = H as f64;
        let coef = 15.0 / (2.0 * std::f64::consts::PI * h.powi(3));
        let w = |r: f64| {
            coef * (-(r.powi(3)) / (2.0 * h.powi(3)) + r * r / (h * h) + h / (2.0 * r) - 1.0)
        };
        let total = radial_integral(w, h);
        assert!((total - 1.0).abs() < 1e-4, "∫W_visc dV = {total}");
    }

    #[test]
    fn kernels_vanish_at_and_beyond_support() {
        let k = Kernels::new(H);
        for r in [H, H * 1.0001, 2.0 * H] {
            let d = Vec3::new(r, 0.0, 0.0);
            assert_eq!(k.poly6(r * r), 0.0);
            assert_eq!(k.spiky_grad(d, r), Vec3::ZERO);
            assert_eq!(k.viscosity_laplacian(r), 0.0);
            assert_eq!(k.poly6_grad(d, r * r), Vec3::ZERO);
            assert_eq!(k.poly6_laplacian(r * r), 0.0);
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let k = Kernels::new(H);
        let h = H as f64;
        let spiky = |x: [f64; 3]| {
            let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            if r >= h {
                0.0
            } else {
                15.0 / (std::f64::consts::PI * h.powi(6)) * (h - r).powi(3)
            }
        };
        let poly6 = |x: [f64; 3]| {
            let r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
            if r2 >= h * h {
                0.0
            } else {
                315.0 / (64.0 * std::f64::consts::PI * h.powi(9)) * (h * h - r2).powi(3)
            }
        };
        let fd = |f: &dyn Fn([f64; 3]) -> f64, x: [f64; 3]| {
            let e = 1e-7;
            let mut g = [0.0; 3];
            for a in 0..3 {
                let (mut p, mut m) = (x, x);
                p[a] += e;
                m[a] -= e;
                g[a] = (f(p) - f(m)) / (2.0 * e);
            }
            g
        };
        for x in [
            [0.01, 0.005, -0.02],
            [0.03, 0.0, 0.0],
            [-0.001, 0.02, 0.025],
        ] {
            let d = Vec3::new(x[0] as f32, x[1] as f32, x[2] as f32);
            let r = d.length();
            for (analytic, numeric) in [
                (k.spiky_grad(d, r), fd(&spiky, x)),
                (k.poly6_grad(d, r * r), fd(&poly6, x)),
            ] {
                let scale = numeric.iter().map(|v| v.abs()).fold(0.0, f64::max);
                for a in 0..3 {
                    let err = (analytic[a] as f64 - numeric[a]).abs() / scale;
                    assert!(err < 1e-3, "axis {a} at {x:?}: {analytic:?} vs {numeric:?}");
                }
            }
        }
    }

    #[test]
    fn viscosity_laplacian_is_positive_inside_support() {
        let k = Kernels::new(H);
        for i in 0..100 {
            let r = H * i as f32 / 100.0;
            assert!(k.viscosity_laplacian(r) > 0.0);
        }
    }
}
