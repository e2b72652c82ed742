//! Maps a simulation scene onto the renderer's scenery: the domain box becomes the tank,
//! obstacles keep their shapes, and the fluid's spacing sizes anchors and foam.

use glam::Vec3;

use super::{ObstacleShape, RenderScene};
use crate::engine::scene::{FluidParams, Obstacle, Scene};

impl RenderScene {
    /// The render scene of a simulation scene with resolved fluid parameters, e.g.
    /// `RenderScene::from_scene(sim.scene(), sim.fluid())`.
    pub fn from_scene(scene: &Scene, fluid: &FluidParams) -> RenderScene {
        let obstacles = scene
            .obstacles
            .iter()
            .map(|o| match *o {
                Obstacle::Box { min, max } => ObstacleShape::Box {
                    min: Vec3::from(min),
                    max: Vec3::from(max),
                },
                Obstacle::Sphere { center, radius } => ObstacleShape::Sphere {
                    center: Vec3::from(center),
                    radius,
                },
            })
            .collect();
        RenderScene {
            domain_min: Vec3::from(scene.domain.min),
            domain_max: Vec3::from(scene.domain.max),
            open_top: scene.domain.open_top,
            obstacles,
            particle_spacing: fluid.spacing,
        }
    }
}
