//! `muller2003`'s pressure and viscosity sums for 16 particles at a time with AVX-512:
//! lane l walks particle i + l's neighbour list, the neighbours' fields gathered.
//!
//! Each lane does the scalar loop's operations on its own particle in the scalar loop's
//! order (no fused multiply-add, IEEE division and square root, the same `max` for the
//! pressure floor), so every sum has the scalar path's bits; the scalar loop stays the
//! reference and a test holds the kicked velocities equal. Only the paper's solver
//! (no surface tension, no artificial viscosity) takes this path.

use crate::sim::neighbours::ChunkNeighbours;
use glam::Vec3;

/// The constants the sums read.
#[derive(Clone, Copy, Debug)]
pub(super) struct SumConsts {
    /// Support radius h, metres.
    pub(super) h: f32,
    /// Stiffness k, m²/s².
    pub(super) stiffness: f32,
    /// Rest density ρ0, kg/m³.
    pub(super) rest_density: f32,
    /// Lowest pressure, Pa.
    pub(super) floor: f32,
}

/// The fields the sums read, all of one length.
#[derive(Clone, Copy)]
pub(super) struct SumFields<'a> {
    /// Positions, metres.
    pub(super) positions: &'a [Vec3],
    /// Velocities, m/s.
    pub(super) velocities: &'a [Vec3],
    /// Summation density, kg/m³.
    pub(super) density: &'a [f32],
    /// The density the state equation reads, kg/m³.
    pub(super) eos_density: &'a [f32],
}

/// Whether this CPU runs [`chunk_sums`].
pub(super) fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// For each particle `first + k` of a chunk with lists `list`, the pressure sum
/// Σ (p_i + p_j)/ρ_j (h − r)² d/r (pairs at r > 0) and the viscosity sum
/// Σ (v_j − v_i)(h − r)/ρ_j into `out[k]`, as `muller2003`'s scalar loop computes them.
///
/// # Panics
/// When [`available`] is false, or a list or `out` does not fit the fields.
pub(super) fn chunk_sums(
    c: &SumConsts,
    f: &SumFields,
    first: usize,
    list: &ChunkNeighbours,
    out: &mut [(Vec3, Vec3)],
) {
    let n = f.positions.len();
    let count = list.offsets.len() - 1;
    assert!(out.len() == count && first + count <= n);
    assert!(f.velocities.len() == n && f.density.len() == n && f.eos_density.len() == n);
    assert!(n <= i32::MAX as usize / 3);
    assert!(
        list.offsets
            .last()
            .is_some_and(|&e| e as usize <= list.indices.len())
    );
    #[cfg(target_arch = "x86_64")]
    {
        assert!(available(), "AVX-512F is not available");
        // SAFETY: the CPU has AVX-512F; offsets and particles lie within their arrays
        // (asserted above), and the kernel clamps each neighbour index into them.
        unsafe { x86::chunk_sums(c, f, first, list, out) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (c, first);
        panic!("AVX-512F is not available");
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{SumConsts, SumFields};
    use crate::sim::neighbours::ChunkNeighbours;
    use glam::Vec3;
    use std::arch::x86_64::*;

    /// Three components of a `Vec3` array gathered at `idx3` = 3 × index.
    ///
    /// # Safety
    /// AVX-512F; every unmasked `idx3 + 2` lies within `a`'s floats.
    #[target_feature(enable = "avx512f")]
    unsafe fn gather3(a: &[Vec3], m: __mmask16, idx3: __m512i) -> [__m512; 3] {
        let p = a.as_ptr().cast::<f32>();
        let z = _mm512_setzero_ps();
        let one = _mm512_set1_epi32(1);
        let idx_y = _mm512_add_epi32(idx3, one);
        let idx_z = _mm512_add_epi32(idx_y, one);
        // SAFETY: the caller's bound.
        unsafe {
            [
                _mm512_mask_i32gather_ps::<4>(z, m, idx3, p),
                _mm512_mask_i32gather_ps::<4>(z, m, idx_y, p),
                _mm512_mask_i32gather_ps::<4>(z, m, idx_z, p),
            ]
        }
    }

    /// [`super::chunk_sums`] without its checks.
    ///
    /// # Safety
    /// AVX-512F; the bounds [`super::chunk_sums`] asserts (neighbour indices need none:
    /// they are clamped to the last particle, which a valid list never exceeds).
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn chunk_sums(
        c: &SumConsts,
        f: &SumFields,
        first: usize,
        list: &ChunkNeighbours,
        out: &mut [(Vec3, Vec3)],
    ) {
        let zero = _mm512_setzero_ps();
        let one = _mm512_set1_ps(1.0);
        let (vh, vk) = (_mm512_set1_ps(c.h), _mm512_set1_ps(c.stiffness));
        let (vrest, vfloor) = (_mm512_set1_ps(c.rest_density), _mm512_set1_ps(c.floor));
        let lanes = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let three = _mm512_set1_epi32(3);
        let last = _mm512_set1_epi32(f.positions.len() as i32 - 1);
        // Without the density filter the state equation reads the summation density: one
        // gather fewer per 16 pairs.
        let eos_is_density = std::ptr::eq(f.eos_density, f.density);
        // (k (ρ − ρ0)).max(floor): `max_ps` returns its second operand for a NaN, as
        // `f32::max` returns the non-NaN one.
        let pressure =
            |rho: __m512| _mm512_max_ps(_mm512_mul_ps(vk, _mm512_sub_ps(rho, vrest)), vfloor);
        let count = out.len();
        let idx_ptr = list.indices.as_ptr().cast::<i32>();
        let mut g = 0;
        while g < count {
            let left = count - g;
            let valid: __mmask16 = if left >= 16 {
                0xffff
            } else {
                (1u16 << left) - 1
            };
            // SAFETY: offsets g..=g + 16 are read only for valid lanes (offsets has
            // count + 1 entries).
            let (start, end) = unsafe {
                let o = list.offsets.as_ptr().add(g).cast::<i32>();
                (
                    _mm512_maskz_loadu_epi32(valid, o),
                    _mm512_maskz_loadu_epi32(valid, o.add(1)),
                )
            };
            let len = _mm512_sub_epi32(end, start);
            let most = (0..left.min(16))
                .map(|l| list.offsets[g + l + 1] - list.offsets[g + l])
                .max()
                .unwrap_or(0);
            let i = _mm512_add_epi32(_mm512_set1_epi32((first + g) as i32), lanes);
            let i3 = _mm512_mullo_epi32(i, three);
            // SAFETY: particles first + g + l of valid lanes exist.
            let ([xi, yi, zi], [vxi, vyi, vzi], eos_i) = unsafe {
                (
                    gather3(f.positions, valid, i3),
                    gather3(f.velocities, valid, i3),
                    _mm512_maskz_loadu_ps(valid, f.eos_density.as_ptr().add(first + g)),
                )
            };
            let p_i = pressure(eos_i);
            let (mut fpx, mut fpy, mut fpz) = (zero, zero, zero);
            let (mut fvx, mut fvy, mut fvz) = (zero, zero, zero);
            for t in 0..most as i32 {
                let m = _mm512_mask_cmplt_epi32_mask(valid, _mm512_set1_epi32(t), len);
                let at = _mm512_add_epi32(start, _mm512_set1_epi32(t));
                // SAFETY: lane l's entry t < its list length lies within the indices; the
                // clamp keeps every index a particle's.
                let ([xj, yj, zj], [vxj, vyj, vzj], rho_j, eos_j) = unsafe {
                    let j =
                        _mm512_mask_i32gather_epi32::<4>(_mm512_setzero_si512(), m, at, idx_ptr);
                    let j = _mm512_min_epu32(j, last);
                    let j3 = _mm512_mullo_epi32(j, three);
                    (
                        gather3(f.positions, m, j3),
                        gather3(f.velocities, m, j3),
                        _mm512_mask_i32gather_ps::<4>(one, m, j, f.density.as_ptr()),
                        if eos_is_density {
                            zero
                        } else {
                            _mm512_mask_i32gather_ps::<4>(zero, m, j, f.eos_density.as_ptr())
                        },
                    )
                };
                let eos_j = if eos_is_density { rho_j } else { eos_j };
                let (dx, dy, dz) = (
                    _mm512_sub_ps(xi, xj),
                    _mm512_sub_ps(yi, yj),
                    _mm512_sub_ps(zi, zj),
                );
                let r2 = _mm512_add_ps(
                    _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)),
                    _mm512_mul_ps(dz, dz),
                );
                let r = _mm512_sqrt_ps(r2);
                let inv_rho_j = _mm512_div_ps(one, rho_j);
                let q = _mm512_sub_ps(vh, r);
                // Coincident particles have no pressure direction; viscosity still acts.
                let apart = _mm512_mask_cmp_ps_mask::<_CMP_GT_OQ>(m, r, zero);
                let p_j = pressure(eos_j);
                let s = _mm512_div_ps(
                    _mm512_mul_ps(
                        _mm512_mul_ps(_mm512_mul_ps(_mm512_add_ps(p_i, p_j), inv_rho_j), q),
                        q,
                    ),
                    r,
                );
                fpx = _mm512_mask_add_ps(fpx, apart, fpx, _mm512_mul_ps(dx, s));
                fpy = _mm512_mask_add_ps(fpy, apart, fpy, _mm512_mul_ps(dy, s));
                fpz = _mm512_mask_add_ps(fpz, apart, fpz, _mm512_mul_ps(dz, s));
                let w = _mm512_mul_ps(q, inv_rho_j);
                fvx = _mm512_mask_add_ps(fvx, m, fvx, _mm512_mul_ps(_mm512_sub_ps(vxj, vxi), w));
                fvy = _mm512_mask_add_ps(fvy, m, fvy, _mm512_mul_ps(_mm512_sub_ps(vyj, vyi), w));
                fvz = _mm512_mask_add_ps(fvz, m, fvz, _mm512_mul_ps(_mm512_sub_ps(vzj, vzi), w));
            }
            let mut lanes_out = [[0.0f32; 16]; 6];
            for (dst, v) in lanes_out.iter_mut().zip([fpx, fpy, fpz, fvx, fvy, fvz]) {
                // SAFETY: 16 floats fit the array.
                unsafe { _mm512_storeu_ps(dst.as_mut_ptr(), v) };
            }
            for (l, o) in out[g..].iter_mut().take(16).enumerate() {
                let a = |k: usize| lanes_out[k][l];
                *o = (Vec3::new(a(0), a(1), a(2)), Vec3::new(a(3), a(4), a(5)));
            }
            g += 16;
        }
    }
}
