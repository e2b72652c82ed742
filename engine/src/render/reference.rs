//! The naive rasteriser the fast one is tested against: every triangle tests every pixel
//! of the image, evaluating its edge functions from scratch, one thread, no bins or boxes.

use super::raster::{Band, Edges, GBuffer, centre, fragment};
use super::tri::TriChunk;

/// Rasterises `tris` pixel by pixel.
pub fn rasterize_naive(chunks: &[TriChunk], width: usize, height: usize) -> GBuffer {
    let mut g = GBuffer::new(width, height);
    let mut band = Band {
        row0: 0,
        width,
        inv_w: &mut g.inv_w,
        normal: &mut g.normal,
        object: &mut g.object,
        water_back: &mut g.water_back,
    };
    for t in chunks.iter().flat_map(|c| &c.tris) {
        let edges = Edges::new(t);
        let bias = edges.bias();
        for y in 0..height {
            for x in 0..width {
                let e = edges.at(centre(x), centre(y));
                if (0..3).all(|k| e[k] + bias[k] >= 0) {
                    let (iw, n) = fragment(t, e, edges.inv_area);
                    band.write(t, iw, n, y * width + x);
                }
            }
        }
    }
    band.finish();
    g
}

#[cfg(test)]
mod tests {
    use super::super::camera::{Camera, NamedView};
    use super::super::hash::range;
    use super::super::raster::rasterize;
    use super::super::setup::{Part, setup};
    use super::*;
    use glam::Vec3;

    /// `n` random triangles of assorted sizes around the unit cube, some off-screen.
    fn random_triangles(seed: u64, n: u32) -> (Vec<Vec3>, Vec<Vec3>, Vec<[u32; 3]>) {
        let mut pos = Vec::new();
        let mut nor = Vec::new();
        let mut idx = Vec::new();
        for t in 0..n {
            let size = range(seed, t, 99, 0.002, 0.6);
            let c = Vec3::new(
                range(seed, t, 0, -0.3, 1.3),
                range(seed, t, 1, -0.2, 1.2),
                range(seed, t, 2, -0.3, 1.3),
            );
            for v in 0..3u32 {
                let d = Vec3::new(
                    range(seed, t, 10 + v * 3, -1.0, 1.0),
                    range(seed, t, 11 + v * 3, -1.0, 1.0),
                    range(seed, t, 12 + v * 3, -1.0, 1.0),
                );
                pos.push(c + d * size);
                nor.push((d + Vec3::Z).normalize_or(Vec3::Z));
            }
            idx.push([3 * t, 3 * t + 1, 3 * t + 2]);
        }
        (pos, nor, idx)
    }

    #[test]
    fn fast_rasteriser_equals_naive_reference_on_random_triangles() {
        for seed in 0..4u64 {
            let (w, h) = (97, 61);
            let camera = Camera::named(NamedView::ThreeQuarter, Vec3::ZERO, Vec3::ONE, w, h);
            let view = camera.view();
            let (pos, nor, idx) = random_triangles(seed, 300);
            let objects = [1u8, 2, 3];
            let objects: Vec<u8> = (0..idx.len()).map(|i| objects[i % 3]).collect();
            let part = Part {
                positions: &pos,
                normals: &nor,
                indices: &idx,
                objects: &objects,
                two_sided: seed % 2 == 0,
                water: seed < 2,
            };
            let tris = setup(&view, &[part]);
            let count: usize = tris.iter().map(|c| c.tris.len()).sum();
            assert!(count > 100, "too few triangles on screen: {count}");
            let naive = rasterize_naive(&tris, w as usize, h as usize);
            assert!(naive.object.iter().filter(|&&o| o != 0).count() > 1000);
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
                let fast = pool
                    .expect("pool")
                    .install(|| rasterize(&tris, w as usize, h as usize));
                assert!(
                    fast == naive,
                    "seed {seed}, {threads} threads: buffers differ"
                );
            }
        }
    }

    #[test]
    fn shared_edges_cover_each_pixel_exactly_once() {
        // A fan of thin triangles around a centre: every interior pixel is covered by
        // exactly one triangle under the top-left rule, never zero, never two.
        let (w, h) = (64usize, 64usize);
        let camera = Camera {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 40.0,
            width: w as u32,
            height: h as u32,
        };
        let view = camera.view();
        let k = 37u32;
        let mut pos = vec![Vec3::new(0.013, -0.007, 0.0)];
        for i in 0..k {
            let a = i as f32 / k as f32 * std::f32::consts::TAU;
            pos.push(Vec3::new(a.cos(), a.sin(), 0.0) * 1.4);
        }
        let nor = vec![Vec3::Z; pos.len()];
        let idx: Vec<[u32; 3]> = (0..k).map(|i| [0, 1 + i, 1 + (i + 1) % k]).collect();
        let tris = setup(
            &view,
            &[Part {
                positions: &pos,
                normals: &nor,
                indices: &idx,
                objects: &[1],
                two_sided: false,
                water: false,
            }],
        );
        assert_eq!(tris.iter().map(|c| c.tris.len()).sum::<usize>(), k as usize);
        let mut count = vec![0u32; w * h];
        for t in tris.iter().flat_map(|c| &c.tris) {
            let g = rasterize_naive(&[TriChunk::new(vec![*t], 4)], w, h);
            for (c, o) in count.iter_mut().zip(&g.object) {
                *c += u32::from(*o != 0);
            }
        }
        let (cx, cy) = (w / 2, h / 2);
        for y in cy - 15..cy + 15 {
            for x in cx - 15..cx + 15 {
                assert_eq!(count[y * w + x], 1, "pixel ({x}, {y})");
            }
        }
    }
}
