//! The `.glb` read back with the `gltf` crate: counts, bounds, index ranges, frame, speeds,
//! the material and speed colours, the empty case, and byte-identical output at any thread
//! count.

use glam::Vec3;

use super::glb::{GENERATOR, MATERIAL_NAME, MESH_NAME, encode_glb, encode_glb_with, to_y_up};
use super::look::{GlbLook, METALLIC, ROUGHNESS, linear};
use crate::mesh::Mesh;
use crate::render::Style;
use crate::surface::{SurfaceParams, extract};

/// A droplet cloud: lattice sites within 4 spacings of two centres.
fn droplets(spacing: f32) -> Vec<Vec3> {
    let mut out = Vec::new();
    for centre in [Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.25, 0.2, 0.32)] {
        for z in -4..=4 {
            for y in -4..=4 {
                for x in -4..=4 {
                    let site = Vec3::new(x as f32, y as f32, z as f32);
                    if site.length() <= 4.0 {
                        out.push(centre + site * spacing);
                    }
                }
            }
        }
    }
    out
}

fn surface(with_speeds: bool) -> Mesh {
    let positions = droplets(0.02);
    let velocities: Vec<Vec3> = positions.iter().map(|p| Vec3::new(p.y, 0.0, 1.0)).collect();
    let v = with_speeds.then_some(velocities.as_slice());
    extract(&positions, v, &SurfaceParams::for_spacing(0.02)).expect("extract")
}

/// Reads a primitive's accessor as raw f32s straight from the BIN chunk.
fn floats(blob: &[u8], accessor: &gltf::Accessor) -> Vec<f32> {
    let view = accessor.view().expect("a buffer view");
    let start = view.offset() + accessor.offset();
    let len = accessor.count() * accessor.dimensions().multiplicity() * 4;
    blob[start..start + len]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

#[test]
fn a_glb_reads_back_with_counts_bounds_and_index_ranges() {
    let mesh = surface(true);
    let bytes = encode_glb(&mesh).expect("encode");
    assert_eq!(bytes.len() % 4, 0);
    let file = gltf::Gltf::from_slice(&bytes).expect("gltf reads it");
    assert_eq!(
        file.document.as_json().asset.generator.as_deref(),
        Some(GENERATOR)
    );
    let blob = file.blob.as_deref().expect("a BIN chunk");
    let scene = file.document.default_scene().expect("a default scene");
    let node = scene.nodes().next().expect("one node");
    let primitive = node
        .mesh()
        .expect("a mesh")
        .primitives()
        .next()
        .expect("one primitive");
    assert_eq!(primitive.mode(), gltf::mesh::Mode::Triangles);
    let reader = primitive.reader(|_| Some(blob));
    let positions: Vec<[f32; 3]> = reader.read_positions().expect("POSITION").collect();
    let normals: Vec<[f32; 3]> = reader.read_normals().expect("NORMAL").collect();
    assert_eq!(positions.len(), mesh.vertex_count());
    assert_eq!(normals.len(), mesh.vertex_count());
    for (i, p) in positions.iter().enumerate() {
        assert_eq!(
            *p,
            to_y_up(mesh.positions[i]).to_array(),
            "vertex {i} in y-up"
        );
    }
    for n in &normals {
        assert!((Vec3::from_array(*n).length() - 1.0).abs() < 1e-5);
    }
    let bounds = primitive.bounding_box();
    let lo = positions
        .iter()
        .fold([f32::MAX; 3], |a, p| [0, 1, 2].map(|k| a[k].min(p[k])));
    let hi = positions
        .iter()
        .fold([f32::MIN; 3], |a, p| [0, 1, 2].map(|k| a[k].max(p[k])));
    assert_eq!((bounds.min, bounds.max), (lo, hi));
    let indices: Vec<u32> = reader.read_indices().expect("indices").into_u32().collect();
    assert_eq!(indices.len(), 3 * mesh.triangle_count());
    assert!(indices.iter().all(|&i| (i as usize) < positions.len()));
    assert_eq!(indices, mesh.indices.concat());
    let speed = primitive
        .get(&gltf::Semantic::Extras("SPEED".into()))
        .expect("_SPEED attribute");
    let speeds = floats(blob, &speed);
    assert_eq!(Some(&speeds), mesh.speeds.as_ref());
}

#[test]
fn y_up_conversion_keeps_winding_and_maps_up_to_up() {
    assert_eq!(to_y_up(Vec3::Z), Vec3::Y);
    let (a, b, c) = (Vec3::X, Vec3::Y, Vec3::new(0.3, -0.7, 0.2));
    let before = a.cross(b).dot(c);
    let after = to_y_up(a).cross(to_y_up(b)).dot(to_y_up(c));
    assert!(
        (before - after).abs() < 1e-6,
        "a rotation keeps orientation"
    );
}

#[test]
fn no_fluid_gives_a_valid_glb_with_an_empty_scene() {
    let bytes = encode_glb(&Mesh::default()).expect("encode");
    let file = gltf::Gltf::from_slice(&bytes).expect("gltf reads it");
    let scene = file.document.default_scene().expect("a default scene");
    let nodes: Vec<_> = scene.nodes().collect();
    assert_eq!(nodes.len(), 1);
    assert!(nodes[0].mesh().is_none(), "the one node is empty");
    assert_eq!(file.document.meshes().count(), 0);
    assert_eq!(file.document.buffers().count(), 0);
    assert_eq!(file.document.materials().count(), 0);
    assert!(file.blob.is_none());
}

#[test]
fn a_mesh_without_speeds_has_no_speed_attribute() {
    let bytes = encode_glb(&surface(false)).expect("encode");
    let file = gltf::Gltf::from_slice(&bytes).expect("gltf reads it");
    let mesh = file.document.meshes().next().expect("a mesh");
    let primitive = mesh.primitives().next().expect("a primitive");
    assert_eq!(primitive.attributes().count(), 2);
}

#[test]
fn inconsistent_meshes_are_refused() {
    let mut mesh = surface(false);
    mesh.indices.push([0, 1, mesh.vertex_count() as u32]);
    assert!(encode_glb(&mesh).is_err());
    let mut mesh = surface(false);
    mesh.normals.pop();
    assert!(encode_glb(&mesh).is_err());
    let mut mesh = surface(false);
    mesh.positions[5].x = f32::NAN;
    assert!(encode_glb(&mesh).is_err(), "NaN would make min/max null");
}

#[test]
fn the_same_particles_give_the_same_glb_bytes_at_one_and_two_threads() {
    let glb = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        pool.install(|| encode_glb(&surface(true)).expect("encode"))
    };
    let (one, two) = (glb(1), glb(2));
    assert!(!one.is_empty());
    assert!(one == two, "glb bytes differ between 1 and 2 threads");
}

/// The one primitive of a `.glb` and its file.
fn primitive_of(bytes: &[u8]) -> gltf::Gltf {
    gltf::Gltf::from_slice(bytes).expect("gltf reads it")
}

fn json_extras(extras: &gltf::json::Extras) -> serde_json::Value {
    let raw = extras.as_ref().expect("extras");
    serde_json::from_str(raw.get()).expect("extras are JSON")
}

#[test]
fn a_mesh_without_speeds_has_the_palette_water_as_base_colour() {
    let file = primitive_of(&encode_glb(&surface(false)).expect("encode"));
    let root = file.document.as_json();
    assert_eq!(root.meshes[0].name.as_deref(), Some(MESH_NAME));
    assert_eq!(root.nodes[0].name.as_deref(), Some(MESH_NAME));
    assert_eq!(root.materials[0].name.as_deref(), Some(MATERIAL_NAME));
    let mesh = file.document.meshes().next().expect("a mesh");
    let primitive = mesh.primitives().next().expect("a primitive");
    let material = primitive.material();
    assert_eq!(
        material.index(),
        Some(0),
        "the primitive names its material"
    );
    let pbr = material.pbr_metallic_roughness();
    let water = linear(Style::default().palette.water[1]);
    assert_eq!(pbr.base_color_factor(), water.extend(1.0).to_array());
    assert_eq!(pbr.metallic_factor(), METALLIC);
    assert_eq!(pbr.roughness_factor(), ROUGHNESS);
    assert!(primitive.get(&gltf::Semantic::Colors(0)).is_none());
    assert!(mesh.extras().is_none(), "no speed ramp without speeds");
    let extras = json_extras(material.extras());
    let colour: Vec<f32> = serde_json::from_value(extras["water_colour"].clone()).unwrap();
    assert_eq!(colour, water.to_array());
}

#[test]
fn speeds_are_also_written_as_a_colour_ramp_from_water_to_foam() {
    let mesh = surface(true);
    let look = GlbLook::default();
    let bytes = encode_glb(&mesh).expect("encode");
    let file = primitive_of(&bytes);
    let blob = file.blob.as_deref().expect("a BIN chunk");
    let gmesh = file.document.meshes().next().expect("a mesh");
    let primitive = gmesh.primitives().next().expect("a primitive");
    // glTF multiplies the base colour by COLOR_0: white keeps the ramp's colours.
    let pbr = primitive.material().pbr_metallic_roughness();
    assert_eq!(pbr.base_color_factor(), [1.0; 4]);
    let colour = primitive.get(&gltf::Semantic::Colors(0)).expect("COLOR_0");
    assert_eq!(colour.data_type(), gltf::accessor::DataType::U8);
    assert_eq!(colour.dimensions(), gltf::accessor::Dimensions::Vec4);
    assert!(colour.normalized());
    assert_eq!(colour.count(), mesh.vertex_count());
    let reader = primitive.reader(|_| Some(blob));
    let colours: Vec<[u8; 4]> = reader
        .read_colors(0)
        .expect("COLOR_0 reads")
        .into_rgba_u8()
        .collect();
    let speeds = mesh.speeds.as_ref().expect("speeds");
    for (c, &s) in colours.iter().zip(speeds) {
        assert_eq!(*c, look.speed_colour(s));
    }
    let extras = json_extras(gmesh.extras());
    let ramp = &extras["speed_colour"];
    assert_eq!(ramp["unit"], "m/s");
    assert_eq!(ramp["colour_attribute"], "COLOR_0");
    assert_eq!(ramp["speed_attribute"], "_SPEED");
    assert_eq!(
        ramp["rest_speed"].as_f64().map(|v| v as f32),
        Some(look.rest_speed())
    );
    assert_eq!(
        ramp["foam_speed"].as_f64().map(|v| v as f32),
        Some(look.foam_speed())
    );
    // The test surface moves at 1 m/s and up: above the ramp's start, so not every vertex
    // is water-coloured.
    assert!(colours.iter().any(|c| *c != look.speed_colour(0.0)));
}

#[test]
fn the_speed_ramp_runs_from_the_water_colour_to_the_foam_colour() {
    let style = Style::default();
    let look = GlbLook::from_style(&style);
    assert_eq!(look.rest_speed(), style.crest_speed);
    assert_eq!(look.foam_speed(), 2.0 * style.crest_speed);
    let byte = |v: f32| (v * 255.0).round() as u8;
    let water = linear(style.palette.water[1]);
    assert_eq!(
        look.speed_colour(0.0),
        [byte(water.x), byte(water.y), byte(water.z), 255]
    );
    assert_eq!(look.speed_colour(look.rest_speed()), look.speed_colour(0.0));
    assert_eq!(look.speed_colour(look.foam_speed()), [255; 4]);
    assert_eq!(look.speed_colour(100.0), [255; 4]);
    let mut last = look.speed_colour(0.0);
    for i in 1..=40 {
        let c = look.speed_colour(i as f32 * 0.05);
        assert!((0..3).all(|k| c[k] >= last[k]), "the ramp only brightens");
        last = c;
    }
}

#[test]
fn srgb_converts_to_linear_at_the_ends_and_the_middle() {
    assert_eq!(linear([0, 0, 0]), Vec3::ZERO);
    assert_eq!(linear([255, 255, 255]), Vec3::ONE);
    // sRGB 188 is linear 0.5 to within the 8-bit step.
    assert!((linear([188, 188, 188]).x - 0.5).abs() < 0.003);
}

#[test]
fn another_style_gives_its_own_palette_colours() {
    let mut style = Style::default();
    style.palette.water = vec![[0, 0, 0], [10, 200, 30], [255, 255, 255]];
    style.palette.foam = [200, 0, 0];
    let look = GlbLook::from_style(&style);
    let file = primitive_of(&encode_glb_with(&surface(false), &look).expect("encode"));
    let material = file.document.materials().next().expect("a material");
    let base = material.pbr_metallic_roughness().base_color_factor();
    assert_eq!(base, linear([10, 200, 30]).extend(1.0).to_array());
    assert_eq!(look.speed_colour(100.0), [byte_of(200), 0, 0, 255]);
}

fn byte_of(srgb: u8) -> u8 {
    (linear([srgb, 0, 0]).x * 255.0).round() as u8
}
