//! The set-up triangles handed from `setup` to `raster`: fixed-point screen vertices, the
//! triangle with its pixel box, and chunks of them binned to bands of rows.
//!
//! Both stages read these types, so they live apart from either: set-up writes them, the
//! rasteriser reads them, and neither imports the other.

use glam::Vec3;

/// Sub-pixel bits of the fixed-point screen coordinates.
pub const SUB_BITS: u32 = 8;

/// Rows per band (one parallel task each).
pub const BAND_ROWS: usize = 16;

/// A projected vertex ready for rasterisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RVert {
    /// Screen x, 1/256 pixels, y down.
    pub x: i32,
    /// Screen y, 1/256 pixels, y down.
    pub y: i32,
    /// 1 / view depth, 1/metres.
    pub inv_w: f32,
    /// Vertex normal (facing the camera for two-sided back faces).
    pub n: Vec3,
}

/// A screen triangle with positive signed area and its pixel bounding box (inclusive).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RTri {
    /// Vertices, ordered so the edge functions are non-negative inside.
    pub v: [RVert; 3],
    /// First pixel column.
    pub x0: u16,
    /// Last pixel column.
    pub x1: u16,
    /// First pixel row.
    pub y0: u16,
    /// Last pixel row.
    pub y1: u16,
    /// Object id written to the G-buffer (see `super::raster::object`).
    pub object: u8,
    /// Whether this is water (water also records its farthest surface for thickness).
    pub water: bool,
    /// A back face (two-sided parts only): its normals are flipped to face the camera.
    pub back: bool,
}

/// One chunk of set-up triangles, binned to bands of rows right where it was made (while
/// it is in cache).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriChunk {
    /// Triangles in submission order.
    pub tris: Vec<RTri>,
    /// `ids[start[b]..start[b + 1]]` are the triangles touching band `b`, in order.
    start: Vec<u32>,
    /// Triangle indices into `tris`, grouped by band.
    ids: Vec<u32>,
}

impl TriChunk {
    /// Bins `tris` to `bands` bands of [`BAND_ROWS`] rows.
    #[cfg(test)]
    pub fn new(tris: Vec<RTri>, bands: usize) -> TriChunk {
        let mut chunk = TriChunk {
            tris,
            ..TriChunk::default()
        };
        chunk.bin(bands);
        chunk
    }

    /// Empties the chunk, keeping its memory, and hands back its triangle list to refill
    /// (then call [`TriChunk::bin`]).
    pub(crate) fn refill(&mut self) -> &mut Vec<RTri> {
        self.tris.clear();
        &mut self.tris
    }

    /// Bins the chunk's triangles to `bands` bands, reusing the bins' memory.
    pub(crate) fn bin(&mut self, bands: usize) {
        let band = |row: u16| row as usize / BAND_ROWS;
        let start = &mut self.start;
        start.clear();
        start.resize(bands + 1, 0);
        for t in &self.tris {
            for b in band(t.y0)..=band(t.y1) {
                start[b + 1] += 1;
            }
        }
        for b in 0..bands {
            start[b + 1] += start[b];
        }
        let mut fill = start[..bands].to_vec();
        self.ids.clear();
        self.ids.resize(start[bands] as usize, 0);
        for (i, t) in self.tris.iter().enumerate() {
            for f in &mut fill[band(t.y0)..=band(t.y1)] {
                self.ids[*f as usize] = i as u32;
                *f += 1;
            }
        }
    }

    /// The triangles touching band `b`, in submission order.
    pub(super) fn band(&self, b: usize) -> impl Iterator<Item = &RTri> {
        let ids = &self.ids[self.start[b] as usize..self.start[b + 1] as usize];
        ids.iter().map(|&i| &self.tris[i as usize])
    }
}

/// Twice the signed area in fixed point; positive when the edge functions are positive
/// inside (clockwise on a y-down screen).
pub fn signed_area(v: &[RVert; 3]) -> i64 {
    let (ax, ay) = (v[0].x as i64, v[0].y as i64);
    (v[1].x as i64 - ax) * (v[2].y as i64 - ay) - (v[1].y as i64 - ay) * (v[2].x as i64 - ax)
}
