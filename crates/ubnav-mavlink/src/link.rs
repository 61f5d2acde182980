//! The link: one MAVLink connection and two background threads. The receiver keeps the latest
//! telemetry, heartbeat and command acknowledgements; the streamer sends the current setpoint at
//! the configured rate and our own heartbeat once a second, whatever the mission is doing
//! (PX4 leaves OFFBOARD when setpoints stop for 0.5 s). When the commands stop coming (between
//! take-off and the mission, after it, while a command is acknowledged) the streamer holds the
//! vehicle instead of repeating a stale command: a stale body rate would keep the vehicle
//! tilting. The autopilot's STATUSTEXT messages (why it refuses to arm, what its estimator is
//! doing) are shown on standard error as they come.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mavlink::dialects::common::*;
use mavlink::{MavConnection, MavHeader};

use ubnav_core::scenario::Mavlink;

use crate::MavlinkError;
use crate::protocol::{self, Autopilot, Telemetry};

/// Our identity on the link: a companion computer.
const OUR_SYSTEM: u32 = 255;
const OUR_COMPONENT: u8 = MavComponent::MAV_COMP_ID_ONBOARD_COMPUTER as u8;
/// A command older than this is stale: the streamer sends the hold setpoint instead.
const STALE: Duration = Duration::from_millis(100);
/// How long the receiver sleeps when nothing is waiting.
const IDLE: Duration = Duration::from_millis(2);

/// The autopilot's last heartbeat.
#[derive(Debug, Clone, Copy)]
pub struct Heartbeat {
    pub at: Instant,
    pub autopilot: Autopilot,
    pub system: u8,
    pub component: u8,
    pub custom_mode: u32,
    pub armed: bool,
}

#[derive(Default)]
pub struct Shared {
    pub heartbeat: Option<Heartbeat>,
    pub telemetry: Telemetry,
    /// The latest COMMAND_ACK per command.
    pub acks: Vec<(MavCmd, MavResult)>,
    /// A heartbeat from an autopilot the driver cannot fly.
    pub unsupported: Option<MavlinkError>,
    /// The latest command's setpoint and when it was set; none before the first command.
    pub setpoint: Option<(MavMessage, Instant)>,
    /// Whether the streamer may send at all (not after landing, nor once a pilot has the
    /// vehicle).
    pub streaming: bool,
    /// Why the link is known to be closed (a TCP peer gone): nothing more will come.
    pub closed: Option<String>,
}

type Connection = mavlink::Connection<MavMessage>;

pub struct Link {
    connection: Arc<Connection>,
    shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl Link {
    /// Opens `address` (a `mavlink` crate address) and starts the threads; setpoints go out
    /// `setpoint_rate` times a second once one is set.
    pub fn open(connection: &str, address: &str, config: &Mavlink) -> Result<Self, MavlinkError> {
        let opened = mavlink::connect::<MavMessage>(address).map_err(|e| MavlinkError::BadConnection { connection: connection.to_owned(), problem: format!("cannot be opened: {e}") })?;
        let connection = Arc::new(opened);
        let shared = Arc::new(Mutex::new(Shared { streaming: true, ..Shared::default() }));
        let stop = Arc::new(AtomicBool::new(false));
        // A stream link ends when its peer does; a datagram link can only fall silent.
        let stream_link = address.starts_with("tcp");
        let threads = vec![
            spawn("ubnav-mavlink-receive", receive(connection.clone(), shared.clone(), stop.clone(), stream_link)),
            spawn("ubnav-mavlink-stream", stream(connection.clone(), shared.clone(), stop.clone(), config.clone())),
        ];
        Ok(Self { connection, shared, stop, threads })
    }

    pub fn shared(&self) -> MutexGuard<'_, Shared> {
        self.shared.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    pub fn send(&self, message: &MavMessage) -> Result<(), MavlinkError> {
        match self.connection.send(&header(), message) {
            Ok(_) => Ok(()),
            Err(e) => {
                note_closed(&mut self.shared(), &e);
                Err(MavlinkError::Io(format!("sending {}: {e}", message_name(message))))
            }
        }
    }

    /// Sends `COMMAND_LONG` and waits for its `COMMAND_ACK`: accepted is `Ok`, anything else an
    /// error naming the command and the result.
    pub fn command(&self, target: (u8, u8), command: MavCmd, params: [f32; 7], timeout: Duration) -> Result<(), MavlinkError> {
        self.shared().acks.retain(|(c, _)| *c != command);
        let [param1, param2, param3, param4, param5, param6, param7] = params;
        let message = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA { param1, param2, param3, param4, param5, param6, param7, command, target_system: target.0, target_component: target.1, confirmation: 0 });
        self.send(&message)?;
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            let result = self.shared().acks.iter().find(|(c, _)| *c == command).map(|(_, r)| *r);
            match result {
                Some(MavResult::MAV_RESULT_ACCEPTED) => return Ok(()),
                Some(MavResult::MAV_RESULT_IN_PROGRESS) | None => std::thread::sleep(IDLE),
                Some(result) => return Err(MavlinkError::Denied { command: format!("{command:?}"), result: format!("{result:?}") }),
            }
        }
        Err(MavlinkError::NoAck { command: format!("{command:?}"), seconds: timeout.as_secs_f64() })
    }

    /// Waits until `done` holds for the shared state, up to `timeout`.
    pub fn wait_for(&self, timeout: Duration, done: impl Fn(&Shared) -> bool) -> bool {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if done(&self.shared()) {
                return true;
            }
            std::thread::sleep(IDLE);
        }
        false
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn header() -> MavHeader {
    MavHeader { system_id: OUR_SYSTEM, component_id: OUR_COMPONENT, sequence: 0 }
}

fn message_name(m: &MavMessage) -> &'static str {
    use mavlink::Message;
    m.message_name()
}

fn spawn(name: &str, job: impl FnOnce() + Send + 'static) -> JoinHandle<()> {
    std::thread::Builder::new().name(name.to_owned()).spawn(job).expect("threads can be spawned")
}

fn receive(connection: Arc<Connection>, shared: Arc<Mutex<Shared>>, stop: Arc<AtomicBool>, stream_link: bool) -> impl FnOnce() + Send + 'static {
    move || {
        while !stop.load(Ordering::Relaxed) {
            match connection.try_recv() {
                Ok((header, message)) => absorb(&mut shared.lock().unwrap_or_else(|p| p.into_inner()), header, &message),
                Err(mavlink::error::MessageReadError::Io(e)) if stream_link && ends_stream(e.kind()) => {
                    shared.lock().unwrap_or_else(|p| p.into_inner()).closed.get_or_insert_with(|| format!("the autopilot closed the link ({e})"));
                    return;
                }
                // Nothing waiting (or a frame that did not parse): look again shortly.
                Err(_) => std::thread::sleep(IDLE),
            }
        }
    }
}

/// Whether an I/O error means the peer of a stream has gone.
fn ends_stream(kind: std::io::ErrorKind) -> bool {
    use std::io::ErrorKind::*;
    matches!(kind, UnexpectedEof | ConnectionReset | ConnectionAborted | BrokenPipe | NotConnected)
}

/// Notes a send that failed because the peer has gone.
fn note_closed(shared: &mut Shared, e: &mavlink::error::MessageWriteError) {
    if let mavlink::error::MessageWriteError::Io(io) = e
        && ends_stream(io.kind())
    {
        shared.closed.get_or_insert_with(|| format!("the autopilot closed the link ({io})"));
    }
}

fn absorb(shared: &mut Shared, header: MavHeader, message: &MavMessage) {
    match message {
        MavMessage::HEARTBEAT(h) => match Autopilot::of(h) {
            Ok(Some(autopilot)) => {
                let armed = h.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                shared.heartbeat = Some(Heartbeat { at: Instant::now(), autopilot, system: header.system_id as u8, component: header.component_id, custom_mode: h.custom_mode, armed });
            }
            Ok(None) => {}
            Err(e) => shared.unsupported = Some(e),
        },
        MavMessage::STATUSTEXT(t) => {
            let text = t.text.to_str().unwrap_or("(not UTF-8)").trim_end_matches('\0');
            eprintln!("autopilot: {text}");
        }
        MavMessage::COMMAND_ACK(a) => {
            shared.acks.retain(|(c, _)| *c != a.command);
            shared.acks.push((a.command, a.result));
        }
        other => shared.telemetry.absorb(other),
    }
}

/// What the streamer sends now: the latest command's setpoint, or the hold setpoint when that
/// is stale.
fn current_setpoint(shared: &Shared, config: &Mavlink) -> Option<MavMessage> {
    let (message, at) = shared.setpoint.as_ref().filter(|_| shared.streaming)?;
    if at.elapsed() < STALE {
        return Some(message.clone());
    }
    let h = shared.heartbeat?;
    // The time-out was checked when the driver connected: it holds as a duration.
    let climb_rate = shared.telemetry.motion(0.0, Duration::from_secs_f64(config.telemetry_timeout)).climb_rate;
    Some(protocol::hold_setpoint(config, h.autopilot, shared.telemetry.yaw.unwrap_or(0.0), climb_rate, (h.system, h.component)))
}

fn stream(connection: Arc<Connection>, shared: Arc<Mutex<Shared>>, stop: Arc<AtomicBool>, config: Mavlink) -> impl FnOnce() + Send + 'static {
    move || {
        // The scenario's setpoint_rate is finite and at least 20 Hz: the period is at most 50 ms.
        let period = Duration::from_secs_f64(1.0 / config.setpoint_rate);
        let mut next_heartbeat = Instant::now();
        let mut next = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            let setpoint = current_setpoint(&shared.lock().unwrap_or_else(|p| p.into_inner()), &config);
            // A failed send is retried on the next period; a link that stays down shows as a
            // silent heartbeat, which the runtime's failsafes handle.
            let mut sent = Vec::new();
            if let Some(s) = setpoint {
                sent.push(connection.send(&header(), &s));
            }
            if Instant::now() >= next_heartbeat {
                sent.push(connection.send(&header(), &our_heartbeat()));
                next_heartbeat += Duration::from_secs(1);
            }
            for e in sent.iter().filter_map(|r| r.as_ref().err()) {
                note_closed(&mut shared.lock().unwrap_or_else(|p| p.into_inner()), e);
            }
            next += period;
            if let Some(wait) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            } else {
                next = Instant::now();
            }
        }
    }
}

fn our_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}
