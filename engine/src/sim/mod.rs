//! The SPH simulation: a validated scene in, particles stepped frame by frame.
//!
//! [`Simulation`] is the entry point: [`Simulation::from_scene`], then
//! [`Simulation::step_frame`] per frame, reading [`Simulation::particles`] and the
//! [`FrameReport`] each frame returns.
//!
//! # Layout
//!
//! - `simulation`: the frame and substep loop shared by every solver: emit, sort by cell,
//!   density pass, the solver's kick, drift with collisions; `particles`: the
//!   structure-of-arrays state, owned by the simulation.
//! - `solver`: one module per paper behind the `Solver` enum: `muller2003` (Müller,
//!   Charypar & Gross 2003) and `dfsph/` (Bender & Koschier 2015).
//! - `boundary`: one module per boundary model: `collisions` (walls and obstacles as
//!   swept collisions, every solver) and `akinci2012` (Akinci et al. 2012 boundary
//!   particles, the solid's share of `dfsph`'s density and pressure sums).
//! - `density`: the poly6 density pass that builds the neighbour lists on the crate's
//!   shared neighbour grid (its vector scans in `density_simd`); `neighbours`: those lists
//!   and the naive O(n²) reference search; `simd`: which vector level (AVX-512F, AVX2 or
//!   none) the passes run, detected at run time.
//! - `kernels`: Müller's poly6, spiky and viscosity kernels (and the one poly6 the
//!   surface uses too); `cubic`: the cubic spline of `dfsph` and `akinci2012`.
//! - `checkpoint/`: the state between frames as versioned bytes and back
//!   ([`Simulation::checkpoint`], [`Simulation::from_checkpoint`]; docs/checkpoint.md).
//! - `stop`: the caller's stop predicate as the passes poll it, chunk by chunk
//!   ([`Simulation::step_frame_or_stop`]).
//! - `emitter`: nozzles; `report`: health and per-frame reports; `phases`: where the
//!   wall-clock time goes; `error`: why a simulation stops; `guard`: the frame-level
//!   blow-up checks (substep cap, compression, energy) and their bounds.

mod boundary;
mod checkpoint;
pub(crate) mod cubic;
mod density;
mod density_simd;
mod emitter;
mod error;
mod guard;
pub(crate) mod kernels;
pub(crate) mod neighbours;
mod particles;
mod phases;
mod report;
pub(crate) mod simd;
mod simulation;
mod skin;
mod skin_simd;
mod solver;
mod stop;

pub use checkpoint::{CHECKPOINT_VERSION, CheckpointError};
pub use error::{Instability, SimError};
pub use particles::Particles;
pub use phases::PhaseTimes;
pub use report::{FrameReport, Health};
pub use simulation::Simulation;
pub use solver::DFSPH_REFERENCE_SPEED;

/// The all-pairs neighbour search the grid search is tested against.
#[cfg(feature = "test-support")]
pub use neighbours::naive_neighbours;
