//! Exporters: engine meshes to file formats clients open.
//!
//! [`glb`] writes binary glTF 2.0, converting the engine's z-up frame to glTF's y-up;
//! [`look`] gives it a material and per-vertex speed colours from the style's palette.

pub mod glb;
pub mod look;
#[cfg(test)]
mod tests;

pub use glb::{GlbError, encode_glb, encode_glb_with};
pub use look::GlbLook;
