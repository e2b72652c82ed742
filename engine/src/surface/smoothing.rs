//! Taubin λ|μ mesh smoothing: removes the bumps that isotropic kernels leave on flat water
//! without the shrinking plain Laplacian smoothing causes.
//!
//! Each iteration is a Laplacian step forward by λ and one back by μ (Taubin 1995, "A
//! signal processing approach to fair surface design"), with uniform weights over each
//! vertex's one-ring. Normals get the same filter and are renormalised, so shading follows
//! the smoothed shape. Each step reads the previous positions only, so vertices update in
//! parallel with a result independent of the thread count.

use glam::Vec3;
use rayon::prelude::*;

use crate::mesh::Mesh;

/// Taubin's forward factor.
pub const LAMBDA: f32 = 0.5;
/// Taubin's backward factor (|μ| slightly above λ: pass band k ≈ 0.1).
pub const MU: f32 = -0.53;

/// Vertex one-rings in compressed rows: `neighbours[starts[v]..starts[v + 1]]`.
pub struct OneRings {
    starts: Vec<usize>,
    neighbours: Vec<u32>,
}

impl OneRings {
    /// One-rings from the triangles' directed edges. In a closed, consistently wound mesh
    /// each undirected edge appears once in each direction, so every neighbour is listed
    /// exactly once as an outgoing edge.
    pub fn new(vertices: usize, indices: &[[u32; 3]]) -> Self {
        let mut starts = vec![0usize; vertices + 1];
        for t in indices {
            for &a in t {
                starts[a as usize + 1] += 1;
            }
        }
        for v in 0..vertices {
            starts[v + 1] += starts[v];
        }
        let mut fill = starts.clone();
        let mut neighbours = vec![0u32; starts[vertices]];
        for &[a, b, c] in indices {
            for (from, to) in [(a, b), (b, c), (c, a)] {
                neighbours[fill[from as usize]] = to;
                fill[from as usize] += 1;
            }
        }
        Self { starts, neighbours }
    }

    /// The neighbours of vertex `v`.
    pub fn of(&self, v: usize) -> &[u32] {
        &self.neighbours[self.starts[v]..self.starts[v + 1]]
    }
}

/// One uniform Laplacian step `x += factor · (mean of neighbours − x)` of positions and
/// normals together (one pass over the rings for both), from `src` into `dst`.
fn laplacian_step(src: &[(Vec3, Vec3)], rings: &OneRings, factor: f32, dst: &mut [(Vec3, Vec3)]) {
    dst.par_iter_mut()
        .with_min_len(1024)
        .enumerate()
        .for_each(|(v, out)| {
            let (p, n) = src[v];
            let ring = rings.of(v);
            if ring.is_empty() {
                *out = (p, n);
                return;
            }
            let (mut sp, mut sn) = (Vec3::ZERO, Vec3::ZERO);
            for &k in ring {
                let (q, m) = src[k as usize];
                sp += q;
                sn += m;
            }
            let len = ring.len() as f32;
            *out = (p + factor * (sp / len - p), n + factor * (sn / len - n));
        });
}

/// The slow, obviously right form of one step, one attribute at a time: the reference
/// the fused step is tested against.
#[cfg(test)]
fn laplacian_step_reference(values: &[Vec3], rings: &OneRings, factor: f32) -> Vec<Vec3> {
    (0..values.len())
        .map(|v| {
            let ring = rings.of(v);
            let x = values[v];
            if ring.is_empty() {
                return x;
            }
            let sum = ring.iter().fold(Vec3::ZERO, |s, &n| s + values[n as usize]);
            x + factor * (sum / ring.len() as f32 - x)
        })
        .collect()
}

/// Applies `iterations` Taubin iterations to positions and normals, in place.
pub fn taubin(mesh: &mut Mesh, iterations: u32) {
    if iterations == 0 || mesh.is_empty() {
        return;
    }
    let rings = OneRings::new(mesh.positions.len(), &mesh.indices);
    let mut a: Vec<(Vec3, Vec3)> = mesh
        .positions
        .iter()
        .copied()
        .zip(mesh.normals.iter().copied())
        .collect();
    let mut b = a.clone();
    for _ in 0..iterations {
        laplacian_step(&a, &rings, LAMBDA, &mut b);
        laplacian_step(&b, &rings, MU, &mut a);
    }
    for ((p, n), &(q, m)) in mesh
        .positions
        .iter_mut()
        .zip(mesh.normals.iter_mut())
        .zip(&a)
    {
        *p = q;
        // A normal that cancels out (a spike) keeps some valid unit direction.
        *n = m
            .try_normalize()
            .unwrap_or_else(|| q.try_normalize().unwrap_or(Vec3::Z));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed octahedron with one vertex pushed out: smoothing pulls it back in.
    #[test]
    fn smoothing_pulls_a_spike_towards_its_neighbours() {
        let mut positions = vec![
            Vec3::X,
            Vec3::NEG_X,
            Vec3::Y,
            Vec3::NEG_Y,
            Vec3::Z * 3.0,
            Vec3::NEG_Z,
        ];
        let indices = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        let normals = positions.iter().map(|p| p.normalize()).collect();
        let mut mesh = Mesh {
            positions: positions.clone(),
            normals,
            indices,
            speeds: None,
        };
        let rings = OneRings::new(6, &mesh.indices);
        assert_eq!(rings.of(4).len(), 4, "each neighbour listed once");
        taubin(&mut mesh, 3);
        positions = mesh.positions;
        assert!(positions[4].z < 2.5, "spike stayed at {}", positions[4].z);
        for n in mesh.normals {
            assert!((n.length() - 1.0).abs() < 1e-5);
        }
    }

    /// The fused position-and-normal step gives the same bits as stepping each attribute
    /// on its own.
    #[test]
    fn the_fused_step_matches_the_reference() {
        let positions: Vec<Vec3> = (0..6)
            .map(|i| {
                Vec3::new(
                    (i as f32 * 1.3).sin(),
                    (i as f32 * 0.7).cos(),
                    i as f32 * 0.1,
                )
            })
            .collect();
        let normals: Vec<Vec3> = positions
            .iter()
            .map(|p| (*p + Vec3::Z).normalize())
            .collect();
        let indices = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        let rings = OneRings::new(6, &indices);
        let src: Vec<(Vec3, Vec3)> = positions
            .iter()
            .copied()
            .zip(normals.iter().copied())
            .collect();
        let mut dst = src.clone();
        laplacian_step(&src, &rings, MU, &mut dst);
        let p = laplacian_step_reference(&positions, &rings, MU);
        let n = laplacian_step_reference(&normals, &rings, MU);
        for v in 0..6 {
            assert_eq!(dst[v], (p[v], n[v]), "vertex {v}");
        }
    }
}
