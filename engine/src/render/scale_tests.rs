//! Issue 16: the style scales with the image, so a frame reads the same at 640×360,
//! 1920×1080 and 3840×2160: outline and ripple widths measured as a fraction of the image
//! height agree across sizes.

use super::synthetic::{self, REST_DENSITY};
use super::*;

/// The ink a pass puts on the image, as a fraction of its area: the sum over pixels of
/// the largest channel change (in [0, 1]), which is linear in a line's coverage. Lines
/// scale in length with the image, so this is proportional to line width / image height.
pub(super) fn inked(with: &RgbImage, without: &RgbImage) -> f32 {
    let ink: u64 = with
        .pixels()
        .zip(without.pixels())
        .map(|(a, b)| (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0) as u64)
        .sum();
    ink as f32 / 255.0 / (with.width() * with.height()) as f32
}

/// Width / image height of outlines and of ripples at `h` rows (16:9).
fn widths_at(h: u32) -> (f32, f32) {
    let f = synthetic::calm_tank(160, 0.0);
    let cam = Camera::named(
        NamedView::ThreeQuarter,
        f.scene.domain_min,
        f.scene.domain_max,
        h * 16 / 9,
        h,
    );
    let draw = |s: &Style| {
        render_frame(&f.mesh, &f.particles, &f.scene, &cam, s, REST_DENSITY).expect("renders")
    };
    let bare = Style {
        ripples: false,
        crests: false,
        foam: false,
        curls: false,
        outline_width: 0.0,
        ..Style::default()
    };
    let outlines = Style {
        outline_width: Style::default().outline_width,
        ..bare.clone()
    };
    let ripples = Style {
        ripples: true,
        ..bare.clone()
    };
    let plain = draw(&bare);
    (
        inked(&draw(&outlines), &plain),
        inked(&draw(&ripples), &plain),
    )
}

#[test]
fn outline_and_ripple_widths_scale_with_the_image_height() {
    let sizes = [360, 1080, 2160];
    let measured: Vec<(f32, f32)> = sizes.iter().map(|&h| widths_at(h)).collect();
    eprintln!("inked fraction (outlines, ripples) at {sizes:?} rows: {measured:?}");
    for (name, pick) in [("outline", 0), ("ripple", 1)] {
        let v: Vec<f32> = measured
            .iter()
            .map(|m| if pick == 0 { m.0 } else { m.1 })
            .collect();
        let (lo, hi) = v
            .iter()
            .fold((f32::MAX, 0f32), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(lo > 0.0, "{name}s not drawn: {v:?}");
        assert!(
            hi / lo < 1.2,
            "{name} width / height differs across sizes: {v:?}"
        );
    }
}
