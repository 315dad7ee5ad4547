//! Shared geometry: the vector type and the one tangent-frame convention.
//!
//! World frame: x east, y north, z up; the ground is z = 0. All core geometry
//! is f64 ([`DVec3`] from glam); ray casting may work in f32 internally.

pub use glam::{DMat3, DMat4, DVec3};

/// The orthonormal tangent frame `(t, b)` of unit normal `n`, with `t x b = n`.
///
/// This is the frame in which every polar plane measures its sector angles:
/// angle 0 lies along `t`, angles grow towards `b`. Everything that indexes
/// sectors (the polar plane, the orientation table, occlusion masks) uses this
/// one function, so a sector index means the same direction everywhere.
///
/// Duff et al., "Building an orthonormal basis, revisited", JCGT 6(1), 2017,
/// with the branch chosen by the sign of `n.z`: continuous within the upper
/// (`n.z >= 0`) and within the lower (`n.z < 0`) hemisphere of normals, but not
/// across the horizontal normals: where `n.z` changes sign, `b` and the
/// vertical part of `t` flip (docs/orientation-table.md measures what that
/// does to the paper's interpolation of planes). For `n = +z` it gives
/// `t = +x`, `b = +y`.
pub fn tangent_frame(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0_f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = DVec3::new(b, sign + n.y * n.y * a, -n.y);
    (t, bt)
}

/// Expresses world vector `v` in the frame `(t, b, n)`.
#[inline]
pub fn to_local(v: DVec3, t: DVec3, b: DVec3, n: DVec3) -> DVec3 {
    DVec3::new(v.dot(t), v.dot(b), v.dot(n))
}

/// Expresses local vector `v = (x, y, z)` of frame `(t, b, n)` in the world.
#[inline]
pub fn to_world(v: DVec3, t: DVec3, b: DVec3, n: DVec3) -> DVec3 {
    t * v.x + b * v.y + n * v.z
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal_and_right_handed() {
        let normals = [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(0.3, -0.4, 0.866).normalize(),
            DVec3::new(-0.2, 0.1, -0.97).normalize(),
        ];
        for n in normals {
            let (t, b) = tangent_frame(n);
            assert!((t.length() - 1.0).abs() < 1e-12);
            assert!((b.length() - 1.0).abs() < 1e-12);
            assert!(t.dot(b).abs() < 1e-12 && t.dot(n).abs() < 1e-12);
            assert!((t.cross(b) - n).length() < 1e-12);
            let v = DVec3::new(0.1, 0.7, -0.2);
            assert!((to_world(to_local(v, t, b, n), t, b, n) - v).length() < 1e-12);
        }
        let (t, b) = tangent_frame(DVec3::Z);
        assert!((t - DVec3::X).length() < 1e-12 && (b - DVec3::Y).length() < 1e-12);
    }
}
