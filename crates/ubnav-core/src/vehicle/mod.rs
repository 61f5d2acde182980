//! The vehicle driver (paper Section 3, Figure 1): it takes the motion control module's output
//! and returns the on-board sensor readings. [`sim::SimVehicle`] is the built-in multirotor
//! simulator; drivers for real vehicles implement the same trait, so the planner, controller,
//! observation module and runtime do not change between simulation and flight.

pub mod camera;
pub mod sim;

use thiserror::Error;

use crate::geometry::Vec3;

/// The references of the motion control module's four loops, `a = (V_f*, V_l*, Ψ_a*, z_a*)`
/// (radians for the heading).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    pub forward_velocity: f64,
    pub lateral_velocity: f64,
    pub heading: f64,
    pub altitude: f64,
}

/// The motion control module's output, the control vector `u` (rad/s for the rates, m/s for
/// the climb rate).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    pub pitch_rate: f64,
    pub roll_rate: f64,
    pub yaw_rate: f64,
    pub climb_rate: f64,
}

/// What the runtime hands the driver every control period: the action's references and the
/// motion control module's output for them. A driver that flies rates (the simulator) uses the
/// output; one whose autopilot closes its own velocity loops uses the references.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    pub reference: Reference,
    pub output: ControlOutput,
}

/// An AR-tag pose fix from the front camera: the tag read, the UAV position it implies and,
/// from a detector that measures them, the heading and the accuracy of both.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagFix {
    pub tag: u32,
    pub position: Vec3,
    /// `None`: a fix as accurate as the scenario's `observation.tag_sd` and with no heading of
    /// its own (the simulator's synthetic fixes, a vehicle's LANDING_TARGET messages).
    pub pose: Option<FixPose>,
}

/// What a camera's fix measures beyond the position: the UAV's true heading (rad) and the
/// standard deviations of the heading (rad) and of the position along each horizontal axis (m),
/// which grow with the tag's distance and viewing angle (`ubnav.perception`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixPose {
    pub heading: f64,
    pub position_sd: f64,
    pub heading_sd: f64,
}

impl FixPose {
    /// What is wrong with the fix's numbers (a finite heading, a finite position sd ≥ 0, a
    /// finite heading sd > 0), if anything.
    pub fn problem(&self) -> Option<String> {
        let ok = self.heading.is_finite() && self.position_sd.is_finite() && self.position_sd >= 0.0 && self.heading_sd.is_finite() && self.heading_sd > 0.0;
        (!ok).then(|| format!("a fix needs a finite heading, a position sd ≥ 0 and a heading sd > 0, got heading {} rad, position sd {} m, heading sd {} rad", self.heading, self.position_sd, self.heading_sd))
    }

    /// The likelihood of this fix's heading for a vehicle whose true heading is `heading`,
    /// relative to its peak: `exp(−½ (Δ / heading_sd)²)`, `Δ` the wrapped difference.
    pub fn heading_likelihood(&self, heading: f64) -> f64 {
        let d = crate::geometry::wrap_angle(self.heading - heading);
        (-0.5 * (d / self.heading_sd).powi(2)).exp()
    }
}

/// A horizontal position (world x, y; m) from the vehicle's navigation, with its standard
/// deviation per axis (m) as the source states it (`sensors.position_sd`; the planner's
/// model of the fix's error is the scenario's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionFix {
    pub position: [f64; 2],
    pub sd: f64,
}

/// What the on-board sensors report in one driver period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorReadings {
    /// Optical-flow body velocities (m/s).
    pub forward_velocity: f64,
    pub lateral_velocity: f64,
    /// IMU/magnetometer heading (rad).
    pub heading: f64,
    /// Fused ultrasonic/barometric altitude (m).
    pub altitude: f64,
    pub tag_fix: Option<TagFix>,
    /// The vehicle's own horizontal position, where it has a navigation source beside the
    /// odometry (GNSS, visual-inertial odometry, motion capture).
    pub position_fix: Option<PositionFix>,
    /// The target's [column, row] in the downward image, when the camera sees it.
    pub target_in_image: Option<[u16; 2]>,
}

/// The true pose, known to a simulator (and to a motion-capture system in a lab).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TruePose {
    pub position: Vec3,
    pub heading: f64,
    pub forward_velocity: f64,
    pub lateral_velocity: f64,
}

/// What happened to the vehicle, as far as the driver can tell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleEvent {
    Collision,
    OutOfRegion,
    /// A pilot took over: the autopilot left the external-control mode or was disarmed. The
    /// runtime stops commanding the vehicle.
    Preempted,
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum DriverError {
    #[error("vehicle link lost: {0}")]
    LinkLost(String),
    #[error("vehicle driver failed: {0}")]
    Failed(String),
}

pub trait VehicleDriver {
    /// Sends the command; it holds until the next one.
    fn send(&mut self, command: &Command) -> Result<(), DriverError>;

    /// Lets `dt` seconds pass (a simulator integrates, a real link waits for fresh data) and
    /// returns the latest sensor readings.
    fn tick(&mut self, dt: f64) -> Result<SensorReadings, DriverError>;

    /// The true pose, when the driver knows it (simulators, motion capture).
    fn truth(&self) -> Option<TruePose>;

    /// A collision or region exit the driver detected on the true pose.
    fn event(&self) -> Option<VehicleEvent>;

    /// Seconds since the vehicle last showed it is alive (its heartbeat), infinite once the
    /// link is known to be closed; `None` for drivers without a link, such as the simulator.
    fn link_silence(&self) -> Option<f64> {
        None
    }

    /// Whether the vehicle's velocity readings stopped coming while its link lives (the
    /// MAVLink driver's `mavlink.telemetry_timeout`): odometry then takes it as still.
    fn telemetry_stale(&self) -> bool {
        false
    }

    /// How many sensor values from the vehicle were out of their range and dropped.
    fn dropped_readings(&self) -> usize {
        0
    }

    /// How far the vehicle moved on the floor (world x, y; m) from where it was placed before
    /// the mission's clock starts, by its own estimate: an autopilot's take-off can drift
    /// half a metre, and the dead reckoning starts from the place plus this. A simulator's
    /// mission starts where it places the vehicle.
    fn moved_before_start(&self) -> [f64; 2] {
        [0.0; 2]
    }

    /// How the driver tied the world frame to the vehicle's own when it chose the tie itself
    /// rather than the scenario (the MAVLink driver without `mavlink.origin`): the record
    /// keeps it as an `origin_anchored` event, since every position in it depends on it.
    fn frame_anchoring(&self) -> Option<String> {
        None
    }

    /// Lands the vehicle where it is: the end of every mission not preempted by a pilot. A
    /// simulated flight simply ends.
    fn land(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    /// Makes a scheduled change of the environment happen. A simulator changes its world; the
    /// real world changes by itself, so real drivers keep this default.
    fn change_environment(&mut self, _change: &crate::scenario::Change) -> Result<(), DriverError> {
        Ok(())
    }
}
