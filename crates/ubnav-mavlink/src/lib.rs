//! ubnav-mavlink: a [`VehicleDriver`] that flies PX4 and ArduPilot multirotors over MAVLink, so
//! the mission runtime, the planner and the observation module fly a real vehicle unchanged.
//!
//! [`MavlinkDriver::connect`] opens the link, waits for the autopilot's heartbeat, streams
//! setpoints, switches to OFFBOARD (PX4) or GUIDED (ArduPilot), arms and takes off to the
//! scenario's hover altitude; the runtime then hovers for `vehicle.hover_time` and flies the
//! planner's actions. docs/vehicles.md describes the connection strings, the two command paths,
//! the frames, the `LANDING_TARGET` convention for camera detections and the failsafes.

mod address;
mod link;
mod protocol;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use mavlink::dialects::common::MavCmd;
use ubnav_core::control::{Measured, MotionController};
use ubnav_core::geometry::Vec3;
use ubnav_core::models::uav::UavModel;
use ubnav_core::runtime::{self, MissionObserver, MissionRecord, RuntimeError, SimulationOptions};
use ubnav_core::scenario::{Mavlink, Scenario};
use ubnav_core::seconds::{self, SecondsError};
use ubnav_core::vehicle::{Command, DriverError, Reference, SensorReadings, TruePose, VehicleDriver, VehicleEvent};

pub use address::mavlink_address;
pub use protocol::{Autopilot, SEARCH_TARGET_NUM};

use link::{Heartbeat, Link};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MavlinkError {
    #[error("vehicle connection `{connection}` {problem}")]
    BadConnection { connection: String, problem: String },
    #[error("no heartbeat from an autopilot on `{connection}` within {seconds} s (mavlink.heartbeat_timeout): is the vehicle (or PX4 SITL) running and sending to this address?")]
    NoHeartbeat { connection: String, seconds: f64 },
    #[error("unsupported autopilot {0}")]
    Unsupported(String),
    #[error("the autopilot denied {command}: {result}")]
    Denied { command: String, result: String },
    #[error("no COMMAND_ACK for {command} within {seconds} s (mavlink.command_timeout)")]
    NoAck { command: String, seconds: f64 },
    #[error("the autopilot acknowledged {0} but its heartbeat did not show it within {1} s (mavlink.command_timeout)")]
    NotConfirmed(String, f64),
    #[error("take-off did not reach {altitude} m within {seconds} s (mavlink.takeoff_timeout); last altitude {reached:.2} m")]
    Takeoff { altitude: f64, seconds: f64, reached: f64 },
    #[error("AR tag id {0} cannot be sent as a LANDING_TARGET target_num (ids must be below {SEARCH_TARGET_NUM})")]
    TagId(u32),
    #[error("MAVLink link: {0}")]
    Io(String),
    #[error(transparent)]
    Seconds(#[from] SecondsError),
}

impl From<MavlinkError> for DriverError {
    fn from(e: MavlinkError) -> Self {
        DriverError::Failed(e.to_string())
    }
}

pub struct MavlinkDriver {
    link: Link,
    config: Mavlink,
    model: Arc<UavModel>,
    /// The autopilot's local NED origin in the world frame.
    origin: Vec3,
    autopilot: Autopilot,
    /// The autopilot's (system, component).
    target: (u8, u8),
    control: ubnav_core::scenario::Control,
    landed: bool,
}

impl MavlinkDriver {
    /// Connects to the vehicle at `connection`, arms it and takes off to `uav.start`'s
    /// altitude, facing `uav.heading_deg`. `model` gives the tags' positions and the camera
    /// model for the detections.
    pub fn connect(connection: &str, scenario: &Scenario, model: Arc<UavModel>) -> Result<Self, MavlinkError> {
        if let Some(id) = scenario.obstacles.iter().flat_map(|o| &o.tags).map(|t| t.id).find(|id| *id >= SEARCH_TARGET_NUM as u32) {
            return Err(MavlinkError::TagId(id));
        }
        let address = mavlink_address(connection)?;
        let config = scenario.mavlink.clone();
        let link = Link::open(connection, &address, &config)?;
        let heartbeat = wait_for_autopilot(&link, connection, config.heartbeat_timeout)?;
        let mut driver = Self {
            link,
            origin: config.origin(&scenario.uav),
            config,
            model,
            autopilot: heartbeat.autopilot,
            target: (heartbeat.system, heartbeat.component),
            control: scenario.control.clone(),
            landed: false,
        };
        let hover = Reference { forward_velocity: 0.0, lateral_velocity: 0.0, heading: scenario.uav.heading_deg.to_radians(), altitude: scenario.uav.start[2] };
        driver.take_off(hover)?;
        Ok(driver)
    }

    /// Streams hover setpoints, switches to the external-control mode, arms and climbs to the
    /// hover altitude under the motion control module.
    fn take_off(&mut self, hover: Reference) -> Result<(), MavlinkError> {
        let mut controller = MotionController::new(&self.control);
        // The autopilot accepts OFFBOARD only once setpoints are streaming.
        self.fly_until(&mut controller, &hover, ("mavlink.stream_before_mode", self.config.stream_before_mode), |_| false)?;
        let timeout = seconds::duration("mavlink.command_timeout", self.config.command_timeout)?;
        let [p1, p2, p3] = self.autopilot.set_mode_params();
        let switch = format!("the switch to {}", self.autopilot.control_mode_name());
        self.link.command(self.target, MavCmd::MAV_CMD_DO_SET_MODE, [p1, p2, p3, 0.0, 0.0, 0.0, 0.0], timeout).map_err(|e| during(e, &switch))?;
        let autopilot = self.autopilot;
        self.confirm(&switch, |h| autopilot.in_control_mode(h.custom_mode))?;
        self.link.command(self.target, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], timeout).map_err(|e| during(e, "arming"))?;
        self.confirm("arming", |h| h.armed)?;
        if self.autopilot == Autopilot::ArduPilot {
            // ArduCopter ignores guided setpoints on the ground until told to take off.
            self.link.command(self.target, MavCmd::MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, hover.altitude as f32], timeout).map_err(|e| during(e, "take-off"))?;
        }
        let (origin, tolerance) = (self.origin, self.config.takeoff_tolerance);
        let reached = self.fly_until(&mut controller, &hover, ("mavlink.takeoff_timeout", self.config.takeoff_timeout), |t| t.altitude(origin).is_some_and(|a| (a - hover.altitude).abs() < tolerance))?;
        if !reached {
            let last = self.link.shared().telemetry.altitude(origin).unwrap_or(0.0);
            return Err(MavlinkError::Takeoff { altitude: hover.altitude, seconds: self.config.takeoff_timeout, reached: last });
        }
        Ok(())
    }

    /// Waits for a heartbeat that shows `what` happened.
    fn confirm(&self, what: &str, shows: impl Fn(&Heartbeat) -> bool) -> Result<(), MavlinkError> {
        let seconds = self.config.command_timeout;
        if self.link.wait_for(seconds::duration("mavlink.command_timeout", seconds)?, |s| s.heartbeat.as_ref().is_some_and(&shows)) { Ok(()) } else { Err(MavlinkError::NotConfirmed(what.to_owned(), seconds)) }
    }

    /// Runs the motion control module on the telemetry at its rate, streaming its commands,
    /// until `done` or the time-out `(field, seconds)` passes; whether `done` held.
    fn fly_until(&mut self, controller: &mut MotionController, reference: &Reference, (field, timeout): (&str, f64), done: impl Fn(&protocol::Telemetry) -> bool) -> Result<bool, MavlinkError> {
        let dt = 1.0 / self.control.rate;
        let period = seconds::duration("1 / control.rate", dt)?;
        let deadline = Instant::now() + seconds::duration(field, timeout)?;
        while Instant::now() < deadline {
            let r = self.link.shared().telemetry.take_readings(&self.model, self.origin);
            let measured = Measured { forward_velocity: r.forward_velocity, lateral_velocity: r.lateral_velocity, heading: r.heading, altitude: r.altitude };
            let command = controller.command(reference, &measured, dt);
            let mut shared = self.link.shared();
            shared.setpoint = Some((protocol::setpoint(&self.config, &command, self.target), Instant::now()));
            if done(&shared.telemetry) {
                return Ok(true);
            }
            drop(shared);
            std::thread::sleep(period);
        }
        Ok(false)
    }
}

fn during(e: MavlinkError, step: &str) -> MavlinkError {
    match e {
        MavlinkError::Denied { result, .. } => MavlinkError::Denied { command: step.to_owned(), result },
        MavlinkError::NoAck { seconds, .. } => MavlinkError::NoAck { command: step.to_owned(), seconds },
        other => other,
    }
}

fn wait_for_autopilot(link: &Link, connection: &str, timeout: f64) -> Result<Heartbeat, MavlinkError> {
    link.wait_for(seconds::duration("mavlink.heartbeat_timeout", timeout)?, |s| s.heartbeat.is_some() || s.unsupported.is_some());
    let shared = link.shared();
    match (shared.heartbeat, &shared.unsupported) {
        (Some(h), _) => Ok(h),
        (None, Some(e)) => Err(e.clone()),
        (None, None) => Err(MavlinkError::NoHeartbeat { connection: connection.to_owned(), seconds: timeout }),
    }
}

impl VehicleDriver for MavlinkDriver {
    fn send(&mut self, command: &Command) -> Result<(), DriverError> {
        if !self.landed {
            self.link.shared().setpoint = Some((protocol::setpoint(&self.config, command, self.target), Instant::now()));
        }
        Ok(())
    }

    /// The runtime paces real-time missions; the readings are the latest telemetry.
    fn tick(&mut self, _dt: f64) -> Result<SensorReadings, DriverError> {
        Ok(self.link.shared().telemetry.take_readings(&self.model, self.origin))
    }

    /// A real vehicle's true pose is unknown.
    fn truth(&self) -> Option<TruePose> {
        None
    }

    /// Without a true pose, collisions and region exits are not detected (the geofence acts
    /// on the estimate instead).
    fn event(&self) -> Option<VehicleEvent> {
        None
    }

    fn link_silence(&self) -> Option<f64> {
        self.link.shared().heartbeat.map(|h| h.at.elapsed().as_secs_f64())
    }

    /// `MAV_CMD_NAV_LAND`. A denial is an error; no acknowledgement is not, because the link may
    /// be the thing that failed — the autopilot's own offboard-loss failsafe then lands, as the
    /// setpoints stop.
    fn land(&mut self) -> Result<(), DriverError> {
        if self.landed {
            return Ok(());
        }
        self.landed = true;
        self.link.shared().streaming = false;
        let timeout = seconds::duration("mavlink.command_timeout", self.config.command_timeout).map_err(MavlinkError::from)?;
        match self.link.command(self.target, MavCmd::MAV_CMD_NAV_LAND, [0.0; 7], timeout) {
            Ok(()) | Err(MavlinkError::NoAck { .. }) => Ok(()),
            Err(e) => Err(during(e, "landing").into()),
        }
    }
}

/// Why a flight over MAVLink failed.
#[derive(Debug, thiserror::Error)]
pub enum FlightError {
    #[error(transparent)]
    Vehicle(#[from] MavlinkError),
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
}

/// Flies `scenario` on the vehicle at `connection` in real time, the target prior centred at
/// `target_mean`, streaming it to `observer`; lands at the end whatever the outcome. `abort`
/// lands early.
pub fn fly_vehicle(connection: &str, scenario: &Scenario, target_mean: Vec3, options: &SimulationOptions, observer: Option<&mut dyn MissionObserver>, abort: Arc<AtomicBool>) -> Result<MissionRecord, FlightError> {
    let model = Arc::new(UavModel::for_planning(scenario, target_mean).map_err(RuntimeError::from)?);
    let mut driver = MavlinkDriver::connect(connection, scenario, model.clone())?;
    let options = SimulationOptions { clock: runtime::Clock::Realtime, ..*options };
    let flown = runtime::fly(scenario, model, &mut driver, &options, None, observer, abort);
    driver.land().map_err(RuntimeError::from)?;
    Ok(flown?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;
    use ubnav_core::scenario::builtin;

    fn scenario() -> Scenario {
        Scenario::from_toml(builtin("paper-four-obstacles-tags").unwrap(), "four").unwrap()
    }

    fn connect(connection: &str, sc: &Scenario) -> Result<MavlinkDriver, MavlinkError> {
        MavlinkDriver::connect(connection, sc, Arc::new(UavModel::new(sc, 0).unwrap()))
    }

    #[test]
    fn a_silent_link_is_a_clear_error() {
        let mut sc = scenario();
        sc.mavlink.heartbeat_timeout = 0.3;
        let port = std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let connection = format!("udp:127.0.0.1:{port}");
        let started = Instant::now();
        let e = connect(&connection, &sc).err().expect("nobody is there");
        assert_eq!(e, MavlinkError::NoHeartbeat { connection: connection.clone(), seconds: 0.3 });
        assert!(started.elapsed() < Duration::from_secs(2), "it waited the heartbeat timeout, not longer");
        assert!(e.to_string().contains(&connection) && e.to_string().contains("mavlink.heartbeat_timeout"));
    }

    #[test]
    fn a_time_out_no_duration_can_hold_is_an_error_naming_it() {
        // A scenario built in code skips the file's validation; the conversion still checks.
        let mut sc = scenario();
        sc.mavlink.heartbeat_timeout = 1e300;
        let port = std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let e = connect(&format!("udp:127.0.0.1:{port}"), &sc).err().expect("the time-out is refused");
        assert!(matches!(e, MavlinkError::Seconds(_)), "{e:?}");
        assert!(e.to_string().starts_with("mavlink.heartbeat_timeout must be"), "{e}");
    }

    #[test]
    fn bad_input_is_refused_before_connecting() {
        let mut sc = scenario();
        assert!(matches!(connect("udp:127.0.0.1", &sc), Err(MavlinkError::BadConnection { .. })));
        sc.obstacles[0].tags[0].id = 300;
        assert_eq!(connect("udp:127.0.0.1:14540", &sc).err(), Some(MavlinkError::TagId(300)));
    }
}
