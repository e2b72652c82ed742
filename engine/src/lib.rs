//! The compute core: scenes in, particles, meshes and frames out.
//!
//! Nothing here knows about tokio, axum or HTTP; every stage is a plain function or struct
//! that the CLI and the server call. Work is data-parallel with rayon and deterministic at
//! any thread count.

pub mod export;
pub mod mesh;
pub mod pipeline;
pub mod render;
pub mod scene;
pub mod sim;
pub mod surface;
pub mod validation;
