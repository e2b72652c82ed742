//! The SPH simulation: particles, neighbour grid, kernels, solvers and boundaries.
//!
//! - `particles`: structure-of-arrays particle storage.
//! - `grid`: the uniform grid and counting sort; `neighbours`: per-particle lists and the
//!   naive O(n²) reference search.
//! - `kernels`: poly6, spiky gradient, viscosity Laplacian.
//! - `density`: the density pass; `muller2003`: the paper's pressure and viscosity forces.
//! - `dfsph`: Bender & Koschier 2015's incompressible solver, with `cubic` (its kernel and
//!   the flat-wall integrals) and `walls` (the solid's share of density and pressure).
//! - `boundary`: walls and obstacles as swept collisions; `emitter`: nozzles.
//! - `simulation`: the frame/substep loop; `report`: health and per-frame reports;
//!   `phases`: where the wall-clock time goes.

pub mod boundary;
pub mod cubic;
pub mod density;
pub mod dfsph;
pub mod emitter;
pub mod error;
pub mod grid;
pub mod kernels;
pub mod muller2003;
pub mod neighbours;
pub mod particles;
pub mod phases;
pub mod report;
pub mod simulation;
pub mod walls;

pub use error::{Instability, SimError};
pub use particles::Particles;
pub use phases::PhaseTimes;
pub use report::{FrameReport, Health};
pub use simulation::Simulation;
