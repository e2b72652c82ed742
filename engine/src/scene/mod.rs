//! Scenes: what a simulation contains, validated before anything is allocated.
//!
//! - `schema`: the JSON a user writes (serde, unknown fields refused).
//! - `valid`: what validation hands on: limits, resolved fluid parameters, the valid scene.
//! - `validate`: range and consistency checks, the discretisation resolved, particle counts.
//! - `lattice`: where blocks and spheres put their particles.
//! - `presets`: the built-in scenes, each also a JSON file under `presets/`.
//! - `quality`: the named quality presets (`draft`, `preview`, `final`).
//! - `ramp`: the geometry of ramp obstacles (three half-spaces).

mod error;
mod lattice;
mod motion;
mod presets;
mod quality;
mod ramp;
mod schema;
mod valid;
mod validate;

pub use error::{Problem, SceneError};
pub use lattice::{fill, natural_emitter_rate};
pub use presets::{
    PRESETS, Preset, SCALED_DAM_BREAK_PARTICLES, SCALED_DAM_BREAK_PREFIX, named_scene, preset,
    preset_names, scaled_dam_break,
};
pub use quality::{QualitySettings, apply_quality};
pub use ramp::RampPlanes;
pub use schema::{
    Block, DEFAULT_ARTIFICIAL_VISCOSITY, DEFAULT_DENSITY_DIFFUSION, Domain, Emitter, FillLattice,
    Fluid, FluidSphere, FreeSurface, Motion, Obstacle, Probe, Quality, Scene, Shot, ShotFrame,
    Solver, SolverMethod, WallModel,
};
pub use valid::{FillGrid, FluidParams, Limits, ValidScene};
pub use validate::{
    MAX_EMITTERS, MAX_FRAME_DT, MAX_ITERATIONS, MAX_MOTION_TIME, MAX_OBSTACLE_SPEED, MAX_OBSTACLES,
    MAX_PROBE_NAME, MAX_PROBES, MAX_SHAPES, MAX_SUBSTEPS, MAX_TOLERANCE, MIN_TOLERANCE,
    NEIGHBOUR_RANGE, validate,
};

impl Scene {
    /// Parses scene JSON; a schema error names the JSON path of the offending value.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        serde_path_to_error::deserialize(de)
            .map_err(|e| SceneError::parse(e.path().to_string(), e.inner()))
    }

    /// Loads a scene from a preset name, `scaled_dam_break:N` (the benchmark dam break
    /// with about N particles; see [`named_scene`]), or a JSON file path.
    pub fn load(name_or_path: &str) -> Result<Scene, LoadError> {
        let path = std::path::Path::new(name_or_path);
        match named_scene(name_or_path) {
            Err(SceneError::UnknownPreset { .. })
                if path.exists() || name_or_path.ends_with(".json") =>
            {
                let text = std::fs::read_to_string(path).map_err(|e| LoadError::Io {
                    path: name_or_path.to_string(),
                    source: e,
                })?;
                Ok(Scene::from_json(&text)?)
            }
            named => Ok(named?),
        }
    }
}

/// Why a scene could not be loaded from a name or a file.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("cannot read scene file {path}: {source}")]
    Io {
        /// The path given.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file or name did not give a valid scene.
    #[error(transparent)]
    Scene(#[from] SceneError),
}
