//! Style parameters (JSON): palette, bands, outlines, strokes and foam, with defaults that
//! look good without tuning.
//!
//! Lengths marked "domain units" are fractions of the domain's largest side, so one style
//! suits a 30 cm tank and a 3 m pool alike; lengths in particle spacings follow the
//! simulation's resolution; widths are in pixels of a [`REFERENCE_HEIGHT`]-row image and
//! scale with the image height, so a frame looks the same at 640×360 and 3840×2160.

use serde::{Deserialize, Serialize};

use super::{RenderError, StyleProblem};

/// An sRGB colour, 8 bits per channel.
pub type Rgb = [u8; 3];

/// The colours of a style.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Palette {
    /// Background at the top of the image.
    pub background_top: Rgb,
    /// Background at the bottom of the image.
    pub background_bottom: Rgb,
    /// Water bands from shadow to lit, 2 to 4 colours.
    pub water: Vec<Rgb>,
    /// Colour thin water (splashes, sheets, shallows) is pulled towards.
    pub water_shallow: Rgb,
    /// Hard specular highlight.
    pub highlight: Rgb,
    /// Rim band near the water's silhouette.
    pub rim: Rgb,
    /// Tank floor.
    pub floor: Rgb,
    /// Tank walls.
    pub wall: Rgb,
    /// Obstacles.
    pub obstacle: Rgb,
    /// Ripple strokes.
    pub ripple: Rgb,
    /// Foam, spray and crest bubbles.
    pub foam: Rgb,
}

impl Default for Palette {
    fn default() -> Self {
        Palette {
            background_top: [196, 228, 248],
            background_bottom: [250, 246, 236],
            water: vec![[22, 92, 170], [38, 136, 212], [86, 184, 238]],
            water_shallow: [150, 222, 246],
            highlight: [255, 255, 255],
            rim: [160, 220, 250],
            floor: [222, 200, 158],
            wall: [236, 228, 214],
            obstacle: [224, 118, 82],
            ripple: [232, 248, 255],
            foam: [255, 255, 255],
        }
    }
}

/// Everything that decides how a frame looks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Style {
    /// Seed of every random stroke draw.
    pub seed: u64,
    /// Colours.
    pub palette: Palette,
    /// Direction towards the light, engine frame (normalised on use).
    pub light_dir: [f32; 3],
    /// Ascending N·L thresholds between the water bands: one fewer than `palette.water`.
    pub band_thresholds: Vec<f32>,
    /// N·H above which the hard specular highlight shows, in (0, 1).
    pub specular_threshold: f32,
    /// N·V below which the rim band shows, in [0, 1).
    pub rim_threshold: f32,
    /// Water thinner than this (front to back, domain units) is drawn in the shallow band.
    pub shallow_thickness: f32,
    /// How far the shallow band pulls towards `palette.water_shallow`, in [0, 1].
    pub shallow_mix: f32,
    /// Outline width, pixels at [`REFERENCE_HEIGHT`] rows (scaled with the image height),
    /// in [0, 8]; 0 turns outlines off.
    pub outline_width: f32,
    /// Outline colour as a fraction of the fill colour it darkens, in [0, 1].
    pub outline_darken: f32,
    /// Relative depth jump (second difference / depth) that makes a silhouette.
    pub depth_edge: f32,
    /// Cosine of the normal angle below which neighbouring pixels make a crease.
    pub crease_cos: f32,
    /// Draw ripple strokes on calm water.
    pub ripples: bool,
    /// Ripples per domain unit² of calm surface (a 1 m tank: per m²), in [0, 10⁵]; each
    /// surface particle carries one with probability `ripple_density · (spacing/extent)²`,
    /// so the count does not depend on the particle resolution.
    pub ripple_density: f32,
    /// Ripple length range, domain units.
    pub ripple_length: [f32; 2],
    /// Ripple sine amplitude, domain units.
    pub ripple_amplitude: f32,
    /// Ripple stroke width at its middle, pixels at [`REFERENCE_HEIGHT`] rows (scaled with
    /// the image height).
    pub ripple_width: f32,
    /// Water slower than this (m/s) is calm; ripples fade out to twice this.
    pub calm_speed: f32,
    /// Draw wave crests where the water is fast or rising.
    pub crests: bool,
    /// Speed (m/s, rising motion counted double) where crests start to fade in.
    pub crest_speed: f32,
    /// Crests per domain unit² of fast surface, in [0, 10⁵], like `ripple_density`.
    pub crest_density: f32,
    /// Crest width, domain units.
    pub crest_size: f32,
    /// Draw an ink curl along crest edges, where fast water runs out over air.
    pub curls: bool,
    /// Curl loop radius, domain units (kept between 1.2 % and 5 % of the image height).
    pub curl_size: f32,
    /// Curl line width, pixels at [`REFERENCE_HEIGHT`] rows (scaled with the image height).
    pub curl_width: f32,
    /// Draw foam and spray blobs for isolated particles.
    pub foam: bool,
    /// Particles below this fraction of the rest density are isolated (foam, spray).
    pub foam_density_ratio: f32,
    /// Foam blob radius, particle spacings.
    pub foam_size: f32,
}

impl Default for Style {
    fn default() -> Self {
        Style {
            seed: 1,
            palette: Palette::default(),
            light_dir: [-0.35, -0.3, 0.89],
            band_thresholds: vec![0.2, 0.6],
            specular_threshold: 0.996,
            rim_threshold: 0.22,
            shallow_thickness: 0.05,
            shallow_mix: 0.45,
            outline_width: 3.0,
            outline_darken: 0.42,
            depth_edge: 0.03,
            crease_cos: 0.5,
            ripples: true,
            ripple_density: 130.0,
            ripple_length: [0.05, 0.1],
            ripple_amplitude: 0.005,
            ripple_width: 2.2,
            calm_speed: 0.25,
            crests: true,
            crest_speed: 0.9,
            crest_density: 100.0,
            crest_size: 0.06,
            curls: true,
            curl_size: 0.02,
            curl_width: 2.5,
            foam: true,
            foam_density_ratio: 0.55,
            foam_size: 0.9,
        }
    }
}

/// Image height, pixels, at which style widths are given in pixels: an image `h` rows high
/// draws them `h / REFERENCE_HEIGHT` times as wide.
pub const REFERENCE_HEIGHT: f32 = 720.0;

/// Fewest and most colours in the water palette, one per shading band.
pub const WATER_BANDS: (usize, usize) = (2, 4);

fn bad(field: &'static str, problem: StyleProblem) -> RenderError {
    RenderError::Style { field, problem }
}

fn in_range(field: &'static str, v: f32, lo: f32, hi: f32) -> Result<(), RenderError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        let problem = StyleProblem::OutOfRange {
            value: v,
            min: lo,
            max: hi,
        };
        Err(bad(field, problem))
    }
}

impl Style {
    /// Parses a style from JSON; unknown fields are refused, missing ones take defaults.
    pub fn from_json(text: &str) -> Result<Style, RenderError> {
        let style: Style = serde_json::from_str(text).map_err(|e| RenderError::StyleJson {
            message: e.to_string(),
        })?;
        style.validate()?;
        Ok(style)
    }

    /// Probability that one surface particle carries a stroke of `density` per domain
    /// unit², for particles `spacing` apart in a domain of largest side `extent` (metres).
    pub(crate) fn per_particle(density: f32, spacing: f32, extent: f32) -> f32 {
        (density * (spacing / extent).powi(2)).min(1.0)
    }

    /// Pixels per style width unit in an image `height` rows high.
    pub(crate) fn px_scale(height: usize) -> f32 {
        height as f32 / REFERENCE_HEIGHT
    }

    /// Checks every field's range, naming the first that is out of it.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bands = self.palette.water.len();
        let (min, max) = WATER_BANDS;
        if !(min..=max).contains(&bands) {
            let problem = StyleProblem::Bands {
                count: bands,
                min,
                max,
            };
            return Err(bad("palette.water", problem));
        }
        let t = &self.band_thresholds;
        if t.len() + 1 != bands || t.windows(2).any(|w| w[0] >= w[1]) {
            return Err(bad("band_thresholds", StyleProblem::Thresholds));
        }
        for &v in t {
            in_range("band_thresholds", v, -1.0, 1.0)?;
        }
        let l = self.light_dir;
        if !l.iter().all(|c| c.is_finite()) || l.iter().map(|c| c * c).sum::<f32>() < 1e-8 {
            return Err(bad("light_dir", StyleProblem::ZeroVector));
        }
        in_range("specular_threshold", self.specular_threshold, 0.0, 1.0)?;
        in_range("rim_threshold", self.rim_threshold, 0.0, 1.0)?;
        in_range("shallow_thickness", self.shallow_thickness, 0.0, 1.0)?;
        in_range("shallow_mix", self.shallow_mix, 0.0, 1.0)?;
        in_range("outline_width", self.outline_width, 0.0, 8.0)?;
        in_range("outline_darken", self.outline_darken, 0.0, 1.0)?;
        in_range("depth_edge", self.depth_edge, 1e-4, 10.0)?;
        in_range("crease_cos", self.crease_cos, -1.0, 1.0)?;
        in_range("ripple_density", self.ripple_density, 0.0, 1e5)?;
        let [lo, hi] = self.ripple_length;
        in_range("ripple_length", lo, 1e-4, 1.0)?;
        in_range("ripple_length", hi, lo, 1.0)?;
        in_range("ripple_amplitude", self.ripple_amplitude, 0.0, 0.2)?;
        in_range("ripple_width", self.ripple_width, 0.1, 16.0)?;
        in_range("calm_speed", self.calm_speed, 1e-3, 100.0)?;
        in_range("crest_speed", self.crest_speed, 1e-3, 100.0)?;
        in_range("crest_density", self.crest_density, 0.0, 1e5)?;
        in_range("crest_size", self.crest_size, 1e-3, 0.5)?;
        in_range("curl_size", self.curl_size, 1e-3, 0.2)?;
        in_range("curl_width", self.curl_width, 0.1, 16.0)?;
        in_range("foam_density_ratio", self.foam_density_ratio, 0.0, 1.0)?;
        in_range("foam_size", self.foam_size, 0.05, 10.0)?;
        Ok(())
    }
}

/// An sRGB colour as floats in [0, 1].
pub(crate) fn rgb(c: Rgb) -> glam::Vec3 {
    glam::Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_json() {
        let style = Style::default();
        style.validate().expect("defaults valid");
        let text = serde_json::to_string(&style).expect("serialise");
        assert_eq!(Style::from_json(&text).expect("parse"), style);
        assert_eq!(Style::from_json("{}").expect("empty is defaults"), style);
    }

    #[test]
    fn unknown_fields_and_bad_ranges_are_refused() {
        let err = Style::from_json(r#"{"outline_widht": 3}"#).expect_err("typo refused");
        assert!(err.to_string().contains("outline_widht"), "{err}");
        let err = Style::from_json(r#"{"outline_width": -1}"#).expect_err("range");
        assert!(err.to_string().contains("outline_width"), "{err}");
        let err = Style::from_json(r#"{"band_thresholds": [0.5]}"#).expect_err("count");
        assert!(err.to_string().contains("band_thresholds"), "{err}");
    }
}
