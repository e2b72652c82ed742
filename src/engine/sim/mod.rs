//! The SPH simulation: particles, neighbour grid, kernels, solvers and boundaries.

pub mod particles;

pub use particles::Particles;
