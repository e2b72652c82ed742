//! Toon shading: flat colour bands from the palette, a hard specular highlight, a rim band
//! near silhouettes, a shallow band where the water is thin, and the background gradient.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::camera::View;
use super::draw::pack;
use super::raster::{GBuffer, object};
use super::style::{Style, rgb};

/// Shading constants derived once per frame from a style.
pub(crate) struct Shader {
    light: Vec3,
    water: Vec<Vec3>,
    thresholds: Vec<f32>,
    shallow: Vec3,
    shallow_thickness: f32,
    shallow_mix: f32,
    highlight: Vec3,
    rim: Vec3,
    spec: f32,
    rim_threshold: f32,
    floor: Vec3,
    wall: Vec3,
    obstacle: Vec3,
    bg_top: Vec3,
    bg_bottom: Vec3,
}

/// Scenery shadow band: N·L below this is drawn darker.
const SCENERY_SHADOW_NDL: f32 = 0.25;
/// Brightness of the scenery shadow band.
const SCENERY_SHADOW: f32 = 0.8;

impl Shader {
    /// `extent` is the domain's largest side, metres (the unit of `shallow_thickness`).
    pub fn new(style: &Style, extent: f32) -> Shader {
        let p = &style.palette;
        Shader {
            light: Vec3::from(style.light_dir).normalize(),
            water: p.water.iter().map(|&c| rgb(c)).collect(),
            thresholds: style.band_thresholds.clone(),
            shallow: rgb(p.water_shallow),
            shallow_thickness: style.shallow_thickness * extent,
            shallow_mix: style.shallow_mix,
            highlight: rgb(p.highlight),
            rim: rgb(p.rim),
            spec: style.specular_threshold,
            rim_threshold: style.rim_threshold,
            floor: rgb(p.floor),
            wall: rgb(p.wall),
            obstacle: rgb(p.obstacle),
            bg_top: rgb(p.background_top),
            bg_bottom: rgb(p.background_bottom),
        }
    }

    /// The flat base colour of an object: what its outline darkens.
    pub fn base(&self, obj: u8) -> Vec3 {
        match obj {
            object::NONE => self.bg_bottom,
            object::WATER => self.water[0],
            object::FLOOR => self.floor,
            o if o < object::OBSTACLE => self.wall,
            _ => self.obstacle,
        }
    }

    fn water(&self, n: Vec3, v: Vec3, thickness: f32) -> Vec3 {
        let h = (self.light + v).normalize_or_zero();
        if n.dot(h) > self.spec {
            return self.highlight;
        }
        if n.dot(v) < self.rim_threshold {
            return self.rim;
        }
        let ndl = n.dot(self.light);
        let band = self.thresholds.iter().filter(|&&t| ndl > t).count();
        let c = self.water[band];
        if thickness < self.shallow_thickness {
            c.lerp(self.shallow, self.shallow_mix)
        } else {
            c
        }
    }

    fn scenery(&self, obj: u8, n: Vec3, v: Vec3) -> Vec3 {
        let base = self.base(obj);
        if obj >= object::OBSTACLE && n.dot((self.light + v).normalize_or_zero()) > 0.97 {
            return base.lerp(self.highlight, 0.6);
        }
        if n.dot(self.light) < SCENERY_SHADOW_NDL {
            base * SCENERY_SHADOW
        } else {
            base
        }
    }

    /// Colour of the surface at pixel `i`, screen position `s`.
    fn pixel(&self, g: &GBuffer, view: &View, i: usize, s: Vec2) -> Vec3 {
        let obj = g.object[i];
        let n = g.normal(i);
        let v = view.to_eye(s);
        if obj == object::WATER {
            let back = g.water_back[i];
            let thickness = if back > 0.0 {
                1.0 / back - 1.0 / g.inv_w[i]
            } else {
                f32::INFINITY
            };
            self.water(n, v, thickness)
        } else {
            self.scenery(obj, n, v)
        }
    }
}

/// Shades every pixel of `g`: 8-bit sRGB, row-major.
pub(crate) fn shade(g: &GBuffer, view: &View, shader: &Shader) -> Vec<[u8; 3]> {
    let mut out = vec![[0u8; 3]; g.width * g.height];
    out.par_chunks_mut(g.width)
        .enumerate()
        .for_each(|(y, row)| {
            let sy = y as f32 + 0.5;
            let background = pack(shader.bg_top.lerp(shader.bg_bottom, sy / g.height as f32));
            let objects = &g.object[y * g.width..(y + 1) * g.width];
            for (x, (c, &o)) in row.iter_mut().zip(objects).enumerate() {
                *c = if o == object::NONE {
                    background
                } else {
                    pack(shader.pixel(g, view, y * g.width + x, Vec2::new(x as f32 + 0.5, sy)))
                };
            }
        });
    out
}

/// Shades `g` over `base`, the shaded scenery layer `g` was rasterised over
/// ([`super::raster::rasterize_over`]): a pixel water did not cover holds the layer's exact
/// G-buffer values, so its colour is the layer's; only water pixels are shaded. The same
/// colours as [`shade`], into `out`.
pub(crate) fn shade_over(
    g: &GBuffer,
    view: &View,
    shader: &Shader,
    base: &[[u8; 3]],
    out: &mut [[u8; 3]],
) {
    out.par_chunks_mut(g.width)
        .zip(base.par_chunks(g.width))
        .enumerate()
        .for_each(|(y, (row, base))| {
            row.copy_from_slice(base);
            let sy = y as f32 + 0.5;
            let objects = &g.object[y * g.width..(y + 1) * g.width];
            for (x, (c, &o)) in row.iter_mut().zip(objects).enumerate() {
                if o == object::WATER {
                    *c =
                        pack(shader.pixel(g, view, y * g.width + x, Vec2::new(x as f32 + 0.5, sy)));
                }
            }
        });
}
