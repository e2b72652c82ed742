//! Binary glTF 2.0 (`.glb`) of a [`Mesh`]: one mesh, one node, one scene, one material.
//!
//! Layout: a 12-byte header, a JSON chunk (padded with spaces) and a BIN chunk (padded
//! with zeros) holding, in order, POSITION (f32×3), NORMAL (f32×3), when the mesh has
//! speeds the `_SPEED` attribute (f32, m/s) and `COLOR_0` (u8×4 normalised, linear RGBA),
//! then the u32 triangle indices, one buffer view each. glTF is y-up, the engine z-up:
//! `(x, y, z) → (x, z, −y)`, a rotation, so winding and handedness stay. No triangles → a
//! valid file whose scene holds one empty node and that has no buffer.
//!
//! The material "toonwater water" and the speed ramp in `COLOR_0` come from the style's
//! palette ([`GlbLook`]); the ramp's speeds and colours are in the file's extras: the
//! mesh's `speed_colour` (`rest_speed`, `foam_speed` in m/s, and the attribute names) and
//! the material's `water_colour` and `foam_colour` (linear RGB). `_SPEED` is kept for
//! readers that want the speed itself; `COLOR_0` is what every viewer shows (Blender 3.4's
//! importer reads it as the colour attribute `Col` and multiplies it into the material).
//!
//! A sequence is one `.glb` per frame, not one animated glTF: glTF animates a mesh's shape
//! only through morph targets, which keep the vertex count and triangles fixed, while the
//! marching-cubes surface has a new vertex count and topology every frame.

use std::collections::BTreeMap;

use glam::Vec3;
use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;
use serde::Serialize;

use super::look::{GlbLook, METALLIC, ROUGHNESS};
use crate::mesh::Mesh;

/// `asset.generator` in every file.
pub const GENERATOR: &str = concat!("toonwater ", env!("CARGO_PKG_VERSION"));
/// Name of the per-vertex fluid speed attribute (m/s); glTF wants a leading underscore
/// for application-specific semantics.
pub const SPEED_ATTRIBUTE: &str = "_SPEED";
/// Name of the water material (Blender names the imported material after it).
pub const MATERIAL_NAME: &str = "toonwater water";
/// Name of the mesh and its node (Blender names the imported object after the node).
pub const MESH_NAME: &str = "toonwater surface";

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

/// Encodes `mesh` as a binary glTF file with the look of the default style. The bytes
/// depend only on the mesh.
pub fn encode_glb(mesh: &Mesh) -> Result<Vec<u8>, GlbError> {
    encode_glb_with(mesh, &GlbLook::default())
}

/// Encodes `mesh` as a binary glTF file with the material and speed colours of `look`.
/// The bytes depend only on the mesh and the look.
pub fn encode_glb_with(mesh: &Mesh, look: &GlbLook) -> Result<Vec<u8>, GlbError> {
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
        let mut primitive = add_primitive(&mut root, &mut bin, mesh, look);
        let coloured = mesh.speeds.is_some();
        primitive.material = Some(root.push(material(look, coloured)?));
        let extras = if coloured {
            raw_json(&speed_extras(look))?
        } else {
            None
        };
        node.mesh = Some(root.push(json::Mesh {
            extensions: None,
            extras,
            name: Some(MESH_NAME.to_string()),
            primitives: vec![primitive],
            weights: None,
        }));
        node.name = Some(MESH_NAME.to_string());
    }
    let node = root.push(node);
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: None,
        nodes: vec![node],
    });
    root.scene = Some(scene);
    let text = root.to_vec()?;
    assemble(text, bin)
}

/// The water material: the water colour as base colour, or white when `COLOR_0` carries
/// the colour (glTF multiplies the two).
fn material(look: &GlbLook, coloured: bool) -> Result<json::Material, GlbError> {
    let base = if coloured {
        [1.0; 4]
    } else {
        look.water().extend(1.0).to_array()
    };
    let extras = MaterialExtras {
        water_colour: look.water().to_array(),
        foam_colour: look.foam().to_array(),
    };
    Ok(json::Material {
        name: Some(MATERIAL_NAME.to_string()),
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: json::material::PbrBaseColorFactor(base),
            metallic_factor: json::material::StrengthFactor(METALLIC),
            roughness_factor: json::material::StrengthFactor(ROUGHNESS),
            ..Default::default()
        },
        extras: raw_json(&extras)?,
        ..Default::default()
    })
}

/// The material's extras: the palette colours it was made from, linear RGB.
#[derive(Serialize)]
struct MaterialExtras {
    water_colour: [f32; 3],
    foam_colour: [f32; 3],
}

/// The mesh's extras: which attributes carry the speed and how `COLOR_0` maps it.
#[derive(Serialize)]
struct MeshExtras {
    speed_colour: SpeedColour,
}

#[derive(Serialize)]
struct SpeedColour {
    speed_attribute: &'static str,
    colour_attribute: &'static str,
    unit: &'static str,
    rest_speed: f32,
    foam_speed: f32,
}

fn speed_extras(look: &GlbLook) -> MeshExtras {
    MeshExtras {
        speed_colour: SpeedColour {
            speed_attribute: SPEED_ATTRIBUTE,
            colour_attribute: "COLOR_0",
            unit: "m/s",
            rest_speed: look.rest_speed(),
            foam_speed: look.foam_speed(),
        },
    }
}

/// `value` as glTF extras; f32 fields print as the shortest decimal that reads back.
fn raw_json(value: &impl Serialize) -> Result<json::Extras, GlbError> {
    let text = serde_json::to_string(value)?;
    Ok(Some(serde_json::value::RawValue::from_string(text)?))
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
fn add_primitive(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    mesh: &Mesh,
    look: &GlbLook,
) -> json::mesh::Primitive {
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
        let colours: Vec<[u8; 4]> = speeds.iter().map(|&s| look.speed_colour(s)).collect();
        let view = push_view(root, bin, &colours, vertex);
        let u8_component = Valid(json::accessor::GenericComponentType(
            json::accessor::ComponentType::U8,
        ));
        let acc = push_accessor(
            root,
            view,
            colours.len(),
            json::accessor::Type::Vec4,
            u8_component,
        );
        root.accessors[acc.value()].normalized = true;
        attributes.insert(Valid(json::mesh::Semantic::Colors(0)), acc);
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
        name: None,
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
        name: None,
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
        name: None,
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
impl ToLe for [u8; 4] {
    fn to_le(self) -> [u8; 4] {
        self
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
