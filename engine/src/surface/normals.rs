//! Vertex normals from the field gradient.
//!
//! The field falls from inside to outside, so the outward normal is the normalised negative
//! gradient. Gradients come from central differences at the grid points, interpolated
//! along the edge like the position; that needs the one-point halo each block stores.

use glam::{IVec3, Vec3};

use super::field::BlockField;

/// The central-difference gradient at stored point `l` of a block, in field units per
/// cell (the scale does not matter for a direction).
#[inline]
pub fn central_gradient(values: &[f32], l: IVec3) -> Vec3 {
    let d = |axis: IVec3| values[BlockField::at(l + axis)] - values[BlockField::at(l - axis)];
    Vec3::new(d(IVec3::X), d(IVec3::Y), d(IVec3::Z)) * 0.5
}

/// The unit outward normal for gradient `g`, or `fallback` (a unit vector) where the
/// gradient vanishes or is not finite.
#[inline]
pub fn outward(g: Vec3, fallback: Vec3) -> Vec3 {
    (-g).try_normalize().unwrap_or(fallback)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outward_points_down_the_gradient_and_is_unit() {
        let n = outward(Vec3::new(0.0, 0.0, 3.0), Vec3::X);
        assert!((n - Vec3::NEG_Z).length() < 1e-6);
        assert_eq!(outward(Vec3::ZERO, Vec3::X), Vec3::X);
        assert_eq!(outward(Vec3::splat(f32::NAN), Vec3::Y), Vec3::Y);
    }

    #[test]
    fn central_gradient_of_a_linear_field_is_exact() {
        let side = super::super::field::SIDE as i32;
        let mut values = vec![0.0; (side * side * side) as usize];
        for z in 0..side {
            for y in 0..side {
                for x in 0..side {
                    let i = BlockField::at(IVec3::new(x, y, z));
                    values[i] = 2.0 * x as f32 - y as f32 + 0.5 * z as f32;
                }
            }
        }
        let g = central_gradient(&values, IVec3::new(3, 4, 5));
        assert!((g - Vec3::new(2.0, -1.0, 0.5)).length() < 1e-5, "{g}");
    }
}
