//! Scene validation: every number checked, the discretisation resolved, the particle count
//! bounded before anything is allocated.

use super::error::{Problem, SceneError};
use super::lattice;
use super::quality::apply_quality;
use super::schema::{
    DEFAULT_ARTIFICIAL_VISCOSITY, DEFAULT_DENSITY_DIFFUSION, Emitter, FillLattice, FreeSurface,
    Motion, Obstacle, Probe, Scene, SolverMethod, WallModel,
};
use super::valid::{FillGrid, FluidParams, Limits, ValidScene};

/// Fewest and most neighbours (within h, self included) a lattice particle may expect.
pub const NEIGHBOUR_RANGE: (f32, f32) = (10.0, 200.0);
/// Most blocks plus spheres: overlap removal tests each lattice point against earlier shapes.
pub const MAX_SHAPES: usize = 256;
/// Most emitters and most obstacles, each.
pub const MAX_EMITTERS: usize = 64;
/// Most obstacles; each is tested against every particle every substep.
pub const MAX_OBSTACLES: usize = 64;
/// Longest frame, seconds.
pub const MAX_FRAME_DT: f32 = 1.0;
/// Most substeps per frame a scene may allow.
pub const MAX_SUBSTEPS: u32 = 100_000;
/// `dfsph` tolerance range, dimensionless: below 1e-5 single precision cannot resolve the
/// residual; above 0.1 the fluid is no longer incompressible in any useful sense.
pub const MIN_TOLERANCE: f32 = 1e-5;
/// Largest `dfsph` tolerance, dimensionless.
pub const MAX_TOLERANCE: f32 = 0.1;
/// Largest `dfsph` `solver.max_compression`, dimensionless (its smallest is
/// [`MIN_TOLERANCE`]).
pub const MAX_COMPRESSION: f32 = 0.5;
/// Most `dfsph` solver iterations per substep a scene may allow.
pub const MAX_ITERATIONS: u32 = 10_000;
/// Most probes a scene may have; each reads the fluid around it at every sample.
pub const MAX_PROBES: usize = 256;
/// Longest probe name, characters.
pub const MAX_PROBE_NAME: usize = 64;

fn finite(field: &str, v: f32) -> Result<f32, SceneError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(SceneError::invalid(field, Problem::NotFinite { value: v }))
    }
}

fn positive(field: &str, v: f32) -> Result<f32, SceneError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(SceneError::invalid(
            field,
            Problem::NotPositive { value: v },
        ))
    }
}

fn non_negative(field: &str, v: f32) -> Result<f32, SceneError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(SceneError::invalid(field, Problem::Negative { value: v }))
    }
}

/// A coefficient in [0, 1]: beyond 1 either stabilising term would dominate the physics it
/// is meant to regularise.
fn unit_interval(field: &str, v: f32) -> Result<f32, SceneError> {
    let v = non_negative(field, v)?;
    if v > 1.0 {
        return Err(SceneError::invalid(
            field,
            Problem::OutOfRange {
                value: v,
                min: 0.0,
                max: 1.0,
                min_inclusive: true,
                max_inclusive: true,
            },
        ));
    }
    Ok(v)
}

fn vec3(field: &str, v: [f32; 3]) -> Result<[f32; 3], SceneError> {
    for (axis, value) in v.into_iter().enumerate() {
        if !value.is_finite() {
            return Err(SceneError::invalid(
                field,
                Problem::ComponentNotFinite { axis, value },
            ));
        }
    }
    Ok(v)
}

/// Checks that [min, max] is a proper box inside the domain (when `domain` is given).
fn check_box(
    field: &str,
    min: [f32; 3],
    max: [f32; 3],
    domain: Option<([f32; 3], [f32; 3])>,
) -> Result<(), SceneError> {
    vec3(&format!("{field}.min"), min)?;
    vec3(&format!("{field}.max"), max)?;
    for a in 0..3 {
        if max[a] <= min[a] {
            return Err(SceneError::invalid(
                format!("{field}.max"),
                Problem::NotAboveMin {
                    axis: a,
                    min: min[a],
                    max: max[a],
                },
            ));
        }
    }
    if let Some((dmin, dmax)) = domain {
        for a in 0..3 {
            if min[a] < dmin[a] || max[a] > dmax[a] {
                return Err(SceneError::invalid(
                    field,
                    Problem::OutsideDomain { axis: a },
                ));
            }
        }
    }
    Ok(())
}

fn check_ball_inside(
    field: &str,
    center: [f32; 3],
    radius: f32,
    dmin: [f32; 3],
    dmax: [f32; 3],
) -> Result<(), SceneError> {
    for a in 0..3 {
        if center[a] - radius < dmin[a] || center[a] + radius > dmax[a] {
            return Err(SceneError::invalid(
                field,
                Problem::OutsideDomain { axis: a },
            ));
        }
    }
    Ok(())
}

fn resolve_fluid(scene: &Scene) -> Result<FluidParams, SceneError> {
    let f = &scene.fluid;
    let rest_density = positive("fluid.rest_density", f.rest_density)?;
    let (mass, spacing) = match (f.particle_mass, f.particle_spacing) {
        (Some(_), Some(_)) => {
            return Err(SceneError::invalid(
                "fluid.particle_spacing",
                Problem::Exclusive {
                    first: "particle_mass",
                    second: "particle_spacing",
                },
            ));
        }
        (None, Some(s)) => {
            let s = positive("fluid.particle_spacing", s)?;
            (rest_density * s * s * s, s)
        }
        (m, None) => {
            let m = positive("fluid.particle_mass", m.unwrap_or(0.02))?;
            (m, (m / rest_density).cbrt())
        }
    };
    if !(mass.is_normal() && spacing.is_normal()) {
        // Name the field the scene gave: a tiny spacing underflows the mass as surely as a
        // tiny mass (or a huge density under the default mass) underflows the spacing.
        let (field, value) = match (f.particle_spacing, f.particle_mass) {
            (Some(s), _) => ("fluid.particle_spacing", s),
            (None, Some(m)) => ("fluid.particle_mass", m),
            (None, None) => ("fluid.rest_density", rest_density),
        };
        return Err(SceneError::invalid(
            field,
            Problem::Unrepresentable { value },
        ));
    }
    let (kernel_radius, kernel_field) = match (f.kernel_radius, f.kernel_ratio) {
        (Some(_), Some(_)) => {
            return Err(SceneError::invalid(
                "fluid.kernel_ratio",
                Problem::Exclusive {
                    first: "kernel_radius",
                    second: "kernel_ratio",
                },
            ));
        }
        (None, Some(r)) => (
            positive("fluid.kernel_ratio", r)? * spacing,
            "fluid.kernel_ratio",
        ),
        (h, None) => (
            positive("fluid.kernel_radius", h.unwrap_or(0.0457))?,
            "fluid.kernel_radius",
        ),
    };
    let params = FluidParams {
        rest_density,
        mass,
        spacing,
        kernel_radius,
        viscosity: non_negative("fluid.viscosity", f.viscosity)?,
        stiffness: positive("fluid.stiffness", f.stiffness)?,
        surface_tension: match f.surface_tension {
            Some(s) => Some(non_negative("fluid.surface_tension", s)?),
            None => None,
        },
        clamp_pressure: f.clamp_pressure,
        artificial_viscosity: unit_interval(
            "fluid.artificial_viscosity",
            f.artificial_viscosity
                .unwrap_or(DEFAULT_ARTIFICIAL_VISCOSITY),
        )?,
        density_diffusion: unit_interval(
            "fluid.density_diffusion",
            f.density_diffusion.unwrap_or(DEFAULT_DENSITY_DIFFUSION),
        )?,
        lattice: match scene.fill {
            FillLattice::Cubic => FillGrid::cubic(spacing),
            FillLattice::Fcc => FillGrid::fcc(
                spacing,
                [0, 1, 2].map(|a| scene.domain.max[a] - scene.domain.min[a]),
            ),
        },
    };
    let n = params.expected_neighbours();
    let (lo, hi) = NEIGHBOUR_RANGE;
    if !(lo..=hi).contains(&n) {
        return Err(SceneError::invalid(
            kernel_field,
            Problem::Neighbours {
                kernel_radius,
                spacing,
                neighbours: n,
                min: lo,
                max: hi,
            },
        ));
    }
    Ok(params)
}

fn check_solver(scene: &Scene) -> Result<(), SceneError> {
    let s = &scene.solver;
    let dt = positive("solver.frame_dt", s.frame_dt)?;
    if dt > MAX_FRAME_DT {
        return Err(SceneError::invalid(
            "solver.frame_dt",
            Problem::AtMost {
                value: dt,
                max: MAX_FRAME_DT,
                unit: "s",
            },
        ));
    }
    let cfl = positive("solver.cfl", s.cfl)?;
    if cfl > 1.0 {
        return Err(SceneError::invalid(
            "solver.cfl",
            Problem::OutOfRange {
                value: cfl,
                min: 0.0,
                max: 1.0,
                min_inclusive: false,
                max_inclusive: true,
            },
        ));
    }
    if s.max_substeps == 0 || s.max_substeps > MAX_SUBSTEPS {
        return Err(SceneError::invalid(
            "solver.max_substeps",
            Problem::CountOutOfRange {
                value: s.max_substeps,
                min: 1,
                max: MAX_SUBSTEPS,
            },
        ));
    }
    for (field, tol) in [
        ("solver.tolerance", s.tolerance),
        ("solver.divergence_tolerance", s.divergence_tolerance),
    ] {
        let tol = positive(field, tol)?;
        if !(MIN_TOLERANCE..=MAX_TOLERANCE).contains(&tol) {
            return Err(SceneError::invalid(
                field,
                Problem::OutOfRange {
                    value: tol,
                    min: MIN_TOLERANCE,
                    max: MAX_TOLERANCE,
                    min_inclusive: true,
                    max_inclusive: true,
                },
            ));
        }
    }
    let worst = positive("solver.max_compression", s.max_compression)?;
    if !(MIN_TOLERANCE..=MAX_COMPRESSION).contains(&worst) {
        return Err(SceneError::invalid(
            "solver.max_compression",
            Problem::OutOfRange {
                value: worst,
                min: MIN_TOLERANCE,
                max: MAX_COMPRESSION,
                min_inclusive: true,
                max_inclusive: true,
            },
        ));
    }
    if s.free_surface == FreeSurface::Completed && s.method != SolverMethod::Dfsph {
        return Err(SceneError::invalid(
            "solver.free_surface",
            Problem::OnlyForMethod {
                value: s.free_surface.name(),
                only: "dfsph",
            },
        ));
    }
    if s.walls == WallModel::Mirror && s.method != SolverMethod::Dfsph {
        return Err(SceneError::invalid(
            "solver.walls",
            Problem::OnlyForMethod {
                value: s.walls.name(),
                only: "dfsph",
            },
        ));
    }
    if s.max_iterations == 0 || s.max_iterations > MAX_ITERATIONS {
        return Err(SceneError::invalid(
            "solver.max_iterations",
            Problem::CountOutOfRange {
                value: s.max_iterations,
                min: 1,
                max: MAX_ITERATIONS,
            },
        ));
    }
    Ok(())
}

/// Refuses a scene whose fluid needs more substeps per frame than allowed from the start:
/// the CFL limit λ h / (v0 + √k) (`muller2003`) or λ s / max(v0, 1 m/s) (`dfsph`, which has
/// no speed of sound), with v0 the fastest initial, jet or obstacle speed, and the viscous limit
/// 0.125 h² ρ0 / μ.
fn check_substeps_at_rest(scene: &Scene, fluid: &FluidParams) -> Result<(), SceneError> {
    let s = &scene.solver;
    let h = fluid.kernel_radius as f64;
    // The fastest speed the scene starts with (blocks, balls, jets) bounds the first
    // frames' CFL step as surely as the speed of sound does.
    let speed = |v: [f32; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() as f64;
    let v0 = (scene.blocks.iter().map(|b| speed(b.velocity)))
        .chain(scene.spheres.iter().map(|b| speed(b.velocity)))
        .chain(scene.emitters.iter().map(|e| e.speed as f64))
        .chain(
            scene
                .obstacles
                .iter()
                .filter_map(|o| o.motion())
                .map(|m| speed(m.velocity)),
        )
        .fold(0.0, f64::max);
    let mut dt = match s.method {
        SolverMethod::Muller2003 => s.cfl as f64 * h / (v0 + (fluid.stiffness as f64).sqrt()),
        // The floor matches the simulation's `DFSPH_REFERENCE_SPEED` (1 m/s).
        SolverMethod::Dfsph => s.cfl as f64 * fluid.spacing as f64 / v0.max(1.0),
    };
    if fluid.viscosity > 0.0 {
        dt = dt.min(0.125 * h * h * fluid.rest_density as f64 / fluid.viscosity as f64);
    }
    let needed = (s.frame_dt as f64 / dt).ceil();
    if needed > s.max_substeps as f64 {
        return Err(SceneError::invalid(
            "solver.max_substeps",
            Problem::TooFewSubsteps {
                max_substeps: s.max_substeps,
                needed,
                stable_dt: dt,
                stiffness: fluid.stiffness,
                viscosity: fluid.viscosity,
                initial_speed: v0,
            },
        ));
    }
    Ok(())
}

fn check_emitter(
    i: usize,
    e: &Emitter,
    fluid: &FluidParams,
    dmin: [f32; 3],
    dmax: [f32; 3],
) -> Result<u64, SceneError> {
    let f = format!("emitters[{i}]");
    vec3(&format!("{f}.position"), e.position)?;
    vec3(&format!("{f}.direction"), e.direction)?;
    if e.direction.iter().map(|c| c * c).sum::<f32>() < 1e-12 {
        return Err(SceneError::invalid(
            format!("{f}.direction"),
            Problem::ZeroVector,
        ));
    }
    positive(&format!("{f}.speed"), e.speed)?;
    let radius = positive(&format!("{f}.radius"), e.radius)?;
    if radius < 0.5 * fluid.spacing {
        return Err(SceneError::invalid(
            format!("{f}.radius"),
            Problem::BelowHalfSpacing {
                value: radius,
                min: 0.5 * fluid.spacing,
            },
        ));
    }
    check_ball_inside(&f, e.position, radius, dmin, dmax)?;
    let rate = match e.rate {
        Some(r) => positive(&format!("{f}.rate"), r)?,
        None => lattice::natural_emitter_rate(e, fluid.spacing),
    };
    let (start, stop) = interval(&f, e.start, e.stop)?;
    Ok((rate as f64 * (stop - start) as f64).ceil() as u64)
}

/// `{f}.start` (≥ 0) and `{f}.stop` (finite, after start), seconds.
fn interval(f: &str, start: f32, stop: f32) -> Result<(f32, f32), SceneError> {
    let start = non_negative(&format!("{f}.start"), start)?;
    let stop = finite(&format!("{f}.stop"), stop)?;
    if stop <= start {
        return Err(SceneError::invalid(
            format!("{f}.stop"),
            Problem::NotAfterStart { start, stop },
        ));
    }
    Ok((start, stop))
}

/// Fastest an obstacle may move, m/s: ten times a 10 m fall (14 m/s); faster than that
/// the fluid it pushes could not be resolved by any substep count allowed.
pub const MAX_OBSTACLE_SPEED: f32 = 140.0;
/// Latest time an obstacle's motion may stop, seconds: a day of simulated time is far
/// beyond any scene and keeps displacements finite.
pub const MAX_MOTION_TIME: f32 = 86_400.0;

fn check_motion(f: &str, m: &Motion) -> Result<(), SceneError> {
    vec3(&format!("{f}.velocity"), m.velocity)?;
    if m.top_speed() > MAX_OBSTACLE_SPEED {
        return Err(SceneError::invalid(
            format!("{f}.velocity"),
            Problem::TooFast {
                speed: m.top_speed(),
                max: MAX_OBSTACLE_SPEED,
            },
        ));
    }
    let (_, stop) = interval(f, m.start, m.stop)?;
    if stop > MAX_MOTION_TIME {
        return Err(SceneError::invalid(
            format!("{f}.stop"),
            Problem::AtMost {
                value: stop,
                max: MAX_MOTION_TIME,
                unit: "s",
            },
        ));
    }
    Ok(())
}

fn check_obstacle(
    i: usize,
    o: &Obstacle,
    dmin: [f32; 3],
    dmax: [f32; 3],
) -> Result<(), SceneError> {
    let f = format!("obstacles[{i}]");
    if let Some(m) = o.motion() {
        check_motion(&format!("{f}.motion"), m)?;
    }
    match o {
        Obstacle::Box { min, max, .. } => check_box(&f, *min, *max, None),
        Obstacle::Sphere { center, radius, .. } => {
            vec3(&format!("{f}.center"), *center)?;
            positive(&format!("{f}.radius"), *radius)?;
            // An obstacle may poke out of the domain (a pillar through the floor); only its
            // centre must be inside.
            check_ball_inside(&format!("{f}.center"), *center, 0.0, dmin, dmax)
        }
        Obstacle::Ramp { from, to, .. } => {
            for (name, p) in [("from", from), ("to", to)] {
                vec3(&format!("{f}.{name}"), [p[0], 0.0, p[1]])?;
            }
            if to[0] <= from[0] {
                return Err(SceneError::invalid(
                    format!("{f}.to"),
                    Problem::NotAboveMin {
                        axis: 0,
                        min: from[0],
                        max: to[0],
                    },
                ));
            }
            // It must overlap the domain in x, and its top must be above the floor
            // somewhere, or it is no obstacle at all.
            if to[0] <= dmin[0] || from[0] >= dmax[0] {
                return Err(SceneError::invalid(
                    f.as_str(),
                    Problem::OutsideDomain { axis: 0 },
                ));
            }
            if from[1].max(to[1]) <= dmin[2] {
                return Err(SceneError::invalid(
                    f.as_str(),
                    Problem::OutsideDomain { axis: 2 },
                ));
            }
            Ok(())
        }
    }
}

/// A finite vector of non-zero length (a direction).
fn non_zero(field: &str, v: [f32; 3]) -> Result<(), SceneError> {
    let v = vec3(field, v)?;
    if v.iter().map(|c| c * c).sum::<f32>() < 1e-12 {
        return Err(SceneError::invalid(field, Problem::ZeroVector));
    }
    Ok(())
}

/// Checks every probe (a name unique and CSV-safe, a point or line inside the domain, a
/// direction of non-zero length) and the sampling interval.
fn check_probes(scene: &Scene, dmin: [f32; 3], dmax: [f32; 3]) -> Result<(), SceneError> {
    if let Some(n) = scene.probe_every_substeps
        && (n == 0 || n > MAX_SUBSTEPS)
    {
        return Err(SceneError::invalid(
            "probe_every_substeps",
            Problem::CountOutOfRange {
                value: n,
                min: 1,
                max: MAX_SUBSTEPS,
            },
        ));
    }
    for (i, p) in scene.probes.iter().enumerate() {
        let f = format!("probes[{i}]");
        let name = p.name();
        let safe = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
        if name.is_empty() || name.len() > MAX_PROBE_NAME || !name.chars().all(safe) {
            return Err(SceneError::invalid(
                format!("{f}.name"),
                Problem::BadName {
                    name: name.to_string(),
                    max: MAX_PROBE_NAME,
                },
            ));
        }
        if scene.probes[..i].iter().any(|q| q.name() == name) {
            return Err(SceneError::invalid(
                format!("{f}.name"),
                Problem::DuplicateName {
                    name: name.to_string(),
                },
            ));
        }
        let inside = |field: String, x: &[f32]| -> Result<(), SceneError> {
            for (a, &v) in x.iter().enumerate() {
                if !v.is_finite() {
                    return Err(SceneError::invalid(
                        field,
                        Problem::ComponentNotFinite { axis: a, value: v },
                    ));
                }
                if v < dmin[a] || v > dmax[a] {
                    return Err(SceneError::invalid(
                        field,
                        Problem::OutsideDomain { axis: a },
                    ));
                }
            }
            Ok(())
        };
        match p {
            Probe::Height { position, .. } => inside(format!("{f}.position"), position)?,
            Probe::Pressure {
                position, normal, ..
            } => {
                inside(format!("{f}.position"), position)?;
                non_zero(&format!("{f}.normal"), *normal)?;
            }
            Probe::Front { direction, .. } => non_zero(&format!("{f}.direction"), *direction)?,
        }
    }
    Ok(())
}

/// Validates a scene against `limits`, resolving its fluid parameters and counting its
/// particles without allocating them.
pub fn validate(scene: &Scene, limits: &Limits) -> Result<ValidScene, SceneError> {
    let scene = &apply_quality(scene)?;
    vec3("gravity", scene.gravity)?;
    let (dmin, dmax) = (scene.domain.min, scene.domain.max);
    check_box("domain", dmin, dmax, None)?;
    let fluid = resolve_fluid(scene)?;
    check_solver(scene)?;
    let jitter = finite("jitter", scene.jitter)?;
    if !(0.0..0.5).contains(&jitter) {
        return Err(SceneError::invalid(
            "jitter",
            Problem::OutOfRange {
                value: jitter,
                min: 0.0,
                max: 0.5,
                min_inclusive: true,
                max_inclusive: false,
            },
        ));
    }

    let h = fluid.kernel_radius as f64;
    let cells: f64 = (0..3)
        .map(|a| ((dmax[a] - dmin[a]) as f64 / h).ceil().max(1.0))
        .product();
    if cells > limits.max_grid_cells as f64 {
        return Err(SceneError::TooManyGridCells {
            field: "domain".into(),
            // A product of whole numbers; past u64 it saturates, still over any limit.
            cells: cells as u64,
            limit: limits.max_grid_cells,
        });
    }

    for (field, count, max, what) in [
        (
            "blocks",
            scene.blocks.len() + scene.spheres.len(),
            MAX_SHAPES,
            "blocks and spheres",
        ),
        ("emitters", scene.emitters.len(), MAX_EMITTERS, "emitters"),
        ("probes", scene.probes.len(), MAX_PROBES, "probes"),
        (
            "obstacles",
            scene.obstacles.len(),
            MAX_OBSTACLES,
            "obstacles",
        ),
    ] {
        if count > max {
            return Err(SceneError::invalid(
                field,
                Problem::TooMany { count, max, what },
            ));
        }
    }
    for (i, b) in scene.blocks.iter().enumerate() {
        check_box(&format!("blocks[{i}]"), b.min, b.max, Some((dmin, dmax)))?;
        vec3(&format!("blocks[{i}].velocity"), b.velocity)?;
    }
    for (i, s) in scene.spheres.iter().enumerate() {
        let f = format!("spheres[{i}]");
        vec3(&format!("{f}.center"), s.center)?;
        positive(&format!("{f}.radius"), s.radius)?;
        vec3(&format!("{f}.velocity"), s.velocity)?;
        check_ball_inside(&f, s.center, s.radius, dmin, dmax)?;
    }
    for (i, o) in scene.obstacles.iter().enumerate() {
        check_obstacle(i, o, dmin, dmax)?;
    }
    check_probes(scene, dmin, dmax)?;
    // Inside the domain: a frame beyond it shows nothing of the scene, and a far one would
    // place the camera arbitrarily far away.
    if let Some(frame) = scene.camera.as_ref().and_then(|c| c.frame) {
        check_box("camera.frame", frame.min, frame.max, Some((dmin, dmax)))?;
    }

    let limit = limits.max_particles;
    let mut total: u64 = 0;
    for (i, e) in scene.emitters.iter().enumerate() {
        total += check_emitter(i, e, &fluid, dmin, dmax)?;
        if total > limit as u64 {
            return Err(SceneError::TooManyParticles {
                field: format!("emitters[{i}]"),
                count: total,
                limit,
            });
        }
    }
    // After the shapes and jets: their speeds must be known to be finite.
    check_substeps_at_rest(scene, &fluid)?;
    let initial = lattice::count_initial(scene, &fluid, limit as u64 - total, limit)?;
    Ok(ValidScene {
        scene: scene.clone(),
        fluid,
        initial_particles: initial as usize,
        max_particles: (initial + total) as usize,
    })
}
