//! Joins the blocks' partial meshes into one indexed mesh.
//!
//! Vertices are numbered block by block in ascending block key order, each block's in the
//! order it created them, so the mesh is the same at every thread count. A foreign
//! reference is resolved by finding the owner block (binary search over the sorted keys)
//! and the edge in the owner's sorted list of lower-face vertices.

use rayon::prelude::*;

use super::SurfaceError;
use super::marching_cubes::{BlockMesh, FOREIGN};
use crate::mesh::Mesh;

/// Concatenates `blocks` (one per key in `keys`, same order) into a mesh.
pub fn stitch(keys: &[u64], blocks: &[BlockMesh], with_speeds: bool) -> Result<Mesh, SurfaceError> {
    let mut offsets = Vec::with_capacity(blocks.len());
    let mut total = 0u64;
    for b in blocks {
        offsets.push(total);
        total += b.positions.len() as u64;
    }
    if total >= u64::from(u32::MAX) {
        return Err(SurfaceError::TooManyVertices { vertices: total });
    }
    let triangles: Vec<Vec<[u32; 3]>> = blocks
        .par_iter()
        .zip(&offsets)
        .map(|(block, &offset)| {
            let resolve = |v: u32| resolve(v, block, offset as u32, keys, blocks, &offsets);
            block
                .triangles
                .iter()
                .map(|t| Ok([resolve(t[0])?, resolve(t[1])?, resolve(t[2])?]))
                .collect::<Result<Vec<_>, SurfaceError>>()
        })
        .collect::<Result<_, _>>()?;
    Ok(Mesh {
        positions: blocks
            .iter()
            .flat_map(|b| b.positions.iter().copied())
            .collect(),
        normals: blocks
            .iter()
            .flat_map(|b| b.normals.iter().copied())
            .collect(),
        indices: triangles.into_iter().flatten().collect(),
        speeds: with_speeds.then(|| {
            blocks
                .iter()
                .flat_map(|b| b.speeds.iter().copied())
                .collect()
        }),
    })
}

/// The global index of triangle corner `v` of `block`.
fn resolve(
    v: u32,
    block: &BlockMesh,
    offset: u32,
    keys: &[u64],
    blocks: &[BlockMesh],
    offsets: &[u64],
) -> Result<u32, SurfaceError> {
    if v & FOREIGN == 0 {
        return Ok(offset + v);
    }
    let (owner_key, edge) = block.foreign[(v & !FOREIGN) as usize];
    // An owner always exists and has the vertex: a crossing edge has a point with a
    // non-zero field at each end's block, and the owner triangulates the cube at its origin.
    let missing = SurfaceError::Internal("a block edge vertex has no owner");
    let owner = keys
        .binary_search(&owner_key)
        .map_err(|_| missing.clone())?;
    let boundary = &blocks[owner].boundary;
    let at = boundary
        .binary_search_by_key(&edge, |&(e, _)| e)
        .map_err(|_| missing)?;
    Ok(offsets[owner] as u32 + boundary[at].1)
}
