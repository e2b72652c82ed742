//! Mesh checks: closedness, manifoldness, winding and enclosed volume.
//!
//! Used by the tests here and by callers (the CLI, integration tests) that want to verify a
//! mesh. Linear-time apart from one sort of the mesh's edges.

use crate::mesh::Mesh;

/// How a mesh's edges are shared.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EdgeReport {
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges with only one triangle (holes).
    pub open: usize,
    /// Edges with more than two triangles (not manifold).
    pub overshared: usize,
    /// Edges with two triangles that run it the same way (inconsistent winding).
    pub misoriented: usize,
    /// Triangles that repeat a vertex.
    pub degenerate: usize,
    /// Vertices whose triangles do not form one fan around them (two sheets touching at a
    /// point, or a fan with a gap).
    pub pinched_vertices: usize,
}

impl EdgeReport {
    /// True when every edge has exactly two triangles, wound consistently, and no
    /// triangle repeats a vertex.
    pub fn is_closed_manifold(&self) -> bool {
        self.open == 0
            && self.overshared == 0
            && self.misoriented == 0
            && self.degenerate == 0
            && self.pinched_vertices == 0
    }
}

/// Counts how the edges of `mesh` are shared.
pub fn edge_report(mesh: &Mesh) -> EdgeReport {
    let mut report = EdgeReport::default();
    // (low, high, +1 if the triangle runs low→high else −1)
    let mut directed: Vec<(u32, u32, i8)> = Vec::with_capacity(mesh.indices.len() * 3);
    for &[a, b, c] in &mesh.indices {
        if a == b || b == c || c == a {
            report.degenerate += 1;
            continue;
        }
        for (p, q) in [(a, b), (b, c), (c, a)] {
            directed.push((p.min(q), p.max(q), if p < q { 1 } else { -1 }));
        }
    }
    directed.sort_unstable();
    for group in directed.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
        report.edges += 1;
        match group.len() {
            1 => report.open += 1,
            2 if group[0].2 == group[1].2 => report.misoriented += 1,
            2 => {}
            _ => report.overshared += 1,
        }
    }
    report.pinched_vertices = pinched_vertices(mesh);
    report
}

/// Counts vertices whose triangle fan is not a single cycle. Around a manifold vertex `v`,
/// each triangle `(v, a, b)` links `a` to `b`, and following the links from any start
/// visits every triangle once before returning.
fn pinched_vertices(mesh: &Mesh) -> usize {
    let mut links: Vec<(u32, u32, u32)> = Vec::with_capacity(mesh.indices.len() * 3);
    for &[a, b, c] in &mesh.indices {
        links.extend([(a, b, c), (b, c, a), (c, a, b)]);
    }
    links.sort_unstable();
    let mut pinched = 0;
    for fan in links.chunk_by(|x, y| x.0 == y.0) {
        // `fan` is sorted by link start, so the next link is a binary search away.
        let next = |from: u32| {
            fan.binary_search_by_key(&from, |l| l.1)
                .ok()
                .map(|i| fan[i].2)
        };
        let starts_unique = fan.windows(2).all(|w| w[0].1 != w[1].1);
        let mut steps = 0;
        let mut at = fan[0].2;
        while at != fan[0].1 && steps <= fan.len() {
            match next(at) {
                Some(n) => at = n,
                None => break,
            }
            steps += 1;
        }
        if !starts_unique || at != fan[0].1 || steps + 1 != fan.len() {
            pinched += 1;
        }
    }
    pinched
}

/// Signed volume enclosed by a closed mesh, m³ (divergence theorem, f64 sums); positive
/// when the triangles wind outward.
pub fn enclosed_volume(mesh: &Mesh) -> f64 {
    mesh.indices
        .iter()
        .map(|&[a, b, c]| {
            let p = |i: u32| mesh.positions[i as usize].as_dvec3();
            p(a).dot(p(b).cross(p(c))) / 6.0
        })
        .sum()
}

/// Number of connected pieces of a mesh (vertices joined by triangle edges); isolated
/// vertices count as pieces too.
pub fn components(mesh: &Mesh) -> usize {
    let mut parent: Vec<u32> = (0..mesh.positions.len() as u32).collect();
    fn root(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            parent[v as usize] = parent[parent[v as usize] as usize];
            v = parent[v as usize];
        }
        v
    }
    for &[a, b, c] in &mesh.indices {
        for (p, q) in [(a, b), (b, c)] {
            let (rp, rq) = (root(&mut parent, p), root(&mut parent, q));
            parent[rp.max(rq) as usize] = rp.min(rq);
        }
    }
    (0..parent.len() as u32)
        .filter(|&v| root(&mut parent, v) == v)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn tetrahedron() -> Mesh {
        Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            normals: vec![Vec3::Z; 4],
            indices: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
            speeds: None,
        }
    }

    #[test]
    fn a_tetrahedron_is_closed_and_has_a_sixth_of_a_unit_cube() {
        let mesh = tetrahedron();
        let report = edge_report(&mesh);
        assert!(report.is_closed_manifold(), "{report:?}");
        assert_eq!(report.edges, 6);
        assert!((enclosed_volume(&mesh) - 1.0 / 6.0).abs() < 1e-12);
        assert_eq!(components(&mesh), 1);
    }

    #[test]
    fn two_tetrahedra_sharing_a_vertex_are_pinched() {
        let mut mesh = tetrahedron();
        let shifted: Vec<Vec3> = mesh.positions[1..].iter().map(|p| -*p).collect();
        mesh.positions.extend(shifted);
        // A second tetrahedron with vertices 0, 4, 5, 6 (mirrored, so the winding flips).
        mesh.indices
            .extend([[0, 4, 5], [0, 6, 4], [0, 5, 6], [4, 6, 5]]);
        let report = edge_report(&mesh);
        assert_eq!(report.pinched_vertices, 1, "{report:?}");
        assert_eq!(report.open + report.overshared + report.misoriented, 0);
        assert!(!report.is_closed_manifold());
    }

    #[test]
    fn holes_and_flipped_triangles_are_reported() {
        let mut mesh = tetrahedron();
        mesh.indices.pop();
        assert_eq!(edge_report(&mesh).open, 3);
        let mut mesh = tetrahedron();
        mesh.indices[3] = [1, 3, 2];
        assert_eq!(edge_report(&mesh).misoriented, 3);
        assert!(enclosed_volume(&mesh) < 1.0 / 6.0);
    }
}
