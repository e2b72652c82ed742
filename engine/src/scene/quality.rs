//! The named quality presets (`"quality": "draft" | "preview" | "final"` in a scene): each
//! picks a particle spacing, kernel ratio, CFL factor, solver tolerances and a surface cell
//! size, so one word moves a scene along the speed/accuracy curve.
//!
//! A quality owns the knobs it sets: a scene that names one and also gives the fluid's
//! spacing, mass, kernel radius or kernel ratio is refused (naming the field), because one
//! of the two would be silently ignored. `solver.cfl` and the tolerances have defaults, so
//! they cannot be told apart from explicit values; the quality always sets them.

use super::error::{Problem, SceneError};
use super::schema::{Quality, Scene};

/// What a quality preset sets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QualitySettings {
    /// Particle spacing, metres.
    pub particle_spacing: f32,
    /// Kernel support radius over spacing, dimensionless.
    pub kernel_ratio: f32,
    /// CFL factor λ, dimensionless.
    pub cfl: f32,
    /// `dfsph` density tolerance (mean compression), dimensionless.
    pub tolerance: f32,
    /// `dfsph` divergence tolerance, dimensionless.
    pub divergence_tolerance: f32,
    /// Marching-cubes cell size as a fraction of the particle spacing, dimensionless.
    pub surface_cell_ratio: f32,
}

impl Quality {
    /// Every quality, cheapest first.
    pub const ALL: [Quality; 3] = [Quality::Draft, Quality::Preview, Quality::Final];

    /// The preset's name as written in scenes.
    pub fn name(self) -> &'static str {
        match self {
            Quality::Draft => "draft",
            Quality::Preview => "preview",
            Quality::Final => "final",
        }
    }

    /// The knobs this quality sets. A kernel of twice the spacing (≈33 neighbours) is what
    /// the cubic spline of `dfsph` wants; the final tolerance is SPlisHSPlasH's 0.05%.
    pub fn settings(self) -> QualitySettings {
        match self {
            Quality::Draft => QualitySettings {
                particle_spacing: 0.01,
                kernel_ratio: 2.0,
                cfl: 0.5,
                tolerance: 0.005,
                divergence_tolerance: 0.01,
                surface_cell_ratio: 1.0,
            },
            Quality::Preview => QualitySettings {
                particle_spacing: 0.1 / 15.0,
                kernel_ratio: 2.0,
                cfl: 0.45,
                tolerance: 0.002,
                divergence_tolerance: 0.005,
                surface_cell_ratio: 0.75,
            },
            Quality::Final => QualitySettings {
                particle_spacing: 0.005,
                kernel_ratio: 2.0,
                cfl: 0.4,
                tolerance: 0.0005,
                divergence_tolerance: 0.001,
                surface_cell_ratio: 0.5,
            },
        }
    }
}

/// The scene with its quality preset (if any) applied; refuses a scene that also sets a
/// knob the quality owns.
pub fn apply_quality(scene: &Scene) -> Result<Scene, SceneError> {
    let Some(q) = scene.quality else {
        return Ok(scene.clone());
    };
    let f = &scene.fluid;
    for (field, given) in [
        ("fluid.particle_spacing", f.particle_spacing.is_some()),
        ("fluid.particle_mass", f.particle_mass.is_some()),
        ("fluid.kernel_radius", f.kernel_radius.is_some()),
        ("fluid.kernel_ratio", f.kernel_ratio.is_some()),
    ] {
        if given {
            return Err(SceneError::invalid(
                field,
                Problem::SetByQuality { quality: q },
            ));
        }
    }
    let s = q.settings();
    let mut out = scene.clone();
    out.fluid.particle_spacing = Some(s.particle_spacing);
    out.fluid.kernel_ratio = Some(s.kernel_ratio);
    out.solver.cfl = s.cfl;
    out.solver.tolerance = s.tolerance;
    out.solver.divergence_tolerance = s.divergence_tolerance;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Limits, preset, validate};

    #[test]
    fn a_quality_by_name_sets_spacing_and_tolerance() {
        let mut scene = preset("dam_break").unwrap();
        scene.fluid.particle_spacing = None;
        scene.fluid.kernel_ratio = None;
        scene.quality = Some(Quality::Final);
        let v = validate(&scene, &Limits::default()).unwrap();
        assert_eq!(v.fluid.spacing, 0.005);
        assert_eq!(v.fluid.kernel_radius, 0.01);
        assert_eq!(v.scene.solver.tolerance, 0.0005);
        assert!(v.initial_particles > 20_000);
    }

    #[test]
    fn a_quality_with_an_explicit_spacing_is_refused_naming_the_field() {
        let mut scene = preset("dam_break").unwrap();
        scene.quality = Some(Quality::Draft);
        let err = validate(&scene, &Limits::default()).unwrap_err();
        assert_eq!(err.field(), Some("fluid.particle_spacing"), "{err}");
    }

    #[test]
    fn quality_parses_from_json() {
        let s = Scene::from_json(
            r#"{"domain": {"min": [0,0,0], "max": [1,1,1]}, "quality": "preview"}"#,
        )
        .unwrap();
        assert_eq!(s.quality, Some(Quality::Preview));
    }
}
