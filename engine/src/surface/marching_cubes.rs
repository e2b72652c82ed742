//! Marching cubes over one block of the sparse field.
//!
//! Each cube gets its 8-bit case from its corners (inside: field above the iso-level), then
//! only the edges the case lists are interpolated. A vertex belongs to the block that owns
//! its edge: the block holding the edge's lower grid point. Edges on a block's upper faces
//! belong to the neighbour, so the block records them as foreign references that the
//! stitching stage resolves; every surface vertex exists exactly once in the mesh.

use glam::{IVec3, Vec3};

use super::field::{BLOCK, BlockField, Lattice, SIDE, Sources};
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
    /// Inside bits of the block's own points, one `u64` per row: bit x of
    /// `inside[z * POINTS + y]`.
    inside: Vec<u64>,
    slots: Vec<u32>,
    /// Slots set in the current block: resetting only these is cheaper than clearing all.
    touched: Vec<u32>,
    /// Per owned vertex, when speeds are wanted: the stored indices of its edge's ends and
    /// the interpolation parameter, for [`add_speeds`].
    pending: Vec<(u32, u32, f32)>,
    /// Stored points whose speed is read, a bit per x: `rows[z * SIDE + y]`.
    rows: Vec<u64>,
}

impl Default for Scratch {
    fn default() -> Self {
        Self {
            inside: vec![0; POINTS * POINTS],
            slots: vec![UNSET; POINTS * POINTS * POINTS * 3],
            touched: Vec::new(),
            pending: Vec::new(),
            rows: vec![0; SIDE * SIDE],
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
/// When the field carries speeds, the mesh's `speeds` stay empty until [`add_speeds`].
pub fn triangulate(
    field: &BlockField,
    iso: f32,
    lattice: &Lattice,
    key_of: impl Fn(IVec3) -> u64,
    scratch: &mut Scratch,
) -> BlockMesh {
    let mut out = BlockMesh::default();
    scratch.pending.clear();
    if !classify(field, iso, &mut scratch.inside) {
        return out;
    }
    for slot in scratch.touched.drain(..) {
        scratch.slots[slot as usize] = UNSET;
    }
    let p = POINTS;
    let cells = (1u64 << BLOCK) - 1;
    for cz in 0..BLOCK {
        for cy in 0..BLOCK {
            let at = cz as usize * p + cy as usize;
            let inside = &scratch.inside;
            let rows = [
                inside[at],
                inside[at + 1],
                inside[at + p],
                inside[at + p + 1],
            ];
            // Cube x is all inside (all outside) when bits x and x + 1 are set (clear) in
            // all four corner rows: only the others are visited, in ascending x.
            let (all, any) = (
                rows[0] & rows[1] & rows[2] & rows[3],
                rows[0] | rows[1] | rows[2] | rows[3],
            );
            let mut mixed = !((all & (all >> 1)) | (!any & (!any >> 1))) & cells;
            while mixed != 0 {
                let cx = mixed.trailing_zeros();
                mixed &= mixed - 1;
                let case = cube_case(rows, cx);
                let cell = IVec3::new(cx as i32, cy, cz);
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

/// Fills `out.speeds` for the vertices [`triangulate`] just made from `field`: sums the
/// speed-weighted field of `members` at the ends of their edges only, then interpolates
/// it like the positions.
pub fn add_speeds(
    field: &mut BlockField,
    members: &[u32],
    particles: Sources,
    iso: f32,
    lattice: &Lattice,
    scratch: &mut Scratch,
    out: &mut BlockMesh,
) {
    if particles.speeds.is_none() || scratch.pending.is_empty() {
        return;
    }
    scratch.rows.fill(0);
    for &(i0, i1, _) in &scratch.pending {
        for i in [i0 as usize, i1 as usize] {
            scratch.rows[i / SIDE] |= 1 << (i % SIDE);
        }
    }
    field.fill_speeds(members, particles, lattice, &scratch.rows);
    let norm = lattice.norm;
    out.speeds
        .extend(scratch.pending.iter().map(|&(i0, i1, t)| {
            let (s0, s1) = (
                field.speed[i0 as usize] * norm,
                field.speed[i1 as usize] * norm,
            );
            ((s0 + t * (s1 - s0)) / iso).max(0.0)
        }));
}

/// Marks the block's own points inside; false when no cube can have a surface.
fn classify(field: &BlockField, iso: f32, inside: &mut [u64]) -> bool {
    let (mut any, mut all) = (0u64, u64::MAX);
    for z in 0..POINTS {
        for y in 0..POINTS {
            let start = BlockField::at(IVec3::new(1, y as i32 + 1, z as i32 + 1));
            let bits = field.values[start..start + POINTS]
                .iter()
                .enumerate()
                .fold(0u64, |bits, (x, &v)| bits | (u64::from(v > iso) << x));
            inside[z * POINTS + y] = bits;
            any |= bits;
            all &= bits;
        }
    }
    any != 0 && all != (1u64 << POINTS) - 1
}

/// The 8-bit case of cube `cx` of a row of cubes, from the inside bits of its four corner
/// rows: (y, z), (y + 1, z), (y, z + 1), (y + 1, z + 1).
#[inline]
fn cube_case(rows: [u64; 4], cx: u32) -> usize {
    let bit = |r: u64, dx: u32| ((r >> (cx + dx)) & 1) as usize;
    let [r0, r1, r2, r3] = rows;
    bit(r0, 0)
        | bit(r0, 1) << 1
        | bit(r1, 1) << 2
        | bit(r1, 0) << 3
        | bit(r2, 0) << 4
        | bit(r2, 1) << 5
        | bit(r3, 1) << 6
        | bit(r3, 0) << 7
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
        add_vertex(field, iso, lattice, &mut scratch.pending, out, origin, axis)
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

/// Interpolates an owned vertex: position, normal from the field gradient; its speed is
/// left for [`add_speeds`], noted in `pending`.
fn add_vertex(
    field: &BlockField,
    iso: f32,
    lattice: &Lattice,
    pending: &mut Vec<(u32, u32, f32)>,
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
    let global = field.base() + 1 + origin;
    let (position, t) = edge_point(global, axis, f0, f1, iso, lattice);
    let g0 = normals::central_gradient(&field.values, origin + 1);
    let g1 = normals::central_gradient(&field.values, origin + step + 1);
    // Fallback for a flat gradient: the edge direction, towards the lower value.
    let fallback = if f0 > f1 { step } else { -step }.as_vec3();
    out.normals.push(normals::outward(g0.lerp(g1, t), fallback));
    if !field.speed.is_empty() {
        pending.push((i0 as u32, i1 as u32, t));
    }
    let index = out.positions.len() as u32;
    out.positions.push(position);
    if origin.min_element() == 0 {
        out.boundary
            .push((edge_id(origin, axis, BLOCK as usize), index));
    }
    index
}
