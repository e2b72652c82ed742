//! The drawing half of the pipeline: one frame's particles in, the outputs asked for out
//! (mesh, `.glb`, image, PNG), through render buffers kept from frame to frame. It works on
//! any particle snapshot, so a server session can keep one beside its simulation.

use std::time::{Duration, Instant};

use image::RgbImage;

use super::{FrameSpec, Outputs, PipelineError};
use crate::export::encode_glb;
use crate::mesh::Mesh;
use crate::render::{RenderScene, Renderer, encode_png};
use crate::scene::{FluidParams, Scene};
use crate::sim::{Particles, Simulation};
use crate::surface::extract;

/// One frame's particles and what places them: the tank and obstacles where they stand at
/// the frame's time, and the fluid's rest density (foam is density relative to it).
#[derive(Clone, Debug)]
pub struct FrameInput<'a> {
    /// The frame's particles.
    pub particles: &'a Particles,
    /// The scenery at the frame's time.
    pub scenery: RenderScene,
    /// Rest density of the fluid, kg/m³.
    pub rest_density: f32,
}

impl<'a> FrameInput<'a> {
    /// `particles` of a simulation of `scene` with resolved `fluid` parameters, at
    /// simulated time `time` (seconds; it places moving obstacles).
    pub fn new(
        particles: &'a Particles,
        scene: &Scene,
        fluid: &FluidParams,
        time: f64,
    ) -> FrameInput<'a> {
        FrameInput {
            particles,
            scenery: RenderScene::from_scene(scene, fluid, time),
            rest_density: fluid.rest_density,
        }
    }

    /// The simulation's current frame.
    pub fn of(sim: &'a Simulation) -> FrameInput<'a> {
        FrameInput::new(sim.particles(), sim.scene(), sim.fluid(), sim.time())
    }
}

/// Wall time of each stage of one drawn frame; zero for stages not run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Surface extraction.
    pub surface: Duration,
    /// `.glb` encoding.
    pub glb: Duration,
    /// Rendering the image.
    pub render: Duration,
    /// PNG encoding.
    pub png: Duration,
}

/// What a frame was made into: the outputs asked for, `None` for the others.
#[derive(Debug, Default)]
pub struct FrameOutputs {
    /// A copy of the particles.
    pub particles: Option<Particles>,
    /// The surface mesh (metres, z up).
    pub mesh: Option<Mesh>,
    /// The mesh as binary glTF.
    pub glb: Option<Vec<u8>>,
    /// The cartoon frame.
    pub image: Option<RgbImage>,
    /// The cartoon frame as PNG.
    pub png: Option<Vec<u8>>,
    /// How long each stage took.
    pub times: StageTimes,
}

/// Makes frames into meshes and images, keeping the [`Renderer`]'s G-buffer, scenery
/// layer and pixel memory between frames (the surface stage keeps its block buffers per
/// thread by itself). Same bytes as the stages called one by one with fresh buffers.
#[derive(Debug, Default)]
pub struct FrameRenderer {
    renderer: Renderer,
}

impl FrameRenderer {
    /// A renderer with no buffers yet (they are made by the first image).
    pub fn new() -> FrameRenderer {
        FrameRenderer::default()
    }

    /// Makes `want` of `input` as `spec` says. The mesh is extracted once and shared by
    /// the `.glb` and the image; an image only encoded to PNG goes back into the
    /// renderer's memory.
    pub fn draw(
        &mut self,
        input: &FrameInput<'_>,
        spec: &FrameSpec,
        want: Outputs,
    ) -> Result<FrameOutputs, PipelineError> {
        let mut out = FrameOutputs::default();
        let p = input.particles;
        if want.particles {
            out.particles = Some(p.clone());
        }
        if !want.needs_mesh() {
            return Ok(out);
        }
        let t = Instant::now();
        // Only the mesh and the `.glb` carry speeds; the image never reads them, and they
        // cost a second field pass over the vertices' edges.
        let carried = want.mesh || want.glb;
        let velocities = (spec.speeds && carried).then_some(p.velocity.as_slice());
        let mesh = extract(&p.position, velocities, &spec.surface)?;
        out.times.surface = t.elapsed();
        if want.glb {
            let t = Instant::now();
            out.glb = Some(encode_glb(&mesh)?);
            out.times.glb = t.elapsed();
        }
        if want.needs_image() {
            let t = Instant::now();
            let camera = spec.camera.resolve(&input.scenery);
            let image = self.renderer.render(
                &mesh,
                p,
                &input.scenery,
                &camera,
                &spec.style,
                input.rest_density,
            )?;
            out.times.render = t.elapsed();
            if want.png {
                let t = Instant::now();
                out.png = Some(encode_png(&image)?);
                out.times.png = t.elapsed();
            }
            if want.image {
                out.image = Some(image);
            } else {
                self.renderer.recycle(image);
            }
        }
        if want.mesh {
            out.mesh = Some(mesh);
        }
        Ok(out)
    }

    /// Hands back an image this renderer made, once the caller is done with it: the next
    /// frame of the same size paints into its memory instead of fresh pages.
    pub fn recycle(&mut self, image: RgbImage) {
        self.renderer.recycle(image);
    }
}
