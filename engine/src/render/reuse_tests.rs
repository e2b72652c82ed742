//! The fast paths of a frame agree with the obviously-right one byte for byte: a
//! [`Renderer`] reusing its scenery layer and G-buffer over a sequence of changing frames,
//! cameras and styles, [`render_frame`], and the banded outlines against the whole-image
//! passes.

use super::synthetic::{self, REST_DENSITY, SyntheticFrame};
use super::*;

fn reference(f: &SyntheticFrame, cam: &Camera, style: &Style) -> Vec<[u8; 3]> {
    render_reference(&f.mesh, &f.particles, &f.scene, cam, style, REST_DENSITY).expect("renders")
}

fn reused(r: &mut Renderer, f: &SyntheticFrame, cam: &Camera, style: &Style) -> Vec<[u8; 3]> {
    let img = r
        .render(&f.mesh, &f.particles, &f.scene, cam, style, REST_DENSITY)
        .expect("renders");
    let out = img.as_raw().chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    // The next frame paints over this one's pixels: nothing of them may show through.
    r.recycle(img);
    out
}

#[test]
fn a_reused_renderer_paints_exactly_the_reference_frames() {
    // Water that moves (so last frame's water pixels must be restored), a camera change
    // and back (a new layer, then the old one rebuilt), wide outlines, a different tank.
    let wide = Style {
        outline_width: 5.0,
        ..Style::default()
    };
    let frames = [0.2, 0.45, 0.7].map(|t| synthetic::dam_break(90, t));
    let drop = synthetic::drop(90);
    let cam = |f: &SyntheticFrame, v: NamedView| {
        Camera::named(v, f.scene.domain_min, f.scene.domain_max, 200, 120)
    };
    let three = cam(&frames[0], NamedView::ThreeQuarter);
    let front = cam(&frames[0], NamedView::Front);
    let plain = Style::default();
    let mut r = Renderer::new();
    let steps: Vec<(&SyntheticFrame, &Camera, &Style)> = vec![
        (&frames[0], &three, &plain),
        (&frames[1], &three, &plain),
        (&frames[2], &three, &plain),
        (&frames[0], &three, &plain),
        (&frames[1], &front, &plain),
        (&frames[2], &three, &wide),
        (&frames[0], &three, &wide),
        (&drop, &three, &plain),
        (&frames[1], &three, &plain),
    ];
    for (k, (f, c, s)) in steps.into_iter().enumerate() {
        let got = reused(&mut r, f, c, s);
        assert!(
            got == reference(f, c, s),
            "frame {k} differs from the reference"
        );
    }
}

#[test]
fn banded_outlines_equal_the_whole_image_passes_at_any_width() {
    let f = synthetic::dam_break(120, 0.45);
    // 75 rows: the last outline band is partial.
    let cam = Camera::named(
        NamedView::ThreeQuarter,
        f.scene.domain_min,
        f.scene.domain_max,
        160,
        75,
    );
    let view = cam.view();
    let scenery = scenery::build(&f.scene);
    let parts = [layer::part(&scenery), water_part(&f.mesh)];
    let g = raster::rasterize(&setup::setup(&view, &parts), 160, 75);
    for width in [1.0, 2.0, 3.0, 5.0, 8.0] {
        let style = Style {
            outline_width: width,
            ..Style::default()
        };
        let shader = shade::Shader::new(&style, f.scene.extent());
        let p = outline::OutlineParams::new(&style, 720).expect("outlines on");
        let base = shade::shade(&g, &view, &shader);
        let (mut fast, mut slow) = (base.clone(), base.clone());
        outline::draw_outlines(&g, &mut fast, &shader, &p, None);
        outline_ref::draw_outlines_reference(&g, &mut slow, &shader, &p);
        assert!(fast != base, "width {width}: no outline drawn");
        assert!(fast == slow, "width {width}: banded outlines differ");
    }
}

#[test]
fn reused_setup_buffers_give_the_fresh_setup() {
    // A big mesh (many chunks), then smaller ones in buffers it left dirty, then big again.
    let big = synthetic::dam_break(200, 0.45);
    let small = synthetic::drop(90);
    let mut buffers = setup::SetupBuffers::default();
    for (k, f) in [&big, &small, &big, &small].into_iter().enumerate() {
        let cam = Camera::named(
            NamedView::ThreeQuarter,
            f.scene.domain_min,
            f.scene.domain_max,
            320,
            200,
        );
        let view = cam.view();
        let scenery = scenery::build(&f.scene);
        let parts = [layer::part(&scenery), water_part(&f.mesh)];
        let fresh = setup::setup(&view, &parts);
        assert!(
            fresh.len() > 1 || k % 2 == 1,
            "the big mesh spans one chunk only"
        );
        let reused = setup::setup_into(&view, &parts, &mut buffers);
        assert!(reused == &fresh[..], "step {k}: reused set-up differs");
    }
}
