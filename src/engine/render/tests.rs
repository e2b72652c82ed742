//! End-to-end renderer tests on synthetic frames: determinism, coherence, strokes that
//! follow the flow, golden images, and the preview writer.

use image::RgbImage;

use super::synthetic::{self, REST_DENSITY, SyntheticFrame};
use super::*;

fn render(f: &SyntheticFrame, view: NamedView, w: u32, h: u32, style: &Style) -> RgbImage {
    let camera = Camera::named(view, f.scene.domain_min, f.scene.domain_max, w, h);
    render_frame(&f.mesh, &f.particles, &f.scene, &camera, style, REST_DENSITY).expect("renders")
}

/// Writes preview frames to `out/` for looking at:
/// `cargo test --release render::tests::write_previews -- --ignored`.
#[test]
#[ignore]
fn write_previews() {
    std::fs::create_dir_all("out").expect("out dir");
    let style = Style::default();
    let frames = [
        ("calm", synthetic::calm_tank(200, 0.0)),
        ("dam", synthetic::dam_break(200, 0.45)),
        ("drop", synthetic::drop(200)),
    ];
    for (name, f) in &frames {
        for view in [NamedView::Front, NamedView::ThreeQuarter, NamedView::Top] {
            let img = render(f, view, 960, 540, &style);
            let png = encode_png(&img).expect("png");
            std::fs::write(format!("out/{name}_{view:?}.png"), png).expect("write");
        }
    }
}
