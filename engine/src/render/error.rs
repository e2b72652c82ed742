//! Everything that can go wrong making a frame, with the field, the value and the bound as
//! data.

/// Everything that can go wrong making a frame.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// An image side outside `MIN_SIDE..=MAX_SIDE`.
    #[error("{field} must be between {min} and {max} pixels, got {value}")]
    ImageSize {
        /// `"width"` or `"height"`.
        field: &'static str,
        /// The requested size, pixels.
        value: u32,
        /// Smallest accepted, pixels.
        min: u32,
        /// Largest accepted, pixels.
        max: u32,
    },
    /// A camera that cannot make an image.
    #[error("invalid camera: {0}")]
    Camera(CameraProblem),
    /// Style JSON that does not parse or names an unknown field.
    #[error("invalid style: {message}")]
    StyleJson {
        /// What serde said.
        message: String,
    },
    /// A style field out of range.
    #[error("invalid style field {field}: {problem}")]
    Style {
        /// The offending field, as named in [`super::Style`].
        field: &'static str,
        /// What is wrong with it.
        problem: StyleProblem,
    },
    /// A scene the renderer cannot draw.
    #[error("invalid render scene: {0}")]
    Scene(SceneProblem),
    /// A mesh whose arrays disagree.
    #[error("invalid mesh: {0}")]
    Mesh(MeshProblem),
    /// Particle arrays of different lengths, or a bad rest density.
    #[error("invalid particles: {0}")]
    Particles(ParticlesProblem),
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    Png(#[source] image::ImageError),
}

/// Why a camera cannot make an image.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CameraProblem {
    /// A vertical field of view outside the open interval (`min`, `max`), degrees.
    #[error("fov_y_deg must be in ({min}, {max}) degrees, got {value}")]
    FieldOfView {
        /// The value given, degrees.
        value: f32,
        /// Lower bound (excluded), degrees.
        min: f32,
        /// Upper bound (excluded), degrees.
        max: f32,
    },
    /// Eye or target not finite, or the two at the same place.
    #[error("eye and target must be finite and distinct")]
    EyeAtTarget,
    /// `up` along the view direction, so the image has no up.
    #[error("up must not be parallel to the view direction")]
    UpAlongView,
}

/// What is wrong with a style field.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum StyleProblem {
    /// A number outside [`min`, `max`].
    #[error("must be in [{min}, {max}], got {value}")]
    OutOfRange {
        /// The value given.
        value: f32,
        /// Lower bound (included).
        min: f32,
        /// Upper bound (included).
        max: f32,
    },
    /// A water palette with too few or too many bands.
    #[error("needs {min} to {max} colours, got {count}")]
    Bands {
        /// Colours given.
        count: usize,
        /// Fewest allowed.
        min: usize,
        /// Most allowed.
        max: usize,
    },
    /// Band thresholds not ascending, or not one fewer than the water colours.
    #[error("must be ascending, one fewer than palette.water")]
    Thresholds,
    /// A light direction of zero length or with a non-finite component.
    #[error("must be a finite non-zero vector")]
    ZeroVector,
}

/// Why the renderer cannot draw a scene.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SceneProblem {
    /// A tank box that is empty or not finite.
    #[error("domain_max must exceed domain_min on every axis")]
    EmptyDomain,
    /// A particle spacing that is not a positive number, metres.
    #[error("particle_spacing must be positive, got {value}")]
    Spacing {
        /// The value given, metres.
        value: f32,
    },
    /// An obstacle that is empty or not finite.
    #[error("obstacles[{index}] is empty or not finite")]
    Obstacle {
        /// Its index in the scene's obstacles.
        index: usize,
    },
}

/// How a mesh's arrays disagree.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum MeshProblem {
    /// Not one normal per position.
    #[error("{normals} normals for {positions} positions")]
    NormalCount {
        /// Normals given.
        normals: usize,
        /// Positions given.
        positions: usize,
    },
    /// A triangle indexing past the last vertex.
    #[error("triangle {triangle} indexes past {vertices} vertices")]
    IndexOutOfRange {
        /// The triangle's index.
        triangle: usize,
        /// Vertices in the mesh.
        vertices: usize,
    },
}

/// How the particle inputs are wrong.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ParticlesProblem {
    /// The attribute arrays have different lengths.
    #[error(
        "position, velocity, density and id lengths differ ({position}, {velocity}, \
         {density}, {id})"
    )]
    Lengths {
        /// Positions.
        position: usize,
        /// Velocities.
        velocity: usize,
        /// Densities.
        density: usize,
        /// Ids.
        id: usize,
    },
    /// A rest density that is not a positive number, kg/m³.
    #[error("rest density must be positive, got {value}")]
    RestDensity {
        /// The value given, kg/m³.
        value: f32,
    },
}
