//! The state variables of Section 4.2.

use crate::geometry::Vec3;

/// `(x_a, y_a, z_a, Ψ_a)`, the target position `(x_t, y_t, z_t)`, and the body velocities
/// `V_f, V_l`. The velocities are what the step responses start from when the command changes,
/// so no other memory of the previous action is needed; the heading and altitude responses start
/// from the current heading and altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavState {
    /// UAV position in the world frame (m).
    pub position: Vec3,
    /// Heading Ψ_a (radians, from +x towards +y).
    pub heading: f64,
    /// Forward velocity V_f (m/s, body frame).
    pub forward_velocity: f64,
    /// Lateral velocity V_l (m/s, body frame, positive to the left).
    pub lateral_velocity: f64,
    /// Target position in the world frame (m).
    pub target: Vec3,
    /// What the dead reckoning gets wrong (all zero under the paper's independent-error model).
    pub odometry: Odometry,
}

/// The dead reckoning's error and the sensor biases that make it drift ([`super::odometry`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Odometry {
    /// The estimated horizontal position minus the true one (m, world frame).
    pub error: [f64; 2],
    /// The optical flow's velocity bias (m/s, body frame: forward, left).
    pub velocity_bias: [f64; 2],
    /// The heading sensor's bias (rad). This and `since_fix` are single precision (a bias of
    /// 0.03 rad to 2e-9, whole and half seconds exactly): at 128 bytes a state is copied by
    /// a few vector moves, at 136 by a call to `memcpy`, and rollouts copy states at every step.
    pub heading_bias: f32,
    /// Seconds the dead reckoning has run since take-off or the last AR-tag fix.
    pub since_fix: f32,
    /// Where the vehicle was at take-off or the last fix (m, world frame, horizontal): the
    /// heading bias's error is the displacement from there turned by the bias.
    pub fixed_at: [f64; 2],
}

impl UavState {
    /// At rest at `position`, where its dead reckoning starts without error.
    pub fn at_rest(position: Vec3, heading: f64, target: Vec3) -> Self {
        let odometry = Odometry { fixed_at: [position[0], position[1]], ..Odometry::default() };
        Self { position, heading, forward_velocity: 0.0, lateral_velocity: 0.0, target, odometry }
    }
}

// Copied by moves, not by `memcpy` (see `Odometry::heading_bias`).
const _: () = assert!(std::mem::size_of::<UavState>() <= 128);
