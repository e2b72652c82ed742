//! The triangle mesh shared by the surface, export and render stages.

use glam::Vec3;

/// An indexed triangle mesh in the engine frame: metres, z up.
///
/// Triangles wind counter-clockwise when seen from outside the fluid, so their geometric
/// normal `(b - a) × (c - a)` points outward, the same way as `normals`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub positions: Vec<Vec3>,
    /// Unit outward normals, one per vertex.
    pub normals: Vec<Vec3>,
    /// Triangles as indices into `positions`.
    pub indices: Vec<[u32; 3]>,
    /// Optional per-vertex fluid speed, m/s (clients colour foam with it).
    pub speeds: Option<Vec<f32>>,
}

impl Mesh {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }

    /// True when the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
}
