//! The naive reference the sparse extraction is tested against: the field summed over every
//! particle at every point of one dense box, and every cube triangulated on its own (a
//! triangle soup, no shared vertices, no blocks).
//!
//! It shares only the per-term arithmetic ([`poly6_term`], [`edge_point`]) and the tables
//! with the fast path, so agreement tests the blocking, halo, ownership and stitching.

use glam::{IVec3, Vec3};

use super::SurfaceParams;
use super::field::{Lattice, poly6_term};
use super::lut::{EDGE_ORIGIN_AXIS, TRIANGLES};
use super::marching_cubes::edge_point;

/// Triangles (as vertex positions, m) of the surface of `positions`, O(points × particles).
pub fn dense_triangles(positions: &[Vec3], params: &SurfaceParams) -> Vec<[Vec3; 3]> {
    let lat = Lattice::new(
        params.cell_size,
        params.kernel_radius,
        params.particle_volume(),
    );
    if positions.is_empty() {
        return Vec::new();
    }
    let factors = super::spray::volume_factors(positions, &lat, params.min_particle_field);
    let factor = |j: usize| factors.as_ref().map_or(1.0, |f| f[j]);
    let (mut lo, mut hi) = (IVec3::MAX, IVec3::MIN);
    for &p in positions {
        let (a, b) = lat.support(p);
        lo = lo.min(a - 1);
        hi = hi.max(b + 1);
    }
    let size = (hi - lo + 1).as_uvec3();
    let at = |g: IVec3| {
        let l = (g - lo).as_uvec3();
        ((l.z * size.y + l.y) * size.x + l.x) as usize
    };
    let mut values = vec![0.0f32; (size.x * size.y * size.z) as usize];
    for z in lo.z..=hi.z {
        for y in lo.y..=hi.y {
            for x in lo.x..=hi.x {
                let g = IVec3::new(x, y, z);
                let off = |i: i32, c: f32| (c - lat.coord(i)) * lat.inv_radius;
                let sum: f32 = positions
                    .iter()
                    .enumerate()
                    .map(|(j, p)| poly6_term(off(x, p.x), off(y, p.y), off(z, p.z)) * factor(j))
                    .fold(0.0, |s, w| s + w);
                values[at(g)] = sum * lat.norm;
            }
        }
    }
    let iso = params.iso_level;
    let mut out = Vec::new();
    for z in lo.z..hi.z {
        for y in lo.y..hi.y {
            for x in lo.x..hi.x {
                let cell = IVec3::new(x, y, z);
                let mut case = 0;
                for (c, o) in super::lut::CORNERS.iter().enumerate() {
                    let g = cell + IVec3::from_array(o.map(i32::from));
                    if values[at(g)] > iso {
                        case |= 1 << c;
                    }
                }
                for tri in TRIANGLES[case].chunks_exact(3).take_while(|t| t[0] >= 0) {
                    out.push([tri[0], tri[1], tri[2]].map(|e| {
                        let (o, axis) = EDGE_ORIGIN_AXIS[e as usize];
                        let origin = cell + IVec3::from_array(o.map(i32::from));
                        let end = origin + IVec3::AXES[axis as usize];
                        let (f0, f1) = (values[at(origin)], values[at(end)]);
                        edge_point(origin, axis as usize, f0, f1, iso, &lat).0
                    }));
                }
            }
        }
    }
    out
}
