//! Errors a scene can be refused with. Each names the offending field.

/// Why a scene was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// The JSON did not parse or did not match the schema (unknown field, wrong type).
    #[error("scene JSON, at `{path}`: {message}")]
    Parse {
        /// JSON path of the problem (`.` for the document itself).
        path: String,
        /// What serde said.
        message: String,
    },
    /// A value is out of its allowed range or inconsistent with another.
    #[error("{field}: {reason}")]
    Invalid {
        /// Dotted path of the field, e.g. `fluid.kernel_radius` or `blocks[1].max`.
        field: String,
        /// Why it was refused.
        reason: String,
    },
    /// The scene would need more particles than the configured limit.
    #[error("{field}: the scene needs {count} particles, more than the limit of {limit}")]
    TooManyParticles {
        /// The field whose shape pushed the count past the limit.
        field: String,
        /// Particles the scene would create (at least).
        count: u64,
        /// The configured maximum.
        limit: usize,
    },
    /// No built-in preset has that name.
    #[error("unknown preset `{name}`; known presets: {known}")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// Comma-separated list of the built-in presets.
        known: String,
    },
}

impl SceneError {
    /// The offending field's path, where the error has one.
    pub fn field(&self) -> Option<&str> {
        match self {
            SceneError::Parse { path, .. } => Some(path),
            SceneError::Invalid { field, .. } | SceneError::TooManyParticles { field, .. } => {
                Some(field)
            }
            SceneError::UnknownPreset { .. } => None,
        }
    }

    pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        SceneError::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
