//! The skin lists' filter 8 candidates at a time with AVX2: the candidates' positions
//! gathered, one compare per 8, the hits' indices and squared distances moved to the front
//! by the density scan's lane permutations ([`density_simd::COMPACT`]).
//!
//! The squared distance is the scalar filter's ((dx² + dy²) + dz², no fused
//! multiply-add) and the hits come out in list order, so the density sum over them has the
//! scalar path's bits; a test holds the two equal.

use super::simd::Simd;
use glam::Vec3;

/// Entries past the candidates that [`compact_list`] may overwrite.
pub(crate) const SLACK: usize = 8;

/// Writes to the front of `idx` the `candidates` (indices into `positions`) closer than
/// √`h2` to `xi`, in order, and their squared distances (m²) to the front of `r2`;
/// returns how many. Both buffers must hold every candidate and [`SLACK`] more.
///
/// # Panics
/// When `level` is [`Simd::Scalar`] or this CPU does not run AVX2, when a buffer is short
/// or `positions` is empty.
pub(crate) fn compact_list(
    level: Simd,
    positions: &[Vec3],
    candidates: &[u32],
    xi: Vec3,
    h2: f32,
    idx: &mut [u32],
    r2: &mut [f32],
) -> usize {
    let room = candidates.len() + SLACK;
    assert!(idx.len() >= room && r2.len() >= room && !positions.is_empty());
    assert!(positions.len() <= i32::MAX as usize / 3);
    assert!(
        level != Simd::Scalar && Simd::Avx2.available(),
        "{level:?}: this CPU runs no AVX2"
    );
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the CPU runs AVX2 (checked above); the buffers hold every candidate and
        // SLACK more (asserted above); indices are clamped into `positions`.
        unsafe { x86::compact_list_avx2(positions, candidates, xi, h2, idx, r2) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (positions, candidates, xi, h2, idx, r2);
        unreachable!("no vector level off x86_64");
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use crate::sim::density_simd::COMPACT;
    use glam::Vec3;
    use std::arch::x86_64::*;

    /// [`super::compact_list`] without its checks.
    ///
    /// # Safety
    /// AVX2 and POPCNT; `positions` is not empty and holds fewer than 2³¹/3 entries;
    /// `idx` and `r2` hold every candidate and [`super::SLACK`] more.
    #[target_feature(enable = "avx2,popcnt")]
    pub(super) unsafe fn compact_list_avx2(
        positions: &[Vec3],
        candidates: &[u32],
        xi: Vec3,
        h2: f32,
        idx: &mut [u32],
        r2: &mut [f32],
    ) -> usize {
        let base = positions.as_ptr().cast::<f32>();
        let (px, py, pz) = (
            _mm256_set1_ps(xi.x),
            _mm256_set1_ps(xi.y),
            _mm256_set1_ps(xi.z),
        );
        let vh2 = _mm256_set1_ps(h2);
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let last = _mm256_set1_epi32(positions.len() as i32 - 1);
        let zero = _mm256_setzero_ps();
        let (mut n, mut s) = (0usize, 0usize);
        while s < candidates.len() {
            let left = candidates.len() - s;
            let valid = _mm256_cmpgt_epi32(_mm256_set1_epi32(left.min(8) as i32), lanes);
            // SAFETY: lanes past the list's end are masked off and read nothing; the clamp
            // keeps every gathered index a particle's, so x, y and z lie within the array.
            let (j, x, y, z) = unsafe {
                let j = _mm256_maskload_epi32(candidates.as_ptr().add(s).cast(), valid);
                let j = _mm256_min_epu32(j, last);
                let j3 = _mm256_add_epi32(j, _mm256_add_epi32(j, j));
                let m = _mm256_castsi256_ps(valid);
                (
                    j,
                    _mm256_mask_i32gather_ps::<4>(zero, base, j3, m),
                    _mm256_mask_i32gather_ps::<4>(zero, base.add(1), j3, m),
                    _mm256_mask_i32gather_ps::<4>(zero, base.add(2), j3, m),
                )
            };
            let (dx, dy, dz) = (
                _mm256_sub_ps(px, x),
                _mm256_sub_ps(py, y),
                _mm256_sub_ps(pz, z),
            );
            // (dx² + dy²) + dz², unfused: the scalar filter's bits.
            let d2 = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                _mm256_mul_ps(dz, dz),
            );
            let near = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_LT_OQ>(d2, vh2),
                _mm256_castsi256_ps(valid),
            );
            let mask = _mm256_movemask_ps(near) as u32;
            let perm = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(COMPACT[mask as usize] as i64));
            // SAFETY: n counts the hits among the candidates before s, so n + 8 lies
            // within the candidates and SLACK.
            unsafe {
                _mm256_storeu_si256(
                    idx.as_mut_ptr().add(n).cast(),
                    _mm256_permutevar8x32_epi32(j, perm),
                );
                _mm256_storeu_ps(r2.as_mut_ptr().add(n), _mm256_permutevar8x32_ps(d2, perm));
            }
            n += mask.count_ones() as usize;
            s += 8;
        }
        n
    }
}
