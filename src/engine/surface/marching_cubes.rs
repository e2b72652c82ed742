//! Marching cubes over one block of the sparse field.
//!
//! Each cube gets its 8-bit case from its corners (inside: field above the iso-level), then
//! only the edges the case lists are interpolated. A vertex belongs to the block that owns
//! its edge: the block holding the edge's lower grid point. Edges on a block's upper faces
//! belong to the neighbour, so the block records them as foreign references that the
//! stitching stage resolves; every surface vertex exists exactly once in the mesh.

use glam::{IVec3, Vec3};

use super::field::{BLOCK, BlockField, Lattice};
use super::lut::{EDGE_ORIGIN_AXIS, TRIANGLES};
use super::normals;

/// Marks a triangle corner as an index into [`BlockMesh::foreign`].
pub const FOREIGN: u32 = 1 << 31;
const UNSET: u32 = u32::MAX;
const POINTS: usize = BLOCK as usize + 1;

/// One block's part of the mesh, before stitching.
#[derive(Debug, Default)]
pub struct BlockMesh {
    /// Positions of the vertices this block owns, m.
    pub positions: Vec<Vec3>,
    /// Their unit outward normals.
    pub normals: Vec<Vec3>,
    /// Their fluid speeds, m/s (empty unless asked for).
    pub speeds: Vec<f32>,
    /// Triangles: owned vertex indices, or `FOREIGN | k` for `foreign[k]`.
    pub triangles: Vec<[u32; 3]>,
    /// Vertices owned by neighbours, as (owner block key, edge id in the owner).
    pub foreign: Vec<(u64, u32)>,
    /// Owned vertices on the block's lower faces (the only ones neighbours reference), as
    /// (edge id, vertex index), sorted by edge id.
    pub boundary: Vec<(u32, u32)>,
}

/// Reusable per-thread buffers.
pub struct Scratch {
    inside: Vec<bool>,
    slots: Vec<u32>,
    /// Slots set in the current block: resetting only these is cheaper than clearing all.
    touched: Vec<u32>,
}

impl Default for Scratch {
    fn default() -> Self {
        Self {
            inside: vec![false; POINTS * POINTS * POINTS],
            slots: vec![UNSET; POINTS * POINTS * POINTS * 3],
            touched: Vec::new(),
        }
    }
}

/// An edge's id inside its block: from its origin's local coordinates and its axis.
pub fn edge_id(origin: IVec3, axis: usize, side: usize) -> u32 {
    (((origin.z as usize * side + origin.y as usize) * side + origin.x as usize) * 3 + axis) as u32
}

/// The surface point on the grid edge from point `origin` (global index) along `axis`,
/// where the field goes from `f0` to `f1`, and the interpolation parameter. Shared with the
/// dense reference so both produce the same bits.
#[inline]
pub fn edge_point(
    origin: IVec3,
    axis: usize,
    f0: f32,
    f1: f32,
    iso: f32,
    lat: &Lattice,
) -> (Vec3, f32) {
    let t = (iso - f0) / (f1 - f0);
    let mut p = Vec3::new(
        lat.coord(origin.x),
        lat.coord(origin.y),
        lat.coord(origin.z),
    );
    p[axis] += t * lat.cell;
    (p, t)
}

/// Triangulates the cubes of one block. `key_of` gives a block's key for foreign references.
pub fn triangulate(
    field: &BlockField,
    iso: f32,
    lattice: &Lattice,
    key_of: impl Fn(IVec3) -> u64,
    scratch: &mut Scratch,
) -> BlockMesh {
    let mut out = BlockMesh::default();
    if !classify(field, iso, &mut scratch.inside) {
        return out;
    }
    for slot in scratch.touched.drain(..) {
        scratch.slots[slot as usize] = UNSET;
    }
    let p = POINTS;
    for cz in 0..BLOCK {
        for cy in 0..BLOCK {
            for cx in 0..BLOCK {
                let cell = IVec3::new(cx, cy, cz);
                let base = (cz as usize * p + cy as usize) * p + cx as usize;
                let case = cube_case(&scratch.inside, base);
                if case == 0 || case == 255 {
                    continue;
                }
                let row = &TRIANGLES[case];
                for tri in row.chunks_exact(3).take_while(|t| t[0] >= 0) {
                    let corners = [tri[0], tri[1], tri[2]].map(|e| {
                        let (o, axis) = EDGE_ORIGIN_AXIS[e as usize];
                        let origin = cell + IVec3::from_array(o.map(i32::from));
                        vertex(
                            field, iso, lattice, &key_of, scratch, &mut out, origin, axis,
                        )
                    });
                    out.triangles.push(corners);
                }
            }
        }
    }
    out.boundary.sort_unstable();
    out
}

/// Marks the block's own points inside; false when no cube can have a surface.
fn classify(field: &BlockField, iso: f32, inside: &mut [bool]) -> bool {
    let (mut any_in, mut any_out) = (false, false);
    let p = POINTS as i32;
    for z in 0..p {
        for y in 0..p {
            for x in 0..p {
                let v = field.values[BlockField::at(IVec3::new(x, y, z) + 1)];
                let is_in = v > iso;
                inside[((z * p + y) * p + x) as usize] = is_in;
                any_in |= is_in;
                any_out |= !is_in;
            }
        }
    }
    any_in && any_out
}

/// The 8-bit case of the cube whose lower corner is point `base` of the block's points.
#[inline]
fn cube_case(inside: &[bool], base: usize) -> usize {
    let (dy, dz) = (POINTS, POINTS * POINTS);
    let bits = [
        base,
        base + 1,
        base + 1 + dy,
        base + dy,
        base + dz,
        base + 1 + dz,
        base + 1 + dy + dz,
        base + dy + dz,
    ];
    bits.iter()
        .enumerate()
        .fold(0, |case, (c, &i)| case | (usize::from(inside[i]) << c))
}

/// The index of the vertex on the edge from local point `origin` along `axis`, creating
/// it (owned) or a foreign reference on first use.
#[allow(clippy::too_many_arguments)]
fn vertex(
    field: &BlockField,
    iso: f32,
    lattice: &Lattice,
    key_of: &impl Fn(IVec3) -> u64,
    scratch: &mut Scratch,
    out: &mut BlockMesh,
    origin: IVec3,
    axis: u8,
) -> u32 {
    let axis = axis as usize;
    let slot = edge_id(origin, axis, POINTS) as usize;
    if scratch.slots[slot] != UNSET {
        return scratch.slots[slot];
    }
    let owned = origin.max_element() < BLOCK;
    let index = if owned {
        add_vertex(field, iso, lattice, out, origin, axis)
    } else {
        // The owner is the neighbour the origin falls into; its local origin wraps to 0.
        let step = IVec3::select(origin.cmpeq(IVec3::splat(BLOCK)), IVec3::ONE, IVec3::ZERO);
        let local = origin - step * BLOCK;
        let owner = key_of(field.block + step);
        out.foreign
            .push((owner, edge_id(local, axis, BLOCK as usize)));
        FOREIGN | (out.foreign.len() as u32 - 1)
    };
    scratch.slots[slot] = index;
    scratch.touched.push(slot as u32);
    index
}

/// Interpolates an owned vertex: position, normal from the field gradient, speed.
fn add_vertex(
    field: &BlockField,
    iso: f32,
    lattice: &Lattice,
    out: &mut BlockMesh,
    origin: IVec3,
    axis: usize,
) -> u32 {
    let step = IVec3::AXES[axis];
    let (i0, i1) = (
        BlockField::at(origin + 1),
        BlockField::at(origin + step + 1),
    );
    let (f0, f1) = (field.values[i0], field.values[i1]);
    let global = field.block * BLOCK + origin;
    let (position, t) = edge_point(global, axis, f0, f1, iso, lattice);
    let g0 = normals::central_gradient(&field.values, origin + 1);
    let g1 = normals::central_gradient(&field.values, origin + step + 1);
    // Fallback for a flat gradient: the edge direction, towards the lower value.
    let fallback = if f0 > f1 { step } else { -step }.as_vec3();
    out.normals.push(normals::outward(g0.lerp(g1, t), fallback));
    if !field.speed.is_empty() {
        let s = field.speed[i0] + t * (field.speed[i1] - field.speed[i0]);
        out.speeds.push((s / iso).max(0.0));
    }
    let index = out.positions.len() as u32;
    out.positions.push(position);
    if origin.min_element() == 0 {
        out.boundary
            .push((edge_id(origin, axis, BLOCK as usize), index));
    }
    index
}
