//! Cameras: look-at placement, named views fitted to a domain box, and the projection the
//! rasteriser and the stroke painters share.

use glam::{Mat4, Vec2, Vec3, Vec4};
use serde::{Deserialize, Serialize};

use super::{CameraProblem, RenderError};

/// Smallest accepted image side, pixels.
pub const MIN_SIDE: u32 = 16;
/// Largest accepted image side, pixels.
pub const MAX_SIDE: u32 = 4096;
/// Vertical field of view a camera may have, degrees, both ends excluded.
pub const FOV_RANGE_DEG: (f32, f32) = (1.0, 170.0);

/// A pinhole camera: where it is, what it looks at, and the image it makes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Eye position, metres, engine frame (z up).
    pub eye: Vec3,
    /// Point the camera looks at, metres.
    pub target: Vec3,
    /// Approximate up direction (need not be unit or orthogonal to the view direction).
    pub up: Vec3,
    /// Vertical field of view, degrees, in (1, 170).
    pub fov_y_deg: f32,
    /// Image width, pixels, in 16..=4096.
    pub width: u32,
    /// Image height, pixels, in 16..=4096.
    pub height: u32,
}

/// The named views every scene offers, computed from its domain box.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NamedView {
    /// From the −y side, slightly above the water: the tank as a cutaway.
    Front,
    /// From the −x −y corner, looking down about 30°: the default.
    #[default]
    ThreeQuarter,
    /// Straight down, +y up in the image.
    Top,
}

impl NamedView {
    /// Parses `front`, `three_quarter` (or `three-quarter`) and `top`.
    pub fn parse(name: &str) -> Option<NamedView> {
        match name {
            "front" => Some(NamedView::Front),
            "three_quarter" | "three-quarter" => Some(NamedView::ThreeQuarter),
            "top" => Some(NamedView::Top),
            _ => None,
        }
    }
}

/// Vertical field of view of the named views, degrees.
const NAMED_FOV_DEG: f32 = 35.0;
/// Fraction of the image half-width and half-height the domain box may fill.
const FIT_MARGIN: f32 = 0.9;

/// Distance from the box centre along `dir` (unit, towards the eye) at which every corner
/// of `lo..hi` lies inside the image, with a margin.
fn fit_distance(lo: Vec3, hi: Vec3, dir: Vec3, up: Vec3, width: u32, height: u32) -> f32 {
    let forward = -dir;
    let right = forward.cross(up).normalize();
    let up = right.cross(forward);
    let tan_y = (NAMED_FOV_DEG * 0.5).to_radians().tan() * FIT_MARGIN;
    let tan_x = tan_y * width as f32 / height.max(1) as f32;
    let center = (lo + hi) * 0.5;
    let mut dist = 1e-3f32;
    for i in 0..8 {
        let corner = Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        // The corner's depth from the eye is dist − o·dir; it must see its offsets within
        // the half-angles.
        let o = corner - center;
        let need = o.dot(dir) + (o.dot(right).abs() / tan_x).max(o.dot(up).abs() / tan_y);
        dist = dist.max(need);
    }
    dist
}

impl Camera {
    /// A named view that frames the box `domain_min..domain_max` (metres).
    pub fn named(
        view: NamedView,
        domain_min: Vec3,
        domain_max: Vec3,
        width: u32,
        height: u32,
    ) -> Camera {
        let center = (domain_min + domain_max) * 0.5;
        let (dir, up) = match view {
            NamedView::Front => (Vec3::new(0.0, -1.0, 0.42), Vec3::Z),
            NamedView::ThreeQuarter => (Vec3::new(-0.75, -1.0, 0.8), Vec3::Z),
            NamedView::Top => (Vec3::Z, Vec3::Y),
        };
        let dir = dir.normalize();
        let dist = fit_distance(domain_min, domain_max, dir, up, width, height);
        Camera {
            eye: center + dir * dist,
            target: center,
            up,
            fov_y_deg: NAMED_FOV_DEG,
            width,
            height,
        }
    }

    /// Checks sizes (naming the offending field), field of view and placement.
    pub fn validate(&self) -> Result<(), RenderError> {
        for (field, value) in [("width", self.width), ("height", self.height)] {
            if !(MIN_SIDE..=MAX_SIDE).contains(&value) {
                return Err(RenderError::ImageSize {
                    field,
                    value,
                    min: MIN_SIDE,
                    max: MAX_SIDE,
                });
            }
        }
        let (min, max) = FOV_RANGE_DEG;
        if !(self.fov_y_deg > min && self.fov_y_deg < max) {
            return Err(RenderError::Camera(CameraProblem::FieldOfView {
                value: self.fov_y_deg,
                min,
                max,
            }));
        }
        let finite = self.eye.is_finite() && self.target.is_finite() && self.up.is_finite();
        let forward = self.target - self.eye;
        if !finite || forward.length() < 1e-6 {
            return Err(RenderError::Camera(CameraProblem::EyeAtTarget));
        }
        if forward.normalize().cross(self.up).length() < 1e-4 {
            return Err(RenderError::Camera(CameraProblem::UpAlongView));
        }
        Ok(())
    }

    /// The derived projection; call after [`Camera::validate`].
    pub(crate) fn view(&self) -> View {
        let forward = (self.target - self.eye).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        let width = self.width as f32;
        let height = self.height as f32;
        let aspect = width / height;
        let tan_y = (self.fov_y_deg.to_radians() * 0.5).tan();
        // Near plane a small fraction of the viewing distance: close enough for any scene in
        // front of the camera, far enough to keep depth precise.
        let near = ((self.target - self.eye).length() * 0.01).max(1e-4);
        // Rows of world → clip: x and y scaled so the image edges land on ±w, w the depth
        // along the view direction (z is unused: the z-buffer keeps 1/w).
        let row = |axis: Vec3, scale: f32| (axis * scale).extend(-axis.dot(self.eye) * scale);
        let view_proj = Mat4::from_cols(
            row(right, 1.0 / (tan_y * aspect)),
            row(up, 1.0 / tan_y),
            row(forward, 1.0),
            row(forward, 1.0),
        )
        .transpose();
        View {
            view_proj,
            eye: self.eye,
            forward,
            right,
            up,
            tan_x: tan_y * aspect,
            tan_y,
            width,
            height,
            near,
            focal_px: height * 0.5 / tan_y,
            target_distance: (self.target - self.eye).length(),
        }
    }
}

/// A camera's derived projection, shared by the rasteriser and the stroke painters.
#[derive(Clone, Debug)]
pub(crate) struct View {
    /// World → clip transform; clip w is the view depth along `forward`, metres.
    pub view_proj: Mat4,
    /// Eye position, metres.
    pub eye: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit image-right direction.
    pub right: Vec3,
    /// Unit image-up direction.
    pub up: Vec3,
    /// Tangent of half the horizontal field of view.
    pub tan_x: f32,
    /// Tangent of half the vertical field of view.
    pub tan_y: f32,
    /// Image width, pixels.
    pub width: f32,
    /// Image height, pixels.
    pub height: f32,
    /// Near clipping distance, metres.
    pub near: f32,
    /// Pixels per metre at view depth 1 m.
    pub focal_px: f32,
    /// Distance from the eye to the camera's target, metres.
    pub target_distance: f32,
}

impl View {
    /// Clip coordinates of a world point.
    pub fn clip(&self, p: Vec3) -> Vec4 {
        self.view_proj * p.extend(1.0)
    }

    /// Screen position (pixels, y down, pixel centres at +0.5) of a clip point with w > 0.
    pub fn clip_to_screen(&self, c: Vec4) -> Vec2 {
        let inv_w = 1.0 / c.w;
        Vec2::new(
            (c.x * inv_w * 0.5 + 0.5) * self.width,
            (0.5 - c.y * inv_w * 0.5) * self.height,
        )
    }

    /// Screen position and view depth (metres) of a world point in front of the near plane.
    pub fn project(&self, p: Vec3) -> Option<(Vec2, f32)> {
        let c = self.clip(p);
        (c.w > self.near).then(|| (self.clip_to_screen(c), c.w))
    }

    /// The world point at screen position `s` (pixels) and view depth `w` (metres).
    pub fn unproject(&self, s: Vec2, w: f32) -> Vec3 {
        let nx = s.x / self.width * 2.0 - 1.0;
        let ny = 1.0 - s.y / self.height * 2.0;
        let ray = self.forward + self.right * (nx * self.tan_x) + self.up * (ny * self.tan_y);
        self.eye + ray * w
    }

    /// Unit direction from the point seen at screen position `s` back to the eye.
    pub fn to_eye(&self, s: Vec2) -> Vec3 {
        let nx = s.x / self.width * 2.0 - 1.0;
        let ny = 1.0 - s.y / self.height * 2.0;
        -(self.forward + self.right * (nx * self.tan_x) + self.up * (ny * self.tan_y)).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(width: u32, height: u32) -> Camera {
        Camera::named(NamedView::Front, Vec3::ZERO, Vec3::ONE, width, height)
    }

    #[test]
    fn sizes_outside_range_are_refused_naming_the_field() {
        for (w, h, field) in [(15, 100, "width"), (100, 4097, "height"), (0, 0, "width")] {
            let err = cam(w, h).validate().expect_err("size must be refused");
            assert!(err.to_string().contains(field), "{err}");
        }
        assert!(cam(16, 4096).validate().is_ok());
    }

    #[test]
    fn project_and_unproject_round_trip() {
        let camera = cam(320, 200);
        camera.validate().expect("valid");
        let view = camera.view();
        let p = Vec3::new(0.3, 0.6, 0.2);
        let (s, w) = view.project(p).expect("in front");
        assert!((view.unproject(s, w) - p).length() < 1e-4);
        let (c, _) = view.project(Vec3::splat(0.5)).expect("centre visible");
        assert!((c - Vec2::new(160.0, 100.0)).length() < 1e-3, "{c}");
    }

    #[test]
    fn named_views_see_the_whole_domain() {
        for v in [NamedView::Front, NamedView::ThreeQuarter, NamedView::Top] {
            let view = Camera::named(v, Vec3::ZERO, Vec3::new(2.0, 1.0, 1.0), 640, 360).view();
            for i in 0..8 {
                let corner = Vec3::new((i & 1) as f32 * 2.0, (i >> 1 & 1) as f32, (i >> 2) as f32);
                let (s, _) = view.project(corner).expect("in front");
                assert!(
                    s.x > -1.0 && s.x < 641.0 && s.y > -1.0 && s.y < 361.0,
                    "{v:?} {s}"
                );
            }
        }
    }
}
