//! The cartoon renderer: water mesh, particles and scenery in, an RGB frame out, on the CPU
//! and byte-identical at any thread count.
//!
//! A frame is made in passes: set up triangles (`setup`), rasterise them into a G-buffer
//! (`raster`), shade flat toon bands (`shade`), paint ripples on calm water (`ripples`),
//! draw outlines (`outline`), then crests and foam as outlined blobs (`crests`, `foam`,
//! `draw`). Strokes hang on particles by stable id (`anchor`, `hash`) and are drawn from
//! quantised inputs, so still water draws the same pixels every frame (`steady`). Call a
//! [`Renderer`] (buffers kept between frames) or [`render_frame`] (one frame), then
//! [`encode_png`]; [`crate::pipeline`] does all of it from a simulation.

mod anchor;
pub mod camera;
mod crests;
mod curls;
mod draw;
mod error;
mod foam;
#[cfg(test)]
mod foam_tests;
mod from_scene;
mod hash;
mod layer;
mod outline;
#[cfg(test)]
mod outline_ref;
pub mod png;
mod raster;
#[cfg(test)]
mod reference;
#[cfg(test)]
mod reuse_tests;
mod ripples;
#[cfg(test)]
mod scale_tests;
mod scenery;
mod setup;
mod shade;
mod steady;
#[cfg(test)]
mod steady_tests;
pub mod style;
#[cfg(any(test, feature = "test-support"))]
pub mod synthetic;
#[cfg(test)]
mod tests;
mod tri;

use glam::Vec3;
use image::RgbImage;
use serde::{Deserialize, Serialize};

pub use camera::{Camera, FOV_RANGE_DEG, MAX_SIDE, MIN_SIDE, NamedView};
pub use error::{
    CameraProblem, MeshProblem, ParticlesProblem, RenderError, SceneProblem, StyleProblem,
};
pub use png::encode_png;
pub use style::{Palette, Style};

use crate::mesh::Mesh;
use crate::sim::Particles;

/// A solid the water flows around.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleShape {
    /// An axis-aligned box, corners in metres.
    Box {
        /// Lowest corner, metres.
        min: Vec3,
        /// Highest corner, metres.
        max: Vec3,
    },
    /// A sphere, metres.
    Sphere {
        /// Centre, metres.
        center: Vec3,
        /// Radius, metres.
        radius: f32,
    },
    /// A slope across the tank in y: the solid under the line from `from` to `to` in the
    /// (x, z) plane, between their x, down to the floor (as the scene's `ramp`).
    Ramp {
        /// (x, z) of the line's low-x end, metres.
        from: [f32; 2],
        /// (x, z) of its high-x end, metres (larger x than `from`).
        to: [f32; 2],
    },
}

/// The scenery of a frame: the tank (domain box) and its obstacles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderScene {
    /// Lowest corner of the tank, metres.
    pub domain_min: Vec3,
    /// Highest corner of the tank, metres.
    pub domain_max: Vec3,
    /// No lid on the tank.
    pub open_top: bool,
    /// Solids inside the tank.
    pub obstacles: Vec<ObstacleShape>,
    /// Particle spacing, metres: sets how far under the surface anchors may lie and foam
    /// blob sizes.
    pub particle_spacing: f32,
    /// The view a [`CameraSpec::Scene`](crate::pipeline::CameraSpec::Scene) takes: the
    /// scene's own (its `camera.view`).
    pub view: NamedView,
    /// The box, metres (lowest and highest corner), named views fit in the image; `None`:
    /// the tank.
    pub frame: Option<(Vec3, Vec3)>,
}

impl RenderScene {
    /// The box named views fit in the image, metres: the scene's shot frame, or the tank.
    pub fn framed(&self) -> (Vec3, Vec3) {
        self.frame.unwrap_or((self.domain_min, self.domain_max))
    }

    /// The domain's largest side, metres: the unit of style lengths in domain units.
    pub fn extent(&self) -> f32 {
        (self.domain_max - self.domain_min).max_element()
    }

    /// Checks the box, spacing and obstacles.
    pub fn validate(&self) -> Result<(), RenderError> {
        let size = self.domain_max - self.domain_min;
        if !(self.domain_min.is_finite() && size.is_finite() && size.min_element() > 0.0) {
            return Err(RenderError::Scene(SceneProblem::EmptyDomain));
        }
        if !(self.particle_spacing.is_finite() && self.particle_spacing > 0.0) {
            return Err(RenderError::Scene(SceneProblem::Spacing {
                value: self.particle_spacing,
            }));
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let ok = match *o {
                ObstacleShape::Box { min, max } => {
                    min.is_finite() && (max - min).min_element() > 0.0
                }
                ObstacleShape::Sphere { center, radius } => center.is_finite() && radius > 0.0,
                ObstacleShape::Ramp { from, to } => {
                    from.iter().chain(&to).all(|c| c.is_finite()) && to[0] > from[0]
                }
            };
            if !ok {
                return Err(RenderError::Scene(SceneProblem::Obstacle { index: i }));
            }
        }
        Ok(())
    }
}

fn validate_inputs(
    mesh: &Mesh,
    particles: &Particles,
    rest_density: f32,
) -> Result<(), RenderError> {
    let nv = mesh.positions.len();
    if mesh.normals.len() != nv {
        return Err(RenderError::Mesh(MeshProblem::NormalCount {
            normals: mesh.normals.len(),
            positions: nv,
        }));
    }
    if let Some(t) = mesh
        .indices
        .iter()
        .position(|t| t.iter().any(|&i| i as usize >= nv))
    {
        return Err(RenderError::Mesh(MeshProblem::IndexOutOfRange {
            triangle: t,
            vertices: nv,
        }));
    }
    let n = particles.position.len();
    let (velocity, density, id) = (
        particles.velocity.len(),
        particles.density.len(),
        particles.id.len(),
    );
    if [velocity, density, id] != [n; 3] {
        return Err(RenderError::Particles(ParticlesProblem::Lengths {
            position: n,
            velocity,
            density,
            id,
        }));
    }
    if !(rest_density.is_finite() && rest_density > 0.0) {
        return Err(RenderError::Particles(ParticlesProblem::RestDensity {
            value: rest_density,
        }));
    }
    Ok(())
}

/// How far under the visible surface an anchor particle or a stroke may lie, in particle
/// spacings: a surface particle sits about half a spacing to a spacing under the mesh.
const SURFACE_TOLERANCE: f32 = 1.5;

/// Renders one cartoon frame of `mesh` (the water surface) with its `particles` (anchors for
/// ripples and crests, and foam), in `scene`, seen by `camera`, drawn in `style`.
/// `rest_density` is the fluid's rest density, kg/m³ (foam is density relative to it).
///
/// For one frame: scenery and water are rasterised together, which is cheaper than building
/// a [`Renderer`]'s scenery layer that no later frame reuses. Same image as a [`Renderer`].
pub fn render_frame(
    mesh: &Mesh,
    particles: &Particles,
    scene: &RenderScene,
    camera: &Camera,
    style: &Style,
    rest_density: f32,
) -> Result<RgbImage, RenderError> {
    let inputs = Inputs {
        mesh,
        particles,
        scene,
        camera,
        style,
        rest_density,
    };
    let outlines = |g: &raster::GBuffer, c: &mut [[u8; 3]], s: &shade::Shader, p: &_| {
        outline::draw_outlines(g, c, s, p, None)
    };
    let colour = render_direct(&inputs, &outlines)?;
    Ok(to_image(
        colour.into_flattened(),
        camera.width,
        camera.height,
    ))
}

/// A renderer that keeps its buffers between frames: its G-buffer, so a session or a
/// render job does not reallocate (and page-fault in) ~20 MB per 1280×720 frame, and the
/// scenery layer (tank and obstacles rasterised and shaded) while camera, scene and style
/// stay the same. Same images as [`render_frame`].
#[derive(Debug, Default)]
pub struct Renderer {
    g: Option<raster::GBuffer>,
    layer: Option<layer::SceneryLayer>,
    /// Whether `g` holds `layer` with one frame's water over it (so restoring the layer
    /// means restoring the water's pixels only).
    g_over_layer: bool,
    /// A finished frame's pixels handed back by [`Renderer::recycle`], painted into next.
    spare: Option<Vec<u8>>,
    /// Triangle set-up memory, refilled every frame.
    setup: setup::SetupBuffers,
}

impl Renderer {
    /// A renderer with no buffers yet.
    pub fn new() -> Renderer {
        Renderer::default()
    }

    /// Renders one frame; see [`render_frame`] for the arguments.
    pub fn render(
        &mut self,
        mesh: &Mesh,
        particles: &Particles,
        scene: &RenderScene,
        camera: &Camera,
        style: &Style,
        rest_density: f32,
    ) -> Result<RgbImage, RenderError> {
        let inputs = Inputs {
            mesh,
            particles,
            scene,
            camera,
            style,
            rest_density,
        };
        let colour = self.render_into(&inputs)?;
        Ok(to_image(colour, camera.width, camera.height))
    }

    /// Hands back an image this renderer made, once it is encoded: the next frame of the
    /// same size paints into its memory instead of fresh pages (faulting in 2.7 MB at
    /// 1280×720 cost about a millisecond).
    pub fn recycle(&mut self, image: RgbImage) {
        self.spare = Some(image.into_raw());
    }

    /// All passes: the water over the (cached) scenery layer, then strokes and blobs.
    fn render_into(&mut self, inputs: &Inputs<'_>) -> Result<Vec<u8>, RenderError> {
        let Inputs {
            mesh,
            scene,
            camera,
            style,
            ..
        } = *inputs;
        validate(inputs)?;
        let view = camera.view();
        let (w, h) = (camera.width as usize, camera.height as usize);
        let shader = shade::Shader::new(style, scene.extent());
        if !matches!(&self.layer, Some(l) if l.is_for(camera, scene, style)) {
            let built = layer::SceneryLayer::build(camera, &view, scene, style, &shader);
            self.layer = Some(built);
            self.g_over_layer = false;
        }
        let layer = self.layer.as_ref().expect("layer was just built");
        if !matches!(&self.g, Some(g) if (g.width, g.height) == (w, h)) {
            self.g = Some(raster::GBuffer::new(w, h));
            self.g_over_layer = false;
        }
        let g = self.g.as_mut().expect("G-buffer was just made");
        let tris = setup::setup_into(&view, &[water_part(mesh)], &mut self.setup);
        raster::rasterize_over(tris, &layer.g, g, !self.g_over_layer);
        self.g_over_layer = true;
        let mut buf = match self.spare.take() {
            Some(b) if b.len() == w * h * 3 => b,
            _ => vec![0; w * h * 3],
        };
        let colour: &mut [[u8; 3]] = bytemuck::cast_slice_mut(&mut buf);
        shade::shade_over(g, &view, &shader, &layer.colour, colour);
        let edges = layer.edges.as_deref();
        let outlines = |g: &raster::GBuffer, c: &mut [[u8; 3]], s: &shade::Shader, p: &_| {
            outline::draw_outlines(g, c, s, p, edges)
        };
        paint(inputs, &view, &shader, g, colour, &outlines);
        Ok(buf)
    }
}

/// The arguments of one frame.
struct Inputs<'a> {
    mesh: &'a Mesh,
    particles: &'a Particles,
    scene: &'a RenderScene,
    camera: &'a Camera,
    style: &'a Style,
    rest_density: f32,
}

/// All passes of [`render_frame`] through a fresh [`Renderer`]; also returns the G-buffer
/// (tests look at it).
#[cfg(test)]
fn render_passes(
    mesh: &Mesh,
    particles: &Particles,
    scene: &RenderScene,
    camera: &Camera,
    style: &Style,
    rest_density: f32,
) -> Result<(Vec<[u8; 3]>, raster::GBuffer), RenderError> {
    let inputs = Inputs {
        mesh,
        particles,
        scene,
        camera,
        style,
        rest_density,
    };
    let mut r = Renderer::new();
    let colour = bytemuck::cast_slice(&r.render_into(&inputs)?).to_vec();
    Ok((colour, r.g.expect("render_into leaves its G-buffer")))
}

/// The obviously-right frame the [`Renderer`] is tested against: scenery and water set up
/// and rasterised together into a fresh G-buffer, every pixel shaded, outlines by
/// whole-image passes; no layer, no reuse.
#[cfg(test)]
fn render_reference(
    mesh: &Mesh,
    particles: &Particles,
    scene: &RenderScene,
    camera: &Camera,
    style: &Style,
    rest_density: f32,
) -> Result<Vec<[u8; 3]>, RenderError> {
    let inputs = Inputs {
        mesh,
        particles,
        scene,
        camera,
        style,
        rest_density,
    };
    render_direct(&inputs, &outline_ref::draw_outlines_reference)
}

/// A frame without a layer: scenery and water set up and rasterised together into a fresh
/// G-buffer, every pixel shaded, outlines by `outlines`.
fn render_direct(
    inputs: &Inputs<'_>,
    outlines: OutlinePass<'_>,
) -> Result<Vec<[u8; 3]>, RenderError> {
    validate(inputs)?;
    let Inputs {
        mesh,
        scene,
        camera,
        style,
        ..
    } = *inputs;
    let view = camera.view();
    let scenery = scenery::build(scene);
    let tris = setup::setup(&view, &[layer::part(&scenery), water_part(mesh)]);
    let mut g = raster::GBuffer::new(camera.width as usize, camera.height as usize);
    raster::rasterize_into(&tris, &mut g);
    let shader = shade::Shader::new(style, scene.extent());
    let mut colour = shade::shade(&g, &view, &shader);
    paint(inputs, &view, &shader, &g, &mut colour, outlines);
    Ok(colour)
}

/// Checks every input of a frame.
fn validate(inputs: &Inputs<'_>) -> Result<(), RenderError> {
    inputs.camera.validate()?;
    inputs.style.validate()?;
    inputs.scene.validate()?;
    validate_inputs(inputs.mesh, inputs.particles, inputs.rest_density)
}

/// The water mesh as a set-up part: two-sided, so its back faces give the thickness band.
fn water_part(mesh: &Mesh) -> setup::Part<'_> {
    setup::Part {
        positions: &mesh.positions,
        normals: &mesh.normals,
        indices: &mesh.indices,
        objects: &[raster::object::WATER],
        two_sided: true,
        water: true,
    }
}

/// How outlines are drawn onto a shaded frame.
type OutlinePass<'a> =
    &'a dyn Fn(&raster::GBuffer, &mut [[u8; 3]], &shade::Shader, &outline::OutlineParams);

/// The passes after shading: ripples, outlines (by `outlines`), then crests and foam.
fn paint(
    inputs: &Inputs<'_>,
    view: &camera::View,
    shader: &shade::Shader,
    g: &raster::GBuffer,
    colour: &mut [[u8; 3]],
    outlines: OutlinePass<'_>,
) {
    let Inputs {
        particles,
        scene,
        style,
        rest_density,
        ..
    } = *inputs;
    let extent = scene.extent();
    let tolerance = SURFACE_TOLERANCE * scene.particle_spacing;
    let anchors = anchor::surface_anchors(particles, g, view, tolerance);
    let mut canvas = draw::Canvas { colour, g };
    if style.ripples {
        let spacing = scene.particle_spacing;
        ripples::draw_ripples(&mut canvas, &anchors, view, style, extent, spacing);
    }
    if let Some(p) = outline::OutlineParams::new(style, g.height) {
        outlines(g, canvas.colour, shader, &p);
    }
    let spacing = scene.particle_spacing;
    let bulk = (style.crests || style.curls || style.foam)
        .then(|| foam::Bulk::new(particles, rest_density, style.foam_density_ratio, spacing));
    let mut discs = Vec::new();
    if let (true, Some(bulk)) = (style.crests, &bulk) {
        crests::crest_discs(&anchors, bulk, view, style, (extent, spacing), &mut discs);
    }
    if let (true, Some(bulk)) = (style.foam, &bulk) {
        let sizes = (spacing, rest_density);
        foam::foam_discs(particles, (g, bulk), view, style, sizes, &mut discs);
        foam::contact_discs(&anchors, view, style, scene, &mut discs);
    }
    let line = shader.base(raster::object::WATER) * style.outline_darken;
    let ring = (0.5 * style.outline_width * style::Style::px_scale(g.height)).max(0.5);
    let fill = style::rgb(style.palette.foam);
    let test = draw::DepthTest {
        tolerance,
        water_only: false,
    };
    if !discs.is_empty() {
        draw::blobs(&mut canvas, &discs, ring, fill, line, test);
    }
    if let (true, Some(bulk)) = (style.curls, &bulk) {
        let curls = curls::crest_curls(&anchors, (g, bulk, scene), view, style);
        let width = style.curl_width * style::Style::px_scale(g.height);
        let mut circles = Vec::new();
        for c in &curls {
            // White under the ink: the curl reads on dark water and on foam.
            for (w, colour) in [(width + 2.0 * ring, fill), (width, line)] {
                let pts: Vec<draw::StrokePoint> = c
                    .line
                    .iter()
                    .map(|p| draw::StrokePoint {
                        half: p.half * w,
                        ..*p
                    })
                    .collect();
                draw::stroke(&mut canvas, &pts, colour, 1.0, test);
            }
            circles.extend_from_slice(&c.circles);
        }
        if !circles.is_empty() {
            draw::blobs(&mut canvas, &circles, ring, fill, line, test);
        }
    }
}

/// The painted frame as an image (a move, not a copy).
fn to_image(colour: Vec<u8>, width: u32, height: u32) -> RgbImage {
    // The buffer is exactly width·height pixels by construction.
    RgbImage::from_raw(width, height, colour).unwrap_or_else(|| RgbImage::new(width, height))
}
