//! A table of invalid scenes, each refused with the offending field named.

use serde_json::{Value, json};
use toonwater_engine::scene::{Limits, Scene, SceneError, validate};

fn base() -> Value {
    json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [1.0, 0.5, 0.5] },
        "fluid": { "particle_spacing": 0.02, "kernel_ratio": 1.7 },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.2, 0.2, 0.2] }]
    })
}

/// Sets `value` at a JSON pointer-like dotted path (array indices as numbers).
fn patched(path: &str, value: Value) -> Value {
    let mut doc = base();
    let mut cur = &mut doc;
    let parts: Vec<&str> = path.split('.').collect();
    for (k, part) in parts.iter().enumerate() {
        let last = k + 1 == parts.len();
        if let Ok(i) = part.parse::<usize>() {
            let arr = cur.as_array_mut().unwrap();
            while arr.len() <= i {
                arr.push(json!({}));
            }
            if last {
                arr[i] = value.clone();
            }
            cur = &mut arr[i];
        } else {
            let obj = cur.as_object_mut().unwrap();
            if last {
                obj.insert(part.to_string(), value.clone());
            }
            let next_is_index = parts.get(k + 1).is_some_and(|n| n.parse::<usize>().is_ok());
            let empty = if next_is_index { json!([]) } else { json!({}) };
            cur = obj.entry(part.to_string()).or_insert(empty);
        }
    }
    doc
}

fn refusal(doc: &Value, limits: &Limits) -> SceneError {
    let text = doc.to_string();
    let scene = match Scene::from_json(&text) {
        Ok(s) => s,
        Err(e) => return e,
    };
    match validate(&scene, limits) {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e,
    }
}

#[test]
fn the_base_scene_is_valid() {
    let scene = Scene::from_json(&base().to_string()).unwrap();
    let v = validate(&scene, &Limits::default()).unwrap();
    assert_eq!(v.initial_particles, 1000);
}

#[test]
fn invalid_scenes_are_refused_naming_the_field() {
    let big = json!(1e39); // parses to f32 infinity
    let table: Vec<(&str, Value, &str)> = vec![
        ("gravity", json!([0.0, big.clone(), -9.8]), "gravity"),
        ("domain.max", json!([0.0, 0.5, 0.5]), "domain.max"),
        ("domain.min", json!([0.0, big.clone(), 0.0]), "domain.min"),
        ("fluid.rest_density", json!(0.0), "fluid.rest_density"),
        ("fluid.rest_density", json!(-1.0), "fluid.rest_density"),
        (
            "fluid.particle_spacing",
            json!(-0.01),
            "fluid.particle_spacing",
        ),
        ("fluid.particle_mass", json!(0.02), "fluid.particle_spacing"),
        ("fluid.kernel_radius", json!(0.03), "fluid.kernel_ratio"),
        ("fluid.kernel_ratio", json!(1.0), "fluid.kernel_ratio"),
        ("fluid.kernel_ratio", json!(4.0), "fluid.kernel_ratio"),
        ("fluid.viscosity", json!(-3.5), "fluid.viscosity"),
        ("fluid.stiffness", json!(0.0), "fluid.stiffness"),
        (
            "fluid.surface_tension",
            json!(big.clone()),
            "fluid.surface_tension",
        ),
        ("fluid.colour", json!(1), "fluid.colour"),
        ("solver.frame_dt", json!(0.0), "solver.frame_dt"),
        ("solver.frame_dt", json!(-0.01), "solver.frame_dt"),
        ("solver.frame_dt", json!(5.0), "solver.frame_dt"),
        ("solver.cfl", json!(1.5), "solver.cfl"),
        ("solver.max_substeps", json!(0), "solver.max_substeps"),
        // Below 1e-5, above 0.5, not positive.
        (
            "solver.max_compression",
            json!(1e-6),
            "solver.max_compression",
        ),
        (
            "solver.max_compression",
            json!(0.6),
            "solver.max_compression",
        ),
        (
            "solver.max_compression",
            json!(-0.02),
            "solver.max_compression",
        ),
        ("solver.method", json!("sph2000"), "solver.method"),
        ("solver.walls", json!("ghost"), "solver.walls"),
        ("fill", json!("hcp"), "fill"),
        ("solver.free_surface", json!("open"), "solver.free_surface"),
        // The base scene runs `muller2003`, whose surface is not `dfsph`'s solve.
        (
            "solver.free_surface",
            json!("completed"),
            "solver.free_surface",
        ),
        // The base scene runs `muller2003`, which has no mirror walls.
        ("solver.walls", json!("mirror"), "solver.walls"),
        ("blocks.0.max", json!([1.2, 0.2, 0.2]), "blocks[0]"),
        ("blocks.0.max", json!([0.0, 0.2, 0.2]), "blocks[0].max"),
        (
            "blocks.0.velocity",
            json!([big.clone(), 0.0, 0.0]),
            "blocks[0].velocity",
        ),
        (
            "spheres.0",
            json!({"center": [0.95, 0.25, 0.25], "radius": 0.1}),
            "spheres[0]",
        ),
        (
            "spheres.0",
            json!({"center": [0.5, 0.25, 0.25], "radius": 0.0}),
            "spheres[0].radius",
        ),
        (
            "obstacles.0",
            json!({"shape": "box", "min": [0.5, 0.0, 0.0], "max": [0.4, 0.1, 0.1]}),
            "obstacles[0].max",
        ),
        (
            "obstacles.0",
            json!({"shape": "cone", "min": [0.5, 0.0, 0.0]}),
            "obstacles[0].shape",
        ),
        (
            "obstacles.0",
            json!({"shape": "sphere", "center": [0.5, 0.2, 0.2], "radius": -1.0}),
            "obstacles[0].radius",
        ),
        (
            "obstacles.0",
            json!({"shape": "box", "min": [0.5, 0.0, 0.0], "max": [0.6, 0.1, 0.1],
                   "motion": {"velocity": [0.0, 0.0, 500.0], "stop": 1.0}}),
            "obstacles[0].motion.velocity",
        ),
        (
            "obstacles.0",
            json!({"shape": "sphere", "center": [0.5, 0.2, 0.2], "radius": 0.05,
                   "motion": {"velocity": [big.clone(), 0.0, 0.0], "stop": 1.0}}),
            "obstacles[0].motion.velocity",
        ),
        (
            "obstacles.0",
            json!({"shape": "box", "min": [0.5, 0.0, 0.0], "max": [0.6, 0.1, 0.1],
                   "motion": {"velocity": [0.0, 0.0, 1.0], "start": 2.0, "stop": 1.0}}),
            "obstacles[0].motion.stop",
        ),
        (
            "obstacles.0",
            json!({"shape": "box", "min": [0.5, 0.0, 0.0], "max": [0.6, 0.1, 0.1],
                   "motion": {"velocity": [0.0, 0.0, 1.0], "start": -1.0, "stop": 1.0}}),
            "obstacles[0].motion.start",
        ),
        (
            "obstacles.0",
            json!({"shape": "box", "min": [0.5, 0.0, 0.0], "max": [0.6, 0.1, 0.1],
                   "motion": {"velocity": [0.0, 0.0, 1.0], "stop": 1e6}}),
            "obstacles[0].motion.stop",
        ),
        (
            "obstacles.0",
            json!({"shape": "box", "min": [0.5, 0.0, 0.0], "max": [0.6, 0.1, 0.1],
                   "motion": {"velocity": [0.0, 0.0, 1.0]}}),
            // A tagged shape is parsed whole, so a missing field is reported at the
            // obstacle (the message names `stop`), as for emitters.
            "obstacles[0]",
        ),
        (
            "obstacles.0",
            json!({"shape": "box", "min": [0.5, 0.0, 0.0], "max": [0.6, 0.1, 0.1],
                   "motion": {"velocity": [0.0, 0.0, 1.0], "stop": 1.0, "spin": 3}}),
            "obstacles[0]",
        ),
        (
            "obstacles.0",
            json!({"shape": "ramp", "from": [0.6, 0.0], "to": [0.4, 0.2]}),
            "obstacles[0].to",
        ),
        (
            "obstacles.0",
            json!({"shape": "ramp", "from": [0.4, big.clone()], "to": [0.6, 0.2]}),
            "obstacles[0].from",
        ),
        (
            "obstacles.0",
            json!({"shape": "ramp", "from": [1.2, 0.0], "to": [1.6, 0.2]}),
            "obstacles[0]",
        ),
        (
            "obstacles.0",
            json!({"shape": "ramp", "from": [0.4, -0.3], "to": [0.6, -0.1]}),
            "obstacles[0]",
        ),
        (
            "obstacles.0",
            json!({"shape": "ramp", "from": [0.4, 0.0, 0.0], "to": [0.6, 0.2]}),
            "obstacles[0]",
        ),
        (
            "emitters.0",
            json!({"position": [0.5, 0.25, 0.25], "direction": [0.0, 0.0, 0.0], "speed": 1.0, "radius": 0.05, "stop": 1.0}),
            "emitters[0].direction",
        ),
        (
            "emitters.0",
            json!({"position": [0.5, 0.25, 0.25], "direction": [0.0, 0.0, 1.0], "speed": 1.0, "radius": 0.05, "start": 2.0, "stop": 1.0}),
            "emitters[0].stop",
        ),
        (
            "emitters.0",
            json!({"position": [1.5, 0.25, 0.25], "direction": [0.0, 0.0, 1.0], "speed": 1.0, "radius": 0.05, "stop": 1.0}),
            "emitters[0]",
        ),
        (
            "emitters.0",
            json!({"position": [0.5, 0.25, 0.25], "direction": [0.0, 0.0, 1.0], "speed": 1.0, "radius": 0.05}),
            "emitters[0]",
        ),
        (
            "emitters.0",
            json!({"position": [0.5, 0.25, 0.25], "direction": [0.0, 0.0, 1.0], "speed": 1.0, "radius": 0.05, "rate": 1e9, "stop": 1.0}),
            "emitters[0]",
        ),
        ("jitter", json!(0.7), "jitter"),
        ("camera.view", json!("sideways"), "camera.view"),
        (
            "camera.frame",
            json!({"min": [0.0, 0.0, 0.3], "max": [1.0, 0.5, 0.2]}),
            "camera.frame.max",
        ),
        (
            "camera.frame",
            json!({"min": [0.0, big.clone(), 0.0], "max": [1.0, 0.5, 0.5]}),
            "camera.frame.min",
        ),
        (
            "camera.frame",
            json!({"min": [0.0, 0.0, -1e30], "max": [1.0, 0.5, 0.5]}),
            "camera.frame",
        ),
        ("camera.lens", json!(50), "camera.lens"),
        ("unknown_top_level", json!(true), "unknown_top_level"),
    ];
    for (path, value, field) in table {
        let err = refusal(&patched(path, value.clone()), &Limits::default());
        assert_eq!(err.field(), Some(field), "{path} = {value}: {err}");
        assert!(!err.to_string().is_empty());
    }
}

#[test]
fn mirror_walls_are_dfsph_s_and_muller2003_refuses_them_saying_so() {
    let mut doc = patched("solver.walls", json!("mirror"));
    let e = refusal(&doc, &Limits::default());
    assert_eq!(e.field(), Some("solver.walls"));
    let text = e.to_string();
    assert!(text.contains("mirror") && text.contains("dfsph"), "{text}");
    doc["solver"]["method"] = json!("dfsph");
    let scene = Scene::from_json(&doc.to_string()).unwrap();
    assert!(validate(&scene, &Limits::default()).is_ok());
    // Both names parse for `dfsph`, and leaving it out is Akinci's points.
    for walls in ["akinci2012", "mirror"] {
        doc["solver"]["walls"] = json!(walls);
        let scene = Scene::from_json(&doc.to_string()).unwrap();
        assert_eq!(scene.solver.walls.name(), walls);
    }
    let scene = Scene::from_json(&base().to_string()).unwrap();
    assert_eq!(scene.solver.walls.name(), "akinci2012");
}

/// `fill: "fcc"` puts the face-centred lattice at number density 1/s³ (N s³ is the
/// block's volume within a layer), every particle at least the close packing's nearest
/// distance 2^(1/6) s from every other, the grid fitted to the domain across x and y;
/// leaving it out is the cubic lattice of before.
#[test]
fn the_fcc_fill_keeps_the_number_density_and_the_close_packing() {
    let mut doc = base();
    doc["solver"] = json!({ "method": "dfsph", "free_surface": "completed" });
    doc["fill"] = json!("fcc");
    let scene = Scene::from_json(&doc.to_string()).unwrap();
    let v = validate(&scene, &Limits::default()).unwrap();
    let s = v.fluid.spacing as f64;
    let grid = v.fluid.lattice;
    assert!((grid.cell_volume() / s.powi(3) - 1.0).abs() < 1e-5);
    for a in 0..2 {
        let steps = (scene.domain.max[a] - scene.domain.min[a]) / grid.pitch[a];
        assert!((steps - steps.round()).abs() < 1e-3, "axis {a}: {steps}");
    }
    let (x, _) = toonwater_engine::scene::fill(&v);
    assert_eq!(x.len(), v.initial_particles);
    // A 0.2 m cube: N s³ within one layer step (of 0.2² m²) of 0.2³ m³.
    let volume = x.len() as f64 * s.powi(3);
    let layer = 0.04 * grid.pitch[2] as f64;
    assert!((volume - 0.008).abs() < layer, "{volume} m³");
    let nearest = 2f64.powf(1.0 / 6.0) * s;
    let mut closest = f64::INFINITY;
    for (i, a) in x.iter().enumerate().step_by(7) {
        for b in &x[i + 1..] {
            closest = closest.min(a.distance(*b) as f64);
        }
    }
    assert!(
        (closest / nearest - 1.0).abs() < 0.03,
        "{closest} vs {nearest}"
    );
    let plain = validate(
        &Scene::from_json(&base().to_string()).unwrap(),
        &Limits::default(),
    );
    assert_eq!(plain.unwrap().fluid.lattice.pitch, [0.02; 3]);
}

#[test]
fn too_many_particles_are_refused_before_allocation() {
    // A sphere of 100 m radius at 2 cm spacing would be 5e11 particles: refused by volume
    // without walking (or allocating) them.
    let mut doc = base();
    doc["domain"]["max"] = json!([300.0, 300.0, 300.0]);
    doc["spheres"] = json!([{ "center": [150.0, 150.0, 150.0], "radius": 100.0 }]);
    let limits = Limits {
        max_grid_cells: usize::MAX,
        ..Limits::default()
    };
    match refusal(&doc, &limits) {
        SceneError::TooManyParticles {
            field,
            count,
            limit,
        } => {
            assert_eq!(field, "spheres[0]");
            assert!(count > 1e11 as u64 && limit == 2_000_000);
        }
        e => panic!("wrong error {e}"),
    }
    // Just over a small configured limit: the exact count is checked too.
    let limits = Limits {
        max_particles: 999,
        ..Limits::default()
    };
    assert!(matches!(
        refusal(&base(), &limits),
        SceneError::TooManyParticles { .. }
    ));
}

#[test]
fn a_domain_needing_too_many_grid_cells_is_refused() {
    let mut doc = base();
    doc["domain"]["max"] = json!([100.0, 100.0, 100.0]);
    assert_eq!(refusal(&doc, &Limits::default()).field(), Some("domain"));
}

#[test]
fn overlapping_shapes_share_lattice_points() {
    let mut doc = base();
    doc["blocks"] = json!([
        { "min": [0.0, 0.0, 0.0], "max": [0.2, 0.2, 0.2] },
        { "min": [0.1, 0.0, 0.0], "max": [0.3, 0.2, 0.2] }
    ]);
    let v = validate(
        &Scene::from_json(&doc.to_string()).unwrap(),
        &Limits::default(),
    )
    .unwrap();
    assert_eq!(v.initial_particles, 15 * 10 * 10);
}

/// Mirror walls: no point of the cubic fill lies nearer a domain wall than half a spacing,
/// where the domain is not a whole number of spacings (SPHERIC test 2's tank at
/// s = 0.55/30 m put the last layer 0.045 s from its 1 m wall, and the run blew up on its
/// images); Akinci's points continue the lattice, so the same scene keeps that layer.
#[test]
fn mirror_walls_fill_no_point_within_half_a_spacing_of_a_wall() {
    let s = 0.55 / 30.0;
    let mut doc = json!({
        "domain": { "min": [0.0, 0.0, 0.0], "max": [0.3, 1.0, 0.4] },
        "fluid": { "particle_spacing": s, "kernel_ratio": 2.0 },
        "solver": { "method": "dfsph" },
        "blocks": [{ "min": [0.0, 0.0, 0.0], "max": [0.3, 1.0, 0.2] }]
    });
    let nearest_wall = |doc: &Value| {
        let scene = Scene::from_json(&doc.to_string()).unwrap();
        let v = validate(&scene, &Limits::default()).unwrap();
        let (x, _) = toonwater_engine::scene::fill(&v);
        assert_eq!(x.len(), v.initial_particles);
        let gap = x
            .iter()
            .flat_map(|p| {
                (0..3).flat_map(move |a| [p[a] - scene.domain.min[a], scene.domain.max[a] - p[a]])
            })
            .fold(f32::MAX, f32::min);
        (gap / s, x.len())
    };
    let (akinci_gap, akinci_n) = nearest_wall(&doc);
    assert!(akinci_gap < 0.1, "{akinci_gap} spacings");
    doc["solver"]["walls"] = json!("mirror");
    let (mirror_gap, mirror_n) = nearest_wall(&doc);
    assert!(mirror_gap > 0.499, "{mirror_gap} spacings");
    // 0.3 / s = 16.4 columns (the last 0.86 s from its wall) and 11 layers up to the
    // block's top, 0.2 m (a free surface, not a wall); of the 54.5 rows across y the last,
    // 0.045 s from y = 1 m, goes.
    assert_eq!(
        akinci_n - mirror_n,
        16 * 11,
        "{akinci_n} against {mirror_n}"
    );
}
