//! `muller2003`'s pressure and viscosity sums for 16 particles at a time with AVX-512 or 8
//! with AVX2: lane l walks particle i + l's neighbour list, the neighbours' fields
//! gathered.
//!
//! Each lane does the scalar loop's operations on its own particle in the scalar loop's
//! order (no fused multiply-add, IEEE division and square root, the same `max` for the
//! pressure floor), so every sum has the scalar path's bits; the scalar loop stays the
//! reference and a test holds the kicked velocities equal. Only the paper's solver
//! (no surface tension, no artificial viscosity) takes this path.

use crate::sim::neighbours::ChunkNeighbours;
use crate::sim::simd::Simd;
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

/// One particle's fields as the AVX2 sums read them: x, y, z (m), ρ (kg/m³), vx, vy, vz
/// (m/s) and the state equation's density (kg/m³), in one aligned 32-byte line so that a
/// neighbour costs one load (8 of them transposed into 8 lanes) instead of 7 gathers,
/// which this AMD core runs slowly. Rebuilt before each force pass ([`pack`]).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub(super) struct Record([f32; 8]);

/// Fills `out` with every particle's [`Record`] (in parallel, chunk by chunk).
pub(super) fn pack(f: &SumFields, out: &mut Vec<Record>) {
    use rayon::prelude::*;
    const PART: usize = 4096;
    out.resize(f.positions.len(), Record::default());
    out.par_chunks_mut(PART).enumerate().for_each(|(c, out)| {
        for (k, o) in out.iter_mut().enumerate() {
            let i = c * PART + k;
            let (x, v) = (f.positions[i], f.velocities[i]);
            *o = Record([x.x, x.y, x.z, f.density[i], v.x, v.y, v.z, f.eos_density[i]]);
        }
    });
}

/// For each particle `first + k` of a chunk with lists `list`, the pressure sum
/// Σ (p_i + p_j)/ρ_j (h − r)² d/r (pairs at r > 0) and the viscosity sum
/// Σ (v_j − v_i)(h − r)/ρ_j into `out[k]`, as `muller2003`'s scalar loop computes them.
///
/// `records` holds [`pack`]'s records of the fields for [`Simd::Avx2`] (other levels
/// read the fields).
///
/// # Panics
/// When `level` is [`Simd::Scalar`] or this CPU does not run it, when a list or `out` does
/// not fit the fields, or when the AVX2 level gets fewer records than particles.
pub(super) fn chunk_sums(
    level: Simd,
    c: &SumConsts,
    f: &SumFields,
    records: &[Record],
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
    assert!(
        level != Simd::Scalar && level.available(),
        "{level:?} is not a vector level this CPU runs"
    );
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the CPU runs the level (checked above); offsets and particles lie within
        // their arrays (asserted above), and the kernels clamp each neighbour index into
        // them.
        unsafe {
            match level {
                Simd::Avx512 => x86::chunk_sums(c, f, first, list, out),
                _ => {
                    assert!(records.len() == n, "one record per particle");
                    x86::chunk_sums_avx2(c, f, records, first, list, out)
                }
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (c, f, records, first, list, out);
        unreachable!("no vector level off x86_64");
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Record, SumConsts, SumFields};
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

    /// Three components of a `Vec3` array gathered at `idx3` = 3 × index, AVX2; lanes off
    /// in `m` read nothing and hold 0.
    ///
    /// # Safety
    /// AVX2; every `idx3 + 2` of a lane on in `m` lies within `a`'s floats.
    #[target_feature(enable = "avx2")]
    unsafe fn gather3_avx2(a: &[Vec3], m: __m256, idx3: __m256i) -> [__m256; 3] {
        let p = a.as_ptr().cast::<f32>();
        let z = _mm256_setzero_ps();
        let one = _mm256_set1_epi32(1);
        let idx_y = _mm256_add_epi32(idx3, one);
        let idx_z = _mm256_add_epi32(idx_y, one);
        // SAFETY: the caller's bound.
        unsafe {
            [
                _mm256_mask_i32gather_ps::<4>(z, p, idx3, m),
                _mm256_mask_i32gather_ps::<4>(z, p, idx_y, m),
                _mm256_mask_i32gather_ps::<4>(z, p, idx_z, m),
            ]
        }
    }

    /// The 8 records `r` as 8 vectors, field k of record l in lane l of vector k.
    #[target_feature(enable = "avx2")]
    fn transpose8(r: [__m256; 8]) -> [__m256; 8] {
        let t0 = _mm256_unpacklo_ps(r[0], r[1]);
        let t1 = _mm256_unpackhi_ps(r[0], r[1]);
        let t2 = _mm256_unpacklo_ps(r[2], r[3]);
        let t3 = _mm256_unpackhi_ps(r[2], r[3]);
        let t4 = _mm256_unpacklo_ps(r[4], r[5]);
        let t5 = _mm256_unpackhi_ps(r[4], r[5]);
        let t6 = _mm256_unpacklo_ps(r[6], r[7]);
        let t7 = _mm256_unpackhi_ps(r[6], r[7]);
        let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
        let s1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
        let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
        let s3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
        let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
        let s5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
        let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
        let s7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
        [
            _mm256_permute2f128_ps::<0x20>(s0, s4),
            _mm256_permute2f128_ps::<0x20>(s1, s5),
            _mm256_permute2f128_ps::<0x20>(s2, s6),
            _mm256_permute2f128_ps::<0x20>(s3, s7),
            _mm256_permute2f128_ps::<0x31>(s0, s4),
            _mm256_permute2f128_ps::<0x31>(s1, s5),
            _mm256_permute2f128_ps::<0x31>(s2, s6),
            _mm256_permute2f128_ps::<0x31>(s3, s7),
        ]
    }

    /// [`super::chunk_sums`] for AVX2 without its checks: [`chunk_sums`]'s loop on 8
    /// lanes, its masked adds as blends (a blend keeps the sum's bits where a lane is off,
    /// as a masked add does), each neighbour's fields one [`Record`] load.
    ///
    /// # Safety
    /// AVX2; the bounds [`super::chunk_sums`] asserts, and one record per particle
    /// (neighbour indices need no bound: they are clamped to the last record).
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn chunk_sums_avx2(
        c: &SumConsts,
        f: &SumFields,
        records: &[Record],
        first: usize,
        list: &ChunkNeighbours,
        out: &mut [(Vec3, Vec3)],
    ) {
        let zero = _mm256_setzero_ps();
        let one = _mm256_set1_ps(1.0);
        let (vh, vk) = (_mm256_set1_ps(c.h), _mm256_set1_ps(c.stiffness));
        let (vrest, vfloor) = (_mm256_set1_ps(c.rest_density), _mm256_set1_ps(c.floor));
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let three = _mm256_set1_epi32(3);
        let last_record = records.len() - 1;
        // `max_ps` returns its second operand for a NaN, as `f32::max` returns the
        // non-NaN one.
        let pressure =
            |rho: __m256| _mm256_max_ps(_mm256_mul_ps(vk, _mm256_sub_ps(rho, vrest)), vfloor);
        let count = out.len();
        let offsets = list.offsets.as_ptr().cast::<i32>();
        let mut g = 0;
        while g < count {
            let left = count - g;
            let valid_i = _mm256_cmpgt_epi32(_mm256_set1_epi32(left as i32), lanes);
            let valid = _mm256_castsi256_ps(valid_i);
            // SAFETY: offsets g..=g + 8 are read only for valid lanes (offsets has
            // count + 1 entries).
            let (start, end) = unsafe {
                (
                    _mm256_maskload_epi32(offsets.add(g), valid_i),
                    _mm256_maskload_epi32(offsets.add(g + 1), valid_i),
                )
            };
            let len = _mm256_sub_epi32(end, start);
            // Each lane's list as a scalar range too: the neighbour indices are read one
            // by one to address the records.
            let mut from = [0u32; 8];
            let mut until = [0u32; 8];
            for l in 0..left.min(8) {
                (from[l], until[l]) = (list.offsets[g + l], list.offsets[g + l + 1]);
            }
            let most = (0..8).map(|l| until[l] - from[l]).max().unwrap_or(0);
            let i = _mm256_add_epi32(_mm256_set1_epi32((first + g) as i32), lanes);
            let i3 = _mm256_mullo_epi32(i, three);
            // SAFETY: particles first + g + l of valid lanes exist.
            let ([xi, yi, zi], [vxi, vyi, vzi], eos_i) = unsafe {
                (
                    gather3_avx2(f.positions, valid, i3),
                    gather3_avx2(f.velocities, valid, i3),
                    _mm256_maskload_ps(f.eos_density.as_ptr().add(first + g), valid_i),
                )
            };
            let p_i = pressure(eos_i);
            let (mut fpx, mut fpy, mut fpz) = (zero, zero, zero);
            let (mut fvx, mut fvy, mut fvz) = (zero, zero, zero);
            for t in 0..most as i32 {
                let m_i = _mm256_and_si256(valid_i, _mm256_cmpgt_epi32(len, _mm256_set1_epi32(t)));
                let m = _mm256_castsi256_ps(m_i);
                // A lane past its list reads record 0 (any record would do): its terms are
                // blended away.
                let rec = std::array::from_fn(|l| {
                    let at = from[l] + t as u32;
                    let j = if at < until[l] {
                        list.indices[at as usize] as usize
                    } else {
                        0
                    };
                    let j = j.min(last_record);
                    // SAFETY: j < records.len(); a record is 32-byte aligned.
                    unsafe { _mm256_load_ps(records.as_ptr().add(j).cast::<f32>()) }
                });
                let [xj, yj, zj, rho_j, vxj, vyj, vzj, eos_j] = transpose8(rec);
                let (dx, dy, dz) = (
                    _mm256_sub_ps(xi, xj),
                    _mm256_sub_ps(yi, yj),
                    _mm256_sub_ps(zi, zj),
                );
                let r2 = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                    _mm256_mul_ps(dz, dz),
                );
                let r = _mm256_sqrt_ps(r2);
                let inv_rho_j = _mm256_div_ps(one, rho_j);
                let q = _mm256_sub_ps(vh, r);
                // Coincident particles have no pressure direction; viscosity still acts.
                let apart = _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_GT_OQ>(r, zero));
                let p_j = pressure(eos_j);
                let s = _mm256_div_ps(
                    _mm256_mul_ps(
                        _mm256_mul_ps(_mm256_mul_ps(_mm256_add_ps(p_i, p_j), inv_rho_j), q),
                        q,
                    ),
                    r,
                );
                let add = |acc: __m256, term: __m256, on: __m256| {
                    _mm256_blendv_ps(acc, _mm256_add_ps(acc, term), on)
                };
                fpx = add(fpx, _mm256_mul_ps(dx, s), apart);
                fpy = add(fpy, _mm256_mul_ps(dy, s), apart);
                fpz = add(fpz, _mm256_mul_ps(dz, s), apart);
                let w = _mm256_mul_ps(q, inv_rho_j);
                fvx = add(fvx, _mm256_mul_ps(_mm256_sub_ps(vxj, vxi), w), m);
                fvy = add(fvy, _mm256_mul_ps(_mm256_sub_ps(vyj, vyi), w), m);
                fvz = add(fvz, _mm256_mul_ps(_mm256_sub_ps(vzj, vzi), w), m);
            }
            let mut lanes_out = [[0.0f32; 8]; 6];
            for (dst, v) in lanes_out.iter_mut().zip([fpx, fpy, fpz, fvx, fvy, fvz]) {
                // SAFETY: 8 floats fit the array.
                unsafe { _mm256_storeu_ps(dst.as_mut_ptr(), v) };
            }
            for (l, o) in out[g..].iter_mut().take(8).enumerate() {
                let a = |k: usize| lanes_out[k][l];
                *o = (Vec3::new(a(0), a(1), a(2)), Vec3::new(a(3), a(4), a(5)));
            }
            g += 8;
        }
    }
}
