//! The marching-cubes lookup tables: cube corners and edges, and the 256-case triangle table.
//!
//! The triangle table is derived at compile time instead of typed in, from one rule that
//! makes neighbouring cubes agree: on every cube face, each run of inside corners (walked
//! counter-clockwise around the face's outward normal) is cut off by one segment, from the
//! edge where the run starts to the edge where it ends. The same face seen from the
//! neighbouring cube gives the same segments reversed, so the surface is closed and
//! consistently wound. The segments of a cube chain into loops; each loop is fanned into
//! triangles that wind counter-clockwise seen from outside the fluid.
//!
//! Numbering follows Lorensen & Cline / Bourke: corner `c` sits at
//! `(c & 1 ^ (c >> 1) & 1, (c >> 1) & 1, c >> 2)`, i.e. 0 (0,0,0), 1 (1,0,0), 2 (1,1,0),
//! 3 (0,1,0) and 4–7 the same one cell up in z.

/// Corner offsets in cells, `[x, y, z]`, by corner number.
pub const CORNERS: [[u8; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [1, 1, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [1, 1, 1],
    [0, 1, 1],
];

/// The two corners of each of the 12 edges.
pub const EDGE_CORNERS: [[u8; 2]; 12] = [
    [0, 1],
    [1, 2],
    [2, 3],
    [3, 0],
    [4, 5],
    [5, 6],
    [6, 7],
    [7, 4],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];

/// Each edge as (offset of its lower corner in cells, axis 0 = x, 1 = y, 2 = z): the key
/// that names an edge of the whole grid, shared by the four cubes around it.
pub const EDGE_ORIGIN_AXIS: [([u8; 3], u8); 12] = [
    ([0, 0, 0], 0),
    ([1, 0, 0], 1),
    ([0, 1, 0], 0),
    ([0, 0, 0], 1),
    ([0, 0, 1], 0),
    ([1, 0, 1], 1),
    ([0, 1, 1], 0),
    ([0, 0, 1], 1),
    ([0, 0, 0], 2),
    ([1, 0, 0], 2),
    ([1, 1, 0], 2),
    ([0, 1, 0], 2),
];

/// The corners of each face, counter-clockwise seen from outside the cube
/// (order: −z, +z, −y, +y, −x, +x).
pub const FACES: [[u8; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [3, 7, 6, 2],
    [0, 4, 7, 3],
    [1, 2, 6, 5],
];

/// For each case (bit `c` set when corner `c` is inside), the edges the surface crosses.
pub static EDGE_MASKS: [u16; 256] = build_edge_masks();

/// For each case, its triangles as edge numbers, three per triangle, ended by −1.
///
/// Each triangle winds counter-clockwise seen from outside (lower field), so its geometric
/// normal points out of the fluid.
pub static TRIANGLES: [[i8; 16]; 256] = build_triangle_table();

const NONE: u8 = 255;

/// The edge joining corners `a` and `b`, or `NONE` when they are not adjacent.
const fn edge_between(a: u8, b: u8) -> u8 {
    let mut e = 0;
    while e < 12 {
        let [p, q] = EDGE_CORNERS[e];
        if (p == a && q == b) || (p == b && q == a) {
            return e as u8;
        }
        e += 1;
    }
    NONE
}

const fn build_edge_masks() -> [u16; 256] {
    let mut masks = [0u16; 256];
    let mut case = 0;
    while case < 256 {
        let mut e = 0;
        while e < 12 {
            let [a, b] = EDGE_CORNERS[e];
            if ((case >> a) & 1) != ((case >> b) & 1) {
                masks[case] |= 1 << e;
            }
            e += 1;
        }
        case += 1;
    }
    masks
}

/// True when corner `c` is inside in `case`.
const fn inside(case: usize, c: u8) -> bool {
    (case >> c) & 1 == 1
}

/// `next[e]` = the edge that follows crossing edge `e` on its loop, from the face rule.
const fn segment_successors(case: usize) -> [u8; 12] {
    let mut next = [NONE; 12];
    let mut f = 0;
    while f < 6 {
        let face = FACES[f];
        let mut i = 0;
        while i < 4 {
            let prev = face[(i + 3) % 4];
            // A run of inside corners starts at face[i]: find where it ends.
            if inside(case, face[i]) && !inside(case, prev) {
                let mut j = i;
                while inside(case, face[(j + 1) % 4]) {
                    j += 1;
                }
                let enter = edge_between(prev, face[i]);
                let leave = edge_between(face[j % 4], face[(j + 1) % 4]);
                next[enter as usize] = leave;
            }
            i += 1;
        }
        f += 1;
    }
    next
}

/// True when edges `a` and `b` lie on a common face of the cube.
const fn share_face(a: u8, b: u8) -> bool {
    let mut f = 0;
    while f < 6 {
        let face = FACES[f];
        let (mut has_a, mut has_b) = (false, false);
        let mut i = 0;
        while i < 4 {
            let e = edge_between(face[i], face[(i + 1) % 4]);
            has_a |= e == a;
            has_b |= e == b;
            i += 1;
        }
        if has_a && has_b {
            return true;
        }
        f += 1;
    }
    false
}

/// The fan apex for a loop: the first vertex none of whose diagonals lies in a cube face.
/// A diagonal in a face could also be drawn by the neighbouring cube, and an edge with four
/// triangles is not manifold.
const fn fan_apex(lp: &[u8; 12], n: usize) -> usize {
    let mut s = 0;
    while s < n {
        let mut ok = true;
        let mut k = 2;
        while k + 1 < n {
            ok &= !share_face(lp[s], lp[(s + k) % n]);
            k += 1;
        }
        if ok {
            return s;
        }
        s += 1;
    }
    0
}

const fn build_triangle_table() -> [[i8; 16]; 256] {
    let mut table = [[-1i8; 16]; 256];
    let mut case = 0;
    while case < 256 {
        let next = segment_successors(case);
        let mut seen = [false; 12];
        let mut out = 0;
        let mut start = 0;
        while start < 12 {
            if next[start] != NONE && !seen[start] {
                let mut lp = [NONE; 12];
                let mut n = 0;
                let mut e = start;
                while !seen[e] {
                    seen[e] = true;
                    lp[n] = e as u8;
                    n += 1;
                    e = next[e] as usize;
                }
                let s = fan_apex(&lp, n);
                let mut k = 1;
                while k + 1 < n {
                    table[case][out] = lp[s] as i8;
                    table[case][out + 1] = lp[(s + k) % n] as i8;
                    table[case][out + 2] = lp[(s + k + 1) % n] as i8;
                    out += 3;
                    k += 1;
                }
            }
            start += 1;
        }
        case += 1;
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corner(c: u8) -> glam::IVec3 {
        let [x, y, z] = CORNERS[c as usize];
        glam::IVec3::new(x as i32, y as i32, z as i32)
    }

    fn triangles(case: usize) -> Vec<[usize; 3]> {
        let row = TRIANGLES[case];
        let n = row.iter().position(|&e| e < 0).unwrap_or(16);
        row[..n]
            .chunks(3)
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
            .collect()
    }

    #[test]
    fn faces_wind_counter_clockwise_around_their_outward_normal() {
        let centre = glam::Vec3::splat(0.5);
        for face in FACES {
            let p = face.map(|c| corner(c).as_vec3());
            let n = (p[1] - p[0]).cross(p[2] - p[1]);
            let face_centre = (p[0] + p[1] + p[2] + p[3]) / 4.0;
            assert!(
                n.dot(face_centre - centre) > 0.0,
                "face {face:?} winds inward"
            );
        }
    }

    #[test]
    fn edge_origin_axis_names_the_same_edges_as_edge_corners() {
        for (e, [a, b]) in EDGE_CORNERS.iter().enumerate() {
            let (origin, axis) = EDGE_ORIGIN_AXIS[e];
            let o = glam::IVec3::from_array(origin.map(i32::from));
            let lo = corner(*a).min(corner(*b));
            let d = (corner(*a) - corner(*b)).abs();
            assert_eq!(o, lo, "edge {e}");
            assert_eq!(d[axis as usize], 1, "edge {e}");
            assert_eq!(d.element_sum(), 1, "edge {e}");
        }
    }

    #[test]
    fn each_case_uses_exactly_its_crossed_edges() {
        for (case, &mask) in EDGE_MASKS.iter().enumerate() {
            let mut used = 0u16;
            for t in triangles(case) {
                for e in t {
                    used |= 1 << e;
                }
            }
            assert_eq!(used, mask, "case {case}");
        }
    }

    /// Inside a closed, consistently wound patch every interior (diagonal) edge is used
    /// once in each direction; what is left over are the face segments, once each.
    #[test]
    fn each_case_is_a_set_of_oriented_disks_bounded_by_face_segments() {
        for (case, &mask) in EDGE_MASKS.iter().enumerate() {
            let mut directed = std::collections::BTreeMap::<(usize, usize), i32>::new();
            for [a, b, c] in triangles(case) {
                for (p, q) in [(a, b), (b, c), (c, a)] {
                    *directed.entry((p, q)).or_default() += 1;
                    *directed.entry((q, p)).or_default() -= 1;
                }
            }
            let boundary: Vec<_> = directed.iter().filter(|(_, n)| **n == 1).collect();
            let crossed = mask.count_ones() as usize;
            assert_eq!(boundary.len(), crossed, "case {case}: {boundary:?}");
            for ((p, q), _) in boundary {
                assert!(share_face(*p as u8, *q as u8), "case {case}: {p}->{q}");
            }
        }
    }

    /// With corners at 1 (inside) and 0 (outside) and the surface at 0.5, the trilinear
    /// field falls along every triangle's normal at the triangle's centre.
    #[test]
    fn triangles_face_down_the_trilinear_gradient() {
        for case in 1..255usize {
            let value = |c: u8| ((case >> c) & 1) as f32;
            let gradient = |p: glam::Vec3| {
                let mut g = glam::Vec3::ZERO;
                for c in 0..8u8 {
                    let o = corner(c).as_vec3();
                    let w = |k: usize| if o[k] > 0.5 { p[k] } else { 1.0 - p[k] };
                    let s = |k: usize| if o[k] > 0.5 { 1.0 } else { -1.0 };
                    let d =
                        glam::Vec3::new(s(0) * w(1) * w(2), w(0) * s(1) * w(2), w(0) * w(1) * s(2));
                    g += value(c) * d;
                }
                g
            };
            for t in triangles(case) {
                let mid = |e: usize| {
                    let [a, b] = EDGE_CORNERS[e];
                    (corner(a) + corner(b)).as_vec3() / 2.0
                };
                let [a, b, c] = t.map(mid);
                let n = (b - a).cross(c - a);
                let g = gradient((a + b + c) / 3.0);
                assert!(
                    n.dot(g) < 0.0,
                    "case {case}, triangle {t:?}: normal {n}, gradient {g}"
                );
            }
        }
    }

    #[test]
    fn known_cases_match_the_classic_table() {
        // Bourke's table: case 1 is one triangle on edges {0, 3, 8}, case 3 a quad.
        assert_eq!(triangles(1).len(), 1);
        let mut t = triangles(1)[0];
        t.sort();
        assert_eq!(t, [0, 3, 8]);
        assert_eq!(triangles(3).len(), 2);
        assert_eq!(triangles(0).len(), 0);
        assert_eq!(triangles(255).len(), 0);
        let most = (0..256).map(|c| triangles(c).len()).max();
        assert_eq!(
            most,
            Some(5),
            "the classic table needs at most five triangles"
        );
    }

    #[test]
    fn complementary_cases_have_reversed_triangles_where_unambiguous() {
        // Without an ambiguous face, flipping inside and outside only reverses winding.
        for case in 0..256usize {
            let ambiguous = FACES.iter().any(|f| {
                let s = f.map(|c| (case >> c) & 1);
                s[0] == s[2] && s[1] == s[3] && s[0] != s[1]
            });
            if ambiguous {
                continue;
            }
            let area = |c: usize| triangles(c).len();
            assert_eq!(area(case), area(255 - case), "case {case}");
        }
    }
}
