//! The protocol, without a connection: which autopilot a heartbeat comes from and how its modes
//! are encoded, the setpoint messages of the two command paths, and the telemetry turned into
//! the observation module's sensor readings. Every frame conversion is `ubnav_core::frames`'.

use mavlink::dialects::common::*;
use ubnav_core::frames;
use ubnav_core::geometry::Vec3;
use ubnav_core::models::uav::UavModel;
use ubnav_core::scenario::{CommandPath, Mavlink};
use ubnav_core::vehicle::{Command, SensorReadings, TagFix};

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

/// The setpoint message of `command` on the configured path, for the autopilot `target`
/// (system, component).
pub fn setpoint(config: &Mavlink, command: &Command, target: (u8, u8)) -> MavMessage {
    match config.command {
        CommandPath::Velocity => velocity_setpoint(command, target),
        CommandPath::Rates => rates_setpoint(config, command, target),
    }
}

/// Body-frame velocities (`MAV_FRAME_BODY_NED`: forward, right, down, rotated by the vehicle's
/// yaw) from the action's references, the climb rate from the altitude loop, the yaw held at
/// the action's heading. Positions, accelerations and the yaw rate are ignored.
fn velocity_setpoint(command: &Command, (system, component): (u8, u8)) -> MavMessage {
    let r = &command.reference;
    let v = frames::body_to_frd([r.forward_velocity, r.lateral_velocity, command.output.climb_rate]);
    let ignore = PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Y_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Z_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        vx: v[0] as f32,
        vy: v[1] as f32,
        vz: v[2] as f32,
        yaw: frames::heading_to_yaw(r.heading) as f32,
        type_mask: ignore,
        target_system: system,
        target_component: component,
        // Deprecated in the spec in favour of BODY_FRD, but the frame PX4 and ArduPilot read
        // body velocities with yaw-only rotation in.
        #[allow(deprecated)]
        coordinate_frame: MavFrame::MAV_FRAME_BODY_NED,
        ..SET_POSITION_TARGET_LOCAL_NED_DATA::DEFAULT
    })
}

/// The motion control module's body rates (FRD) and its climb rate as normalised thrust:
/// `hover_thrust + climb_thrust · climb rate`, clamped to [0, 1]. The attitude is ignored.
fn rates_setpoint(config: &Mavlink, command: &Command, (system, component): (u8, u8)) -> MavMessage {
    let u = &command.output;
    let rates = frames::rates_to_frd(u.roll_rate, u.pitch_rate, u.yaw_rate);
    MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        q: [1.0, 0.0, 0.0, 0.0],
        body_roll_rate: rates[0] as f32,
        body_pitch_rate: rates[1] as f32,
        body_yaw_rate: rates[2] as f32,
        thrust: thrust(config, u.climb_rate) as f32,
        target_system: system,
        target_component: component,
        type_mask: AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE,
        ..SET_ATTITUDE_TARGET_DATA::DEFAULT
    })
}

/// The setpoint that holds the vehicle where it is, facing `yaw` (NED, rad), sent when the
/// commands stop coming: zero body velocities, or a level attitude at hover thrust.
pub fn hold_setpoint(config: &Mavlink, yaw: f64, (system, component): (u8, u8)) -> MavMessage {
    match config.command {
        CommandPath::Velocity => velocity_setpoint(&Command { reference: ubnav_core::vehicle::Reference { heading: frames::yaw_to_heading(yaw), ..Default::default() }, ..Default::default() }, (system, component)),
        CommandPath::Rates => {
            let (sin, cos) = (yaw / 2.0).sin_cos();
            let ignore_rates = AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE;
            MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
                q: [cos as f32, 0.0, 0.0, sin as f32],
                thrust: config.hover_thrust as f32,
                target_system: system,
                target_component: component,
                type_mask: ignore_rates,
                ..SET_ATTITUDE_TARGET_DATA::DEFAULT
            })
        }
    }
}

/// The rates path's thrust for a climb rate (m/s).
pub fn thrust(config: &Mavlink, climb_rate: f64) -> f64 {
    (config.hover_thrust + config.climb_thrust * climb_rate).clamp(0.0, 1.0)
}

/// What the autopilot last reported, in its frames.
#[derive(Debug, Clone, Default)]
pub struct Telemetry {
    /// LOCAL_POSITION_NED: position and velocity (m, m/s).
    pub position_ned: Option<Vec3>,
    pub velocity_ned: Option<Vec3>,
    /// ATTITUDE yaw (rad, from North towards East).
    pub yaw: Option<f64>,
    /// DISTANCE_SENSOR (downward) range (m).
    pub distance: Option<f64>,
    /// LANDING_TARGET detections not yet read: an AR tag (id, position relative to the vehicle
    /// in FRD) and the search target's camera angles.
    pub tag: Option<(u32, Vec3)>,
    pub target_angles: Option<[f64; 2]>,
}

impl Telemetry {
    /// Takes in one telemetry message (others are ignored).
    pub fn absorb(&mut self, message: &MavMessage) {
        match message {
            MavMessage::LOCAL_POSITION_NED(p) => {
                self.position_ned = Some([p.x as f64, p.y as f64, p.z as f64]);
                self.velocity_ned = Some([p.vx as f64, p.vy as f64, p.vz as f64]);
            }
            MavMessage::ATTITUDE(a) => self.yaw = Some(a.yaw as f64),
            MavMessage::DISTANCE_SENSOR(d) if d.orientation == MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270 => self.distance = Some(d.current_distance as f64 / 100.0),
            MavMessage::LANDING_TARGET(t) => self.absorb_landing_target(t),
            _ => {}
        }
    }

    fn absorb_landing_target(&mut self, t: &LANDING_TARGET_DATA) {
        if t.target_num == SEARCH_TARGET_NUM {
            self.target_angles = Some([t.angle_x as f64, t.angle_y as f64]);
        } else if t.position_valid.contains(MavBool::MAV_BOOL_TRUE) && t.frame == MavFrame::MAV_FRAME_BODY_FRD {
            self.tag = Some((t.target_num as u32, [t.x as f64, t.y as f64, t.z as f64]));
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

    /// The sensor readings, taking the detections out (each is read once). A tag the scenario
    /// does not have, or a detection outside the image, is dropped.
    pub fn take_readings(&mut self, model: &UavModel, origin: Vec3) -> SensorReadings {
        let heading = self.heading().unwrap_or(0.0);
        let body = self.velocity_ned.map_or([0.0; 3], |v| frames::world_to_body(frames::ned_vector_to_world(v), heading));
        let tag_fix = self.tag.take().and_then(|(tag, frd)| {
            let center = model.tag_center(tag)?;
            let offset = frames::body_to_world(frames::frd_to_body(frd), heading);
            Some(TagFix { tag, position: std::array::from_fn(|i| center[i] - offset[i]) })
        });
        SensorReadings {
            forward_velocity: body[0],
            lateral_velocity: body[1],
            heading,
            altitude: self.altitude(origin).unwrap_or(0.0),
            tag_fix,
            target_in_image: self.target_angles.take().and_then(|a| model.image_cell_of_angles(a)),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use super::*;
    use ubnav_core::scenario::{Scenario, builtin};
    use ubnav_core::vehicle::{ControlOutput, Reference};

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
    fn velocity_setpoints_are_body_frd_with_the_heading_as_yaw() {
        let config = scenario().mavlink;
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) = setpoint(&config, &command(), (1, 1)) else { panic!() };
        #[allow(deprecated)]
        let body_ned = MavFrame::MAV_FRAME_BODY_NED;
        assert_eq!(m.coordinate_frame, body_ned);
        // Forward 0.6, 0.3 to the left = −0.3 to the right, climbing 0.4 = −0.4 down.
        assert_eq!((m.vx, m.vy, m.vz), (0.6, -0.3, -0.4));
        assert!(m.yaw.abs() < 1e-7, "heading 90° is North");
        assert!(m.type_mask.contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE));
        assert!(!m.type_mask.contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VX_IGNORE));
        assert!(!m.type_mask.contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE));
    }

    #[test]
    fn rate_setpoints_change_sign_and_climb_is_thrust() {
        let mut config = scenario().mavlink;
        config.command = CommandPath::Rates;
        let MavMessage::SET_ATTITUDE_TARGET(m) = setpoint(&config, &command(), (1, 1)) else { panic!() };
        assert_eq!((m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate), (-0.2, -0.1, -0.3));
        // 0.5 + 0.25 · 0.4 = 0.6.
        assert!((m.thrust - 0.6).abs() < 1e-6);
        assert_eq!(thrust(&config, 10.0), 1.0);
        assert_eq!(thrust(&config, -10.0), 0.0);
    }

    #[test]
    fn hold_setpoints_stop_the_vehicle() {
        let mut config = scenario().mavlink;
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) = hold_setpoint(&config, 0.3, (1, 1)) else { panic!() };
        assert_eq!((m.vx, m.vy, m.vz), (0.0, 0.0, 0.0));
        assert!((m.yaw - 0.3).abs() < 1e-6, "the yaw is kept");
        config.command = CommandPath::Rates;
        let MavMessage::SET_ATTITUDE_TARGET(m) = hold_setpoint(&config, FRAC_PI_2, (1, 1)) else { panic!() };
        // Level, yawed 90° about down: q = (cos 45°, 0, 0, sin 45°); hover thrust; rates ignored.
        assert!((m.q[0] - m.q[3]).abs() < 1e-6 && (m.q[0] - 0.70710677).abs() < 1e-6 && m.q[1] == 0.0);
        assert_eq!(m.thrust, 0.5);
        assert!(m.type_mask.contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE));
        assert!(!m.type_mask.contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE));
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
        let r = t.take_readings(&model, origin);
        assert!((r.heading - FRAC_PI_2).abs() < 1e-12);
        assert!((r.forward_velocity - 0.6).abs() < 1e-6 && (r.lateral_velocity - 0.2).abs() < 1e-6, "West is to the left: {r:?}");
        assert!((r.altitude - 0.7).abs() < 1e-6);
        // The range sensor wins over the local position.
        t.absorb(&MavMessage::DISTANCE_SENSOR(DISTANCE_SENSOR_DATA { current_distance: 72, orientation: MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270, ..DISTANCE_SENSOR_DATA::DEFAULT }));
        assert!((t.take_readings(&model, origin).altitude - 0.72).abs() < 1e-12);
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
        let fix = t.take_readings(&model, origin).tag_fix.unwrap();
        assert_eq!(fix.tag, 1);
        let p = fix.position;
        assert!((p[0] - 2.9).abs() < 1e-6 && (p[1] - 1.15).abs() < 1e-6 && (p[2] - 0.7).abs() < 1e-6, "{p:?}");
        assert_eq!(t.take_readings(&model, origin).tag_fix, None, "each detection is read once");
        t.absorb(&MavMessage::LANDING_TARGET(LANDING_TARGET_DATA { target_num: 77, ..tag }));
        assert_eq!(t.take_readings(&model, origin).tag_fix, None, "no tag 77 in the scenario");
        // The search target right of and behind the image centre: cell [2, 2].
        let target = LANDING_TARGET_DATA { target_num: SEARCH_TARGET_NUM, angle_x: 0.4f32.atan(), angle_y: 0.2f32.atan(), ..LANDING_TARGET_DATA::DEFAULT };
        t.absorb(&MavMessage::LANDING_TARGET(target));
        assert_eq!(t.take_readings(&model, origin).target_in_image, Some([2, 2]));
    }
}
