//! Wave crests: the paper's skeleton of two cycloids, `x = A(θ − sin θ)`, `y = B cos θ`,
//! with randomly sized circles along it, where the water is fast or rising.
//!
//! With θ in [−π, π] a cycloid rises to a cusp at θ = 0: a pointed crest with concave
//! flanks. The upper cycloid carries the larger circles, a smaller one under it the
//! smaller; drawn as one outlined union, the circles read as a foaming crest. Crests are
//! billboards on the surface point above their particle, leaning the way the water moves.

use glam::Vec2;

use super::anchor::Anchor;
use super::camera::View;
use super::draw::Disc;
use super::foam::Bulk;
use super::hash::{range, smoothstep, unit};
use super::style::Style;

/// Circles per cycloid.
const CIRCLES: u32 = 11;
/// Draw index of the "does this particle carry a crest" draw; the shape uses later ones.
const SALT: u32 = 0x2000;
/// How far the crest leans forward at its top, as a fraction of its height.
const LEAN: f32 = 0.7;

/// Skeleton point `k` of `CIRCLES` on a cycloid of half-width `a·π` and height `b`, screen
/// pixels relative to the crest base, y down, facing +x.
pub(crate) fn cycloid_point(a: f32, b: f32, k: u32) -> Vec2 {
    let theta = std::f32::consts::PI * (2.0 * k as f32 / (CIRCLES - 1) as f32 - 1.0);
    let x = a * (theta - theta.sin());
    let y = b * theta.cos();
    // Lean the top forward, like a breaking wave.
    Vec2::new(x + LEAN * (y + b), -y)
}

/// Opacity of a crest on anchor `a`: fast water, rising motion counted double.
fn crest_alpha(a: &Anchor, crest_speed: f32) -> f32 {
    let energy = a.velocity.length() + a.velocity.z.max(0.0);
    a.visibility * smoothstep(crest_speed, 1.5 * crest_speed, energy)
}

/// The anchors of `anchors` that carry a drawn crest, with its opacity.
pub(crate) fn drawn_crests<'a>(
    anchors: &'a [Anchor],
    style: &'a Style,
    extent: f32,
    spacing: f32,
) -> impl Iterator<Item = (&'a Anchor, f32)> + 'a {
    let chance = Style::per_particle(style.crest_density, spacing, extent);
    anchors
        .iter()
        .filter(move |a| unit(style.seed, a.id, SALT) < chance)
        .map(|a| (a, crest_alpha(a, style.crest_speed)))
        .filter(|&(_, alpha)| alpha >= 0.02)
}

/// The discs of the crests on `anchors` that have no bulk water over them, appended to
/// `out`.
pub(crate) fn crest_discs(
    anchors: &[Anchor],
    bulk: &Bulk,
    view: &View,
    style: &Style,
    (extent, spacing): (f32, f32),
    out: &mut Vec<Disc>,
) {
    let s = style.seed;
    for (a, alpha) in drawn_crests(anchors, style, extent, spacing) {
        // A cutaway face deep in the water is no crest, however fast it runs.
        if bulk.buried(a.position) {
            continue;
        }
        let px_per_m = view.focal_px / a.depth;
        let width = style.crest_size * extent * range(s, a.id, SALT + 1, 0.7, 1.3) * px_per_m;
        // Which way the crest faces on screen: the screen direction of the flow.
        let ahead = view
            .project(a.surface + a.velocity * 0.05)
            .map(|(p, _)| p.x - a.screen.x);
        let facing = match ahead {
            Some(dx) if dx.abs() > 0.5 => dx.signum(),
            _ => {
                if unit(s, a.id, SALT + 2) < 0.5 {
                    -1.0
                } else {
                    1.0
                }
            }
        };
        // Fade in by growing from nothing, at full opacity: a faint outlined blob reads
        // as a grey ghost.
        let (grow, alpha) = (alpha, 1.0);
        let big_a = width / std::f32::consts::TAU;
        let big_b = width * range(s, a.id, SALT + 3, 0.15, 0.22);
        let skeletons = [
            (big_a, big_b, Vec2::ZERO, (0.06, 0.12)),
            (
                0.75 * big_a,
                0.55 * big_b,
                Vec2::new(0.0, 0.6 * big_b),
                (0.05, 0.08),
            ),
        ];
        for (c, (ca, cb, offset, (r0, r1))) in skeletons.into_iter().enumerate() {
            for k in 0..CIRCLES {
                let draw = SALT + 16 + c as u32 * CIRCLES + k;
                let p = cycloid_point(ca, cb, k) + offset;
                out.push(Disc {
                    c: a.screen + Vec2::new(facing * p.x, p.y),
                    r: grow * (width * range(s, a.id, draw, r0, r1)).max(0.8),
                    // Crests stand on the surface: lift them by half their size so the water
                    // under their base does not cut them.
                    depth: a.depth - 0.5 * width / px_per_m,
                    alpha,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycloid_skeleton_peaks_at_its_cusp() {
        let (a, b) = (10.0, 4.0);
        let pts: Vec<Vec2> = (0..CIRCLES).map(|k| cycloid_point(a, b, k)).collect();
        let mid = pts[(CIRCLES / 2) as usize];
        // The cusp (θ = 0) is the highest point, y = −B on screen, leaned forward by 2B·LEAN.
        assert!(
            (mid - Vec2::new(LEAN * 2.0 * b, -b)).length() < 1e-4,
            "{mid}"
        );
        assert!(pts.iter().all(|p| p.y >= mid.y - 1e-4));
        // Ends at θ = ±π: x = ±Aπ, y = +B (down on screen).
        let end = pts[(CIRCLES - 1) as usize];
        assert!(
            (end - Vec2::new(a * std::f32::consts::PI, b)).length() < 1e-3,
            "{end}"
        );
    }
}
