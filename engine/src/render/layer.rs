//! The static scenery layer: the tank and obstacles rasterised and shaded once per camera,
//! scene and style, then reused by every frame that shares them.
//!
//! Scenery is drawn before the water, so a frame's G-buffer is this layer with the water
//! rasterised over it, and a pixel the water does not cover keeps the layer's colour.
//! Redrawing the big wall and floor triangles and shading their pixels was about half of a
//! frame's rasterising and most of its shading.

use super::camera::{Camera, View};
use super::outline::{self, OutlineParams};
use super::raster::{self, GBuffer};
use super::shade::{self, Shader};
use super::style::Style;
use super::{RenderScene, scenery, setup};

/// The scenery of one camera, scene and style, rasterised (unit normals) and shaded.
#[derive(Debug)]
pub(crate) struct SceneryLayer {
    camera: Camera,
    scene: RenderScene,
    style: Style,
    /// The scenery alone: what every frame's water is rasterised over.
    pub g: GBuffer,
    /// Its shaded colours (background included), 8-bit sRGB, row-major.
    pub colour: Vec<[u8; 3]>,
    /// Its one-pixel outline edge mask, when the style draws outlines.
    pub edges: Option<Vec<u16>>,
}

/// The scenery's triangles as a set-up part.
pub(crate) fn part(m: &scenery::SceneryMesh) -> setup::Part<'_> {
    setup::Part {
        positions: &m.positions,
        normals: &m.normals,
        indices: &m.indices,
        objects: &m.objects,
        two_sided: false,
        water: false,
    }
}

impl SceneryLayer {
    /// Rasterises and shades the scenery of `scene` seen through `camera` (whose derived
    /// projection is `view`) in `style`, shaded by `shader`.
    pub fn build(
        camera: &Camera,
        view: &View,
        scene: &RenderScene,
        style: &Style,
        shader: &Shader,
    ) -> SceneryLayer {
        let mesh = scenery::build(scene);
        let tris = setup::setup(view, &[part(&mesh)]);
        let mut g = GBuffer::new(camera.width as usize, camera.height as usize);
        raster::rasterize_into(&tris, &mut g);
        let colour = shade::shade(&g, view, shader);
        let edges = OutlineParams::new(style, g.height).map(|p| outline::edge_mask(&g, &p));
        SceneryLayer {
            camera: camera.clone(),
            scene: scene.clone(),
            style: style.clone(),
            g,
            colour,
            edges,
        }
    }

    /// Whether this layer is the one for `camera`, `scene` and `style`.
    pub fn is_for(&self, camera: &Camera, scene: &RenderScene, style: &Style) -> bool {
        self.camera == *camera && self.scene == *scene && self.style == *style
    }
}
