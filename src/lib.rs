//! toonwater: the service and the command line on top of [`toonwater_engine`].
//!
//! The compute core (scenes, SPH, surfaces, glTF, cartoon frames) is the
//! `toonwater-engine` crate, usable on its own without any of this crate's network
//! dependencies. This crate adds:
//! - [`server`]: sessions over HTTP and WebSocket, render jobs in a data directory, limits
//!   and one JSON error shape, on axum; CPU work on a bounded pool.
//! - [`farm`]: the distributed mode: jobs on PostgreSQL and an object store, run by
//!   `toonwater worker` processes anywhere.
//!
//! The binary (`src/main.rs`) is the CLI: `serve` (the default) plus offline subcommands.

pub mod farm;
pub mod server;
