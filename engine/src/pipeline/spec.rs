//! What a frame is made into and how: the surface knobs, whether meshes carry speeds, the
//! camera and the style, and which outputs a caller wants.

use crate::render::{Camera, NamedView, RenderScene, Style};
use crate::surface::SurfaceParams;

/// Default image size of a [`CameraSpec::default`], pixels (width, height).
pub const DEFAULT_IMAGE_SIZE: (u32, u32) = (1280, 720);

/// How a frame is turned into a mesh and an image.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSpec {
    /// Surface extraction knobs (cell size, kernel radius, iso-level, smoothing, spray).
    pub surface: SurfaceParams,
    /// Whether meshes carry per-vertex fluid speeds, m/s (the `.glb` `_SPEED` attribute).
    pub speeds: bool,
    /// The camera images are seen from.
    pub camera: CameraSpec,
    /// The cartoon style images are drawn in.
    pub style: Style,
}

impl FrameSpec {
    /// The defaults for particles `spacing` metres apart: the surface's documented
    /// defaults, speeds on, the three-quarter view at [`DEFAULT_IMAGE_SIZE`], the default
    /// style.
    pub fn for_spacing(spacing: f32) -> FrameSpec {
        FrameSpec {
            surface: SurfaceParams::for_spacing(spacing),
            speeds: true,
            camera: CameraSpec::default(),
            style: Style::default(),
        }
    }
}

/// A camera: the scene's own shot, a named view fitted to the scene's frame box (its
/// shot's `frame`, or the tank), or a fixed one.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraSpec {
    /// The scene's own view (its `camera.view`, default three-quarter), fitted to its frame
    /// box, at `width × height` pixels: what a caller that names no camera gets.
    Scene {
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
    },
    /// A named view fitted to the scene's frame box, at `width × height` pixels.
    Named {
        /// Which view.
        view: NamedView,
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
    },
    /// A camera placed by the caller (its own size).
    Fixed(Camera),
}

impl Default for CameraSpec {
    /// The scene's own view at [`DEFAULT_IMAGE_SIZE`].
    fn default() -> CameraSpec {
        CameraSpec::Scene {
            width: DEFAULT_IMAGE_SIZE.0,
            height: DEFAULT_IMAGE_SIZE.1,
        }
    }
}

impl CameraSpec {
    /// The camera for a frame of `scene` (a named view is fitted to its frame box). Not
    /// validated here: rendering checks it, and [`Camera::validate`] names a bad field.
    pub fn resolve(&self, scene: &RenderScene) -> Camera {
        let (lo, hi) = scene.framed();
        match self {
            CameraSpec::Scene { width, height } => {
                Camera::named(scene.view, lo, hi, *width, *height)
            }
            CameraSpec::Named {
                view,
                width,
                height,
            } => Camera::named(*view, lo, hi, *width, *height),
            CameraSpec::Fixed(camera) => camera.clone(),
        }
    }
}

/// Which outputs to make of a frame. Anything past `particles` needs the surface mesh,
/// made once per frame and shared by the `.glb`, the image and the PNG.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Outputs {
    /// A copy of the frame's particles.
    pub particles: bool,
    /// The surface mesh.
    pub mesh: bool,
    /// The mesh as binary glTF bytes.
    pub glb: bool,
    /// The cartoon frame as an RGB image.
    pub image: bool,
    /// The cartoon frame as PNG bytes.
    pub png: bool,
}

impl Outputs {
    /// A copy of the particles only.
    pub const PARTICLES: Outputs = Outputs {
        particles: true,
        ..Outputs::NONE
    };
    /// The mesh only.
    pub const MESH: Outputs = Outputs {
        mesh: true,
        ..Outputs::NONE
    };
    /// `.glb` bytes only.
    pub const GLB: Outputs = Outputs {
        glb: true,
        ..Outputs::NONE
    };
    /// The image only.
    pub const IMAGE: Outputs = Outputs {
        image: true,
        ..Outputs::NONE
    };
    /// PNG bytes only.
    pub const PNG: Outputs = Outputs {
        png: true,
        ..Outputs::NONE
    };
    /// Nothing (drawing is a no-op).
    pub const NONE: Outputs = Outputs {
        particles: false,
        mesh: false,
        glb: false,
        image: false,
        png: false,
    };

    /// Both sets of outputs.
    pub const fn and(self, other: Outputs) -> Outputs {
        Outputs {
            particles: self.particles || other.particles,
            mesh: self.mesh || other.mesh,
            glb: self.glb || other.glb,
            image: self.image || other.image,
            png: self.png || other.png,
        }
    }

    /// Whether any output needs the surface mesh.
    pub fn needs_mesh(&self) -> bool {
        self.mesh || self.glb || self.needs_image()
    }

    /// Whether any output needs the rendered image.
    pub fn needs_image(&self) -> bool {
        self.image || self.png
    }
}
