//! Foam and spray where they belong: isolated particles (density well under the rest
//! density, so few neighbours) drawn as white outlined blobs that merge where they touch,
//! but only where the water moves and near the water they left; and intersection foam, a
//! frothy band where the surface meets an obstacle or a wall (Wind Waker's cue).
//!
//! A lone particle with no neighbours at all is spray: it is drawn as a small droplet,
//! and not at all once it is a few spacings from any visible water (a particle stranded
//! on the floor ahead of a dam-break front, or stuck in a resting tank's corner, is not
//! foam). Sizes grow from nothing as a particle separates or nears the water, so blobs
//! appear and go gradually instead of popping.
//!
//! "Water" here is the bulk of it (`Bulk`): cells holding a particle at the rest density
//! or near it. A cluster of a few spray particles is meshed as a tiny blob of its own, so
//! the image shows water around it; measured against the bulk instead, spray high over a
//! splash's crown is far from water: it keeps only a small droplet over its own blob, and
//! spray the mesh does not show at all goes. Foam also belongs at the free surface: a
//! particle with bulk water over it (under a fast bore, where the floor leaves particles
//! short of neighbours) is not foam, even where a cutaway shows it.

use glam::{IVec3, Vec2, Vec3};
use rayon::prelude::*;

use super::anchor::Anchor;
use super::camera::View;
use super::draw::Disc;
use super::hash::{range, smoothstep};
use super::raster::{GBuffer, object};
use super::style::Style;
use super::{ObstacleShape, RenderScene, steady};
use crate::sim::Particles;

/// Draw index of a foam blob's radius.
const SALT: u32 = 0x3000;
/// Draw index of an intersection-foam blob's radius.
const CONTACT_SALT: u32 = 0x3100;
/// Radius of a spray droplet, particle spacings.
const DROPLET: f32 = 0.3;
/// Radius of the disc over a droplet meshed on its own far from the bulk, particle
/// spacings: about the blob the mesh draws for a few particles.
const FLYING_DROPLET: f32 = 0.6;
/// Spray and foam show within `NEAR.0` spacings of visible water and are gone past `NEAR.1`.
const NEAR: (f32, f32) = (2.0, 4.0);
/// Samples per side of the window searched for nearby water.
const NEAR_SAMPLES: i32 = 9;
/// Intersection foam: surface particles within `CONTACT.0` spacings of a solid carry a
/// full blob, fading to none at `CONTACT.1`.
const CONTACT: (f32, f32) = (0.6, 1.4);
/// Intersection-foam blob radius, particle spacings (still water; fast water doubles it).
const CONTACT_SIZE: f32 = 0.45;
/// Bulk grid cell, particle spacings: wide enough that every cell inside the water holds a
/// particle however they are jittered.
const BULK_CELL: f32 = 2.0;
/// Most cells of a bulk grid; a larger box takes larger cells.
const BULK_MAX_CELLS: usize = 1 << 24;

/// Where the bulk of the water is: a bitmap of the grid cells (about [`BULK_CELL`]
/// spacings wide) that hold a particle at or over the foam density ratio.
pub(crate) struct Bulk {
    /// Lowest corner of cell (0, 0, 0), metres.
    origin: Vec3,
    /// Cell side, metres.
    cell: f32,
    /// Cells along x, y, z.
    dims: IVec3,
    /// One bit per cell, x fastest.
    bits: Vec<u64>,
}

impl Bulk {
    /// The bulk of particles `p`: those at or over `ratio` times `rest_density` (kg/m³),
    /// on a grid of about [`BULK_CELL`] · `spacing` (metres).
    pub(crate) fn new(p: &Particles, rest_density: f32, ratio: f32, spacing: f32) -> Bulk {
        let dense = |i: &usize| p.density[*i] >= ratio * rest_density;
        let (lo, hi) = (0..p.len())
            .filter(dense)
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), i| {
                (l.min(p.position[i]), h.max(p.position[i]))
            });
        let mut cell = BULK_CELL * spacing;
        let mut bulk = Bulk {
            origin: lo,
            cell,
            dims: IVec3::ZERO,
            bits: Vec::new(),
        };
        if !(lo.is_finite() && hi.is_finite()) {
            return bulk;
        }
        let dims = loop {
            let d = ((hi - lo) / cell).floor().as_ivec3() + 1;
            if (d.x as usize) * (d.y as usize) * (d.z as usize) <= BULK_MAX_CELLS {
                break d;
            }
            cell *= 2.0;
        };
        bulk.cell = cell;
        bulk.dims = dims;
        bulk.bits = vec![0; (dims.x as usize * dims.y as usize * dims.z as usize).div_ceil(64)];
        for i in (0..p.len()).filter(dense) {
            let k = bulk
                .index(bulk.cell_of(p.position[i]))
                .expect("inside the box");
            bulk.bits[k / 64] |= 1 << (k % 64);
        }
        bulk
    }

    fn cell_of(&self, q: Vec3) -> IVec3 {
        ((q - self.origin) / self.cell).floor().as_ivec3()
    }

    fn index(&self, c: IVec3) -> Option<usize> {
        let d = self.dims;
        (c.cmpge(IVec3::ZERO).all() && c.cmplt(d).all())
            .then(|| ((c.z * d.y + c.y) * d.x + c.x) as usize)
    }

    fn occupied(&self, c: IVec3) -> bool {
        self.index(c)
            .is_some_and(|k| self.bits[k / 64] & (1 << (k % 64)) != 0)
    }

    /// Distance from `q` to the nearest bulk cell's box, metres (0 inside one), or
    /// infinity when none is within `reach` metres.
    pub(crate) fn distance(&self, q: Vec3, reach: f32) -> f32 {
        let c = self.cell_of(q);
        let n = (reach / self.cell).ceil() as i32;
        let mut best = f32::INFINITY;
        for dz in -n..=n {
            for dy in -n..=n {
                for dx in -n..=n {
                    let at = c + IVec3::new(dx, dy, dz);
                    if !self.occupied(at) {
                        continue;
                    }
                    let lo = self.origin + at.as_vec3() * self.cell;
                    let gap = (lo - q).max(q - (lo + Vec3::splat(self.cell)));
                    best = best.min(gap.max(Vec3::ZERO).length());
                }
            }
        }
        if best <= reach { best } else { f32::INFINITY }
    }

    /// Whether bulk water lies over `q`: the two cells above its own both hold some.
    pub(crate) fn buried(&self, q: Vec3) -> bool {
        let c = self.cell_of(q);
        self.occupied(c + IVec3::Z) && self.occupied(c + 2 * IVec3::Z)
    }
}

/// How near a point at screen `c` (pixels) and view depth `w` (metres) is to visible
/// water: the smallest distance (metres) to a water pixel's surface point in a window of
/// `reach` metres around it, sampled on a grid; infinite when none is in reach.
fn water_distance(g: &GBuffer, view: &View, c: Vec2, w: f32, reach: f32) -> f32 {
    let px_per_m = view.focal_px / w;
    let radius = (reach * px_per_m).clamp(1.0, 64.0);
    let stride = radius / (NEAR_SAMPLES / 2) as f32;
    let mut best = f32::INFINITY;
    for j in -NEAR_SAMPLES / 2..=NEAR_SAMPLES / 2 {
        for i in -NEAR_SAMPLES / 2..=NEAR_SAMPLES / 2 {
            let off = Vec2::new(i as f32, j as f32) * stride;
            let s = c + off;
            if !(s.x >= 0.0 && s.y >= 0.0 && s.x < view.width && s.y < view.height) {
                continue;
            }
            let k = s.y as usize * g.width + s.x as usize;
            if g.object[k] != object::WATER {
                continue;
            }
            let lateral = off.length() / px_per_m;
            let dz = g.depth(k) - w;
            best = best.min((lateral * lateral + dz * dz).sqrt());
        }
    }
    best
}

/// Foam discs of every isolated particle of moving water near visible water and near the
/// bulk (`bulk`) and not under it, appended to `out` in id order. `spacing` is the
/// particle spacing (metres) and `rest_density` the fluid's rest density (kg/m³).
pub(crate) fn foam_discs(
    p: &Particles,
    (g, bulk): (&GBuffer, &Bulk),
    view: &View,
    style: &Style,
    (spacing, rest_density): (f32, f32),
    out: &mut Vec<Disc>,
) {
    let ratio = style.foam_density_ratio;
    let mut discs: Vec<(u32, Disc)> = (0..p.len())
        .into_par_iter()
        .filter_map(|i| {
            let rel = p.density[i] / rest_density;
            let isolated = 1.0 - smoothstep(0.75 * ratio, ratio, rel);
            let speed = p.velocity[i].length();
            let moving = smoothstep(style.calm_speed, 2.0 * style.calm_speed, speed);
            if isolated * moving < 0.02 {
                return None;
            }
            if bulk.buried(p.position[i]) {
                return None;
            }
            let reach = NEAR.1 * spacing;
            let to_bulk = bulk.distance(p.position[i], reach);
            let (c, w) = view.project(p.position[i])?;
            let seen = water_distance(g, view, c, w, reach);
            let (near, size) = if to_bulk > reach {
                // Far from the bulk: only a flying droplet the mesh shows (a few particles
                // meshed as a blob of their own) gets a disc, a small white one over it,
                // so it reads as spray rather than as a dark speck of outline.
                if seen > super::SURFACE_TOLERANCE * spacing {
                    return None;
                }
                (1.0, FLYING_DROPLET)
            } else {
                let d = seen.max(to_bulk);
                let near = 1.0 - smoothstep(NEAR.0 * spacing, NEAR.1 * spacing, d);
                // Foam keeps some neighbours; spray has none and is drawn as a droplet.
                let attached = smoothstep(0.4 * ratio, 0.8 * ratio, rel);
                (near, DROPLET + (style.foam_size - DROPLET) * attached)
            };
            let radius = size * spacing * range(style.seed, p.id[i], SALT, 0.7, 1.3);
            let r = isolated * moving * near * radius * view.focal_px / w;
            if r < 0.5 {
                return None;
            }
            let disc = Disc {
                c,
                r,
                depth: w - radius,
                alpha: 1.0,
            };
            Some((p.id[i], disc))
        })
        .collect();
    discs.sort_by_key(|d| d.0);
    out.extend(discs.into_iter().map(|d| d.1));
}

/// Distance from `p` to the nearest solid the water can be seen meeting at its surface
/// from `eye`: an obstacle, or a side wall of the tank whose inner face the eye sees (the
/// others are cut away; not the floor, which the surface does not touch), metres.
pub(crate) fn solid_distance(scene: &RenderScene, eye: Vec3, p: Vec3) -> f32 {
    let (lo, hi) = (scene.domain_min, scene.domain_max);
    let wall = |seen: bool, d: f32| if seen { d } else { f32::INFINITY };
    let mut d = wall(eye.x > lo.x, p.x - lo.x)
        .min(wall(eye.x < hi.x, hi.x - p.x))
        .min(wall(eye.y > lo.y, p.y - lo.y))
        .min(wall(eye.y < hi.y, hi.y - p.y))
        .max(0.0);
    for o in &scene.obstacles {
        let e = match *o {
            ObstacleShape::Box { min, max } => {
                let q = (min - p).max(p - max);
                q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
            }
            ObstacleShape::Sphere { center, radius } => (p - center).length() - radius,
            // A lower bound off the slope's ends, exact over its face: enough for
            // "is the water touching it".
            ObstacleShape::Ramp { from, to } => {
                crate::scene::RampPlanes::new(from, to).signed_bound(p)
            }
        };
        d = d.min(e.max(0.0));
    }
    d
}

/// Intersection-foam discs of the surface `anchors` (in id order) that touch a solid of
/// `scene`, appended to `out`: small on still water, larger where it moves. Centres are on
/// the anchor grid (`steady`), so still water's band stays put.
pub(crate) fn contact_discs(
    anchors: &[Anchor],
    view: &View,
    style: &Style,
    scene: &RenderScene,
    out: &mut Vec<Disc>,
) {
    let s = scene.particle_spacing;
    let step = steady::anchor_step(view);
    for a in anchors {
        let at = steady::snap(a.position, step);
        let d = solid_distance(scene, view.eye, at);
        let touch = 1.0 - smoothstep(CONTACT.0 * s, CONTACT.1 * s, d);
        if touch <= 0.0 {
            continue;
        }
        let moving = smoothstep(
            style.calm_speed,
            2.0 * style.calm_speed,
            a.velocity.length(),
        );
        let grow = steady::alpha(touch * a.visibility) * (1.0 + moving);
        let radius = CONTACT_SIZE * s * range(style.seed, a.id, CONTACT_SALT, 0.7, 1.3) * grow;
        let Some((c, w)) = view.project(at + Vec3::Z * (0.5 * s)) else {
            continue;
        };
        let r = radius * view.focal_px / w;
        if r >= 0.5 {
            out.push(Disc {
                c,
                r,
                depth: w - radius,
                alpha: 1.0,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solid_distance_sees_walls_and_obstacles_but_not_the_floor() {
        let scene = RenderScene {
            domain_min: Vec3::ZERO,
            domain_max: Vec3::ONE,
            open_top: true,
            obstacles: vec![ObstacleShape::Sphere {
                center: Vec3::new(0.5, 0.5, 0.0),
                radius: 0.1,
            }],
            particle_spacing: 0.01,
            view: crate::render::NamedView::ThreeQuarter,
            frame: None,
        };
        let eye = Vec3::new(0.5, -2.0, 1.0);
        let near_floor = solid_distance(&scene, eye, Vec3::new(0.2, 0.3, 0.001));
        assert!((near_floor - 0.2).abs() < 1e-6, "{near_floor}");
        // The near wall (y = 0) is cut away, so the sphere is the nearest solid.
        let by_near_wall = solid_distance(&scene, eye, Vec3::new(0.5, 0.01, 0.0));
        assert!((by_near_wall - 0.39).abs() < 1e-6, "{by_near_wall}");
        let by_sphere = solid_distance(&scene, eye, Vec3::new(0.65, 0.5, 0.0));
        assert!((by_sphere - 0.05).abs() < 1e-6, "{by_sphere}");
    }
}
