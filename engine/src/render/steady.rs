//! Steady strokes: what a particle-borne stroke is drawn from is quantised, so still water
//! draws the same pixels frame after frame while moving water carries its strokes along.
//!
//! Water at rest is not still at the particle scale: a settled tank's particles jiggle by
//! a few hundredths of a pixel per frame and its surface normals by a little more. Drawn
//! from those inputs directly, every anti-aliased stroke edge changed a few levels every
//! frame. Snapped to a world grid about a pixel wide (the same world grid at any image
//! size) and with opacity in a few levels, a stroke changes only when its particle crosses
//! a grid line; moving water moves it by a step of about a pixel each time, which at the
//! speeds strokes are drawn at is below what the eye reads as steps.

use glam::Vec3;

use super::camera::View;
use super::style::REFERENCE_HEIGHT;

/// Anchor grid step, pixels of a [`REFERENCE_HEIGHT`]-row image at the camera's target.
const ANCHOR_STEP_PX: f32 = 1.5;
/// Opacity levels a stroke is drawn at (besides 0).
const ALPHA_LEVELS: f32 = 4.0;

/// The world grid step of stroke anchors for `view`, metres: [`ANCHOR_STEP_PX`] pixels at
/// the target distance of a [`REFERENCE_HEIGHT`]-row image, so it does not depend on the
/// image size.
pub(crate) fn anchor_step(view: &View) -> f32 {
    ANCHOR_STEP_PX * 2.0 * view.tan_y * view.target_distance / REFERENCE_HEIGHT
}

/// `p` on the grid of `step` metres.
pub(crate) fn snap(p: Vec3, step: f32) -> Vec3 {
    (p / step).round() * step
}

/// Opacity `a` in [0, 1] rounded to one of [`ALPHA_LEVELS`] levels (or 0).
pub(crate) fn alpha(a: f32) -> f32 {
    (a.clamp(0.0, 1.0) * ALPHA_LEVELS).round() / ALPHA_LEVELS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapping_is_idempotent_and_within_half_a_step() {
        let step = 0.003;
        for p in [Vec3::new(0.1234, -0.5, 0.0071), Vec3::splat(0.0015)] {
            let q = snap(p, step);
            assert_eq!(snap(q, step), q);
            assert!(
                (q - p).abs().max_element() <= 0.5 * step + 1e-7,
                "{p} -> {q}"
            );
        }
        assert_eq!(alpha(0.99), 1.0);
        assert_eq!(alpha(0.1), 0.0);
        assert_eq!(alpha(0.3), 0.25);
    }
}
