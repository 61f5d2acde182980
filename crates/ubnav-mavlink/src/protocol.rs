//! The protocol, without a connection: which autopilot a heartbeat comes from and how its modes
//! are encoded, the setpoint messages of the two command paths, and the telemetry turned into
//! the observation module's sensor readings. Every frame conversion is `ubnav_core::frames`'.

use std::time::{Duration, Instant};

use mavlink::dialects::common::*;
use ubnav_core::frames;
use ubnav_core::geometry::Vec3;
use ubnav_core::models::uav::UavModel;
use ubnav_core::scenario::{CommandPath, Mavlink};
use ubnav_core::vehicle::{Command, PositionFix, SensorReadings, TagFix};

use crate::MavlinkError;

/// The `LANDING_TARGET.target_num` of the search target; AR tags use their ids, below it.
pub const SEARCH_TARGET_NUM: u8 = 255;

/// PX4's main mode OFFBOARD, in bits 16–23 of the heartbeat's custom mode.
const PX4_MAIN_MODE_OFFBOARD: u32 = 6;
/// ArduCopter's GUIDED mode number.
const ARDUCOPTER_GUIDED: u32 = 4;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autopilot {
    Px4,
    ArduPilot,
}

impl Autopilot {
    /// The autopilot a heartbeat comes from; `None` for other senders (ground stations,
    /// cameras, companion computers).
    pub fn of(heartbeat: &HEARTBEAT_DATA) -> Result<Option<Self>, MavlinkError> {
        match heartbeat.autopilot {
            MavAutopilot::MAV_AUTOPILOT_PX4 => Ok(Some(Autopilot::Px4)),
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => Ok(Some(Autopilot::ArduPilot)),
            MavAutopilot::MAV_AUTOPILOT_INVALID => Ok(None),
            other => Err(MavlinkError::Unsupported(format!("{other:?}: only PX4 and ArduPilot are supported"))),
        }
    }

    /// The external-control mode: PX4's OFFBOARD, ArduPilot's GUIDED.
    pub fn control_mode_name(self) -> &'static str {
        match self {
            Autopilot::Px4 => "OFFBOARD",
            Autopilot::ArduPilot => "GUIDED",
        }
    }

    /// `MAV_CMD_DO_SET_MODE`'s parameters 1–3 for the external-control mode.
    pub fn set_mode_params(self) -> [f32; 3] {
        let custom = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32;
        match self {
            Autopilot::Px4 => [custom, PX4_MAIN_MODE_OFFBOARD as f32, 0.0],
            Autopilot::ArduPilot => [custom, ARDUCOPTER_GUIDED as f32, 0.0],
        }
    }

    /// Whether a heartbeat's custom mode is the external-control mode.
    pub fn in_control_mode(self, custom_mode: u32) -> bool {
        match self {
            Autopilot::Px4 => (custom_mode >> 16) & 0xff == PX4_MAIN_MODE_OFFBOARD,
            Autopilot::ArduPilot => custom_mode == ARDUCOPTER_GUIDED,
        }
    }
}

/// How the vehicle moves by the latest telemetry: its heading (rad) and climb rate (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    pub heading: f64,
    pub climb_rate: f64,
}

/// The setpoint message of `command` on the configured path for `autopilot` at `target`
/// (system, component), the vehicle moving as `motion` says.
pub fn setpoint(config: &Mavlink, autopilot: Autopilot, command: &Command, motion: Motion, target: (u8, u8)) -> MavMessage {
    match config.command {
        CommandPath::Velocity => velocity_setpoint(command, motion.heading, config.drag_feedforward, target),
        CommandPath::Rates => rates_setpoint(config, autopilot, command, motion.climb_rate, target),
    }
}

/// The action's body velocities and the altitude loop's climb rate turned by the vehicle's
/// `heading` into `MAV_FRAME_LOCAL_NED`, and the action's heading as an absolute yaw:
/// ArduCopter reads the yaw of a body-frame setpoint as relative to the current heading, and
/// both autopilots read it as absolute in LOCAL_NED. With a `drag` feed-forward (1/s) the
/// velocity times it is the acceleration setpoint; without one accelerations are ignored.
/// Positions and the yaw rate are ignored.
fn velocity_setpoint(command: &Command, heading: f64, drag: f64, (system, component): (u8, u8)) -> MavMessage {
    let r = &command.reference;
    let v = frames::world_vector_to_ned(frames::body_to_world([r.forward_velocity, r.lateral_velocity, command.output.climb_rate], heading));
    let mut ignore = PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Y_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Z_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
    if drag == 0.0 {
        ignore |= PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE;
    }
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        vx: v[0] as f32,
        vy: v[1] as f32,
        vz: v[2] as f32,
        afx: (drag * v[0]) as f32,
        afy: (drag * v[1]) as f32,
        afz: (drag * v[2]) as f32,
        yaw: frames::heading_to_yaw(r.heading) as f32,
        type_mask: ignore,
        target_system: system,
        target_component: component,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        ..SET_POSITION_TARGET_LOCAL_NED_DATA::DEFAULT
    })
}

/// The motion control module's body rates (FRD) and its climb rate as the autopilot's thrust,
/// the vehicle climbing at `climb_rate` (see [`thrust`]). The attitude is ignored.
fn rates_setpoint(config: &Mavlink, autopilot: Autopilot, command: &Command, climb_rate: f64, (system, component): (u8, u8)) -> MavMessage {
    let u = &command.output;
    let rates = frames::rates_to_frd(u.roll_rate, u.pitch_rate, u.yaw_rate);
    MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        q: [1.0, 0.0, 0.0, 0.0],
        body_roll_rate: rates[0] as f32,
        body_pitch_rate: rates[1] as f32,
        body_yaw_rate: rates[2] as f32,
        thrust: thrust(config, autopilot, u.climb_rate, climb_rate) as f32,
        target_system: system,
        target_component: component,
        type_mask: AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE,
        ..SET_ATTITUDE_TARGET_DATA::DEFAULT
    })
}

/// The setpoint that holds the vehicle where it is, facing `yaw` (NED, rad), climbing at
/// `climb_rate` (m/s), sent when the commands stop coming: zero velocities, or a level attitude
/// at the thrust that stops the climb.
pub fn hold_setpoint(config: &Mavlink, autopilot: Autopilot, yaw: f64, climb_rate: f64, (system, component): (u8, u8)) -> MavMessage {
    let heading = frames::yaw_to_heading(yaw);
    match config.command {
        CommandPath::Velocity => velocity_setpoint(&Command { reference: ubnav_core::vehicle::Reference { heading, ..Default::default() }, ..Default::default() }, heading, config.drag_feedforward, (system, component)),
        CommandPath::Rates => {
            let (sin, cos) = (yaw / 2.0).sin_cos();
            let ignore_rates = AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE;
            MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
                q: [cos as f32, 0.0, 0.0, sin as f32],
                thrust: thrust(config, autopilot, 0.0, climb_rate) as f32,
                target_system: system,
                target_component: component,
                type_mask: ignore_rates,
                ..SET_ATTITUDE_TARGET_DATA::DEFAULT
            })
        }
    }
}

/// The rates path's thrust for a climb rate (m/s) of a vehicle climbing at `measured` (m/s),
/// clamped to [0, 1]. PX4's thrust is absolute, an acceleration: `hover_thrust + climb_thrust ·
/// (climb rate − measured)`, a climb-rate loop (thrust proportional to the demand alone made
/// the altitude loop a double integrator, which oscillated 0-1.2 m on PX4 SIH). ArduCopter's is
/// a climb-rate demand, its own loop closing it: 0.5 holds, 1 and 0 are its climb and descent
/// limits `ardupilot_climb_up` / `ardupilot_climb_down`.
pub fn thrust(config: &Mavlink, autopilot: Autopilot, climb_rate: f64, measured: f64) -> f64 {
    let t = match autopilot {
        Autopilot::Px4 => config.hover_thrust + config.climb_thrust * (climb_rate - measured),
        Autopilot::ArduPilot => 0.5 + 0.5 * climb_rate / if climb_rate >= 0.0 { config.ardupilot_climb_up } else { config.ardupilot_climb_down },
    };
    t.clamp(0.0, 1.0)
}

/// The telemetry the driver reads, requested from the autopilot at `rate` (Hz) each:
/// ArduCopter streams nothing on a new link until asked.
pub fn telemetry_requests(rate: f64, (system, component): (u8, u8)) -> Vec<MavMessage> {
    const WANTED: [u32; 5] = [
        32,  // LOCAL_POSITION_NED
        30,  // ATTITUDE
        132, // DISTANCE_SENSOR
        1,   // SYS_STATUS
        245, // EXTENDED_SYS_STATE
    ];
    WANTED
        .iter()
        .map(|&id| {
            MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                param1: id as f32,
                param2: (1e6 / rate) as f32,
                target_system: system,
                target_component: component,
                ..COMMAND_LONG_DATA::DEFAULT
            })
        })
        .collect()
}

/// `SET_GPS_GLOBAL_ORIGIN` for an estimator without GPS: [latitude, longitude (degrees),
/// altitude (m)] as the message's 1e-7 degrees and millimetres. Superseded in the spec by
/// `MAV_CMD_DO_SET_GLOBAL_ORIGIN`, but the message ArduCopter waits for.
#[allow(deprecated)]
pub fn gps_origin(origin: Vec3, system: u8) -> MavMessage {
    MavMessage::SET_GPS_GLOBAL_ORIGIN(SET_GPS_GLOBAL_ORIGIN_DATA {
        latitude: (origin[0] * 1e7).round() as i32,
        longitude: (origin[1] * 1e7).round() as i32,
        altitude: (origin[2] * 1e3).round() as i32,
        target_system: system,
        time_usec: 0,
    })
}

/// The largest speed (m/s) and distance from the origin (m) a reading may show: beyond them it
/// is a broken value (an indoor multirotor does neither).
const MAX_SPEED: f64 = 50.0;
const MAX_DISTANCE: f64 = 10_000.0;

/// How the driver turns the telemetry into sensor readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readout {
    /// The autopilot's local NED origin in the world frame.
    pub origin: Vec3,
    /// Age after which a LOCAL_POSITION_NED is stale (`mavlink.telemetry_timeout`).
    pub stale_after: Duration,
    /// `sensors.position_sd`: the local position read as a position fix of this accuracy
    /// (m per axis); `None` dead-reckons on the velocity alone.
    pub position_sd: Option<f64>,
}

/// What the autopilot last reported, in its frames.
#[derive(Debug, Clone, Default)]
pub struct Telemetry {
    /// LOCAL_POSITION_NED: position and velocity (m, m/s).
    pub position_ned: Option<Vec3>,
    pub velocity_ned: Option<Vec3>,
    /// When the last usable LOCAL_POSITION_NED arrived.
    pub velocity_at: Option<Instant>,
    /// ATTITUDE yaw (rad, from North towards East).
    pub yaw: Option<f64>,
    /// DISTANCE_SENSOR (downward) range (m).
    pub distance: Option<f64>,
    /// LANDING_TARGET detections not yet read: an AR tag (id, position relative to the vehicle
    /// in FRD) and the search target's camera angles.
    pub tag: Option<(u32, Vec3)>,
    pub target_angles: Option<[f64; 2]>,
    /// Readings out of their range (a range sensor's unsigned wrap-around, NaN, impossible
    /// speeds), dropped.
    pub dropped: usize,
}

impl Telemetry {
    /// Takes in one telemetry message (others are ignored); a value out of its range is
    /// dropped and counted.
    pub fn absorb(&mut self, message: &MavMessage) {
        match message {
            MavMessage::LOCAL_POSITION_NED(p) => {
                let (position, velocity) = ([p.x as f64, p.y as f64, p.z as f64], [p.vx as f64, p.vy as f64, p.vz as f64]);
                if self.usable(within(&position, MAX_DISTANCE) && within(&velocity, MAX_SPEED)) {
                    self.position_ned = Some(position);
                    self.velocity_ned = Some(velocity);
                    self.velocity_at = Some(Instant::now());
                }
            }
            MavMessage::ATTITUDE(a) => {
                if self.usable(a.yaw.is_finite() && a.yaw.abs() <= 2.0 * std::f32::consts::PI) {
                    self.yaw = Some(a.yaw as f64);
                }
            }
            MavMessage::DISTANCE_SENSOR(d) if d.orientation == MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270 => {
                // PX4's SIH sends a range just below zero as 65519 cm: outside the sensor's
                // own [min_distance, max_distance].
                if self.usable(d.current_distance >= d.min_distance && d.current_distance <= d.max_distance) {
                    self.distance = Some(d.current_distance as f64 / 100.0);
                }
            }
            MavMessage::LANDING_TARGET(t) => self.absorb_landing_target(t),
            _ => {}
        }
    }

    /// Whether a reading is usable; counts it as dropped when it is not.
    fn usable(&mut self, ok: bool) -> bool {
        self.dropped += usize::from(!ok);
        ok
    }

    fn absorb_landing_target(&mut self, t: &LANDING_TARGET_DATA) {
        if t.target_num == SEARCH_TARGET_NUM {
            let angles = [t.angle_x as f64, t.angle_y as f64];
            if self.usable(within(&angles, std::f64::consts::PI)) {
                self.target_angles = Some(angles);
            }
        } else if t.position_valid.contains(MavBool::MAV_BOOL_TRUE) && t.frame == MavFrame::MAV_FRAME_BODY_FRD {
            let offset = [t.x as f64, t.y as f64, t.z as f64];
            if self.usable(within(&offset, MAX_DISTANCE)) {
                self.tag = Some((t.target_num as u32, offset));
            }
        }
    }

    /// The heading (rad), when the attitude is known.
    pub fn heading(&self) -> Option<f64> {
        self.yaw.map(frames::yaw_to_heading)
    }

    /// The altitude above the floor (m): the downward range sensor, else the local position.
    pub fn altitude(&self, origin: Vec3) -> Option<f64> {
        self.distance.or_else(|| self.position_ned.map(|p| frames::ned_to_world(p, origin)[2]))
    }

    /// Whether the last velocity reading is older than `stale_after` (none read yet is not).
    pub fn velocity_stale(&self, stale_after: Duration) -> bool {
        self.velocity_at.is_some_and(|at| at.elapsed() > stale_after)
    }

    /// The heading (`fallback` when the attitude is unknown) and the climb rate (0 when the
    /// velocity is stale).
    pub fn motion(&self, fallback: f64, stale_after: Duration) -> Motion {
        Motion { heading: self.heading().unwrap_or(fallback), climb_rate: self.fresh_velocity(stale_after).map_or(0.0, |v| -v[2]) }
    }

    /// The velocity (NED), unless it is older than `stale_after`.
    fn fresh_velocity(&self, stale_after: Duration) -> Option<Vec3> {
        self.velocity_ned.filter(|_| !self.velocity_stale(stale_after))
    }

    /// The local position as a position fix in the world frame, when the readout asks for one
    /// and the position is fresh (it comes with the velocity).
    fn position_fix(&self, readout: &Readout) -> Option<PositionFix> {
        let sd = readout.position_sd?;
        let p = self.position_ned.filter(|_| !self.velocity_stale(readout.stale_after))?;
        let world = frames::ned_to_world(p, readout.origin);
        Some(PositionFix { position: [world[0], world[1]], sd })
    }

    /// The sensor readings, taking the detections out (each is read once). A tag the scenario
    /// does not have, or a detection outside the image, is dropped. A velocity older than
    /// `stale_after` reads as zero: odometry must not carry a silent vehicle on at its last
    /// speed, for it holds (an autopilot without setpoints does) or is gone.
    pub fn take_readings(&mut self, model: &UavModel, readout: &Readout) -> SensorReadings {
        let heading = self.heading().unwrap_or(0.0);
        let body = self.fresh_velocity(readout.stale_after).map_or([0.0; 3], |v| frames::world_to_body(frames::ned_vector_to_world(v), heading));
        let tag_fix = self.tag.take().and_then(|(tag, frd)| {
            let center = model.tag_center(tag)?;
            let offset = frames::body_to_world(frames::frd_to_body(frd), heading);
            Some(TagFix { tag, position: std::array::from_fn(|i| center[i] - offset[i]), pose: None })
        });
        SensorReadings {
            forward_velocity: body[0],
            lateral_velocity: body[1],
            heading,
            altitude: self.altitude(readout.origin).unwrap_or(0.0),
            tag_fix,
            position_fix: self.position_fix(readout),
            target_in_image: self.target_angles.take().and_then(|a| model.image_cell_of_angles(a)),
        }
    }
}

/// Every component finite and at most `limit` in size.
fn within(v: &[f64], limit: f64) -> bool {
    v.iter().all(|x| x.is_finite() && x.abs() <= limit)
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use super::*;
    use ubnav_core::scenario::{Scenario, builtin};
    use ubnav_core::vehicle::{ControlOutput, Reference};

    /// A readout whose readings stay fresh through a test, dead-reckoning.
    fn fresh(origin: Vec3) -> Readout {
        Readout { origin, stale_after: Duration::from_secs(60), position_sd: None }
    }

    fn scenario() -> Scenario {
        Scenario::from_toml(builtin("paper-four-obstacles-tags").unwrap(), "four").unwrap()
    }

    fn heartbeat(autopilot: MavAutopilot) -> HEARTBEAT_DATA {
        HEARTBEAT_DATA { autopilot, ..HEARTBEAT_DATA::DEFAULT }
    }

    #[test]
    fn autopilots_and_their_modes() {
        assert_eq!(Autopilot::of(&heartbeat(MavAutopilot::MAV_AUTOPILOT_PX4)).unwrap(), Some(Autopilot::Px4));
        assert_eq!(Autopilot::of(&heartbeat(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA)).unwrap(), Some(Autopilot::ArduPilot));
        assert_eq!(Autopilot::of(&heartbeat(MavAutopilot::MAV_AUTOPILOT_INVALID)).unwrap(), None, "a ground station");
        assert!(matches!(Autopilot::of(&heartbeat(MavAutopilot::MAV_AUTOPILOT_GENERIC)), Err(MavlinkError::Unsupported(_))));
        // PX4 OFFBOARD: main mode 6 in bits 16–23, whatever the sub mode.
        assert!(Autopilot::Px4.in_control_mode(6 << 16));
        assert!(!Autopilot::Px4.in_control_mode(4 << 16 | 3 << 24), "AUTO.LOITER");
        assert_eq!(Autopilot::Px4.set_mode_params(), [1.0, 6.0, 0.0]);
        assert!(Autopilot::ArduPilot.in_control_mode(4) && !Autopilot::ArduPilot.in_control_mode(5));
    }

    fn command() -> Command {
        Command {
            reference: Reference { forward_velocity: 0.6, lateral_velocity: 0.3, heading: FRAC_PI_2, altitude: 0.7 },
            output: ControlOutput { pitch_rate: 0.1, roll_rate: 0.2, yaw_rate: 0.3, climb_rate: 0.4 },
        }
    }

    #[test]
    fn velocity_setpoints_are_local_ned_with_the_heading_as_an_absolute_yaw() {
        let config = scenario().mavlink;
        // Facing North (heading 90°): forward 0.6 is North, 0.3 to the left is West (−0.3 East),
        // climbing 0.4 is −0.4 down.
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) = setpoint(&config, Autopilot::ArduPilot, &command(), Motion { heading: FRAC_PI_2, ..Motion::default() }, (1, 1)) else { panic!() };
        assert_eq!(m.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED);
        assert!((m.vx - 0.6).abs() < 1e-6 && (m.vy + 0.3).abs() < 1e-6 && (m.vz + 0.4).abs() < 1e-6, "{m:?}");
        assert!(m.yaw.abs() < 1e-7, "heading 90° is yaw 0 (North), whatever the vehicle's heading");
        // Facing East (heading 0): forward is East, left is North; the yaw is still the action's.
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) = setpoint(&config, Autopilot::Px4, &command(), Motion::default(), (1, 1)) else { panic!() };
        assert!((m.vx - 0.3).abs() < 1e-6 && (m.vy - 0.6).abs() < 1e-6, "{m:?}");
        assert!(m.yaw.abs() < 1e-7);
        assert!(m.type_mask.contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE));
        assert!(!m.type_mask.contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VX_IGNORE));
        assert!(!m.type_mask.contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE));
        assert!(m.type_mask.contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE), "no feed-forward by default");
    }

    #[test]
    fn a_drag_feed_forward_is_the_velocity_times_it() {
        let config = Mavlink { drag_feedforward: 1.5, ..scenario().mavlink };
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) = setpoint(&config, Autopilot::Px4, &command(), Motion::default(), (1, 1)) else { panic!() };
        assert!((m.afx - 0.45).abs() < 1e-6 && (m.afy - 0.9).abs() < 1e-6 && (m.afz + 0.6).abs() < 1e-6, "{m:?}");
        let accelerations = PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE;
        assert!(!m.type_mask.intersects(accelerations), "all three used (PX4 takes none unless all are)");
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(hold) = hold_setpoint(&config, Autopilot::Px4, 0.0, 0.0, (1, 1)) else { panic!() };
        assert_eq!((hold.afx, hold.afy), (0.0, 0.0));
    }

    #[test]
    fn rate_setpoints_change_sign_and_climb_is_each_autopilots_thrust() {
        let mut config = scenario().mavlink;
        config.command = CommandPath::Rates;
        let MavMessage::SET_ATTITUDE_TARGET(m) = setpoint(&config, Autopilot::Px4, &command(), Motion::default(), (1, 1)) else { panic!() };
        assert_eq!((m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate), (-0.2, -0.1, -0.3));
        // PX4, absolute thrust on the climb rate's error: 0.5 + 1.0 · 0.4 = 0.9 from a hover,
        // 0.5 + 1.0 · (0.4 − 0.6) = 0.3 climbing faster than asked.
        assert!((m.thrust - 0.9).abs() < 1e-6);
        let climbing = Motion { climb_rate: 0.6, ..Motion::default() };
        let MavMessage::SET_ATTITUDE_TARGET(m) = setpoint(&config, Autopilot::Px4, &command(), climbing, (1, 1)) else { panic!() };
        assert!((m.thrust - 0.3).abs() < 1e-6, "{}", m.thrust);
        assert_eq!(thrust(&config, Autopilot::Px4, 10.0, 0.0), 1.0);
        assert_eq!(thrust(&config, Autopilot::Px4, -10.0, 0.0), 0.0);
        // ArduCopter, a climb-rate demand: 0.5 holds, 0.4 m/s of 2.5 up is 0.58, 0.3 m/s of
        // 1.5 down is 0.4.
        // Its own loop closes the demand, whatever the vehicle's climb rate.
        let MavMessage::SET_ATTITUDE_TARGET(m) = setpoint(&config, Autopilot::ArduPilot, &command(), climbing, (1, 1)) else { panic!() };
        assert!((m.thrust - 0.58).abs() < 1e-6, "{}", m.thrust);
        assert_eq!(thrust(&config, Autopilot::ArduPilot, 0.0, 0.0), 0.5);
        assert!((thrust(&config, Autopilot::ArduPilot, -0.3, 0.0) - 0.4).abs() < 1e-12);
        assert_eq!(thrust(&config, Autopilot::ArduPilot, 9.0, 0.0), 1.0);
    }

    #[test]
    fn hold_setpoints_stop_the_vehicle() {
        let mut config = scenario().mavlink;
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) = hold_setpoint(&config, Autopilot::Px4, 0.3, 0.0, (1, 1)) else { panic!() };
        assert_eq!((m.vx, m.vy, m.vz), (0.0, 0.0, 0.0));
        assert!((m.yaw - 0.3).abs() < 1e-6, "the yaw is kept");
        config.command = CommandPath::Rates;
        let MavMessage::SET_ATTITUDE_TARGET(m) = hold_setpoint(&config, Autopilot::Px4, FRAC_PI_2, 0.4, (1, 1)) else { panic!() };
        // Level, yawed 90° about down: q = (cos 45°, 0, 0, sin 45°); rates ignored; climbing at
        // 0.4 m/s, the thrust that stops it, 0.5 − 1.0 · 0.4 = 0.1 (hover thrust once still).
        assert!((m.q[0] - m.q[3]).abs() < 1e-6 && (m.q[0] - 0.70710677).abs() < 1e-6 && m.q[1] == 0.0);
        assert!((m.thrust - 0.1).abs() < 1e-6, "{}", m.thrust);
        assert!(m.type_mask.contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE));
        assert!(!m.type_mask.contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE));
    }

    #[test]
    #[allow(deprecated)]
    fn the_gps_origin_is_in_1e7_degrees_and_millimetres() {
        let MavMessage::SET_GPS_GLOBAL_ORIGIN(m) = gps_origin([-35.3632621, 149.1652374, 584.09], 1) else { panic!() };
        assert_eq!((m.latitude, m.longitude, m.altitude, m.target_system), (-353632621, 1491652374, 584090, 1));
    }

    #[test]
    fn readings_out_of_range_are_dropped_and_counted() {
        let sc = scenario();
        let model = UavModel::new(&sc, 0).unwrap();
        let origin = sc.mavlink.origin(&sc.uav);
        let mut t = Telemetry::default();
        let range = |cm| MavMessage::DISTANCE_SENSOR(DISTANCE_SENSOR_DATA { current_distance: cm, min_distance: 1, max_distance: 1000, orientation: MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270, ..DISTANCE_SENSOR_DATA::DEFAULT });
        t.absorb(&range(70));
        // PX4 SIH: a range just below zero arrives as 65519 cm; it must not become 655 m.
        t.absorb(&range(65519));
        assert_eq!(t.dropped, 1);
        assert!((t.take_readings(&model, &fresh(origin)).altitude - 0.7).abs() < 1e-12, "the last good range is kept");
        t.absorb(&MavMessage::ATTITUDE(ATTITUDE_DATA { yaw: f32::NAN, ..ATTITUDE_DATA::DEFAULT }));
        t.absorb(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA { vx: 400.0, ..LOCAL_POSITION_NED_DATA::DEFAULT }));
        assert_eq!((t.dropped, t.yaw, t.velocity_ned), (3, None, None));
    }

    #[test]
    fn telemetry_becomes_sensor_readings() {
        let sc = scenario();
        let model = UavModel::new(&sc, 0).unwrap();
        let origin = sc.mavlink.origin(&sc.uav);
        assert_eq!(origin, [3.0, 0.55, 0.0]);
        let mut t = Telemetry::default();
        // Facing North (heading 90°), flying North at 0.6 and West at 0.2 m/s, 0.7 m up.
        t.absorb(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA { x: 0.6, y: 0.0, z: -0.7, vx: 0.6, vy: -0.2, vz: 0.0, time_boot_ms: 0 }));
        t.absorb(&MavMessage::ATTITUDE(ATTITUDE_DATA { yaw: 0.0, ..ATTITUDE_DATA::DEFAULT }));
        let r = t.take_readings(&model, &fresh(origin));
        assert!((r.heading - FRAC_PI_2).abs() < 1e-12);
        assert!((r.forward_velocity - 0.6).abs() < 1e-6 && (r.lateral_velocity - 0.2).abs() < 1e-6, "West is to the left: {r:?}");
        assert!((r.altitude - 0.7).abs() < 1e-6);
        // The range sensor wins over the local position.
        t.absorb(&MavMessage::DISTANCE_SENSOR(DISTANCE_SENSOR_DATA { current_distance: 72, max_distance: 1000, orientation: MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270, ..DISTANCE_SENSOR_DATA::DEFAULT }));
        assert!((t.take_readings(&model, &fresh(origin)).altitude - 0.72).abs() < 1e-12);
    }

    #[test]
    fn the_local_position_is_a_position_fix_when_asked_for() {
        let sc = scenario();
        let model = UavModel::new(&sc, 0).unwrap();
        let origin = sc.mavlink.origin(&sc.uav);
        let mut t = Telemetry::default();
        // 0.6 m North and 0.2 m West of the NED origin, which is under uav.start (3.0, 0.55).
        t.absorb(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA { x: 0.6, y: -0.2, z: -0.7, ..LOCAL_POSITION_NED_DATA::DEFAULT }));
        assert_eq!(t.take_readings(&model, &fresh(origin)).position_fix, None, "dead reckoning unless asked");
        let aided = Readout { position_sd: Some(0.3), ..fresh(origin) };
        let fix = t.take_readings(&model, &aided).position_fix.unwrap();
        assert!((fix.position[0] - 2.8).abs() < 1e-6 && (fix.position[1] - 1.15).abs() < 1e-6 && fix.sd == 0.3, "{fix:?}");
        t.velocity_at = Some(Instant::now().checked_sub(Duration::from_millis(600)).expect("a monotonic clock 600 ms past its origin"));
        assert_eq!(t.take_readings(&model, &Readout { stale_after: Duration::from_millis(500), ..aided }).position_fix, None, "a stale position is no fix");
    }

    #[test]
    fn a_stale_velocity_reads_as_still() {
        let sc = scenario();
        let model = UavModel::new(&sc, 0).unwrap();
        let origin = sc.mavlink.origin(&sc.uav);
        let mut t = Telemetry::default();
        t.absorb(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA { z: -0.7, vx: 0.6, vy: -0.2, ..LOCAL_POSITION_NED_DATA::DEFAULT }));
        t.absorb(&MavMessage::ATTITUDE(ATTITUDE_DATA { yaw: 0.0, ..ATTITUDE_DATA::DEFAULT }));
        let stale_after = Duration::from_millis(500);
        assert!((t.take_readings(&model, &Readout { stale_after, ..fresh(origin) }).forward_velocity - 0.6).abs() < 1e-6);
        t.velocity_at = Some(Instant::now().checked_sub(Duration::from_millis(600)).expect("a monotonic clock 600 ms past its origin"));
        let r = t.take_readings(&model, &Readout { stale_after, ..fresh(origin) });
        assert_eq!((r.forward_velocity, r.lateral_velocity), (0.0, 0.0), "{r:?}");
        assert!((r.altitude - 0.7).abs() < 1e-6 && r.heading.abs() > 1.0, "the rest is the last known: {r:?}");
    }

    #[test]
    fn landing_targets_become_tag_fixes_and_image_cells() {
        let sc = scenario();
        let model = UavModel::new(&sc, 0).unwrap();
        let origin = sc.mavlink.origin(&sc.uav);
        let mut t = Telemetry::default();
        t.absorb(&MavMessage::ATTITUDE(ATTITUDE_DATA { yaw: 0.0, ..ATTITUDE_DATA::DEFAULT }));
        // Tag 1 at (3.0, 1.9, 0.8) seen 0.75 m ahead, 0.1 m to the right and 0.1 m above
        // (−0.1 down) when facing North (right is East, +x): the UAV is at (2.9, 1.15, 0.7).
        let tag = LANDING_TARGET_DATA { target_num: 1, frame: MavFrame::MAV_FRAME_BODY_FRD, x: 0.75, y: 0.1, z: -0.1, position_valid: MavBool::MAV_BOOL_TRUE, ..LANDING_TARGET_DATA::DEFAULT };
        t.absorb(&MavMessage::LANDING_TARGET(tag.clone()));
        let fix = t.take_readings(&model, &fresh(origin)).tag_fix.unwrap();
        assert_eq!(fix.tag, 1);
        let p = fix.position;
        assert!((p[0] - 2.9).abs() < 1e-6 && (p[1] - 1.15).abs() < 1e-6 && (p[2] - 0.7).abs() < 1e-6, "{p:?}");
        assert_eq!(t.take_readings(&model, &fresh(origin)).tag_fix, None, "each detection is read once");
        t.absorb(&MavMessage::LANDING_TARGET(LANDING_TARGET_DATA { target_num: 77, ..tag }));
        assert_eq!(t.take_readings(&model, &fresh(origin)).tag_fix, None, "no tag 77 in the scenario");
        // The search target right of and behind the image centre: cell [2, 2].
        let target = LANDING_TARGET_DATA { target_num: SEARCH_TARGET_NUM, angle_x: 0.4f32.atan(), angle_y: 0.2f32.atan(), ..LANDING_TARGET_DATA::DEFAULT };
        t.absorb(&MavMessage::LANDING_TARGET(target));
        assert_eq!(t.take_readings(&model, &fresh(origin)).target_in_image, Some([2, 2]));
    }
}
