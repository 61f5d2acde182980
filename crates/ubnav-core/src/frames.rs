//! Coordinate frames, in one place. Every conversion between the core's frames and MAVLink's goes
//! through this module.
//!
//! - **World** (the paper's): x and y on the floor, z up, right-handed; the heading is measured
//!   from +x towards +y. World x points East and world y North, so the world frame is an
//!   East-North-Up frame whose origin is the scenario's, not the autopilot's.
//! - **Local NED** (MAVLink `MAV_FRAME_LOCAL_NED`): North, East, Down from the autopilot's local
//!   origin, which sits at `origin` in world coordinates. Yaw is measured from North towards East.
//! - **Body** (ours): forward, lateral (positive to the left, as in `models/uav/dynamics.rs` and
//!   `vehicle/sim.rs`), up. **Body FRD** (MAVLink `MAV_FRAME_BODY_FRD`): forward, right, down.
//! - **Rates** (ours, `vehicle::ControlOutput`): a positive pitch rate tilts the vehicle so it
//!   accelerates forward (nose down), a positive roll rate so it accelerates to the left, a
//!   positive yaw rate turns the heading towards +y (counter-clockwise seen from above). FRD body
//!   rates are right-handed about forward, right and down, so all three change sign.

use std::f64::consts::FRAC_PI_2;

use crate::geometry::Vec3;
use crate::geometry::wrap_angle;

/// A world position as local NED relative to the autopilot's origin (at `origin` in the world).
pub fn world_to_ned(p: Vec3, origin: Vec3) -> Vec3 {
    [p[1] - origin[1], p[0] - origin[0], origin[2] - p[2]]
}

/// A local NED position as a world position.
pub fn ned_to_world(ned: Vec3, origin: Vec3) -> Vec3 {
    [origin[0] + ned[1], origin[1] + ned[0], origin[2] - ned[2]]
}

/// A world velocity (or any vector) in NED; vectors ignore the origin.
pub fn world_vector_to_ned(v: Vec3) -> Vec3 {
    [v[1], v[0], -v[2]]
}

/// A NED velocity (or any vector) in world axes.
pub fn ned_vector_to_world(v: Vec3) -> Vec3 {
    [v[1], v[0], -v[2]]
}

/// The heading (from +x towards +y) as a NED yaw (from North towards East), in (−π, π].
pub fn heading_to_yaw(heading: f64) -> f64 {
    wrap_angle(FRAC_PI_2 - heading)
}

/// A NED yaw as a heading, in (−π, π].
pub fn yaw_to_heading(yaw: f64) -> f64 {
    wrap_angle(FRAC_PI_2 - yaw)
}

/// Body (forward, lateral-left, up) → FRD (forward, right, down).
pub fn body_to_frd(v: Vec3) -> Vec3 {
    [v[0], -v[1], -v[2]]
}

/// FRD (forward, right, down) → body (forward, lateral-left, up).
pub fn frd_to_body(v: Vec3) -> Vec3 {
    [v[0], -v[1], -v[2]]
}

/// A world vector in the body frame of a vehicle with `heading`: (forward, lateral-left, up).
pub fn world_to_body(v: Vec3, heading: f64) -> Vec3 {
    let (sin, cos) = heading.sin_cos();
    [cos * v[0] + sin * v[1], -sin * v[0] + cos * v[1], v[2]]
}

/// A body vector (forward, lateral-left, up) of a vehicle with `heading` in world axes.
pub fn body_to_world(v: Vec3, heading: f64) -> Vec3 {
    let (sin, cos) = heading.sin_cos();
    [cos * v[0] - sin * v[1], sin * v[0] + cos * v[1], v[2]]
}

/// Our (roll, pitch, yaw) rate commands as FRD body rates (about forward, right, down).
pub fn rates_to_frd(roll_rate: f64, pitch_rate: f64, yaw_rate: f64) -> Vec3 {
    [-roll_rate, -pitch_rate, -yaw_rate]
}

/// FRD body rates (about forward, right, down) as our (roll, pitch, yaw) rate commands.
pub fn frd_to_rates(frd: Vec3) -> Vec3 {
    [-frd[0], -frd[1], -frd[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn close(a: Vec3, b: Vec3) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12)
    }

    #[test]
    fn world_positions_become_ned_from_the_origin() {
        // Origin at (3, 0.55, 0): the world point (4, 2.55, 0.7) is 2 m North, 1 m East, 0.7 m up.
        let origin = [3.0, 0.55, 0.0];
        assert!(close(world_to_ned([4.0, 2.55, 0.7], origin), [2.0, 1.0, -0.7]));
        assert!(close(ned_to_world([2.0, 1.0, -0.7], origin), [4.0, 2.55, 0.7]));
        let p = [-1.25, 7.5, 2.2];
        assert!(close(ned_to_world(world_to_ned(p, origin), origin), p));
        assert!(close(world_vector_to_ned([0.6, 0.0, 0.3]), [0.0, 0.6, -0.3]));
        assert!(close(ned_vector_to_world(world_vector_to_ned(p)), p));
    }

    #[test]
    fn heading_and_yaw() {
        // Heading 90° (facing +y, North) is yaw 0; heading 0 (facing +x, East) is yaw 90°.
        assert!(heading_to_yaw(FRAC_PI_2).abs() < 1e-12);
        assert!((heading_to_yaw(0.0) - FRAC_PI_2).abs() < 1e-12);
        // Heading 180° (West) is yaw −90°; heading −90° (South) is yaw 180°.
        assert!((heading_to_yaw(PI) + FRAC_PI_2).abs() < 1e-12);
        assert!((heading_to_yaw(-FRAC_PI_2).abs() - PI).abs() < 1e-12);
        for h in [-3.0, -1.0, 0.0, 0.4, 2.0, 3.1] {
            assert!((yaw_to_heading(heading_to_yaw(h)) - h).abs() < 1e-12);
        }
    }

    #[test]
    fn body_and_frd() {
        // 0.6 m/s to the left and 0.3 m/s up are 0.6 m/s to the left (−right) and −0.3 m/s down.
        assert!(close(body_to_frd([0.2, 0.6, 0.3]), [0.2, -0.6, -0.3]));
        assert!(close(frd_to_body(body_to_frd([0.2, 0.6, 0.3])), [0.2, 0.6, 0.3]));
    }

    #[test]
    fn body_and_world() {
        // Heading 90°: forward is +y and left is −x.
        assert!(close(body_to_world([0.6, 0.0, 0.0], FRAC_PI_2), [0.0, 0.6, 0.0]));
        assert!(close(body_to_world([0.0, 0.6, 0.0], FRAC_PI_2), [-0.6, 0.0, 0.0]));
        // Heading 0: the body is the world.
        assert!(close(world_to_body([1.0, 2.0, 3.0], 0.0), [1.0, 2.0, 3.0]));
        let v = [0.3, -0.7, 0.1];
        assert!(close(world_to_body(body_to_world(v, 2.5), 2.5), v));
        // The same as the simulator's kinematics: heading 90°, forward 0.6 → world (0, 0.6).
        let ned = world_vector_to_ned(body_to_world([0.6, 0.0, 0.0], FRAC_PI_2));
        assert!(close(ned, [0.6, 0.0, 0.0]), "facing North, forward is North");
    }

    #[test]
    fn rates_change_sign() {
        assert!(close(rates_to_frd(0.1, 0.2, 0.3), [-0.1, -0.2, -0.3]));
        assert!(close(frd_to_rates(rates_to_frd(0.1, 0.2, 0.3)), [0.1, 0.2, 0.3]));
    }
}
