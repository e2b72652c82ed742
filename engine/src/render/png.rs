//! PNG encoding through the `image` crate, fast compression by default.

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder, RgbImage};

use super::RenderError;

/// Encodes a frame as PNG with fast compression (a few ms for 1280×720; the default level
/// is several times slower for files two to three times smaller).
pub fn encode_png(image: &RgbImage) -> Result<Vec<u8>, RenderError> {
    encode_png_with(image, CompressionType::Fast)
}

/// Encodes a frame as PNG with the given compression.
pub fn encode_png_with(
    image: &RgbImage,
    compression: CompressionType,
) -> Result<Vec<u8>, RenderError> {
    let mut out = Vec::with_capacity(image.as_raw().len() / 8);
    PngEncoder::new_with_quality(&mut out, compression, FilterType::Adaptive)
        .write_image(
            image.as_raw(),
            image.width(),
            image.height(),
            ExtendedColorType::Rgb8,
        )
        .map_err(RenderError::Png)?;
    Ok(out)
}
