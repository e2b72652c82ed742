//! Stable random draws: a splitmix64 hash of (seed, particle id, draw index).
//!
//! Every random choice the renderer makes (which particle carries a ripple, a stroke's
//! amplitude, a bubble's radius) is a pure function of the style seed, the particle's stable
//! id and the index of the draw. Nothing depends on the frame number, the particle order or
//! the thread, so a stroke keeps its shape from frame to frame and across thread counts.

/// One splitmix64 finaliser round: a bijective 64-bit mix.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A 64-bit hash of `(seed, id, index)`.
pub fn hash3(seed: u64, id: u32, index: u32) -> u64 {
    let a = splitmix64(seed);
    let b = splitmix64(a ^ u64::from(id));
    splitmix64(b ^ (u64::from(index) << 32 | 0x5151))
}

/// A uniform draw in `[0, 1)` keyed by `(seed, id, index)`.
pub fn unit(seed: u64, id: u32, index: u32) -> f32 {
    // 24 bits: exactly representable in an f32, so the draw is never rounded up to 1.
    (hash3(seed, id, index) >> 40) as f32 / (1u64 << 24) as f32
}

/// A uniform draw in `[lo, hi)` keyed by `(seed, id, index)`.
pub fn range(seed: u64, id: u32, index: u32, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * unit(seed, id, index)
}

/// Hermite smoothstep from `e0` to `e1` (either order), clamped to `[0, 1]`.
pub fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    if e0 == e1 {
        return if x < e0 { 0.0 } else { 1.0 };
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_stable_and_spread() {
        assert_eq!(hash3(7, 42, 3), hash3(7, 42, 3));
        assert_ne!(hash3(7, 42, 3), hash3(7, 42, 4));
        assert_ne!(hash3(7, 42, 3), hash3(8, 42, 3));
        let n = 10_000;
        let mean: f32 = (0..n).map(|i| unit(1, i, 0)).sum::<f32>() / n as f32;
        assert!((mean - 0.5).abs() < 0.02, "mean {mean}");
        assert!((0..n).all(|i| (0.0..1.0).contains(&unit(3, i, 1))));
    }

    #[test]
    fn smoothstep_clamps_and_reverses() {
        assert_eq!(smoothstep(0.0, 1.0, -1.0), 0.0);
        assert_eq!(smoothstep(0.0, 1.0, 2.0), 1.0);
        assert_eq!(smoothstep(1.0, 0.0, 0.0), 1.0);
        assert!((smoothstep(0.0, 2.0, 1.0) - 0.5).abs() < 1e-6);
    }
}
