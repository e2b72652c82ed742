//! The SPH simulation: particles, neighbour grid, kernels, solvers and boundaries.
//!
//! - `particles`: structure-of-arrays particle storage.
//! - `neighbours`: per-particle lists (built on the shared `neighbourhood` grid) and the
//!   naive O(n²) reference search.
//! - `kernels`: poly6, spiky gradient, viscosity Laplacian.
//! - `density`: the density pass; `muller2003`: the paper's pressure and viscosity forces.
//! - `dfsph`: Bender & Koschier 2015's incompressible solver, with `cubic` (its kernel and
//!   the flat-wall integrals).
//! - `boundary`: `collisions` (walls and obstacles as swept collisions) and `akinci2012`
//!   (boundary particles: the solid's share of density and pressure); `emitter`: nozzles.
//! - `simulation`: the frame/substep loop; `report`: health and per-frame reports;
//!   `phases`: where the wall-clock time goes.

mod boundary;
pub mod cubic;
pub mod density;
pub mod emitter;
pub mod error;
pub mod kernels;
pub mod neighbours;
pub mod particles;
pub mod phases;
pub mod report;
pub mod simulation;
mod solver;

pub use error::SimError;
pub use particles::Particles;
pub use phases::PhaseTimes;
pub use report::{FrameReport, Health};
pub use simulation::Simulation;
pub use solver::DFSPH_REFERENCE_SPEED;
