//! Rigid poses (nalgebra `Isometry3`) and the vertical-gripper conventions: a *vertical* tcp pose
//! points its z axis straight down and is described by (x, y, z, yaw), where yaw is the angle of
//! the tcp's x axis about the world's vertical.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A rigid pose in the robot base frame (or relative to another frame).
pub type Pose = Isometry3<f64>;

/// The vertical (pointing-down) pose at (x, y, z) with the given yaw.
pub fn vertical(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
    Isometry3::from_parts(Translation3::new(x, y, z), vertical_rotation(yaw))
}

/// The pointing-down orientation with the given yaw: Rz(yaw) · Rx(π).
pub fn vertical_rotation(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
}

/// Yaw of a (near-)vertical pose: the heading of its x axis in the world's horizontal plane.
pub fn yaw_of(q: &UnitQuaternion<f64>) -> f64 {
    let x = q * Vector3::x();
    x.y.atan2(x.x)
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let mut a = a % std::f64::consts::TAU;
    if a > std::f64::consts::PI {
        a -= std::f64::consts::TAU;
    } else if a <= -std::f64::consts::PI {
        a += std::f64::consts::TAU;
    }
    a
}

/// A pose as (x, y, z, yaw): the form result files record poses in.
pub fn xyz_yaw(p: &Pose) -> [f64; 4] {
    let t = p.translation.vector;
    [t.x, t.y, t.z, yaw_of(&p.rotation)]
}

/// Error of a reached (x, y, z, yaw) against a true one: (3-D distance mm, horizontal
/// distance mm, yaw difference degrees).
pub fn reach_error(reached: &[f64; 4], truth: &[f64; 4]) -> (f64, f64, f64) {
    let d = [reached[0] - truth[0], reached[1] - truth[1], reached[2] - truth[2]];
    let h = d[0] * d[0] + d[1] * d[1];
    ((h + d[2] * d[2]).sqrt() * 1e3, h.sqrt() * 1e3, wrap_angle(reached[3] - truth[3]).abs().to_degrees())
}

/// Angle of the rotation between two orientations, radians, in [0, π].
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

/// Builds a pose from MuJoCo's position and row-major 3×3 rotation matrix.
pub fn from_mujoco(pos: &[f64; 3], mat: &[f64; 9]) -> Pose {
    let m = Matrix3::new(mat[0], mat[1], mat[2], mat[3], mat[4], mat[5], mat[6], mat[7], mat[8]);
    let r = Rotation3::from_matrix_unchecked(m);
    Isometry3::from_parts(Translation3::new(pos[0], pos[1], pos[2]), UnitQuaternion::from_rotation_matrix(&r))
}

/// MuJoCo's quaternion order (w, x, y, z) for a rotation.
pub fn to_mujoco_quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// The vertical pose with the same position and yaw as `p`: the idealised frame in which the
/// harness expresses T_EB (the arm is kept vertical; this removes its servo tilt, ~0.01°).
pub fn vertical_part(p: &Pose) -> Pose {
    let t = p.translation.vector;
    vertical(t.x, t.y, t.z, yaw_of(&p.rotation))
}

/// Planar description (x, y, yaw) of a vertical pose `b` seen from a vertical pose `e`
/// (both pointing down): the coordinates of T_EB that the networks regress.
pub fn planar_in(e: &Pose, b: &Pose) -> (f64, f64, f64) {
    let rel = e.inverse() * b;
    let x = rel.rotation * Vector3::x();
    (rel.translation.x, rel.translation.y, x.y.atan2(x.x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn vertical_points_down_and_keeps_yaw() {
        let p = vertical(0.1, 0.2, 0.3, 0.7);
        let z = p.rotation * Vector3::z();
        assert!((z + Vector3::z()).norm() < 1e-12);
        assert!((yaw_of(&p.rotation) - 0.7).abs() < 1e-12);
    }

    #[test]
    fn planar_relative_pose() {
        let e = vertical(0.5, 0.0, 0.4, 0.3);
        let b = vertical(0.6, 0.1, 0.1, 0.5);
        let (x, y, yaw) = planar_in(&e, &b);
        // Rebuild b from e and the planar numbers plus the height difference.
        let rel = Isometry3::from_parts(
            Translation3::new(x, y, e.translation.z - b.translation.z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        );
        let back = e * rel;
        assert!((back.translation.vector - b.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&b.rotation) < 1e-12);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
    }
}
