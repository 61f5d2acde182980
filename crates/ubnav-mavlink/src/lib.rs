//! ubnav-mavlink: a [`VehicleDriver`] that flies PX4 and ArduPilot multirotors over MAVLink, so
//! the mission runtime, the planner and the observation module fly a real vehicle unchanged.
//!
//! [`MavlinkDriver::connect`] opens the link, waits for the autopilot's heartbeat and requests
//! the telemetry it reads; [`MavlinkDriver::take_off`] switches to OFFBOARD (PX4, with setpoints
//! streaming) or GUIDED (ArduCopter, with none until it is airborne: setpoints on the ground
//! cancel its take-off), arms as soon as the autopilot is ready (showing its STATUSTEXT
//! meanwhile) and takes off to the scenario's hover altitude, done when steady there; the runtime
//! then hovers for `vehicle.hover_time` and flies the planner's actions. Whatever ends a take-off
//! early (a failure, Ctrl-C, the link lost) lands the vehicle and still gives a mission record.
//! docs/vehicles.md describes the connection strings, the two command paths, the frames, the
//! `LANDING_TARGET` convention for camera detections and the failsafes.

mod address;
mod identify;
mod link;
mod protocol;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mavlink::dialects::common::MavCmd;
use ubnav_core::control::{Measured, MotionController};
use ubnav_core::frames;
use ubnav_core::geometry::Vec3;
use ubnav_core::models::uav::UavModel;
use ubnav_core::runtime::{self, MissionObserver, MissionRecord, Outcome, RuntimeError, SimulationOptions};
use ubnav_core::scenario::{Mavlink, Scenario};
use ubnav_core::seconds::{self, SecondsError};
use ubnav_core::vehicle::camera::{Camera, WithCamera};
use ubnav_core::vehicle::{Command, DriverError, Reference, SensorReadings, TruePose, VehicleDriver, VehicleEvent};

pub use address::mavlink_address;
pub use identify::{Failed as IdentifyFailed, HoverNoise, Identified, IdentifyError, MAX_REPEATS as MAX_IDENTIFY_REPEATS, StepLogs, checked_repeats as checked_identify_repeats, identify_vehicle};
pub use protocol::{Autopilot, Readout, SEARCH_TARGET_NUM};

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
    #[error("take-off did not settle at {altitude} m within {seconds} s (mavlink.takeoff_timeout); last altitude {reached:.2} m")]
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
    autopilot: Autopilot,
    /// The autopilot's (system, component).
    target: (u8, u8),
    control: ubnav_core::scenario::Control,
    /// Silence after which a take-off gives the link up (`failsafe.link_land_after`, s).
    link_land_after: f64,
    /// The local NED origin, the telemetry's staleness and the position fixes.
    readout: Readout,
    /// Whether the take-off is done: from then on, leaving the control mode is a pilot's doing.
    airborne: bool,
    /// The autopilot's local position as the climb began: where the vehicle was placed.
    placed_ned: Option<Vec3>,
    /// Where it was placed in the world (`uav.start`, horizontal).
    start: [f64; 2],
    landed: bool,
}

/// How a take-off ended short of the mission; the vehicle has been told to land.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TakeoffEnd {
    #[error("take-off failed: {0}; landing")]
    Failed(MavlinkError),
    #[error("the operator aborted the take-off; landing")]
    Aborted,
    #[error("{0} during the take-off; landing")]
    LinkLost(String),
}

impl TakeoffEnd {
    /// The mission's outcome.
    pub fn outcome(&self) -> Outcome {
        match self {
            TakeoffEnd::Failed(_) => Outcome::TakeoffFailed,
            TakeoffEnd::Aborted => Outcome::Aborted,
            TakeoffEnd::LinkLost(_) => Outcome::LinkLost,
        }
    }
}

impl From<MavlinkError> for TakeoffEnd {
    fn from(e: MavlinkError) -> Self {
        TakeoffEnd::Failed(e)
    }
}

/// How often a waiting take-off looks at the operator's abort and the link.
const POLL: Duration = Duration::from_millis(20);
/// Between two arming attempts of an autopilot that is not ready yet.
const ARM_RETRY: Duration = Duration::from_secs(2);
/// The telemetry rate requested from the autopilot (Hz).
const TELEMETRY_RATE: f64 = 50.0;

impl MavlinkDriver {
    /// Connects to the vehicle at `connection` and requests its telemetry. `model` gives the
    /// tags' positions and the camera model for the detections.
    pub fn connect(connection: &str, scenario: &Scenario, model: Arc<UavModel>) -> Result<Self, MavlinkError> {
        if let Some(id) = scenario.obstacles.iter().flat_map(|o| &o.tags).map(|t| t.id).find(|id| *id >= SEARCH_TARGET_NUM as u32) {
            return Err(MavlinkError::TagId(id));
        }
        let address = mavlink_address(connection)?;
        let config = scenario.mavlink.clone();
        // Checked before the link opens: a take-off must not find a bad time-out midway.
        for (field, seconds) in [("mavlink.command_timeout", config.command_timeout), ("mavlink.ready_timeout", config.ready_timeout), ("mavlink.takeoff_timeout", config.takeoff_timeout), ("mavlink.takeoff_settle", config.takeoff_settle), ("mavlink.stream_before_mode", config.stream_before_mode)] {
            seconds::duration(field, seconds)?;
        }
        let stale_after = seconds::duration("mavlink.telemetry_timeout", config.telemetry_timeout)?;
        let link = Link::open(connection, &address, &config)?;
        let heartbeat = wait_for_autopilot(&link, connection, config.heartbeat_timeout)?;
        let target = (heartbeat.system, heartbeat.component);
        for request in protocol::telemetry_requests(TELEMETRY_RATE, target) {
            link.send(&request)?;
        }
        if let Some(origin) = config.gps_origin {
            link.send(&protocol::gps_origin(origin, target.0))?;
        }
        let readout = Readout { origin: config.origin(&scenario.uav), stale_after, position_sd: scenario.sensors.position_sd };
        Ok(Self {
            link,
            readout,
            config,
            model,
            autopilot: heartbeat.autopilot,
            target,
            control: scenario.control.clone(),
            link_land_after: scenario.failsafe.link_land_after,
            airborne: false,
            placed_ned: None,
            start: [scenario.uav.start[0], scenario.uav.start[1]],
            landed: false,
        })
    }

    /// Takes off to `hover` (its altitude and heading) the way the autopilot supports; on any
    /// end short of it (refused, too slow, `abort` set, the link lost) lands the vehicle.
    pub fn take_off(&mut self, hover: Reference, abort: &AtomicBool) -> Result<(), TakeoffEnd> {
        let climbed = match self.autopilot {
            Autopilot::Px4 => self.take_off_offboard(hover, abort),
            Autopilot::ArduPilot => self.take_off_guided(hover, abort),
        };
        match climbed {
            Ok(()) => {
                self.airborne = true;
                Ok(())
            }
            Err(end) => {
                // The landing is best effort: the link may be what failed.
                let _ = self.land();
                Err(end)
            }
        }
    }

    /// PX4: OFFBOARD is accepted only while setpoints stream; the motion control module climbs.
    fn take_off_offboard(&mut self, hover: Reference, abort: &AtomicBool) -> Result<(), TakeoffEnd> {
        let mut controller = MotionController::new(&self.control);
        self.fly_until(Some(&mut controller), &hover, self.config.stream_before_mode, abort, |_| false)?;
        self.switch_mode()?;
        self.arm_when_ready(abort)?;
        self.note_placement();
        self.climb(Some(&mut controller), &hover, abort)
    }

    /// ArduCopter: GUIDED, armed, `MAV_CMD_NAV_TAKEOFF`, and no setpoint until it is steady at
    /// the altitude (a setpoint on the ground cancels its take-off). Until its estimator is
    /// ready it refuses GUIDED or the take-off, falls back to its initial mode as it finishes
    /// booting, and disarms after a while on the ground: each step is retried, from the mode
    /// on, up to `mavlink.ready_timeout`.
    fn take_off_guided(&mut self, hover: Reference, abort: &AtomicBool) -> Result<(), TakeoffEnd> {
        self.link.shared().setpoint = None;
        let altitude = (hover.altitude - self.readout.origin[2]) as f32;
        let ready_by = Instant::now() + Duration::from_secs_f64(self.config.ready_timeout);
        loop {
            self.interruption(abort)?;
            // Read on the ground, before arming: once armed, a take-off command whose
            // acknowledgement was lost may have the vehicle climbing already.
            if !self.link.shared().heartbeat.is_some_and(|h| h.armed) {
                self.note_placement();
            }
            match self.guided_attempt(altitude) {
                Ok(()) => break,
                Err(MavlinkError::Denied { .. } | MavlinkError::NotConfirmed(..)) if Instant::now() < ready_by => self.pause(ARM_RETRY, abort)?,
                Err(MavlinkError::Denied { command, result }) => {
                    return Err(TakeoffEnd::Failed(MavlinkError::Denied { command: format!("{command} for {} s (mavlink.ready_timeout; the autopilot's reasons are above)", self.config.ready_timeout), result }));
                }
                Err(e) => return Err(e.into()),
            }
        }
        self.climb(None, &hover, abort)
    }

    /// One try of GUIDED, arming and the take-off command, each skipped when already done
    /// (the GPS origin, when configured, sent again: an estimator still starting ignores it).
    fn guided_attempt(&self, altitude: f32) -> Result<(), MavlinkError> {
        if let Some(origin) = self.config.gps_origin {
            self.link.send(&protocol::gps_origin(origin, self.target.0))?;
        }
        let heartbeat = self.link.shared().heartbeat;
        if !heartbeat.is_some_and(|h| self.autopilot.in_control_mode(h.custom_mode)) {
            self.switch_mode()?;
        }
        if !heartbeat.is_some_and(|h| h.armed) {
            self.link.command(self.target, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], self.command_timeout()).map_err(|e| during(e, "arming"))?;
            self.confirm("arming", |h| h.armed)?;
        }
        self.link.command(self.target, MavCmd::MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, altitude], self.command_timeout()).map_err(|e| during(e, "take-off"))
    }

    /// Waits `time`, minding the operator's abort and the link.
    fn pause(&self, time: Duration, abort: &AtomicBool) -> Result<(), TakeoffEnd> {
        let until = Instant::now() + time;
        while Instant::now() < until {
            self.interruption(abort)?;
            std::thread::sleep(POLL);
        }
        Ok(())
    }

    fn command_timeout(&self) -> Duration {
        // Checked in `connect`.
        Duration::from_secs_f64(self.config.command_timeout)
    }

    fn switch_mode(&self) -> Result<(), MavlinkError> {
        let [p1, p2, p3] = self.autopilot.set_mode_params();
        let switch = format!("the switch to {}", self.autopilot.control_mode_name());
        self.link.command(self.target, MavCmd::MAV_CMD_DO_SET_MODE, [p1, p2, p3, 0.0, 0.0, 0.0, 0.0], self.command_timeout()).map_err(|e| during(e, &switch))?;
        let autopilot = self.autopilot;
        self.confirm(&switch, |h| autopilot.in_control_mode(h.custom_mode))
    }

    /// Arms, retrying while the autopilot refuses because it is not ready yet (its reasons come
    /// as STATUSTEXT, shown on standard error), for up to `mavlink.ready_timeout`.
    fn arm_when_ready(&self, abort: &AtomicBool) -> Result<(), TakeoffEnd> {
        let ready_by = Instant::now() + Duration::from_secs_f64(self.config.ready_timeout);
        loop {
            self.interruption(abort)?;
            match self.link.command(self.target, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], self.command_timeout()) {
                Ok(()) => return Ok(self.confirm("arming", |h| h.armed)?),
                Err(MavlinkError::Denied { .. }) if Instant::now() < ready_by => self.pause(ARM_RETRY, abort)?,
                Err(MavlinkError::Denied { result, .. }) => {
                    return Err(TakeoffEnd::Failed(MavlinkError::Denied { command: format!("arming for {} s (mavlink.ready_timeout; the autopilot's reasons are above)", self.config.ready_timeout), result }));
                }
                Err(e) => return Err(during(e, "arming").into()),
            }
        }
    }

    /// Climbs (under `controller`, or the autopilot's own take-off when `None`) until steady
    /// within `mavlink.takeoff_tolerance` of the altitude for `mavlink.takeoff_settle`.
    fn climb(&mut self, controller: Option<&mut MotionController>, hover: &Reference, abort: &AtomicBool) -> Result<(), TakeoffEnd> {
        // No local position before arming: where the climb begins, as close as there is.
        self.placed_ned = self.placed_ned.or(self.link.shared().telemetry.position_ned);
        self.anchor_origin();
        let (origin, tolerance, settle) = (self.readout.origin, self.config.takeoff_tolerance, Duration::from_secs_f64(self.config.takeoff_settle));
        let mut steady_since: Option<Instant> = None;
        let reached = self.fly_until(controller, hover, self.config.takeoff_timeout, abort, |t| {
            let within = t.altitude(origin).is_some_and(|a| (a - hover.altitude).abs() < tolerance);
            steady_since = if within { steady_since.or_else(|| Some(Instant::now())) } else { None };
            steady_since.is_some_and(|since| since.elapsed() >= settle)
        })?;
        if reached {
            return Ok(());
        }
        let last = self.link.shared().telemetry.altitude(origin).unwrap_or(0.0);
        Err(MavlinkError::Takeoff { altitude: hover.altitude, seconds: self.config.takeoff_timeout, reached: last }.into())
    }

    /// Where the vehicle stands before it climbs, by its local position.
    fn note_placement(&mut self) {
        self.placed_ned = self.link.shared().telemetry.position_ned;
    }

    /// Without `mavlink.origin`, puts the local origin where the vehicle was placed, at
    /// `uav.start` on the floor: an autopilot's local origin is where its estimator started,
    /// which after a first flight is not under the vehicle.
    fn anchor_origin(&mut self) {
        if let (None, Some(placed)) = (self.config.origin, self.placed_ned) {
            let placed = frames::ned_vector_to_world(placed);
            self.readout.origin = [self.start[0] - placed[0], self.start[1] - placed[1], self.readout.origin[2]];
            if let Some(anchoring) = self.frame_anchoring() {
                // Said as it happens too, where the autopilot's own messages go: a frame the user did not set.
                eprintln!("ubnav: {anchoring}");
            }
        }
    }

    /// Why a take-off must stop now, if it must: the operator's abort, or a link closed or
    /// silent beyond `failsafe.link_land_after`.
    fn interruption(&self, abort: &AtomicBool) -> Result<(), TakeoffEnd> {
        if abort.load(Ordering::Relaxed) {
            return Err(TakeoffEnd::Aborted);
        }
        let shared = self.link.shared();
        if let Some(why) = &shared.closed {
            return Err(TakeoffEnd::LinkLost(why.clone()));
        }
        match shared.heartbeat.map(|h| h.at.elapsed().as_secs_f64()) {
            Some(silence) if silence > self.link_land_after => Err(TakeoffEnd::LinkLost(format!("no heartbeat for {silence:.1} s"))),
            _ => Ok(()),
        }
    }

    /// Waits for a heartbeat that shows `what` happened.
    fn confirm(&self, what: &str, shows: impl Fn(&Heartbeat) -> bool) -> Result<(), MavlinkError> {
        let seconds = self.config.command_timeout;
        if self.link.wait_for(self.command_timeout(), |s| s.heartbeat.as_ref().is_some_and(&shows)) { Ok(()) } else { Err(MavlinkError::NotConfirmed(what.to_owned(), seconds)) }
    }

    /// The latest telemetry as sensor readings (its detections taken out).
    fn readings(&self) -> SensorReadings {
        self.link.shared().telemetry.take_readings(&self.model, &self.readout)
    }

    /// Runs the motion control module (when given) on the telemetry at its rate, streaming its
    /// commands, until `done`, for at most `timeout` seconds; whether `done` held.
    fn fly_until(&mut self, mut controller: Option<&mut MotionController>, reference: &Reference, timeout: f64, abort: &AtomicBool, mut done: impl FnMut(&protocol::Telemetry) -> bool) -> Result<bool, TakeoffEnd> {
        let dt = 1.0 / self.control.rate;
        let period = Duration::from_secs_f64(dt);
        let deadline = Instant::now() + Duration::from_secs_f64(timeout);
        while Instant::now() < deadline {
            self.interruption(abort)?;
            let mut shared = self.link.shared();
            if let Some(controller) = controller.as_deref_mut() {
                let r = shared.telemetry.take_readings(&self.model, &self.readout);
                let measured = Measured { forward_velocity: r.forward_velocity, lateral_velocity: r.lateral_velocity, heading: r.heading, altitude: r.altitude };
                let command = controller.command(reference, &measured, dt);
                let motion = shared.telemetry.motion(r.heading, self.readout.stale_after);
                shared.setpoint = Some((protocol::setpoint(&self.config, self.autopilot, &command, motion, self.target), Instant::now()));
            }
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
            let mut shared = self.link.shared();
            let motion = shared.telemetry.motion(command.reference.heading, self.readout.stale_after);
            shared.setpoint = Some((protocol::setpoint(&self.config, self.autopilot, command, motion, self.target), Instant::now()));
        }
        Ok(())
    }

    /// The runtime paces real-time missions; the readings are the latest telemetry.
    fn tick(&mut self, _dt: f64) -> Result<SensorReadings, DriverError> {
        Ok(self.readings())
    }

    /// A real vehicle's true pose is unknown.
    fn truth(&self) -> Option<TruePose> {
        None
    }

    /// Without a true pose, collisions and region exits are not detected (the geofence acts
    /// on the estimate instead). Once airborne, a heartbeat outside the control mode, or
    /// disarmed, is a pilot taking over: the streamer stops at once, so as never to fight them.
    fn event(&self) -> Option<VehicleEvent> {
        if !self.airborne || self.landed {
            return None;
        }
        let mut shared = self.link.shared();
        let h = shared.heartbeat?;
        if self.autopilot.in_control_mode(h.custom_mode) && h.armed {
            return None;
        }
        shared.streaming = false;
        Some(VehicleEvent::Preempted)
    }

    fn link_silence(&self) -> Option<f64> {
        let shared = self.link.shared();
        if shared.closed.is_some() {
            return Some(f64::INFINITY);
        }
        shared.heartbeat.map(|h| h.at.elapsed().as_secs_f64())
    }

    fn telemetry_stale(&self) -> bool {
        self.link.shared().telemetry.velocity_stale(self.readout.stale_after)
    }

    fn dropped_readings(&self) -> usize {
        self.link.shared().telemetry.dropped
    }

    /// Once `anchor_origin` has put the local origin (without `mavlink.origin`): where the
    /// vehicle stood in the local frame, and where that put the origin in the world.
    fn frame_anchoring(&self) -> Option<String> {
        let placed = frames::ned_vector_to_world(self.placed_ned.filter(|_| self.config.origin.is_none())?);
        let origin = self.readout.origin;
        Some(format!(
            "the vehicle stood at ({:.2}, {:.2}) m east/north of the autopilot's local origin: that place is uav.start ({:.2}, {:.2}), the local origin at ({:.2}, {:.2}) in the world; set mavlink.origin for a fixed frame",
            placed[0], placed[1], self.start[0], self.start[1], origin[0], origin[1]
        ))
    }

    /// The take-off's drift by the autopilot's local position (PX4 SIH's drifted 0.4-0.6 m
    /// while it climbed, which a mission that started its dead reckoning at the place missed).
    fn moved_before_start(&self) -> [f64; 2] {
        let now = self.link.shared().telemetry.position_ned;
        match (self.placed_ned, now) {
            (Some(placed), Some(now)) => {
                let moved = frames::ned_vector_to_world(std::array::from_fn(|i| now[i] - placed[i]));
                [moved[0], moved[1]]
            }
            _ => [0.0; 2],
        }
    }

    /// `MAV_CMD_NAV_LAND`. A denial is an error; no acknowledgement is not, because the link may
    /// be the thing that failed — the autopilot's own offboard-loss failsafe then lands, as the
    /// setpoints stop.
    fn land(&mut self) -> Result<(), DriverError> {
        if self.landed || !self.link.shared().streaming {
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
    fly_vehicle_seen(connection, scenario, target_mean, options, None, observer, abort)
}

/// [`fly_vehicle`], the tag fixes and target detections read by `camera` (at `rate` Hz, from
/// the vehicle's own cameras) instead of LANDING_TARGET messages when it is given.
pub fn fly_vehicle_seen(connection: &str, scenario: &Scenario, target_mean: Vec3, options: &SimulationOptions, camera: Option<(&mut dyn Camera, f64)>, observer: Option<&mut dyn MissionObserver>, abort: Arc<AtomicBool>) -> Result<MissionRecord, FlightError> {
    let model = Arc::new(UavModel::for_planning(scenario, target_mean).map_err(RuntimeError::from)?);
    let mut driver = MavlinkDriver::connect(connection, scenario, model.clone())?;
    let hover = Reference { forward_velocity: 0.0, lateral_velocity: 0.0, heading: scenario.uav.heading_deg.to_radians(), altitude: scenario.uav.start[2] };
    if let Err(end) = driver.take_off(hover, &abort) {
        let kind = end.outcome().name();
        return Ok(runtime::not_flown(scenario, &model, options.solver.name(), options.seed, observer, end.outcome(), kind, &end.to_string()));
    }
    let options = SimulationOptions { clock: runtime::Clock::Realtime, ..*options };
    let flown = match camera {
        Some((camera, rate)) => runtime::fly(scenario, model, &mut WithCamera::new(&mut driver, camera, rate), &options, None, observer, abort),
        None => runtime::fly(scenario, model, &mut driver, &options, None, observer, abort),
    };
    // The runtime has landed the vehicle unless it could not start the mission (building the
    // solver failed), or a pilot has it: then this does nothing, as the driver knows.
    if flown.is_err() {
        let _ = driver.land();
    }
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
