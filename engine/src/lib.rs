//! The compute core: scenes in, particles, meshes and frames out.
//!
//! Nothing here knows about tokio, axum or HTTP; every stage is a plain function or struct
//! that the CLI and the server call. Work is data-parallel with rayon and deterministic at
//! any thread count.
//!
//! # Layout
//!
//! One module per stage, in the order a frame goes through them:
//!
//! - [`scene`]: the scene description (JSON schema, presets, validation against limits,
//!   the particle lattice fill).
//! - [`sim`]: the SPH simulation (Müller et al. 2003 or DFSPH), stepped frame by frame.
//! - [`surface`]: particles → colour field on a sparse grid → marching cubes → [`mesh`].
//! - [`export`]: meshes as binary glTF (`.glb`).
//! - [`render`]: the cartoon renderer (CPU, byte-identical at any thread count) and PNG.
//! - [`pipeline`]: the stages wired once, with workspaces kept from frame to frame.
//! - [`probes`]: height, pressure and front probes sampled while a scene runs.
//! - [`validation`]: the dam break against Martin & Moyce (1952) and SPHERIC test 2.
//!
//! # Entry points
//!
//! - [`scene::Scene::load`] (a preset name or a scene file) or [`scene::preset`].
//! - [`sim::Simulation::checkpoint`] and [`sim::Simulation::from_checkpoint`]: the state
//!   between frames as versioned bytes, resumed bit for bit elsewhere (docs/checkpoint.md).
//! - [`pipeline::FramePipeline`]: a simulation and its frame workspaces; advance it and
//!   ask each frame for particles, a mesh, `.glb` bytes, an image or PNG bytes. Its
//!   [`pipeline::FrameRenderer`] draws any snapshot of particles (a server's session).
//! - The stages one by one: [`sim::Simulation`] (`step_frame`), [`surface::extract`],
//!   [`export::encode_glb`], [`render::Renderer`] (or the one-shot
//!   [`render::render_frame`]) and [`render::encode_png`].
//!
//! ```no_run
//! use toonwater_engine::pipeline::{FramePipeline, Outputs};
//! use toonwater_engine::scene::{Limits, Scene};
//!
//! let scene = Scene::load("dam_break")?;
//! let mut pipeline = FramePipeline::from_scene(&scene, &Limits::default())?;
//! pipeline.advance_to(30)?;
//! let frame = pipeline.draw(Outputs::GLB.and(Outputs::PNG))?;
//! std::fs::write("frame_30.glb", frame.glb.expect("asked for"))?;
//! std::fs::write("frame_30.png", frame.png.expect("asked for"))?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! `examples/quickstart.rs` is the same as a program: `cargo run --release -p
//! toonwater-engine --example quickstart`.
//!
//! # Cargo features
//!
//! - `test-support` (off by default): exposes reference fixtures for tests and benches
//!   outside this crate — `sim::neighbours::naive_neighbours` (the all-pairs neighbour
//!   search the grid is tested against) and `render::synthetic` (synthetic heightfield
//!   frames). Not part of the stable API. The crate's own integration tests and benches
//!   turn it on through their dev-dependency on the crate itself.

#![warn(missing_docs)]

pub mod export;
pub mod mesh;
mod neighbourhood;
pub mod pipeline;
pub mod probes;
pub mod render;
pub mod scene;
pub mod sim;
pub mod surface;
pub mod validation;
