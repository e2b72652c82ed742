//! Which vector instructions the SPH passes use: the widest this CPU has, AVX-512F, then
//! AVX2, then none, capped by the `TOONWATER_SIMD` environment variable (`scalar` or
//! `avx2`; read once per process) so that a bench or a test can time or check a narrower
//! path on the same machine.
//!
//! Every level computes the scalar path's bits (the same operations in its order, no fused
//! multiply-add): the level changes the speed only, and tests hold each level equal to the
//! scalar one.

use std::sync::OnceLock;

/// A vector instruction set the passes have a path for, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Simd {
    /// One element at a time: the reference.
    Scalar,
    /// 8 f32 lanes (AVX2 with POPCNT).
    Avx2,
    /// 16 f32 lanes (AVX-512F with POPCNT).
    Avx512,
}

impl Simd {
    /// The widest level this CPU runs, capped by `TOONWATER_SIMD`.
    pub(crate) fn detect() -> Self {
        static LEVEL: OnceLock<Simd> = OnceLock::new();
        *LEVEL.get_or_init(|| {
            let cap = match std::env::var("TOONWATER_SIMD").as_deref() {
                Ok("scalar") => Self::Scalar,
                Ok("avx2") => Self::Avx2,
                _ => Self::Avx512,
            };
            Self::supported()
                .iter()
                .copied()
                .filter(|&l| l <= cap)
                .max()
                .unwrap_or(Self::Scalar)
        })
    }

    /// Every level this CPU runs, the scalar one included, narrowest first (what the tests
    /// compare).
    pub(crate) fn supported() -> &'static [Self] {
        static LEVELS: OnceLock<Vec<Simd>> = OnceLock::new();
        LEVELS.get_or_init(|| {
            let mut levels = vec![Self::Scalar];
            #[cfg(target_arch = "x86_64")]
            {
                use std::arch::is_x86_feature_detected as has;
                if has!("avx2") && has!("popcnt") {
                    levels.push(Self::Avx2);
                }
                if has!("avx512f") && has!("popcnt") {
                    levels.push(Self::Avx512);
                }
            }
            levels
        })
    }

    /// Whether this CPU runs the level. Cheap (one load once detected): the vector passes
    /// check it on every call.
    #[inline]
    pub(crate) fn available(self) -> bool {
        static MASK: OnceLock<u8> = OnceLock::new();
        let mask = MASK.get_or_init(|| {
            Self::supported()
                .iter()
                .fold(0, |m, &l| m | (1u8 << l as u8))
        });
        mask & (1 << self as u8) != 0
    }
}
