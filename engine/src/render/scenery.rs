//! Scenery as triangles: the tank's inside faces (floor, walls, a lid unless open-top) and
//! obstacle boxes and spheres, each with its own object id so outlines find their contacts.
//!
//! The tank faces point inwards and are drawn single-sided, so the walls between the camera
//! and the water cull themselves: every view is a cutaway, with no special case per view.

use glam::Vec3;

use super::raster::object;
use super::{ObstacleShape, RenderScene};

/// Scenery triangles with one object id per triangle.
#[derive(Clone, Debug, Default)]
pub struct SceneryMesh {
    /// Vertex positions, metres.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from the visible side.
    pub indices: Vec<[u32; 3]>,
    /// Object id per triangle.
    pub objects: Vec<u8>,
}

/// Segments around a sphere obstacle (rings are half as many).
const SPHERE_SEGMENTS: u32 = 40;

impl SceneryMesh {
    /// A flat quad `a b c d` (counter-clockwise seen from where `normal` points).
    fn quad(&mut self, corners: [Vec3; 4], normal: Vec3, object: u8) {
        let base = self.positions.len() as u32;
        self.positions.extend(corners);
        self.normals.extend([normal; 4]);
        self.indices.push([base, base + 1, base + 2]);
        self.indices.push([base, base + 2, base + 3]);
        self.objects.extend([object; 2]);
    }

    /// The six faces of the box `lo..hi`, facing outwards (`inward == false`) or inwards.
    fn cuboid(&mut self, lo: Vec3, hi: Vec3, inward: bool, objects: [u8; 6], skip_top: bool) {
        let c = |i: u32| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        // Outward normal and corners, counter-clockwise seen from outside.
        let faces: [(Vec3, [u32; 4]); 6] = [
            (-Vec3::Z, [0, 2, 3, 1]),
            (-Vec3::X, [0, 4, 6, 2]),
            (Vec3::X, [1, 3, 7, 5]),
            (-Vec3::Y, [0, 1, 5, 4]),
            (Vec3::Y, [2, 6, 7, 3]),
            (Vec3::Z, [4, 5, 7, 6]),
        ];
        for (k, (n, q)) in faces.into_iter().enumerate() {
            if skip_top && k == 5 {
                continue;
            }
            let mut corners = q.map(c);
            if inward {
                corners.reverse();
            }
            self.quad(corners, if inward { -n } else { n }, objects[k]);
        }
    }

    /// A UV sphere with smooth normals.
    fn sphere(&mut self, center: Vec3, radius: f32, object: u8) {
        let (seg, rings) = (SPHERE_SEGMENTS, SPHERE_SEGMENTS / 2);
        let base = self.positions.len() as u32;
        for r in 0..=rings {
            let phi = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..=seg {
                let th = std::f32::consts::TAU * s as f32 / seg as f32;
                let n = Vec3::new(phi.sin() * th.cos(), phi.sin() * th.sin(), phi.cos());
                self.positions.push(center + n * radius);
                self.normals.push(n);
            }
        }
        let row = seg + 1;
        for r in 0..rings {
            for s in 0..seg {
                let (a, b) = (base + r * row + s, base + (r + 1) * row + s);
                // Rings run from the north pole down, so (a, b, b+1) winds outward.
                self.indices.push([a, b, b + 1]);
                self.indices.push([a, b + 1, a + 1]);
                self.objects.extend([object; 2]);
            }
        }
    }
}

impl SceneryMesh {
    /// A ramp under the line `from → to` ((x, z), metres) cut to the tank `lo..hi`: its
    /// sloped top, its vertical ends inside the tank and its two sides against the y walls
    /// (seen in a cutaway), all facing outwards.
    fn ramp(&mut self, from: [f32; 2], to: [f32; 2], lo: Vec3, hi: Vec3, object: u8) {
        let slope = (to[1] - from[1]) / (to[0] - from[0]);
        let (xa, xb) = (from[0].max(lo.x), to[0].min(hi.x));
        if xb <= xa {
            return;
        }
        let top = |x: f32| (from[1] + slope * (x - from[0])).clamp(lo.z, hi.z);
        let (za, zb, floor) = (top(xa), top(xb), lo.z);
        let v = Vec3::new;
        let len = (xb - xa).hypot(zb - za).max(f32::MIN_POSITIVE);
        let n = v(-(zb - za) / len, 0.0, (xb - xa) / len);
        self.quad(
            [
                v(xa, lo.y, za),
                v(xb, lo.y, zb),
                v(xb, hi.y, zb),
                v(xa, hi.y, za),
            ],
            n,
            object,
        );
        if xa > lo.x && za > floor {
            self.quad(
                [
                    v(xa, lo.y, floor),
                    v(xa, lo.y, za),
                    v(xa, hi.y, za),
                    v(xa, hi.y, floor),
                ],
                -Vec3::X,
                object,
            );
        }
        if xb < hi.x && zb > floor {
            self.quad(
                [
                    v(xb, lo.y, floor),
                    v(xb, hi.y, floor),
                    v(xb, hi.y, zb),
                    v(xb, lo.y, zb),
                ],
                Vec3::X,
                object,
            );
        }
        self.quad(
            [
                v(xa, lo.y, floor),
                v(xb, lo.y, floor),
                v(xb, lo.y, zb),
                v(xa, lo.y, za),
            ],
            -Vec3::Y,
            object,
        );
        self.quad(
            [
                v(xa, hi.y, floor),
                v(xa, hi.y, za),
                v(xb, hi.y, zb),
                v(xb, hi.y, floor),
            ],
            Vec3::Y,
            object,
        );
    }
}

/// Object id of obstacle `i`; ids saturate at 255 past 247 obstacles.
fn obstacle_id(i: usize) -> u8 {
    (object::OBSTACLE as usize + i).min(255) as u8
}

/// Builds the scenery triangles of a scene.
pub fn build(scene: &RenderScene) -> SceneryMesh {
    let mut m = SceneryMesh::default();
    let w = object::WALL;
    // Face order: floor, −x, +x, −y, +y, lid.
    let tank = [object::FLOOR, w, w + 1, w + 2, w + 3, w + 4];
    m.cuboid(
        scene.domain_min,
        scene.domain_max,
        true,
        tank,
        scene.open_top,
    );
    for (i, o) in scene.obstacles.iter().enumerate() {
        let id = obstacle_id(i);
        match *o {
            ObstacleShape::Box { min, max } => m.cuboid(min, max, false, [id; 6], false),
            ObstacleShape::Sphere { center, radius } => m.sphere(center, radius, id),
            ObstacleShape::Ramp { from, to } => {
                m.ramp(from, to, scene.domain_min, scene.domain_max, id)
            }
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_wind_the_way_their_normals_point() {
        let scene = RenderScene {
            domain_min: Vec3::ZERO,
            domain_max: Vec3::new(2.0, 1.0, 1.0),
            open_top: false,
            obstacles: vec![
                ObstacleShape::Box {
                    min: Vec3::splat(0.2),
                    max: Vec3::splat(0.4),
                },
                ObstacleShape::Sphere {
                    center: Vec3::splat(0.5),
                    radius: 0.1,
                },
                ObstacleShape::Ramp {
                    from: [1.2, 0.0],
                    to: [1.9, 0.4],
                },
            ],
            particle_spacing: 0.02,
            view: crate::render::NamedView::ThreeQuarter,
            frame: None,
        };
        let m = build(&scene);
        assert_eq!(m.objects.len(), m.indices.len());
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let geo = (b - a).cross(c - a);
            if geo.length() < 1e-9 {
                continue; // degenerate triangles at the sphere's poles
            }
            let n = m.normals[t[0] as usize] + m.normals[t[1] as usize] + m.normals[t[2] as usize];
            assert!(geo.dot(n) > 0.0, "triangle {t:?} winds against its normal");
        }
    }
}
