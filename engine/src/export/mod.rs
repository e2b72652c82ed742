//! Exporters: engine meshes to file formats clients open.
//!
//! [`glb`] writes binary glTF 2.0, converting the engine's z-up frame to glTF's y-up.

pub mod glb;
#[cfg(test)]
mod tests;

pub use glb::{GlbError, encode_glb};
