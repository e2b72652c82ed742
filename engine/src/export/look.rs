//! How a `.glb` looks in a glTF viewer: a material from the style's palette and the
//! per-vertex speed as a colour ramp.
//!
//! The material is metallic-roughness PBR (not `KHR_materials_unlit`: Blender's importer
//! honours unlit as a flat emission, which hides the surface's shape). Its base colour is
//! the palette's middle water band. When the mesh carries speeds, `COLOR_0` ramps from that
//! water colour at [`GlbLook::rest_speed`] to the foam colour at [`GlbLook::foam_speed`]
//! (linear in speed, mixed in linear RGB), and the material's base colour factor is white:
//! glTF multiplies the base colour by `COLOR_0`, and a blue factor would darken the ramp
//! to blue² at rest and could never reach white. Either way a viewer shows blue water.

use glam::Vec3;

use crate::render::Style;

/// Metallic factor of the water material: water is a dielectric.
pub const METALLIC: f32 = 0.0;
/// Roughness factor of the water material: soft highlights that still show the shape.
pub const ROUGHNESS: f32 = 0.4;

/// The palette colours and speed ramp a `.glb` carries.
#[derive(Clone, Debug, PartialEq)]
pub struct GlbLook {
    water: Vec3,
    foam: Vec3,
    rest_speed: f32,
    foam_speed: f32,
}

impl Default for GlbLook {
    /// The look of [`Style::default`].
    fn default() -> Self {
        GlbLook::from_style(&Style::default())
    }
}

impl GlbLook {
    /// The look of `style`: its middle water band and foam colour; the ramp runs from
    /// `crest_speed` (where the renderer starts drawing white crests) to twice that, so
    /// water the renderer draws as blue bands stays blue. Expects a validated style.
    pub fn from_style(style: &Style) -> GlbLook {
        let bands = &style.palette.water;
        let water = bands.get(bands.len() / 2).copied().unwrap_or([0, 0, 255]);
        GlbLook {
            water: linear(water),
            foam: linear(style.palette.foam),
            rest_speed: style.crest_speed,
            foam_speed: 2.0 * style.crest_speed,
        }
    }

    /// Water colour, linear RGB in [0, 1]: the base colour of a mesh without speeds, and
    /// `COLOR_0` at rest.
    pub fn water(&self) -> Vec3 {
        self.water
    }

    /// Foam colour, linear RGB in [0, 1]: `COLOR_0` at and above [`GlbLook::foam_speed`].
    pub fn foam(&self) -> Vec3 {
        self.foam
    }

    /// Speed at and below which `COLOR_0` is the water colour, m/s.
    pub fn rest_speed(&self) -> f32 {
        self.rest_speed
    }

    /// Speed at and above which `COLOR_0` is the foam colour, m/s.
    pub fn foam_speed(&self) -> f32 {
        self.foam_speed
    }

    /// `COLOR_0` for a vertex moving at `speed` m/s: linear RGBA, 8-bit normalised.
    pub fn speed_colour(&self, speed: f32) -> [u8; 4] {
        let span = (self.foam_speed - self.rest_speed).max(f32::EPSILON);
        let t = ((speed - self.rest_speed) / span).clamp(0.0, 1.0);
        let c = self.water.lerp(self.foam, t);
        let byte = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        [byte(c.x), byte(c.y), byte(c.z), 255]
    }
}

/// An 8-bit sRGB colour in linear RGB (glTF's colour space for factors and `COLOR_0`).
pub fn linear(c: [u8; 3]) -> Vec3 {
    let channel = |v: u8| {
        let s = v as f32 / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    Vec3::new(channel(c[0]), channel(c[1]), channel(c[2]))
}
