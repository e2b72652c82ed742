//! The density pass's candidate test, 16 candidates at a time with AVX-512 or 8 with AVX2:
//! positions in separate x, y and z arrays, one compare per 16 (8) candidates and the hits'
//! indices and squared distances compacted to the front of two buffers. AVX-512 has a
//! compress instruction; AVX2 has none, so its hit mask (`movemask`) picks one of 256
//! lane permutations from a table and a lane permute does the compaction.
//!
//! The squared distance is computed with the scalar path's operations in its order
//! ((dx² + dy²) + dz², no fused multiply-add) and the hits come out in candidate order,
//! so the density sum over them, done by the caller in that order, has the scalar path's
//! bits: the scalar scan stays the reference and a test holds the two equal.

use super::simd::Simd;
use glam::Vec3;
use rayon::prelude::*;

/// Particle positions as one array per axis, metres: rebuilt by each density pass.
#[derive(Clone, Debug, Default)]
pub(crate) struct SoaPositions {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl SoaPositions {
    /// Copies `positions` into the three arrays.
    pub(crate) fn fill(&mut self, positions: &[Vec3]) {
        let n = positions.len();
        for a in [&mut self.x, &mut self.y, &mut self.z] {
            a.resize(n, 0.0);
        }
        // One parallel loop for the three arrays: each fork and join costs more than the
        // copy on a busy machine.
        const PART: usize = 4096;
        self.x
            .par_chunks_mut(PART)
            .zip(self.y.par_chunks_mut(PART))
            .zip(self.z.par_chunks_mut(PART))
            .zip(positions.par_chunks(PART))
            .for_each(|(((x, y), z), p)| {
                for (k, p) in p.iter().enumerate() {
                    (x[k], y[k], z[k]) = (p.x, p.y, p.z);
                }
            });
    }

    /// Bytes held by the arrays.
    pub(crate) fn heap_bytes(&self) -> usize {
        (self.x.capacity() + self.y.capacity() + self.z.capacity()) * 4
    }
}

/// Entries past the candidates that [`compact_rows`] may overwrite.
pub(crate) const SLACK: usize = 16;

/// Writes to the front of `idx` the candidates of `rows` (ranges of `soa`) closer than
/// √`h2` to `xi`, skipping `me`, in candidate order, and their squared distances to the
/// front of `r2`; returns the hit count. Both buffers must hold every candidate and
/// [`SLACK`] more (each 16- or 8-candidate test stores all its lanes, of which the hits
/// are kept).
///
/// # Panics
/// When `level` is [`Simd::Scalar`] or this CPU does not run it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn compact_rows(
    level: Simd,
    soa: &SoaPositions,
    rows: &[(u32, u32)],
    xi: Vec3,
    me: u32,
    h2: f32,
    idx: &mut [u32],
    r2: &mut [f32],
) -> usize {
    let candidates: usize = rows.iter().map(|&(a, b)| (b - a) as usize).sum();
    assert!(idx.len() >= candidates + SLACK && r2.len() >= candidates + SLACK);
    assert!(
        rows.iter()
            .all(|&(a, b)| a <= b && b as usize <= soa.x.len())
    );
    assert!(soa.y.len() == soa.x.len() && soa.z.len() == soa.x.len());
    assert!(
        level != Simd::Scalar && level.available(),
        "{level:?} is not a vector level this CPU runs"
    );
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the CPU runs the level (checked above); rows lie within the arrays and
        // the buffers hold every candidate (asserted above).
        unsafe {
            match level {
                Simd::Avx512 => x86::compact_rows(soa, rows, xi, me, h2, idx, r2),
                _ => x86::compact_rows_avx2(soa, rows, xi, me, h2, idx, r2),
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (soa, xi, me, h2);
        unreachable!("no vector level off x86_64");
    }
}

/// For each 8-bit hit mask, the byte lanes that move its hits to the front (AVX2 has no
/// compress instruction).
#[cfg(target_arch = "x86_64")]
pub(crate) use x86::COMPACT;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::SoaPositions;
    use glam::Vec3;
    use std::arch::x86_64::*;

    /// [`super::compact_rows`] without its checks.
    ///
    /// # Safety
    /// The CPU has AVX-512F and POPCNT; every row lies within the arrays; `idx` and `r2` hold every
    /// candidate and [`super::SLACK`] more.
    #[target_feature(enable = "avx512f,popcnt")]
    pub(super) unsafe fn compact_rows(
        soa: &SoaPositions,
        rows: &[(u32, u32)],
        xi: Vec3,
        me: u32,
        h2: f32,
        idx: &mut [u32],
        r2: &mut [f32],
    ) -> usize {
        let (px, py, pz) = (
            _mm512_set1_ps(xi.x),
            _mm512_set1_ps(xi.y),
            _mm512_set1_ps(xi.z),
        );
        let vh2 = _mm512_set1_ps(h2);
        let vme = _mm512_set1_epi32(me as i32);
        let lanes = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let mut n = 0usize;
        for &(a, b) in rows {
            let mut s = a as usize;
            while s < b as usize {
                let left = b as usize - s;
                let valid: __mmask16 = if left >= 16 {
                    0xffff
                } else {
                    (1u16 << left) - 1
                };
                // SAFETY: lanes past the row's end are masked off, so no load leaves it.
                let (x, y, z) = unsafe {
                    (
                        _mm512_maskz_loadu_ps(valid, soa.x.as_ptr().add(s)),
                        _mm512_maskz_loadu_ps(valid, soa.y.as_ptr().add(s)),
                        _mm512_maskz_loadu_ps(valid, soa.z.as_ptr().add(s)),
                    )
                };
                let (dx, dy, dz) = (
                    _mm512_sub_ps(px, x),
                    _mm512_sub_ps(py, y),
                    _mm512_sub_ps(pz, z),
                );
                // (dx² + dy²) + dz², unfused: the scalar path's bits.
                let d2 = _mm512_add_ps(
                    _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)),
                    _mm512_mul_ps(dz, dz),
                );
                let j = _mm512_add_epi32(_mm512_set1_epi32(s as i32), lanes);
                let near = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(valid, d2, vh2);
                let hits = _mm512_mask_cmpneq_epi32_mask(near, j, vme);
                // Compressed in a register and stored whole: a compress-store to memory is
                // several times slower on current cores.
                // SAFETY: n counts hits among the candidates before s, so n + 16 lies
                // within candidates + SLACK.
                unsafe {
                    _mm512_storeu_epi32(
                        idx.as_mut_ptr().add(n).cast(),
                        _mm512_maskz_compress_epi32(hits, j),
                    );
                    _mm512_storeu_ps(r2.as_mut_ptr().add(n), _mm512_maskz_compress_ps(hits, d2));
                }
                n += hits.count_ones() as usize;
                s += 16;
            }
        }
        n
    }

    /// For each 8-bit hit mask, the lanes of its set bits in ascending order, one byte
    /// each (the rest 0): the permutation that moves the hits to the front.
    pub(crate) const COMPACT: [u64; 256] = {
        let mut t = [0u64; 256];
        let mut m = 0;
        while m < 256 {
            let (mut out, mut k, mut lane) = (0u64, 0, 0);
            while lane < 8 {
                if m & (1 << lane) != 0 {
                    out |= (lane as u64) << (8 * k);
                    k += 1;
                }
                lane += 1;
            }
            t[m] = out;
            m += 1;
        }
        t
    };

    /// [`super::compact_rows`] for AVX2 without its checks: 8 candidates per compare, the
    /// hits moved to the front by the [`COMPACT`] permutation of their mask.
    ///
    /// # Safety
    /// The CPU has AVX2 and POPCNT; every row lies within the arrays; `idx` and `r2` hold
    /// every candidate and [`super::SLACK`] more.
    #[target_feature(enable = "avx2,popcnt")]
    pub(super) unsafe fn compact_rows_avx2(
        soa: &SoaPositions,
        rows: &[(u32, u32)],
        xi: Vec3,
        me: u32,
        h2: f32,
        idx: &mut [u32],
        r2: &mut [f32],
    ) -> usize {
        let (px, py, pz) = (
            _mm256_set1_ps(xi.x),
            _mm256_set1_ps(xi.y),
            _mm256_set1_ps(xi.z),
        );
        let vh2 = _mm256_set1_ps(h2);
        let vme = _mm256_set1_epi32(me as i32);
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let mut n = 0usize;
        for &(a, b) in rows {
            let mut s = a as usize;
            while s < b as usize {
                let left = b as usize - s;
                let j = _mm256_add_epi32(_mm256_set1_epi32(s as i32), lanes);
                // SAFETY: a full load reads 8 candidates of the row; a short one masks the
                // lanes past its end off, and those lanes read nothing.
                let (x, y, z, valid) = unsafe {
                    let (xp, yp, zp) = (
                        soa.x.as_ptr().add(s),
                        soa.y.as_ptr().add(s),
                        soa.z.as_ptr().add(s),
                    );
                    if left >= 8 {
                        (
                            _mm256_loadu_ps(xp),
                            _mm256_loadu_ps(yp),
                            _mm256_loadu_ps(zp),
                            _mm256_set1_epi32(-1),
                        )
                    } else {
                        let m = _mm256_cmpgt_epi32(_mm256_set1_epi32(left as i32), lanes);
                        (
                            _mm256_maskload_ps(xp, m),
                            _mm256_maskload_ps(yp, m),
                            _mm256_maskload_ps(zp, m),
                            m,
                        )
                    }
                };
                let (dx, dy, dz) = (
                    _mm256_sub_ps(px, x),
                    _mm256_sub_ps(py, y),
                    _mm256_sub_ps(pz, z),
                );
                // (dx² + dy²) + dz², unfused: the scalar path's bits.
                let d2 = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                    _mm256_mul_ps(dz, dz),
                );
                let near = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LT_OQ>(d2, vh2));
                let keep =
                    _mm256_andnot_si256(_mm256_cmpeq_epi32(j, vme), _mm256_and_si256(near, valid));
                let mask = _mm256_movemask_ps(_mm256_castsi256_ps(keep)) as u32;
                let perm = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(COMPACT[mask as usize] as i64));
                // SAFETY: n counts hits among the candidates before s, so n + 8 lies
                // within candidates + SLACK.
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
        }
        n
    }
}
