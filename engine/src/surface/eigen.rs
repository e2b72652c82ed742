//! Eigen-decomposition of symmetric 3 × 3 matrices (the anisotropic kernels' covariances):
//! [`symmetric`], in closed form, and [`jacobi`], rotations to full precision, the reference
//! it is tested against.
//!
//! Matrices are given as their six entries xx, yy, zz, xy, xz, yz; eigenvalues come
//! descending, with unit eigenvectors that form an orthonormal basis.

use glam::{DVec3, Vec3};

/// Eigenvalues (descending) and unit eigenvectors of the symmetric 3×3 matrix `c` (xx, yy,
/// zz, xy, xz, yz), in closed form: the eigenvalues from the trigonometric solution of the
/// characteristic cubic, the eigenvector of the eigenvalue farthest from the other two as
/// the widest cross product of two rows of `A − λI`, the middle one from the 2 × 2 problem
/// in the plane normal to it, the last as their cross product. Repeated eigenvalues get
/// some orthonormal basis of their eigenspace (which leaves any function of the matrix,
/// such as a kernel's shape, unchanged). Matrices are scaled by their largest entry first,
/// so the result does not depend on units. A fixed sequence of operations: deterministic.
pub fn symmetric(c: [f64; 6]) -> ([f64; 3], [Vec3; 3]) {
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return jacobi(c);
    }
    let [xx, yy, zz, xy, xz, yz] = c.map(|v| v / scale);
    let q = (xx + yy + zz) / 3.0;
    let (dx, dy, dz) = (xx - q, yy - q, zz - q);
    let p2 = dx * dx + dy * dy + dz * dz + 2.0 * (xy * xy + xz * xz + yz * yz);
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    // A multiple of the identity to rounding: every basis is an eigenbasis.
    if p2 <= 1e-24 {
        return ([q * scale; 3], axes);
    }
    let p = (p2 / 6.0).sqrt();
    // det(A − qI) / (2 p³) = cos(3φ) for the eigenvalues q + 2p cos(φ + 2πk/3).
    let det = dx * (dy * dz - yz * yz) - xy * (xy * dz - yz * xz) + xz * (xy * yz - dy * xz);
    let phi = (det / (2.0 * p * p * p)).clamp(-1.0, 1.0).acos() / 3.0;
    let l1 = q + 2.0 * p * phi.cos();
    let l3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let l2 = 3.0 * q - l1 - l3;
    let a = [
        DVec3::new(xx, xy, xz),
        DVec3::new(xy, yy, yz),
        DVec3::new(xz, yz, zz),
    ];
    let mul = |v: DVec3| DVec3::new(a[0].dot(v), a[1].dot(v), a[2].dot(v));
    // The eigenvalue farthest from the others has a well-conditioned null vector.
    let (far, far_value) = if l1 - l2 >= l2 - l3 { (0, l1) } else { (2, l3) };
    let Some(v_far) = null_vector(a, far_value) else {
        return jacobi(c);
    };
    // An orthonormal basis (u, w) of the plane normal to it, and the 2 × 2 problem there.
    let u = if v_far.x.abs() > v_far.y.abs() {
        DVec3::new(-v_far.z, 0.0, v_far.x)
    } else {
        DVec3::new(0.0, v_far.z, -v_far.y)
    }
    .normalize();
    let w = v_far.cross(u);
    let (au, aw) = (mul(u), mul(w));
    let (m00, m01, m11) = (u.dot(au) - l2, u.dot(aw), w.dot(aw) - l2);
    // The null vector of [[m00, m01], [m01, m11]] from its larger row; none when both vanish
    // (the plane is one eigenspace).
    let (s, t) = if m00.abs() + m01.abs() >= m01.abs() + m11.abs() {
        (-m01, m00)
    } else {
        (m11, -m01)
    };
    let n = s.hypot(t);
    let v_mid = if n > 0.0 { (u * s + w * t) / n } else { u };
    let v_near = v_far.cross(v_mid);
    let (v1, v3) = if far == 0 {
        (v_far, v_near)
    } else {
        (v_near, v_far)
    };
    (
        [l1 * scale, l2 * scale, l3 * scale],
        [v1, v_mid, v3].map(|v| v.as_vec3()),
    )
}

/// A unit vector in the null space of `A − λI` (rows `a`), from the widest cross product of
/// two of its rows; `None` when all vanish.
fn null_vector(a: [DVec3; 3], lambda: f64) -> Option<DVec3> {
    let m = [
        a[0] - DVec3::X * lambda,
        a[1] - DVec3::Y * lambda,
        a[2] - DVec3::Z * lambda,
    ];
    let best = [m[0].cross(m[1]), m[0].cross(m[2]), m[1].cross(m[2])]
        .into_iter()
        .max_by(|x, y| x.length_squared().total_cmp(&y.length_squared()))?;
    let n2 = best.length_squared();
    (n2 > 0.0).then(|| best / n2.sqrt())
}

/// Eigenvalues (descending) and unit eigenvectors of the symmetric 3×3 matrix given as xx,
/// yy, zz, xy, xz, yz, by cyclic Jacobi rotations in f64 to full precision: robust for
/// repeated and zero eigenvalues, and a fixed sequence of operations, so deterministic. The
/// reference [`symmetric`] is tested against.
pub fn jacobi(c: [f64; 6]) -> ([f64; 3], [Vec3; 3]) {
    let mut a = [[c[0], c[3], c[4]], [c[3], c[1], c[5]], [c[4], c[5], c[2]]];
    let mut v = [[1.0f64, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let scale = a.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    for _sweep in 0..16 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= 1e-15 * scale || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            // The rotation that zeroes a[p][q] (Golub & Van Loan's symmetric Schur step).
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let cs = 1.0 / (t * t + 1.0).sqrt();
            let sn = t * cs;
            // A ← Jᵀ A J: columns p and q, then rows p and q.
            for row in &mut a {
                let (akp, akq) = (row[p], row[q]);
                row[p] = cs * akp - sn * akq;
                row[q] = sn * akp + cs * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = cs * rp[k] - sn * rq[k];
                a[q][k] = sn * rp[k] + cs * rq[k];
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = cs * vp - sn * vq;
                row[q] = sn * vp + cs * vq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let values = order.map(|i| a[i][i]);
    let vectors = order.map(|i| Vec3::new(v[0][i] as f32, v[1][i] as f32, v[2][i] as f32));
    (values, vectors)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mul(c: [f64; 6], x: Vec3) -> [f64; 3] {
        let x = x.as_dvec3();
        [
            c[0] * x.x + c[3] * x.y + c[4] * x.z,
            c[3] * x.x + c[1] * x.y + c[5] * x.z,
            c[4] * x.x + c[5] * x.y + c[2] * x.z,
        ]
    }

    /// `Σ f(λ_k) v_k v_kᵀ` with the kernels' clamp `f(λ) = max(λ, λ₁ / 4)`: what a kernel's
    /// shape depends on, unchanged by the choice of basis in a repeated eigenspace.
    fn clamped(values: [f64; 3], vectors: [Vec3; 3]) -> [f64; 6] {
        let mut m = [0.0; 6];
        for (l, v) in values.iter().zip(vectors) {
            let f = l.max(values[0] / 4.0);
            let v = v.as_dvec3();
            let outer = [
                v.x * v.x,
                v.y * v.y,
                v.z * v.z,
                v.x * v.y,
                v.x * v.z,
                v.y * v.z,
            ];
            for (m, o) in m.iter_mut().zip(outer) {
                *m += f * o;
            }
        }
        m
    }

    /// A v = λ v for each pair from either solver, on matrices with distinct, repeated and
    /// zero eigenvalues.
    #[test]
    fn both_find_eigenpairs() {
        let cases = [
            [4.0, 3.0, 2.0, 0.5, -0.25, 0.125],
            [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
            [2.0, 2.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
            [1e-6, 3e-6, 2e-6, 1e-6, 0.0, -5e-7],
        ];
        for c in cases {
            for (values, vectors) in [jacobi(c), symmetric(c)] {
                assert!(
                    values[0] >= values[1] && values[1] >= values[2],
                    "{values:?}"
                );
                let size = values[0].abs().max(1e-30);
                for (l, v) in values.iter().zip(vectors) {
                    assert!(
                        (v.length() - 1.0).abs() < 1e-5,
                        "{c:?}: |v| = {}",
                        v.length()
                    );
                    let av = mul(c, v);
                    let lv = v.as_dvec3() * *l;
                    for k in 0..3 {
                        assert!(
                            (av[k] - lv[k]).abs() < 1e-5 * size,
                            "{c:?}: {av:?} vs {lv:?}"
                        );
                    }
                }
            }
        }
    }

    /// The closed form against the rotations on covariances of every shape a kernel meets
    /// (round, flat, needle-like, tilted, rank-deficient, nearly repeated, tiny and huge
    /// entries): the same eigenvalues, an orthonormal basis, and the same clamped matrix.
    #[test]
    fn closed_form_agrees_with_jacobi() {
        let mut cases: Vec<[f64; 6]> = vec![
            [1.0, 1.0, 0.25, 0.0, 0.0, 0.0],
            [1.0, 1.0 + 1e-9, 1.0 - 1e-9, 1e-10, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [2.0, 2.0, 2.0, 0.0, 0.0, 0.0],
        ];
        let mut seed = 0x2545f4914f6cdd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for k in 0..4000 {
            // A random rotation (a unit quaternion) of random axes, some repeated or zero.
            let qv = glam::DVec4::new(next() - 0.5, next() - 0.5, next() - 0.5, next() - 0.5);
            let qv = qv.normalize();
            let r = glam::DMat3::from_quat(glam::DQuat::from_vec4(qv));
            let mut s = [next(), next(), next()];
            match k % 5 {
                1 => s[1] = s[0],
                2 => s[2] = 0.0,
                3 => s[1] = s[0] * (1.0 + 1e-7 * next()),
                _ => {}
            }
            let size = 10f64.powi(k % 9 - 6);
            let m =
                r * glam::DMat3::from_diagonal(glam::DVec3::from_array(s) * size) * r.transpose();
            cases.push([
                m.x_axis.x, m.y_axis.y, m.z_axis.z, m.y_axis.x, m.z_axis.x, m.z_axis.y,
            ]);
        }
        for c in cases {
            let (jv, jx) = jacobi(c);
            let (sv, sx) = symmetric(c);
            let size = c.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
            for k in 0..3 {
                assert!(
                    (jv[k] - sv[k]).abs() <= 1e-7 * size,
                    "{c:?}: {jv:?} vs {sv:?}"
                );
                for l in 0..3 {
                    let want = if k == l { 1.0 } else { 0.0 };
                    assert!(
                        (sx[k].dot(sx[l]) - want).abs() < 1e-5,
                        "{c:?}: basis {sx:?}"
                    );
                }
            }
            let (a, b) = (clamped(jv, jx), clamped(sv, sx));
            for (a, b) in a.iter().zip(b) {
                assert!((a - b).abs() <= 1e-6 * size, "{c:?}: {a} vs {b}");
            }
        }
    }
}
