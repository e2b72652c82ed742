//! Binary glTF 2.0 (`.glb`) of a [`Mesh`]: one mesh, one node, one scene.
//!
//! Layout: a 12-byte header, a JSON chunk (padded with spaces) and a BIN chunk (padded
//! with zeros) holding, in order, POSITION (f32×3), NORMAL (f32×3), the optional `_SPEED`
//! attribute (f32, m/s) and the u32 triangle indices, one buffer view each. glTF is y-up,
//! the engine z-up: `(x, y, z) → (x, z, −y)`, a rotation, so winding and handedness stay.
//! No triangles → a valid file whose scene holds one empty node and that has no buffer.

use std::collections::BTreeMap;

use glam::Vec3;
use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use crate::mesh::Mesh;

/// `asset.generator` in every file.
pub const GENERATOR: &str = concat!("toonwater ", env!("CARGO_PKG_VERSION"));
/// Name of the per-vertex fluid speed attribute (m/s); glTF wants a leading underscore
/// for application-specific semantics.
pub const SPEED_ATTRIBUTE: &str = "_SPEED";

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// Why a mesh could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum GlbError {
    /// Attribute arrays of different lengths, an index past the vertex count, or a
    /// non-finite value.
    #[error("inconsistent mesh: {0}")]
    InconsistentMesh(&'static str),
    /// The file would pass glb's 4 GiB limit.
    #[error("the mesh is too large for one .glb ({0} bytes)")]
    TooLarge(u64),
    /// The JSON chunk could not be written.
    #[error("writing the glTF JSON: {0}")]
    Json(#[from] json::Error),
}

/// The engine's z-up point or direction in glTF's y-up frame.
#[inline]
pub fn to_y_up(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.z, -v.y)
}

/// Encodes `mesh` as a binary glTF file. The bytes depend only on the mesh.
pub fn encode_glb(mesh: &Mesh) -> Result<Vec<u8>, GlbError> {
    check(mesh)?;
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some(GENERATOR.to_string()),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut bin = Vec::new();
    // The scene always holds one node: readers such as the `gltf` crate reject a scene
    // without nodes, and an empty node is valid glTF.
    let mut node = json::Node::default();
    if !mesh.is_empty() {
        let primitive = add_primitive(&mut root, &mut bin, mesh);
        node.mesh = Some(root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            primitives: vec![primitive],
            weights: None,
        }));
    }
    let node = root.push(node);
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        nodes: vec![node],
    });
    root.scene = Some(scene);
    let text = root.to_vec()?;
    assemble(text, bin)
}

/// Rejects meshes whose arrays disagree, so the file never points past its data.
fn check(mesh: &Mesh) -> Result<(), GlbError> {
    let n = mesh.positions.len();
    if mesh.normals.len() != n {
        return Err(GlbError::InconsistentMesh("one normal per vertex"));
    }
    if mesh.speeds.as_ref().is_some_and(|s| s.len() != n) {
        return Err(GlbError::InconsistentMesh("one speed per vertex"));
    }
    let finite = mesh
        .positions
        .iter()
        .chain(&mesh.normals)
        .all(|v| v.is_finite())
        && mesh.speeds.iter().flatten().all(|s| s.is_finite());
    if !finite {
        return Err(GlbError::InconsistentMesh("a NaN or infinite value"));
    }
    if mesh.indices.iter().flatten().any(|&i| i as usize >= n) {
        return Err(GlbError::InconsistentMesh("an index past the last vertex"));
    }
    Ok(())
}

/// Appends the mesh's arrays to `bin` and their views and accessors to `root`.
fn add_primitive(root: &mut json::Root, bin: &mut Vec<u8>, mesh: &Mesh) -> json::mesh::Primitive {
    let positions: Vec<Vec3> = mesh.positions.iter().map(|&p| to_y_up(p)).collect();
    // Renormalise after the rotation so the validator's unit-length check holds exactly.
    let normals: Vec<Vec3> = mesh
        .normals
        .iter()
        .map(|&n| to_y_up(n).normalize_or(Vec3::Y))
        .collect();
    let (min, max) = positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let vertex = Some(Valid(json::buffer::Target::ArrayBuffer));
    let floats = |v: &[Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
    let pos = push_view(root, bin, &floats(&positions), vertex);
    let pos = push_accessor(
        root,
        pos,
        positions.len(),
        json::accessor::Type::Vec3,
        f32_component(),
    );
    root.accessors[pos.value()].min = Some(json::Value::from(min.to_array().to_vec()));
    root.accessors[pos.value()].max = Some(json::Value::from(max.to_array().to_vec()));
    let nrm = push_view(root, bin, &floats(&normals), vertex);
    let nrm = push_accessor(
        root,
        nrm,
        normals.len(),
        json::accessor::Type::Vec3,
        f32_component(),
    );
    let mut attributes = BTreeMap::new();
    attributes.insert(Valid(json::mesh::Semantic::Positions), pos);
    attributes.insert(Valid(json::mesh::Semantic::Normals), nrm);
    if let Some(speeds) = &mesh.speeds {
        let view = push_view(root, bin, speeds, vertex);
        let acc = push_accessor(
            root,
            view,
            speeds.len(),
            json::accessor::Type::Scalar,
            f32_component(),
        );
        let name = SPEED_ATTRIBUTE.trim_start_matches('_').to_string();
        attributes.insert(Valid(json::mesh::Semantic::Extras(name)), acc);
    }
    let flat: Vec<u32> = mesh.indices.iter().flatten().copied().collect();
    let elements = Some(Valid(json::buffer::Target::ElementArrayBuffer));
    let idx = push_view(root, bin, &flat, elements);
    let u32_component = Valid(json::accessor::GenericComponentType(
        json::accessor::ComponentType::U32,
    ));
    let idx = push_accessor(
        root,
        idx,
        flat.len(),
        json::accessor::Type::Scalar,
        u32_component,
    );
    root.push(json::Buffer {
        byte_length: USize64::from(bin.len()),
        extensions: None,
        extras: Default::default(),
        uri: None,
    });
    json::mesh::Primitive {
        attributes,
        extensions: None,
        extras: Default::default(),
        indices: Some(idx),
        material: None,
        mode: Valid(json::mesh::Mode::Triangles),
        targets: None,
    }
}

fn f32_component() -> json::validation::Checked<json::accessor::GenericComponentType> {
    Valid(json::accessor::GenericComponentType(
        json::accessor::ComponentType::F32,
    ))
}

/// Appends 4-byte little-endian values to `bin` as a new buffer view of buffer 0.
fn push_view<T: Copy + ToLe>(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    values: &[T],
    target: Option<json::validation::Checked<json::buffer::Target>>,
) -> json::Index<json::buffer::View> {
    let offset = bin.len();
    for v in values {
        bin.extend_from_slice(&v.to_le());
    }
    root.push(json::buffer::View {
        buffer: json::Index::new(0),
        byte_length: USize64::from(bin.len() - offset),
        byte_offset: Some(USize64::from(offset)),
        byte_stride: None,
        extensions: None,
        extras: Default::default(),
        target,
    })
}

fn push_accessor(
    root: &mut json::Root,
    view: json::Index<json::buffer::View>,
    count: usize,
    type_: json::accessor::Type,
    component: json::validation::Checked<json::accessor::GenericComponentType>,
) -> json::Index<json::Accessor> {
    root.push(json::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64::from(count),
        component_type: component,
        extensions: None,
        extras: Default::default(),
        type_: Valid(type_),
        min: None,
        max: None,
        normalized: false,
        sparse: None,
    })
}

/// Little-endian bytes of a 4-byte value.
trait ToLe {
    fn to_le(self) -> [u8; 4];
}
impl ToLe for f32 {
    fn to_le(self) -> [u8; 4] {
        self.to_le_bytes()
    }
}
impl ToLe for u32 {
    fn to_le(self) -> [u8; 4] {
        self.to_le_bytes()
    }
}

/// Header + JSON chunk + optional BIN chunk, each chunk padded to 4 bytes.
fn assemble(mut text: Vec<u8>, mut bin: Vec<u8>) -> Result<Vec<u8>, GlbError> {
    text.resize(text.len().next_multiple_of(4), b' ');
    bin.resize(bin.len().next_multiple_of(4), 0);
    let bin_chunk = if bin.is_empty() { 0 } else { 8 + bin.len() };
    let total = 12 + 8 + text.len() + bin_chunk;
    let length = u32::try_from(total).map_err(|_| GlbError::TooLarge(total as u64))?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(GLB_MAGIC);
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&length.to_le_bytes());
    for (kind, data) in [(CHUNK_JSON, &text), (CHUNK_BIN, &bin)] {
        if data.is_empty() {
            continue;
        }
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(&kind.to_le_bytes());
        out.extend_from_slice(data);
    }
    Ok(out)
}
