//! The frame pipeline: simulate → surface → render → encode, wired once.
//!
//! A [`FramePipeline`] owns a [`Simulation`] and a [`FrameRenderer`] (render buffers kept
//! from frame to frame) and, per frame, makes what it is asked for ([`Outputs`]): a copy of
//! the particles, the surface mesh and its `.glb` bytes, the cartoon image and its PNG
//! bytes, as its [`FrameSpec`] says (surface knobs, speeds, camera, style).
//!
//! Advancing and drawing are separate calls, so a caller can draw a frame while the next
//! one simulates ([`FramePipeline::draw_and_advance`]), and a [`FrameRenderer`] works on
//! any snapshot of particles ([`FrameInput`]), so a server keeps one per session and draws
//! copied-out frames without holding the simulation. Every output is the same bytes as the
//! stages called one by one.
//!
//! ```
//! use toonwater_engine::pipeline::{CameraSpec, FramePipeline, Outputs};
//! use toonwater_engine::render::NamedView;
//! use toonwater_engine::scene::{Limits, preset};
//!
//! let scene = preset("drop").expect("a built-in preset");
//! let mut pipeline = FramePipeline::from_scene(&scene, &Limits::default())?;
//! pipeline.spec_mut().camera = CameraSpec::Named {
//!     view: NamedView::Front,
//!     width: 160,
//!     height: 90,
//! };
//! pipeline.advance()?;
//! let out = pipeline.draw(Outputs::GLB.and(Outputs::PNG))?;
//! assert_eq!(&out.glb.expect("asked for")[..4], b"glTF");
//! assert_eq!(&out.png.expect("asked for")[1..4], b"PNG");
//! assert!(out.mesh.is_none(), "not asked for");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod frame;
mod spec;
#[cfg(test)]
mod tests;

use std::time::{Duration, Instant};

use image::RgbImage;

pub use error::PipelineError;
pub use frame::{FrameInput, FrameOutputs, FrameRenderer, StageTimes};
pub use spec::{CameraSpec, DEFAULT_IMAGE_SIZE, FrameSpec, Outputs};

use crate::render::Camera;
use crate::scene::{Limits, Scene, SceneError};
use crate::sim::{FrameReport, Particles, SimError, Simulation};

/// A simulation with its frame workspaces: advance it, and draw each frame into the
/// outputs asked for.
#[derive(Debug)]
pub struct FramePipeline {
    sim: Simulation,
    spec: FrameSpec,
    renderer: FrameRenderer,
}

impl FramePipeline {
    /// A pipeline over `sim` with the default [`FrameSpec`] for its particle spacing.
    pub fn new(sim: Simulation) -> FramePipeline {
        FramePipeline {
            spec: FrameSpec::for_spacing(sim.fluid().spacing),
            sim,
            renderer: FrameRenderer::new(),
        }
    }

    /// Validates `scene` against `limits` and builds its simulation's pipeline.
    pub fn from_scene(scene: &Scene, limits: &Limits) -> Result<FramePipeline, SceneError> {
        Ok(FramePipeline::new(Simulation::from_scene(scene, limits)?))
    }

    /// The same pipeline making frames as `spec` says.
    pub fn with_spec(mut self, spec: FrameSpec) -> FramePipeline {
        self.spec = spec;
        self
    }

    /// How frames are made.
    pub fn spec(&self) -> &FrameSpec {
        &self.spec
    }

    /// How frames are made, to change.
    pub fn spec_mut(&mut self) -> &mut FrameSpec {
        &mut self.spec
    }

    /// The simulation.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The simulation, given back.
    pub fn into_simulation(self) -> Simulation {
        self.sim
    }

    /// The current frame number (0 is the initial state).
    pub fn frame(&self) -> u64 {
        self.sim.frame()
    }

    /// The current frame's particles.
    pub fn particles(&self) -> &Particles {
        self.sim.particles()
    }

    /// The camera images are seen from, resolved for this scene (not validated).
    pub fn camera(&self) -> Camera {
        self.spec.camera.resolve(&FrameInput::of(&self.sim).scenery)
    }

    /// Simulates one frame.
    pub fn advance(&mut self) -> Result<FrameReport, SimError> {
        self.sim.step_frame()
    }

    /// Simulates up to frame `frame` (nothing if it is already there or past).
    pub fn advance_to(&mut self, frame: u64) -> Result<(), SimError> {
        while self.sim.frame() < frame {
            self.sim.step_frame()?;
        }
        Ok(())
    }

    /// Makes `want` of the current frame.
    pub fn draw(&mut self, want: Outputs) -> Result<FrameOutputs, PipelineError> {
        let input = FrameInput::of(&self.sim);
        self.renderer.draw(&input, &self.spec, want)
    }

    /// Makes `want` of the current frame while the next one simulates (when `advance`):
    /// the frame is drawn from a copy of its particles, so the serial parts of each stage
    /// overlap the other's parallel loops. Each is deterministic on its own, so the bytes
    /// are those of [`FramePipeline::draw`] then [`FramePipeline::advance`]. Returns the
    /// outputs and the step's wall time (zero without `advance`); a drawing error comes
    /// before a step error.
    pub fn draw_and_advance(
        &mut self,
        want: Outputs,
        advance: bool,
    ) -> Result<(FrameOutputs, Duration), PipelineError> {
        if !advance {
            return Ok((self.draw(want)?, Duration::ZERO));
        }
        let particles = self.sim.particles().clone();
        let (sim, renderer, spec) = (&mut self.sim, &mut self.renderer, &self.spec);
        let input = FrameInput::new(&particles, sim.scene(), sim.fluid(), sim.time());
        // The copy is the particles output, if one was asked for.
        let drawn_want = Outputs {
            particles: false,
            ..want
        };
        let draw = || renderer.draw(&input, spec, drawn_want);
        let step = || {
            let t = Instant::now();
            sim.step_frame().map(|_| t.elapsed())
        };
        let (drawn, stepped) = rayon::join(draw, step);
        let mut outputs = drawn?;
        let stepped = stepped?;
        if want.particles {
            outputs.particles = Some(particles);
        }
        Ok((outputs, stepped))
    }

    /// Hands back an image this pipeline made, once the caller is done with it (e.g.
    /// encoded it on another thread): the next frame paints into its memory.
    pub fn recycle(&mut self, image: RgbImage) {
        self.renderer.recycle(image);
    }
}
