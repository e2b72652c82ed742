//! Why a checkpoint could not be written or read, with what was seen as data.

use super::super::error::SimError;
use crate::scene::SceneError;

/// Why [`Simulation::checkpoint`](crate::sim::Simulation::checkpoint) or
/// [`Simulation::from_checkpoint`](crate::sim::Simulation::from_checkpoint) failed.
///
/// Reading never panics and never allocates more than the input's length allows: every
/// damaged, cut or foreign input is one of these.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CheckpointError {
    /// The input does not start with the checkpoint magic bytes: not a checkpoint.
    #[error("not a toonwater checkpoint: the magic bytes differ")]
    BadMagic,
    /// The checkpoint was written in a format version this build does not read.
    #[error(
        "checkpoint format version {found} is not supported; this build reads version {supported}"
    )]
    UnsupportedVersion {
        /// Version in the input.
        found: u32,
        /// The version this build writes and reads, [`CHECKPOINT_VERSION`](super::CHECKPOINT_VERSION).
        supported: u32,
    },
    /// The input ends inside `section` (its header or its payload).
    #[error("checkpoint truncated in section `{section}`")]
    Truncated {
        /// Name of the section (docs/checkpoint.md), or `header`.
        section: &'static str,
    },
    /// A section's tag is not the one the format has at that place.
    #[error("checkpoint section `{expected}` expected, found tag {found:?}")]
    UnexpectedSection {
        /// Name of the section expected.
        expected: &'static str,
        /// The four tag bytes found.
        found: [u8; 4],
    },
    /// The digest at the end does not match the bytes before it: the checkpoint was damaged.
    #[error("checkpoint damaged: CRC-32 {stored:#010x} stored, {computed:#010x} computed")]
    Corrupt {
        /// The digest the input carries.
        stored: u32,
        /// The digest of the bytes before it.
        computed: u32,
    },
    /// Bytes follow the digest.
    #[error("{count} bytes follow the checkpoint's digest")]
    TrailingBytes {
        /// How many.
        count: usize,
    },
    /// A section's length does not fit its contents.
    #[error("checkpoint section `{section}`: {length} bytes, expected {expected}")]
    Length {
        /// Name of the section.
        section: &'static str,
        /// Its length in the input, bytes.
        length: u64,
        /// The length its contents and the other sections call for, bytes.
        expected: u64,
    },
    /// A count or index lies past what the scene and the other sections allow.
    #[error("checkpoint section `{section}`: {field} is {value}, more than {max}")]
    OutOfRange {
        /// Name of the section.
        section: &'static str,
        /// What was counted or indexed.
        field: &'static str,
        /// The value in the input.
        value: u64,
        /// The largest value allowed.
        max: u64,
    },
    /// A value that must follow a rule does not (not UTF-8, not ascending, not a
    /// permutation, not agreeing with another section).
    #[error("checkpoint section `{section}`: {field} is inconsistent")]
    Inconsistent {
        /// Name of the section.
        section: &'static str,
        /// What breaks its rule.
        field: &'static str,
    },
    /// The scene inside did not parse or did not validate against the limits given.
    #[error("checkpoint scene: {0}")]
    Scene(#[from] SceneError),
    /// The scene does not survive its JSON round trip bit for bit, so a restore could not
    /// be exact; a bug, not a user error.
    #[error("the scene does not survive its JSON round trip exactly")]
    SceneNotExact,
    /// A frame was stopped part-way ([`Simulation::mid_frame`](crate::sim::Simulation::mid_frame)):
    /// a checkpoint is taken between frames; finish the frame first.
    #[error("the simulation is part-way through a frame; finish the frame before a checkpoint")]
    MidFrame,
    /// The simulation has stopped with this error: there is nothing to resume.
    #[error("the simulation has stopped: {0}")]
    Stopped(SimError),
}
