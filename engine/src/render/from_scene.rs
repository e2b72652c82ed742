//! Maps a simulation scene onto the renderer's scenery: the domain box becomes the tank,
//! obstacles keep their shapes (moving ones where they are at the frame's time), and the
//! fluid's spacing sizes anchors and foam, and the scene's shot picks the default view and
//! the box named views frame.

use glam::Vec3;

use super::{ObstacleShape, RenderScene};
use crate::scene::{FluidParams, Obstacle, Scene};

impl RenderScene {
    /// The render scene of a simulation scene with resolved fluid parameters at simulated
    /// time `time` (seconds; it places moving obstacles), e.g.
    /// `RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time())`.
    pub fn from_scene(scene: &Scene, fluid: &FluidParams, time: f64) -> RenderScene {
        let obstacles = scene
            .obstacles
            .iter()
            .map(|o| match o.at_time(time) {
                Obstacle::Box { min, max, .. } => ObstacleShape::Box {
                    min: Vec3::from(min),
                    max: Vec3::from(max),
                },
                Obstacle::Sphere { center, radius, .. } => ObstacleShape::Sphere {
                    center: Vec3::from(center),
                    radius,
                },
                Obstacle::Ramp { from, to, .. } => ObstacleShape::Ramp { from, to },
            })
            .collect();
        let shot = scene.camera.as_ref();
        RenderScene {
            domain_min: Vec3::from(scene.domain.min),
            domain_max: Vec3::from(scene.domain.max),
            open_top: scene.domain.open_top,
            obstacles,
            particle_spacing: fluid.spacing,
            view: shot.map(|c| c.view).unwrap_or_default(),
            frame: shot
                .and_then(|c| c.frame)
                .map(|f| (Vec3::from(f.min), Vec3::from(f.max))),
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use crate::pipeline::CameraSpec;
    use crate::render::{Camera, NamedView, RenderScene};
    use crate::scene::{Limits, Scene, validate};

    fn scene(camera: serde_json::Value) -> Scene {
        let mut doc = serde_json::json!({
            "domain": { "min": [0.0, 0.0, 0.0], "max": [2.0, 0.2, 0.6] },
            "fluid": { "particle_spacing": 0.02, "kernel_ratio": 2.0 },
            "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.4, 0.2, 0.3] }]
        });
        if !camera.is_null() {
            doc["camera"] = camera;
        }
        serde_json::from_value(doc).expect("parses")
    }

    /// A scene's shot sets the view a caller naming none gets and the box every named view
    /// fits; without one, the three-quarter view fits the tank, as before shots existed.
    #[test]
    fn the_scene_s_shot_picks_the_default_view_and_the_framed_box() {
        let (w, h) = (640, 360);
        let of = |s: &Scene| {
            let valid = validate(s, &Limits::default()).expect("valid");
            RenderScene::from_scene(s, &valid.fluid, 0.0)
        };
        let plain = of(&scene(serde_json::Value::Null));
        let (lo, hi) = (Vec3::ZERO, Vec3::new(2.0, 0.2, 0.6));
        let scene_cam = CameraSpec::Scene {
            width: w,
            height: h,
        };
        assert_eq!(
            scene_cam.resolve(&plain),
            Camera::named(NamedView::ThreeQuarter, lo, hi, w, h)
        );
        let shot = of(&scene(serde_json::json!({
            "view": "front",
            "frame": { "min": [0.5, 0.0, 0.0], "max": [1.0, 0.2, 0.3] }
        })));
        let (flo, fhi) = (Vec3::new(0.5, 0.0, 0.0), Vec3::new(1.0, 0.2, 0.3));
        assert_eq!(
            scene_cam.resolve(&shot),
            Camera::named(NamedView::Front, flo, fhi, w, h)
        );
        let top = CameraSpec::Named {
            view: NamedView::Top,
            width: w,
            height: h,
        };
        assert_eq!(
            top.resolve(&shot),
            Camera::named(NamedView::Top, flo, fhi, w, h)
        );
        // The framed shot is nearer than the whole tank's.
        let near = scene_cam.resolve(&shot);
        let far = Camera::named(NamedView::Front, lo, hi, w, h);
        assert!((near.eye - near.target).length() < 0.6 * (far.eye - far.target).length());
    }
}
