//! Ripples: the paper's perturbed sine strokes on calm, upward-facing water.
//!
//! Each stroke is `y = y0 + (A+ΔA) sin((ω+Δω)(x−x0) + Δφ)` for `0 ≤ x − x0 ≤ θ_rand`, laid in
//! the horizontal plane through the surface point above its anchor particle, with `x` along
//! the image's horizontal so ripples read as hand-drawn wiggles. ΔA, Δω, Δφ and θ_rand are
//! drawn per particle id; the stroke fades with speed, tilt and depth under the surface.
//! Anchor and opacity are quantised (`steady`), so a ripple on still water stays put.

use glam::{Quat, Vec3};

use super::anchor::Anchor;
use super::camera::View;
use super::draw::{Canvas, DepthTest, StrokePoint, stroke};
use super::hash::{range, smoothstep, unit};
use super::steady;
use super::style::{Style, rgb};

/// Points per ripple stroke.
const POINTS: usize = 17;
/// Draw index of the "does this particle carry a ripple" draw; the shape uses the next ones.
const SALT: u32 = 0x1000;
/// Normal z where ripples start to show, and where they are fully shown.
const UP: (f32, f32) = (0.7, 0.9);

/// Shape of one ripple, drawn from its particle id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RippleShape {
    /// Stroke length θ_rand, metres.
    pub length: f32,
    /// Amplitude A + ΔA, metres.
    pub amplitude: f32,
    /// Angular frequency ω + Δω, radians per metre.
    pub omega: f32,
    /// Phase Δφ, radians.
    pub phase: f32,
    /// Turn of the stroke about the vertical from the image horizontal, radians.
    pub turn: f32,
}

impl RippleShape {
    /// The draws for particle `id`; `extent` is the domain's largest side, metres.
    pub fn draw(style: &Style, id: u32, extent: f32) -> RippleShape {
        let s = style.seed;
        let [lo, hi] = style.ripple_length;
        let length = range(s, id, SALT + 1, lo, hi) * extent;
        let a = style.ripple_amplitude * extent;
        // ω makes 1.5 periods over the stroke; Δω ±⅓ of it.
        let omega = std::f32::consts::TAU * 1.5 / length;
        RippleShape {
            length,
            amplitude: a + a * range(s, id, SALT + 2, -0.4, 0.4),
            omega: omega + omega * range(s, id, SALT + 3, -0.33, 0.33),
            phase: range(s, id, SALT + 4, 0.0, std::f32::consts::TAU),
            turn: range(s, id, SALT + 5, -0.3, 0.3),
        }
    }

    /// World points of the stroke centred on `at`, `x` along the horizontal `across`.
    pub fn points(&self, at: Vec3, across: Vec3) -> [Vec3; POINTS] {
        let t = Quat::from_rotation_z(self.turn) * across;
        let b = Vec3::Z.cross(t);
        let x0 = -0.5 * self.length;
        std::array::from_fn(|k| {
            let x = self.length * k as f32 / (POINTS - 1) as f32;
            let y = self.amplitude * (self.omega * x + self.phase).sin();
            at + t * (x0 + x) + b * y
        })
    }
}

/// Opacity of a ripple on anchor `a`: calm, upward-facing and at the surface, in a few
/// levels.
fn ripple_alpha(a: &Anchor, calm_speed: f32) -> f32 {
    let calm = 1.0 - smoothstep(calm_speed, 2.0 * calm_speed, a.velocity.length());
    steady::alpha(a.visibility * calm * smoothstep(UP.0, UP.1, a.normal.z))
}

/// Where the ripple of anchor `a` is centred: its particle on the anchor grid of `step`
/// metres, lifted by half a particle spacing `spacing` (metres) towards the surface it
/// lies under.
pub(crate) fn ripple_centre(a: &Anchor, step: f32, spacing: f32) -> Vec3 {
    steady::snap(a.position, step) + Vec3::Z * (0.5 * spacing)
}

/// The ids and opacities of the ripples drawn on `anchors`.
pub(crate) fn drawn_ripples<'a>(
    anchors: &'a [Anchor],
    style: &'a Style,
    extent: f32,
    spacing: f32,
) -> impl Iterator<Item = (&'a Anchor, f32)> + 'a {
    let chance = Style::per_particle(style.ripple_density, spacing, extent);
    anchors
        .iter()
        .filter(move |a| unit(style.seed, a.id, SALT) < chance)
        .map(|a| (a, ripple_alpha(a, style.calm_speed)))
        .filter(|&(_, alpha)| alpha > 0.0)
}

/// Paints the ripples of `anchors` (in id order, so overlaps paint the same every frame).
pub(crate) fn draw_ripples(
    canvas: &mut Canvas<'_>,
    anchors: &[Anchor],
    view: &View,
    style: &Style,
    extent: f32,
    spacing: f32,
) {
    let tolerance = super::SURFACE_TOLERANCE * spacing;
    let step = steady::anchor_step(view);
    let across = view.right.with_z(0.0).normalize_or(Vec3::X);
    let colour = rgb(style.palette.ripple);
    let width = style.ripple_width * Style::px_scale(canvas.g.height);
    let test = DepthTest {
        tolerance,
        water_only: true,
    };
    for (a, alpha) in drawn_ripples(anchors, style, extent, spacing) {
        let at = ripple_centre(a, step, spacing);
        let world = RippleShape::draw(style, a.id, extent).points(at, across);
        let mut pts = Vec::with_capacity(POINTS);
        for (k, p) in world.iter().enumerate() {
            let Some((s, depth)) = view.project(*p) else {
                break;
            };
            // Tapered like a brush: thin ends, full width in the middle.
            let u = k as f32 / (POINTS - 1) as f32;
            let half = 0.5 * width * (0.3 + 0.7 * (u * std::f32::consts::PI).sin());
            pts.push(StrokePoint { s, depth, half });
        }
        if pts.len() == POINTS {
            stroke(canvas, &pts, colour, alpha, test);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ripple_follows_the_paper_formula() {
        let style = Style::default();
        let shape = RippleShape::draw(&style, 77, 1.0);
        assert_eq!(
            shape,
            RippleShape::draw(&style, 77, 1.0),
            "draws are keyed by id"
        );
        assert_ne!(shape, RippleShape::draw(&style, 78, 1.0));
        let [lo, hi] = style.ripple_length;
        assert!((lo..hi).contains(&shape.length));
        let pts = shape.points(Vec3::ZERO, Vec3::X);
        let t = Quat::from_rotation_z(shape.turn) * Vec3::X;
        let b = Vec3::Z.cross(t);
        for (k, p) in pts.iter().enumerate() {
            let x = p.dot(t) + 0.5 * shape.length;
            let y = shape.amplitude * (shape.omega * x + shape.phase).sin();
            assert!((p.dot(b) - y).abs() < 1e-5, "point {k} off the sine");
            assert!(
                (-1e-5..=shape.length + 1e-5).contains(&x),
                "point {k} off the stroke"
            );
        }
    }
}
