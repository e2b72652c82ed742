//! Surface extraction: particles → colour field on a sparse grid → marching cubes → mesh.
//!
//! [`extract`] is the entry point. The stages, one file each: [`field`] (which blocks the
//! particles reach, and the field sampled in a block), [`lut`] (the 256-case tables),
//! [`marching_cubes`] (one block's triangles), `stitch` (blocks joined into one indexed
//! mesh), [`normals`], [`smoothing`], [`spray`] (optional volume boost for lone particles),
//! and [`checks`] (closedness and volume, for tests and callers that want to verify a mesh).
//!
//! ```
//! use glam::Vec3;
//! use toonwater_engine::export::encode_glb;
//! use toonwater_engine::surface::{SurfaceParams, checks, extract};
//!
//! // A 5×5×5 cube of particles 2 cm apart.
//! let spacing = 0.02;
//! let positions: Vec<Vec3> = (0..125)
//!     .map(|i| Vec3::new((i % 5) as f32, (i / 5 % 5) as f32, (i / 25) as f32) * spacing)
//!     .collect();
//! let mesh = extract(&positions, None, &SurfaceParams::for_spacing(spacing))?;
//! assert!(checks::edge_report(&mesh).is_closed_manifold());
//! let glb: Vec<u8> = encode_glb(&mesh)?;
//! assert_eq!(&glb[..4], b"glTF");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod anisotropy;
pub mod checks;
#[cfg(test)]
mod dense_reference;
pub mod eigen;
mod ellipsoid_splat;
mod error;
pub mod field;
pub mod lut;
pub mod marching_cubes;
pub mod normals;
pub mod smoothing;
pub mod spray;
mod stitch;
#[cfg(test)]
mod tests;

use glam::Vec3;
use rayon::prelude::*;

pub use anisotropy::AnisotropyParams;
pub use error::{ParamRule, SurfaceError};

use crate::mesh::Mesh;
use field::{BlockField, Lattice, Sources};

/// Most cells per kernel radius: field work per particle grows as (kernel_radius /
/// cell_size)³.
pub const MAX_KERNEL_CELLS: f32 = 16.0;
/// Most Taubin smoothing iterations a caller may ask for.
pub const MAX_SMOOTHING_ITERATIONS: u32 = 100;

thread_local! {
    /// Each thread's block buffers (≈ 0.8 MB), kept between blocks and between calls: a
    /// fresh set per block or per frame costs page faults and a memset as large as the
    /// field work itself. Nothing in them outlives one block's use.
    static WORKSPACE: std::cell::RefCell<(BlockField, marching_cubes::Scratch)> =
        std::cell::RefCell::default();
}

/// Optional overrides of [`SurfaceParams`], as a CLI or a request gives them; absent ones
/// keep the defaults for the particle spacing. One place for the rule both front ends need:
/// a larger `cell_size` drags the default kernel radius up to at least one cell.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceOverrides {
    /// Marching-cubes cell size, m.
    pub cell_size: Option<f32>,
    /// Field kernel radius, m.
    pub kernel_radius: Option<f32>,
    /// Iso-level, dimensionless.
    pub iso_level: Option<f32>,
    /// Taubin smoothing iterations.
    pub smoothing_iterations: Option<u32>,
    /// Spray floor, dimensionless (0 = off).
    pub min_particle_field: Option<f32>,
    /// The field's kernel by name, one of [`SurfaceKernel::NAMES`] (default anisotropic).
    pub kernel: Option<String>,
}

impl SurfaceOverrides {
    /// The parameters for particles `spacing` metres apart with these overrides, validated.
    pub fn params(&self, spacing: f32) -> Result<SurfaceParams, SurfaceError> {
        let mut p = SurfaceParams::for_spacing(spacing);
        if let Some(c) = self.cell_size {
            p.cell_size = c;
            p.kernel_radius = p.kernel_radius.max(c);
        }
        if let Some(k) = self.kernel_radius {
            p.kernel_radius = k;
        }
        if let Some(i) = self.iso_level {
            p.iso_level = i;
        }
        if let Some(s) = self.smoothing_iterations {
            p.smoothing_iterations = s;
        }
        if let Some(m) = self.min_particle_field {
            p.min_particle_field = m;
        }
        if let Some(name) = &self.kernel {
            p.kernel = SurfaceKernel::from_name(name)
                .ok_or_else(|| SurfaceError::UnknownKernel { name: name.clone() })?;
        }
        p.validate().map_err(|e| self.blame_given(e, &p))?;
        Ok(p)
    }

    /// Names the parameter the caller gave: a kernel radius left at its default but too
    /// large for the given cell size is the cell size's fault.
    fn blame_given(&self, e: SurfaceError, p: &SurfaceParams) -> SurfaceError {
        match (&e, self.cell_size, self.kernel_radius) {
            (SurfaceError::InvalidParams { param, .. }, Some(cell_size), None)
                if *param == "kernel_radius" =>
            {
                SurfaceError::InvalidParams {
                    param: "cell_size",
                    value: cell_size,
                    rule: ParamRule::CellFitsKernel {
                        max_cells: MAX_KERNEL_CELLS,
                        kernel_radius: p.kernel_radius,
                    },
                }
            }
            _ => e,
        }
    }
}

/// Which kernel the colour field is summed with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SurfaceKernel {
    /// Round poly6 kernels on the particles themselves: the reference.
    Isotropic,
    /// Yu & Turk 2013 ellipsoids from each particle's neighbourhood, on smoothed centres
    /// (see [`anisotropy`]): flat water meshes flat.
    Anisotropic(AnisotropyParams),
}

impl Default for SurfaceKernel {
    /// Anisotropic, with Yu & Turk's settings ([`AnisotropyParams::yu_turk`]).
    fn default() -> Self {
        SurfaceKernel::Anisotropic(AnisotropyParams::yu_turk())
    }
}

impl SurfaceKernel {
    /// The names [`SurfaceKernel::from_name`] knows, the default first.
    pub const NAMES: [&'static str; 2] = ["anisotropic", "isotropic"];

    /// The kernel's name as the CLI and the service spell it.
    pub fn name(&self) -> &'static str {
        match self {
            SurfaceKernel::Isotropic => "isotropic",
            SurfaceKernel::Anisotropic(_) => "anisotropic",
        }
    }

    /// The kernel named `name` ("isotropic" or "anisotropic", with Yu & Turk's settings).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "isotropic" => Some(SurfaceKernel::Isotropic),
            "anisotropic" => Some(SurfaceKernel::Anisotropic(AnisotropyParams::yu_turk())),
            _ => None,
        }
    }
}

/// Knobs of the surface extraction. Build with [`SurfaceParams::for_spacing`] and change
/// what you need; [`SurfaceParams::validate`] says what is out of range.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceParams {
    /// Rest spacing of the particles, m. Each particle carries a volume of `spacing³`.
    pub particle_spacing: f32,
    /// Marching-cubes cell size, m. Default: half the particle spacing.
    pub cell_size: f32,
    /// Support radius of the field's poly6 kernel, m. Default: twice the particle spacing
    /// (about 33 particles in reach); larger is smoother and rounder, and costs ∝ radius³.
    pub kernel_radius: f32,
    /// Iso-level of the colour field, dimensionless (1 deep inside the fluid). Default 0.5:
    /// on a flat surface the field is 0.5 where the particles' volume ends.
    pub iso_level: f32,
    /// Taubin smoothing iterations on the mesh; 0 turns smoothing off. Default 2.
    pub smoothing_iterations: u32,
    /// Spray: a particle whose own colour-field value is below this carries more volume,
    /// enough to reach it, so lone droplets and one-particle sheets mesh instead of
    /// vanishing (see [`spray`]). Dimensionless, 0 (off) or above `iso_level`, below 1;
    /// 0.6 keeps bulk water as it is. Costs a particle neighbour search (≈ half the
    /// extraction's time again at 100k particles). Default 0 (off).
    pub min_particle_field: f32,
    /// Most grid cells the sparse grid may sample; past it [`extract`] fails with
    /// [`SurfaceError::TooManyCells`]. Default 2²⁷ (≈134 M cells, ≈1 s of work).
    pub max_cells: u64,
    /// The field's kernel. Default: anisotropic with Yu & Turk's settings.
    pub kernel: SurfaceKernel,
}

impl SurfaceParams {
    /// Volume each particle carries, spacing³, m³. Written as two multiplications, not
    /// `powi(3)`: `powi`'s precision is unspecified, and LLVM may constant-fold it in one
    /// caller and call the runtime in another, which made the sparse path and the dense
    /// reference disagree by one ulp in some builds.
    pub fn particle_volume(&self) -> f32 {
        let s = self.particle_spacing;
        s * s * s
    }

    /// The documented defaults for particles `spacing` metres apart.
    pub fn for_spacing(spacing: f32) -> Self {
        Self {
            particle_spacing: spacing,
            cell_size: spacing / 2.0,
            kernel_radius: 2.0 * spacing,
            iso_level: 0.5,
            smoothing_iterations: 2,
            min_particle_field: 0.0,
            max_cells: 1 << 27,
            kernel: SurfaceKernel::default(),
        }
    }

    /// Checks every knob is finite and in range.
    pub fn validate(&self) -> Result<(), SurfaceError> {
        let bad = |param, value, rule| Err(SurfaceError::InvalidParams { param, value, rule });
        let positive = |x: f32| x.is_finite() && x > 0.0;
        if !positive(self.particle_spacing) {
            return bad(
                "particle_spacing",
                self.particle_spacing,
                ParamRule::Positive,
            );
        }
        let cell_size = self.cell_size;
        if !positive(cell_size) {
            return bad("cell_size", cell_size, ParamRule::Positive);
        }
        if !positive(self.kernel_radius) || self.kernel_radius > MAX_KERNEL_CELLS * cell_size {
            let rule = ParamRule::KernelAtMostCells {
                max_cells: MAX_KERNEL_CELLS,
                cell_size,
            };
            return bad("kernel_radius", self.kernel_radius, rule);
        }
        if self.kernel_radius < cell_size {
            let rule = ParamRule::KernelAtLeastOneCell { cell_size };
            return bad("kernel_radius", self.kernel_radius, rule);
        }
        if !(self.iso_level.is_finite() && self.iso_level > 0.0 && self.iso_level < 1.0) {
            let rule = ParamRule::StrictlyBetweenZeroAndOne;
            return bad("iso_level", self.iso_level, rule);
        }
        let m = self.min_particle_field;
        if !(m == 0.0 || (m > self.iso_level && m < 1.0)) {
            let rule = ParamRule::OffOrAboveIso {
                iso_level: self.iso_level,
            };
            return bad("min_particle_field", m, rule);
        }
        if let SurfaceKernel::Anisotropic(a) = &self.kernel
            && let Some((param, value, (min, max))) = a.out_of_range()
        {
            return bad(param, value, ParamRule::Between { min, max });
        }
        if self.smoothing_iterations > MAX_SMOOTHING_ITERATIONS {
            return Err(SurfaceError::SmoothingIterations {
                value: self.smoothing_iterations,
                max: MAX_SMOOTHING_ITERATIONS,
            });
        }
        Ok(())
    }
}

/// Extracts the fluid surface from particle `positions` (m, z up).
///
/// With `velocities` (m/s, one per particle) the mesh carries per-vertex fluid speeds,
/// kernel-weighted like the field. The mesh is closed, manifold and wound outward; its
/// vertex order is the same at every thread count. No particles give an empty mesh.
pub fn extract(
    positions: &[Vec3],
    velocities: Option<&[Vec3]>,
    params: &SurfaceParams,
) -> Result<Mesh, SurfaceError> {
    extract_with(positions, velocities, params, anisotropy::ellipsoids)
}

/// [`extract`] with the anisotropic kernels of [`anisotropy::ellipsoids_unskipped`] (every
/// covariance computed, deep water included): the reference the deep-water shortcut is
/// tested against.
pub fn extract_unskipped(
    positions: &[Vec3],
    velocities: Option<&[Vec3]>,
    params: &SurfaceParams,
) -> Result<Mesh, SurfaceError> {
    extract_with(
        positions,
        velocities,
        params,
        anisotropy::ellipsoids_unskipped,
    )
}

/// The anisotropic kernels of particles (positions m, kernel radius m, particle volume m³).
type KernelsOf = fn(&[Vec3], f32, f32, &AnisotropyParams) -> Vec<anisotropy::Ellipsoid>;

fn extract_with(
    positions: &[Vec3],
    velocities: Option<&[Vec3]>,
    params: &SurfaceParams,
    ellipsoids: KernelsOf,
) -> Result<Mesh, SurfaceError> {
    params.validate()?;
    if positions.len() >= u32::MAX as usize {
        return Err(SurfaceError::TooManyParticles(positions.len()));
    }
    if let Some(v) = velocities.filter(|v| v.len() != positions.len()) {
        return Err(SurfaceError::VelocityCount {
            positions: positions.len(),
            velocities: v.len(),
        });
    }
    if let Some(index) = velocities.and_then(|v| v.iter().position(|v| !v.is_finite())) {
        return Err(SurfaceError::NonFiniteVelocity { index });
    }
    let lattice = Lattice::new(
        params.cell_size,
        params.kernel_radius,
        params.particle_volume(),
    );
    field::check_positions(positions, &lattice, lattice.radius)?;
    let kernels = match &params.kernel {
        SurfaceKernel::Isotropic => None,
        SurfaceKernel::Anisotropic(a) => Some(ellipsoids(
            positions,
            params.kernel_radius,
            params.particle_volume(),
            a,
        )),
    };
    let lists = field::bin_particles(positions, kernels.as_deref(), &lattice)?;
    let cells = lists.keys.len() as u64 * (field::BLOCK as u64).pow(3);
    if cells > params.max_cells {
        return Err(SurfaceError::TooManyCells {
            cells,
            max: params.max_cells,
        });
    }
    let speeds: Option<Vec<f32>> = velocities.map(|v| v.par_iter().map(|v| v.length()).collect());
    let factors = spray::volume_factors(positions, &lattice, params.min_particle_field);
    let sources = Sources {
        positions,
        speeds: speeds.as_deref(),
        factors: factors.as_deref(),
        kernels: kernels.as_deref(),
    };
    let iso = params.iso_level;
    let blocks: Vec<_> = (0..lists.keys.len())
        .into_par_iter()
        .map(|i| {
            WORKSPACE.with_borrow_mut(|(field, scratch)| {
                let block = field::key_block(lists.keys[i]);
                let members = lists.particles_of(i);
                field.fill(block, members, sources, &lattice);
                let mut mesh =
                    marching_cubes::triangulate(field, iso, &lattice, field::key_of, scratch);
                marching_cubes::add_speeds(
                    field, members, sources, iso, &lattice, scratch, &mut mesh,
                );
                mesh
            })
        })
        .collect();
    let mut mesh = stitch::stitch(&lists.keys, &blocks, speeds.is_some())?;
    smoothing::taubin(&mut mesh, params.smoothing_iterations);
    Ok(mesh)
}
