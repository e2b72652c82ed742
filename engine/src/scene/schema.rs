//! The scene JSON schema: what a user writes. Defaults are the paper's (Kelager 2006) set.
//!
//! Every struct refuses unknown fields so a typo is an error, not a silently ignored knob.
//! Vectors are `[x, y, z]` in SI units with z up.

use serde::{Deserialize, Serialize};

use crate::render::NamedView;

/// A whole scene: domain, fluid, solver and the shapes that hold fluid at the start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Optional human-readable name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Gravity, m/s². Default `[0, 0, -9.8]`.
    #[serde(default = "default_gravity")]
    pub gravity: [f32; 3],
    /// The box of solid walls that contains everything.
    pub domain: Domain,
    /// Material and discretisation of the fluid.
    #[serde(default)]
    pub fluid: Fluid,
    /// Solver choice and time stepping.
    #[serde(default)]
    pub solver: Solver,
    /// Boxes filled with fluid on a lattice at the particle spacing.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub blocks: Vec<Block>,
    /// Balls of fluid (drops).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spheres: Vec<FluidSphere>,
    /// Nozzles that add particles over time.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub emitters: Vec<Emitter>,
    /// Solid shapes inside the domain that fluid flows around.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<Obstacle>,
    /// Seed for every random draw (lattice jitter).
    #[serde(default)]
    pub seed: u64,
    /// Lattice jitter as a fraction of the particle spacing, in [0, 0.5). Default 0.
    #[serde(default)]
    pub jitter: f32,
    /// The lattice blocks and spheres are filled on (see [`FillLattice`]). Default `cubic`.
    #[serde(default, skip_serializing_if = "FillLattice::is_cubic")]
    pub fill: FillLattice,
    /// A named quality preset (`draft`, `preview`, `final`): when given it sets the particle
    /// spacing, kernel ratio, CFL factor and solver tolerance (see [`Quality`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quality: Option<Quality>,
    /// Measurements taken from the fluid while it runs (see [`Probe`]); none: no probe
    /// code runs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub probes: Vec<Probe>,
    /// Sample the probes every this many substeps; absent: once per frame, at its start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probe_every_substeps: Option<u32>,
    /// The shot frames of this scene take unless their caller names a camera (see
    /// [`Shot`]); absent: the three-quarter view of the whole domain.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<Shot>,
}

/// A scene's own shot (docs/scenes.md, "Camera"): which named view a frame takes when its
/// caller names none, and the box every named view fits in the image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shot {
    /// The view frames take by default. Default `three_quarter`.
    #[serde(default)]
    pub view: NamedView,
    /// The box, metres, the named views fit in the image instead of the whole domain: where
    /// the action is; inside the domain. Absent: the domain.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<ShotFrame>,
}

/// The box a [`Shot`] frames, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShotFrame {
    /// Lowest corner, metres.
    pub min: [f32; 3],
    /// Highest corner, metres; above `min` on every axis.
    pub max: [f32; 3],
}

/// A probe: one number read from the fluid at every sample (docs/scenes.md, "Probes").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Probe {
    /// Free-surface height above the domain floor on the vertical line at `position`,
    /// metres: where the kernel colour field of the fluid (mirrored in the floor) first
    /// falls below one half going up from the floor; 0 where that happens at the floor.
    Height {
        /// Column name in outputs (letters, digits, `_`, `-`, `.`).
        name: String,
        /// (x, y) of the line, metres.
        position: [f32; 2],
    },
    /// Gauge pressure the fluid exerts at `position` (a point on a wall or obstacle face),
    /// Pa: the kernel-weighted Shepard average of the particles' pressures around the
    /// point one kernel radius h along `normal` into the fluid, each carried
    /// hydrostatically to `position` (Adami, Hu & Adams 2012); 0 with no fluid in reach.
    /// Sampling off the face skips the layer of particles touching the wall, whose
    /// pressure the boundary models overstate (docs/validation.md, "Probes").
    Pressure {
        /// Column name in outputs.
        name: String,
        /// The point, metres.
        position: [f32; 3],
        /// The face's normal, pointing into the fluid (normalised internally).
        normal: [f32; 3],
    },
    /// Surge front along `direction`, metres: the largest `direction · x` over particles
    /// with at least a quarter of a resting particle's neighbours, plus half a spacing
    /// (the dam-break validation's front); NaN with no such particle.
    Front {
        /// Column name in outputs.
        name: String,
        /// Direction the front advances in (normalised internally).
        direction: [f32; 3],
    },
}

impl Probe {
    /// The probe's column name.
    pub fn name(&self) -> &str {
        match self {
            Probe::Height { name, .. }
            | Probe::Pressure { name, .. }
            | Probe::Front { name, .. } => name,
        }
    }

    /// The kind as written in scenes: `height`, `pressure` or `front`.
    pub fn kind(&self) -> &'static str {
        match self {
            Probe::Height { .. } => "height",
            Probe::Pressure { .. } => "pressure",
            Probe::Front { .. } => "front",
        }
    }

    /// Unit of the probe's values: `m` or `Pa`.
    pub fn unit(&self) -> &'static str {
        match self {
            Probe::Pressure { .. } => "Pa",
            _ => "m",
        }
    }
}

/// The simulation box, metres. Its faces are solid walls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner, metres.
    pub min: [f32; 3],
    /// Upper corner, metres.
    pub max: [f32; 3],
    /// When true the top face (z = max.z) is open: fluid may leave upward and falls back.
    #[serde(default)]
    pub open_top: bool,
}

/// Fluid material and resolution. Give `particle_mass` or `particle_spacing` (not both), and
/// `kernel_radius` or `kernel_ratio` (not both); absent ones take the paper's values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Rest density ρ0, kg/m³. Default 998.29.
    #[serde(default = "default_rest_density")]
    pub rest_density: f32,
    /// Mass of one particle, kg. Default 0.02 when `particle_spacing` is absent too.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particle_mass: Option<f32>,
    /// Lattice spacing of the initial fluid, metres; sets mass = ρ0 · spacing³.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particle_spacing: Option<f32>,
    /// SPH support radius h, metres. Default 0.0457 when `kernel_ratio` is absent too.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel_radius: Option<f32>,
    /// Support radius as a multiple of the particle spacing (h / spacing), dimensionless.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel_ratio: Option<f32>,
    /// Dynamic viscosity μ, Pa·s (the paper's artificial 3.5 by default).
    #[serde(default = "default_viscosity")]
    pub viscosity: f32,
    /// Gas stiffness k in p = k (ρ − ρ0), m²/s² (speed of sound √k). Default 3.
    #[serde(default = "default_stiffness")]
    pub stiffness: f32,
    /// Surface tension coefficient σ, N/m; absent means no surface tension term at all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface_tension: Option<f32>,
    /// Clamp pressure at zero, p = max(0, k (ρ − ρ0)). Default false (the paper). Free
    /// surfaces read below ρ0, and with a stiff k the negative pressure there pulls particles
    /// into clumps (tensile instability); clamping removes that attraction.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub clamp_pressure: bool,
    /// `muller2003`: Monaghan's artificial viscosity α, dimensionless in [0, 1], acting on
    /// approaching pairs only (an added kinematic viscosity of about α c h / 20 with c = √k
    /// and h the support radius). Absent: [`DEFAULT_ARTIFICIAL_VISCOSITY`]; 0 is the
    /// paper's solver. `dfsph` ignores it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub artificial_viscosity: Option<f32>,
    /// `muller2003`: δ-SPH density diffusion coefficient δ, dimensionless in [0, 1],
    /// applied as a filter of the density the state equation reads (see
    /// docs/scenes.md). Absent: [`DEFAULT_DENSITY_DIFFUSION`]; 0 is the paper's solver.
    /// `dfsph` ignores it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_diffusion: Option<f32>,
}

/// α a scene gets when it does not set `fluid.artificial_viscosity`, dimensionless.
pub const DEFAULT_ARTIFICIAL_VISCOSITY: f32 = 0.1;

/// δ a scene gets when it does not set `fluid.density_diffusion`, dimensionless: off, as
/// on summed densities the filter did not stabilise and raised the peak compression
/// (docs/scenes.md); 0.1 is the literature's value.
pub const DEFAULT_DENSITY_DIFFUSION: f32 = 0.0;

/// The pressure solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SolverMethod {
    /// Müller, Charypar & Gross 2003: state equation p = k (ρ − ρ0), symplectic Euler.
    #[serde(rename = "muller2003")]
    Muller2003,
    /// Bender & Koschier 2015, divergence-free SPH: a constant-density and a
    /// divergence-free pressure solve every substep (incompressible to `tolerance`).
    #[serde(rename = "dfsph")]
    Dfsph,
}

/// Named quality presets: points on the speed/accuracy curve. Tuned for tabletop scenes
/// (fluid bodies of about 0.1–1 m); the values are in [`Quality::settings`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quality {
    /// Coarse and fast: spacing 1 cm, loose tolerance.
    Draft,
    /// In between: spacing 6.7 mm.
    Preview,
    /// Fine: spacing 5 mm, the tolerance of SPlisHSPlasH's benchmark (0.05%).
    Final,
}

/// Time stepping: fixed frames outside, CFL-limited substeps inside.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    /// Which pressure solver runs. Default `muller2003`.
    #[serde(default = "default_method")]
    pub method: SolverMethod,
    /// Length of one frame, seconds. Default 0.01.
    #[serde(default = "default_frame_dt")]
    pub frame_dt: f32,
    /// CFL factor λ in dt ≤ λ h / (v_max + c), dimensionless in (0, 1]. Default 0.4.
    #[serde(default = "default_cfl")]
    pub cfl: f32,
    /// Most substeps one frame may take; past it the frame reports `capped`. Default 64.
    #[serde(default = "default_max_substeps")]
    pub max_substeps: u32,
    /// `dfsph`: the constant-density solve stops once the mean predicted compression
    /// (ρ* − ρ0)/ρ0 is at most this, dimensionless. Default 0.001 (0.1%).
    #[serde(default = "default_tolerance")]
    pub tolerance: f32,
    /// `dfsph`: the divergence-free solve stops once the mean predicted density change
    /// over one substep, dt (Dρ/Dt)/ρ0, is at most this, dimensionless. Default 0.001.
    #[serde(default = "default_tolerance")]
    pub divergence_tolerance: f32,
    /// `dfsph`: the constant-density solve also goes on while any particle's predicted
    /// compression (ρ* − ρ0)/ρ0 is above this, dimensionless (a value below `tolerance`
    /// acts as `tolerance`). Default 0.03 (3 %). The mean alone lets the bottom of a deep column stay
    /// compressed (a 45-layer column at a 0.5 % mean held its floor layer at 10–24 %) and
    /// spring back with more energy than it stored.
    #[serde(default = "default_max_compression")]
    pub max_compression: f32,
    /// `dfsph`: most iterations of each solve per substep. Default 100.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: u32,
    /// `dfsph`: how the domain box's walls enter the density and pressure sums. Default
    /// `akinci2012`; `muller2003` refuses `mirror`.
    #[serde(default)]
    pub walls: WallModel,
    /// `dfsph`: what a particle whose kernel a free surface cuts is held to (see
    /// [`FreeSurface`]). Default `clamped`; `muller2003` refuses `completed`.
    #[serde(default, skip_serializing_if = "FreeSurface::is_clamped")]
    pub free_surface: FreeSurface,
}

/// How `dfsph`'s constant-density solve treats particles near a free surface, whose
/// kernel sum misses the fluid that is not there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FreeSurface {
    /// Every particle is held to ρ ≤ ρ0 and nothing more (κ ≥ 0): a particle reading
    /// less, as one under a free surface does, has no pressure of its own, so the layers
    /// under a resting surface press together until their cut sums read ρ0
    /// (docs/validation.md, "Hydrostatics"). What every published figure used.
    #[default]
    #[serde(rename = "clamped")]
    Clamped,
    /// A particle is held to ρ ≤ ρ0 C, C the share of a full kernel that the fluid fills
    /// when a flat surface cuts it as far away as the particle's colour gradient
    /// |Σ_j (m/ρ0) ∇W_ij| says (1 in the bulk, ½ on the surface itself): fluid of
    /// uniform density under a surface reads ρ0 C, so the surface layers keep their
    /// spacing instead of pressing together.
    #[serde(rename = "completed")]
    Completed,
}

impl FreeSurface {
    /// The name as written in scenes: `clamped` or `completed`.
    pub fn name(self) -> &'static str {
        match self {
            FreeSurface::Clamped => "clamped",
            FreeSurface::Completed => "completed",
        }
    }

    /// Whether this is the default, `clamped`.
    pub fn is_clamped(&self) -> bool {
        *self == FreeSurface::Clamped
    }
}

/// How `dfsph` models the domain box's walls (obstacles always use Akinci et al. 2012
/// boundary points).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum WallModel {
    /// Akinci et al. 2012: fixed boundary points on the fluid lattice continued beyond the
    /// walls, still and summed like fluid neighbours. What every published figure used.
    #[default]
    #[serde(rename = "akinci2012")]
    Akinci2012,
    /// Mirror (ghost-particle) walls: a particle within the kernel radius of a wall
    /// counts its neighbours' images and its own across it, which move with the fluid.
    /// A resting floor layer holds its place better (docs/validation.md, "Hydrostatics");
    /// the walls are smooth and free-slip, and the SPHERIC test 2 heights are worse.
    #[serde(rename = "mirror")]
    Mirror,
}

impl WallModel {
    /// The name as written in scenes: `akinci2012` or `mirror`.
    pub fn name(self) -> &'static str {
        match self {
            WallModel::Akinci2012 => "akinci2012",
            WallModel::Mirror => "mirror",
        }
    }
}

/// The lattice the fluid shapes are filled on, at number density 1/s³ for spacing s
/// either way, so N s³ is the filled volume.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FillLattice {
    /// Simple cubic, spacing s, half a spacing inside the domain's lower corner. What
    /// every preset and published figure uses.
    #[default]
    #[serde(rename = "cubic")]
    Cubic,
    /// Face-centred cubic: the points of a grid of pitch ≈ s / 2^(1/3) whose indices sum
    /// to an even number, the pitch fitted to whole steps across the domain in x and y
    /// and set in z to keep 1/s³. A close packing, which a fluid at rest under gravity
    /// keeps where the simple cubic lattice slides and repacks (docs/validation.md,
    /// "Hydrostatics"). Meant with `dfsph`'s `solver.walls: "mirror"`: Akinci et al.
    /// 2012's wall points stay on the cubic lattice.
    #[serde(rename = "fcc")]
    Fcc,
}

impl FillLattice {
    /// The name as written in scenes: `cubic` or `fcc`.
    pub fn name(self) -> &'static str {
        match self {
            FillLattice::Cubic => "cubic",
            FillLattice::Fcc => "fcc",
        }
    }

    /// Whether this is the default, simple cubic lattice.
    pub fn is_cubic(&self) -> bool {
        *self == FillLattice::Cubic
    }
}

/// A box of fluid, metres, filled on the global lattice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Block {
    /// Lower corner, metres.
    pub min: [f32; 3],
    /// Upper corner, metres.
    pub max: [f32; 3],
    /// Initial velocity, m/s. Default zero.
    #[serde(default)]
    pub velocity: [f32; 3],
}

/// A ball of fluid (a drop).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSphere {
    /// Centre, metres.
    pub center: [f32; 3],
    /// Radius, metres.
    pub radius: f32,
    /// Initial velocity, m/s. Default zero.
    #[serde(default)]
    pub velocity: [f32; 3],
}

/// A round nozzle that emits particles along `direction` from `start` to `stop`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Emitter {
    /// Centre of the nozzle disc, metres.
    pub position: [f32; 3],
    /// Direction of the jet (normalised internally).
    pub direction: [f32; 3],
    /// Jet speed, m/s.
    pub speed: f32,
    /// Nozzle radius, metres.
    pub radius: f32,
    /// Particles per second. Default: the rate that fills the nozzle at the particle
    /// spacing, π r² / s² · speed / s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f32>,
    /// Time emission starts, seconds. Default 0.
    #[serde(default)]
    pub start: f32,
    /// Time emission stops, seconds (required: it bounds the particle count).
    pub stop: f32,
}

/// A solid obstacle inside the domain, at rest or moving (see [`Motion`]); its shape is
/// where it stands at t = 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Obstacle {
    /// An axis-aligned box, metres.
    Box {
        /// Lower corner, metres.
        min: [f32; 3],
        /// Upper corner, metres.
        max: [f32; 3],
        /// How it moves; absent: it stays put.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        motion: Option<Motion>,
    },
    /// A ball, metres.
    Sphere {
        /// Centre, metres.
        center: [f32; 3],
        /// Radius, metres.
        radius: f32,
        /// How it moves; absent: it stays put.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        motion: Option<Motion>,
    },
    /// A slope (a beach, a weir's face): the solid under the straight line from `from` to
    /// `to` in the (x, z) plane, between their x, across the whole tank in y and down
    /// through the floor; a run-up to a wall when `to` reaches the domain's upper x.
    Ramp {
        /// (x, z) of the line's low-x end, metres.
        from: [f32; 2],
        /// (x, z) of its high-x end, metres; its x must exceed `from`'s.
        to: [f32; 2],
        /// How it moves; absent: it stays put.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        motion: Option<Motion>,
    },
}

impl Obstacle {
    /// A ramp's half-spaces; `None` for other shapes.
    pub fn ramp_planes(&self) -> Option<crate::scene::RampPlanes> {
        match *self {
            Obstacle::Ramp { from, to, .. } => Some(crate::scene::RampPlanes::new(from, to)),
            _ => None,
        }
    }
}

/// A translation at constant velocity between two times, e.g. the gate of a dam-break
/// tank lifted out of the way: at rest before `start`, moving at `velocity` until `stop`,
/// at rest again after. The fluid feels it through the collision pass (relative velocity)
/// and, with `dfsph`, through boundary points that move with it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    /// Velocity while moving, m/s.
    pub velocity: [f32; 3],
    /// Time the motion starts, seconds. Default 0.
    #[serde(default)]
    pub start: f32,
    /// Time the motion stops, seconds (required: it bounds how far the obstacle goes).
    pub stop: f32,
}

fn default_gravity() -> [f32; 3] {
    [0.0, 0.0, -9.8]
}
fn default_rest_density() -> f32 {
    998.29
}
fn default_viscosity() -> f32 {
    3.5
}
fn default_stiffness() -> f32 {
    3.0
}
fn default_method() -> SolverMethod {
    SolverMethod::Muller2003
}
fn default_frame_dt() -> f32 {
    0.01
}
fn default_cfl() -> f32 {
    0.4
}
fn default_max_substeps() -> u32 {
    64
}
fn default_tolerance() -> f32 {
    0.001
}
fn default_max_compression() -> f32 {
    0.03
}
fn default_max_iterations() -> u32 {
    100
}

impl Default for Fluid {
    fn default() -> Self {
        Self {
            rest_density: default_rest_density(),
            particle_mass: None,
            particle_spacing: None,
            kernel_radius: None,
            kernel_ratio: None,
            viscosity: default_viscosity(),
            stiffness: default_stiffness(),
            surface_tension: None,
            clamp_pressure: false,
            artificial_viscosity: None,
            density_diffusion: None,
        }
    }
}

impl Default for Solver {
    fn default() -> Self {
        Self {
            method: default_method(),
            frame_dt: default_frame_dt(),
            cfl: default_cfl(),
            max_substeps: default_max_substeps(),
            tolerance: default_tolerance(),
            divergence_tolerance: default_tolerance(),
            max_compression: default_max_compression(),
            max_iterations: default_max_iterations(),
            walls: WallModel::default(),
            free_surface: FreeSurface::default(),
        }
    }
}
