//! toonwater: SPH water, marching-cubes surfaces and cartoon frames, as a library and a service.
//!
//! # Layout
//! - [`engine`]: the compute core. Synchronous, deterministic, no network types.
//!   - [`engine::scene`]: scene JSON, its validation, and the built-in presets.
//!   - [`engine::sim`]: the fixed-step SPH simulation (particles, neighbour grid, kernels,
//!     solvers, boundaries, health checks).
//!   - [`engine::mesh`]: the triangle mesh type that the surface stage produces and the
//!     exporter and renderer consume.
//!   - [`engine::surface`]: particles → sparse colour field → marching cubes → closed mesh.
//!   - [`engine::export`]: meshes as binary glTF (`.glb`), y-up.
//!   - [`engine::render`]: the deterministic CPU cartoon renderer (toon bands, outlines,
//!     ripples, crests, foam) and PNG encoding.
//! - [`server`]: the service. Sessions over HTTP and WebSocket, render jobs in a data
//!   directory, limits and one JSON error shape, on axum; CPU work on a bounded pool.
//!
//! The binary (`src/main.rs`) is the CLI: `serve` (the default) plus offline subcommands.

pub mod engine;
pub mod server;
