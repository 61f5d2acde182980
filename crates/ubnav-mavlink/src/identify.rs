//! `ubnav identify --vehicle`: the step-response manoeuvres of the paper's Section 5.3 flown on
//! the real vehicle, so that the planner's `[step_response]` tables are the vehicle's own. After
//! the take-off the vehicle hovers (its readings there give the sensor noise), then flies each
//! step from hover: a velocity step forward, backward, left and right, a turn each way (when an
//! action turns the vehicle) and a climb and a descent, each of the scenario's largest size for
//! one action, with a hover between them. Each step's log gives a normalised response
//! (`ubnav_core::identify::response_from_log`); the steps of one loop are averaged, over
//! several rounds of the manoeuvres for a vehicle whose single steps scatter. It lands at the
//! end, and on any failure or interruption.

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use ubnav_core::control::{Measured, MotionController};
use ubnav_core::geometry::Aabb;
use ubnav_core::identify::{self, LogSample, Loop, StepSizes};
use ubnav_core::scenario::{Scenario, StepResponse};
use ubnav_core::vehicle::{Reference, SensorReadings, VehicleDriver};

use crate::{MavlinkDriver, MavlinkError, TakeoffEnd};

/// How long the vehicle hovers before the first step, its readings giving the noise (s).
const NOISE_HOVER: f64 = 5.0;
/// The hover before each step, so that it starts from rest (s), back over the start.
const SETTLE: f64 = 3.0;
/// The position hold of that hover: the velocity commanded towards the start per metre away
/// (1/s), at most `HOLD_SPEED` (m/s). A velocity-commanded vehicle drifts otherwise (PX4's SIH
/// ran 3.5 m off in the manoeuvres' 40 s).
const HOLD_GAIN: f64 = 1.0;
const HOLD_SPEED: f64 = 0.3;
/// The hover logged before each step's reference change (s).
const BEFORE_STEP: f64 = 0.5;
/// After the return over the start, the vehicle holds there in windows of `REST_WINDOW` (s)
/// until its mean horizontal velocity and its altitude's rate over one are below `REST_SPEED`
/// (m/s; [`at_rest`]), for at most `REST_TIMEOUT` (s): a step started while it still slowed
/// from the return flew its first tenths of a second the wrong way (PX4 SIH: −0.47 of a lateral
/// step).
const REST_WINDOW: f64 = 0.5;
const REST_SPEED: f64 = 0.03;
const REST_TIMEOUT: f64 = 4.0;
/// The most rounds of the manoeuvres one identification flies: each takes about a minute, and
/// ten are already longer than many small multirotors' batteries last.
pub const MAX_REPEATS: usize = 10;

/// One manoeuvre: a step of one loop from hover.
#[derive(Debug, Clone, Copy)]
struct Step {
    name: &'static str,
    which: Loop,
    /// Forward and lateral velocity (m/s), or the heading (rad) or altitude (m) change.
    forward: f64,
    lateral: f64,
    change: f64,
}

/// The manoeuvres; the turns only when `turns` (an action changes the heading).
fn steps(sizes: &StepSizes, turns: bool) -> Vec<Step> {
    let velocity = |name, forward, lateral| Step { name, which: Loop::Velocity, forward, lateral, change: 0.0 };
    let lateral = if sizes.lateral > 0.0 { sizes.lateral } else { sizes.forward };
    let turn = |name, change| Step { name, which: Loop::Heading, forward: 0.0, lateral: 0.0, change };
    let mut steps = vec![velocity("forward", sizes.forward, 0.0), velocity("backward", -sizes.forward, 0.0), velocity("left", 0.0, lateral), velocity("right", 0.0, -lateral)];
    if turns {
        steps.extend([turn("turn_left", sizes.heading), turn("turn_right", -sizes.heading)]);
    }
    steps.extend([Step { name: "climb", which: Loop::Altitude, forward: 0.0, lateral: 0.0, change: sizes.climb }, Step { name: "descend", which: Loop::Altitude, forward: 0.0, lateral: 0.0, change: -sizes.climb }]);
    steps
}

/// Whether an action flies another heading than the start's: otherwise no mission steps the
/// heading loop, and its table never enters a prediction.
fn actions_turn(scenario: &Scenario) -> bool {
    scenario.actions.list.iter().any(|a| (a.heading_deg - scenario.uav.heading_deg).abs() > 1e-9)
}

/// The sensor noise seen in a hover: the standard deviations of the readings about their means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverNoise {
    /// Forward and lateral velocity, pooled (m/s).
    pub velocity_sd: f64,
    pub heading_sd_deg: f64,
    pub altitude_sd: f64,
    pub samples: usize,
}

/// What the manoeuvres gave: the tables (or why they cannot be a scenario's: a loop that does
/// not settle within an action, with each step's table), the noise, and each step's log (time
/// from the log's start, the loop's reference and its measured state; heading in radians).
#[derive(Debug, Clone)]
pub struct Identified {
    pub step_response: Result<StepResponse, String>,
    /// Whether the heading table was flown; when no action turns, it is the scenario's own.
    pub heading_flown: bool,
    pub noise: HoverNoise,
    pub logs: StepLogs,
    /// The steps begun before the vehicle came to rest (within `REST_TIMEOUT`).
    pub unrested: Vec<String>,
}

/// The logs of the steps flown, each with its label.
pub type StepLogs = Vec<(String, Vec<LogSample>)>;

/// An identification that stopped: why, and the logs of the steps flown before it (minutes of
/// flight over many rounds, which the user keeps).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{error}")]
pub struct Failed {
    pub error: IdentifyError,
    pub logs: StepLogs,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    #[error(transparent)]
    Vehicle(#[from] MavlinkError),
    #[error(transparent)]
    Takeoff(#[from] TakeoffEnd),
    #[error("the manoeuvres need room the scenario's region does not have: {0}")]
    Room(String),
    #[error("repeats must be 1 to {MAX_REPEATS} rounds of the manoeuvres, not {0}")]
    Repeats(i64),
    #[error("{0} during the manoeuvres; landing")]
    Interrupted(String),
    #[error("the vehicle left the scenario's flying region during the `{step}` step (estimated at {position}); landing")]
    OutOfRegion { step: String, position: String },
    #[error("`{step}` step: {problem}")]
    Response { step: String, problem: String },
}

/// Flies the manoeuvres on the vehicle at `connection` and measures the `[step_response]`
/// tables on the scenario's `dt` and action duration, `repeats` rounds of them; lands at the
/// end whatever happens.
pub fn identify_vehicle(connection: &str, scenario: &Scenario, repeats: usize, abort: &AtomicBool) -> Result<Identified, Failed> {
    let mut logs = Vec::new();
    identify_logged(connection, scenario, repeats, abort, &mut logs).map_err(|error| Failed { error, logs })
}

/// `requested` rounds of the manoeuvres as a count, or the error naming the request when it is
/// outside 1 to [`MAX_REPEATS`] (a negative one from a binding included).
pub fn checked_repeats(requested: i64) -> Result<usize, IdentifyError> {
    usize::try_from(requested).ok().filter(|r| (1..=MAX_REPEATS).contains(r)).ok_or(IdentifyError::Repeats(requested))
}

fn identify_logged(connection: &str, scenario: &Scenario, repeats: usize, abort: &AtomicBool, logs: &mut StepLogs) -> Result<Identified, IdentifyError> {
    checked_repeats(i64::try_from(repeats).unwrap_or(i64::MAX))?;
    let sizes = StepSizes::of(scenario).map_err(IdentifyError::Room)?;
    let fence = Aabb::new(scenario.region.min, scenario.region.max).inflated(scenario.failsafe.geofence_margin);
    check_room(scenario, &sizes)?;
    let model = std::sync::Arc::new(ubnav_core::models::uav::UavModel::for_planning(scenario, scenario.uav.start).map_err(|e| IdentifyError::Room(e.to_string()))?);
    let mut driver = MavlinkDriver::connect(connection, scenario, model)?;
    let hover = Reference { forward_velocity: 0.0, lateral_velocity: 0.0, heading: scenario.uav.heading_deg.to_radians(), altitude: scenario.uav.start[2] };
    driver.take_off(hover, abort)?;
    let turns = actions_turn(scenario);
    let flown = fly_steps(&mut driver, scenario, &rounds(&sizes, turns, repeats), turns, hover, &fence, abort, logs);
    let _ = driver.land();
    flown
}

/// The steps must fit in the region around the start: two steps' flight each way in x and y
/// (a lagging vehicle runs on after its step), the climb above and the descent below.
fn check_room(scenario: &Scenario, sizes: &StepSizes) -> Result<(), IdentifyError> {
    let reach = 2.0 * sizes.forward.max(sizes.lateral) * scenario.actions.duration;
    let [x, y, z] = scenario.uav.start;
    let (min, max) = (scenario.region.min, scenario.region.max);
    let needed = Aabb::new([x - reach, y - reach, z - sizes.climb], [x + reach, y + reach, z + sizes.climb]);
    if (0..3).any(|i| needed.min[i] < min[i] || needed.max[i] > max[i]) {
        return Err(IdentifyError::Room(format!("the steps from uav.start {:?} reach {:?} to {:?}, beyond region {:?} to {:?}", scenario.uav.start, needed.min, needed.max, min, max)));
    }
    Ok(())
}

/// The steps of `repeats` rounds, each with its label: the step's name, and in the later rounds
/// the round's number (`forward-2`).
fn rounds(sizes: &StepSizes, turns: bool, repeats: usize) -> Vec<(String, Step)> {
    (1..=repeats).flat_map(|round| steps(sizes, turns).into_iter().map(move |step| (if round == 1 { step.name.to_owned() } else { format!("{}-{round}", step.name) }, step))).collect()
}

/// Flies `rounds` (with the turns when `turns`), each step's log into `logs` as it is flown.
#[allow(clippy::too_many_arguments)]
fn fly_steps(driver: &mut MavlinkDriver, scenario: &Scenario, rounds: &[(String, Step)], turns: bool, hover: Reference, fence: &Aabb, abort: &AtomicBool, logs: &mut StepLogs) -> Result<Identified, IdentifyError> {
    let mut controller = MotionController::new(&scenario.control);
    let (dt, duration) = (scenario.step_response.dt, scenario.actions.duration);
    let mut reference = hover;
    let home = [scenario.uav.start[0], scenario.uav.start[1]];
    let quiet = driver.fly_logged(&mut controller, &reference, NOISE_HOVER, abort, fence, "hover", Instant::now())?;
    let noise = hover_noise(&quiet);
    let mut tables: Vec<(Loop, &str, Vec<f64>)> = Vec::new();
    let mut unrested = Vec::new();
    for (label, step) in rounds {
        driver.hold_over(&mut controller, &reference, home, SETTLE - BEFORE_STEP, abort, fence, label)?;
        if !driver.come_to_rest(&mut controller, &reference, home, abort, fence, label)? {
            unrested.push(label.clone());
        }
        let epoch = Instant::now();
        let before = driver.fly_logged(&mut controller, &reference, BEFORE_STEP, abort, fence, label, epoch)?;
        let during_reference = Reference { forward_velocity: step.forward, lateral_velocity: step.lateral, heading: reference.heading + if step.which == Loop::Heading { step.change } else { 0.0 }, altitude: reference.altitude + if step.which == Loop::Altitude { step.change } else { 0.0 } };
        // A little past the action, so that its last sample is inside the log.
        let during = driver.fly_logged(&mut controller, &during_reference, duration + 0.1, abort, fence, label, epoch)?;
        logs.push((label.clone(), step_log(step, &reference, &during_reference, &before, &during)));
        let table = identify::response_from_log(&logs[logs.len() - 1].1, dt, duration).map_err(|problem| IdentifyError::Response { step: label.clone(), problem })?;
        tables.push((step.which, label, table));
        // Velocity steps last one action, as the planner's; a turn or a climb holds its new
        // heading or altitude, and the opposite step brings it back.
        reference = Reference { forward_velocity: 0.0, lateral_velocity: 0.0, ..during_reference };
    }
    driver.hold_over(&mut controller, &reference, home, SETTLE, abort, fence, "hover")?;
    let of = |which: Loop| -> Result<Vec<f64>, String> {
        let of_loop: Vec<&(Loop, &str, Vec<f64>)> = tables.iter().filter(|(w, _, _)| *w == which).collect();
        identify::mean_response(which, &of_loop.iter().map(|(_, _, t)| t.clone()).collect::<Vec<_>>()).map_err(|problem| {
            let each: Vec<String> = of_loop.iter().map(|(_, name, t)| format!("{name} [{}]", t.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>().join(", "))).collect();
            format!("{problem}; the steps: {}", each.join("; "))
        })
    };
    let heading = || if turns { of(Loop::Heading) } else { Ok(scenario.step_response.heading.clone()) };
    // No reversal is flown (it needs twice a step's room): the vehicle's own step response is
    // the better guess for it than another vehicle's reversal.
    let step_response = (|| {
        let velocity = of(Loop::Velocity)?;
        Ok(StepResponse { dt, velocity_reversal: velocity.clone(), velocity, heading: heading()?, altitude: of(Loop::Altitude)? })
    })();
    Ok(Identified { step_response, heading_flown: turns, noise, logs: std::mem::take(logs), unrested })
}

/// The loop's reference and measured state over the hover before a step and the step itself
/// (their times on one clock), the heading unwrapped around the hover's so that a turn through
/// ±180° stays continuous.
fn step_log(step: &Step, before_reference: &Reference, during_reference: &Reference, before: &[(f64, SensorReadings)], during: &[(f64, SensorReadings)]) -> Vec<LogSample> {
    let pick = |r: &Reference, s: &SensorReadings| -> (f64, f64) {
        match step.which {
            Loop::Velocity if step.forward != 0.0 => (r.forward_velocity, s.forward_velocity),
            Loop::Velocity => (r.lateral_velocity, s.lateral_velocity),
            Loop::Heading => (r.heading, before_reference.heading + wrap(s.heading - before_reference.heading)),
            Loop::Altitude => (r.altitude, s.altitude),
        }
    };
    let samples = |readings: &[(f64, SensorReadings)], reference: &Reference| -> Vec<LogSample> {
        readings
            .iter()
            .map(|(time, s)| {
                let (reference, measured) = pick(reference, s);
                LogSample { time: *time, reference, measured }
            })
            .collect()
    };
    [samples(before, before_reference), samples(during, during_reference)].concat()
}

fn wrap(angle: f64) -> f64 {
    angle.sin().atan2(angle.cos())
}

fn hover_noise(readings: &[(f64, SensorReadings)]) -> HoverNoise {
    let sd = |values: &mut dyn Iterator<Item = f64>| -> f64 {
        let v: Vec<f64> = values.collect();
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len().max(2) - 1) as f64).sqrt()
    };
    let (forward, lateral) = (sd(&mut readings.iter().map(|(_, r)| r.forward_velocity)), sd(&mut readings.iter().map(|(_, r)| r.lateral_velocity)));
    let heading0 = readings.first().map_or(0.0, |(_, r)| r.heading);
    HoverNoise {
        velocity_sd: ((forward * forward + lateral * lateral) / 2.0).sqrt(),
        heading_sd_deg: sd(&mut readings.iter().map(|(_, r)| wrap(r.heading - heading0))).to_degrees(),
        altitude_sd: sd(&mut readings.iter().map(|(_, r)| r.altitude)),
        samples: readings.len(),
    }
}

/// Whether `readings` show the vehicle at rest: their mean horizontal velocity below
/// `REST_SPEED` (the mean, as the estimator's velocity is noisier than that in a steady hover),
/// and the altitude's rate over them not above it (a least-squares slope, allowed two of its
/// standard errors: a barometric altitude is noisier than a rangefinder's): a step begun while
/// the altitude still settled would log that drift as its response.
fn at_rest(readings: &[(f64, SensorReadings)]) -> bool {
    if readings.is_empty() {
        return false;
    }
    let n = readings.len() as f64;
    let mean = |v: fn(&SensorReadings) -> f64| readings.iter().map(|(_, r)| v(r)).sum::<f64>() / n;
    let horizontal = mean(|r| r.forward_velocity).hypot(mean(|r| r.lateral_velocity));
    let (rate, standard_error) = altitude_rate(readings);
    horizontal < REST_SPEED && rate.abs() < REST_SPEED + 2.0 * standard_error
}

/// The least-squares slope of the altitude over time in `readings` (m/s) and its standard
/// error; (0, 0) when they span no time or are too few to tell.
fn altitude_rate(readings: &[(f64, SensorReadings)]) -> (f64, f64) {
    if readings.len() < 3 {
        return (0.0, 0.0);
    }
    let n = readings.len() as f64;
    let t_mean = readings.iter().map(|(t, _)| t).sum::<f64>() / n;
    let z_mean = readings.iter().map(|(_, r)| r.altitude).sum::<f64>() / n;
    let (covariance, spread) = readings.iter().fold((0.0, 0.0), |(c, s), (t, r)| (c + (t - t_mean) * (r.altitude - z_mean), s + (t - t_mean).powi(2)));
    if spread <= 0.0 {
        return (0.0, 0.0);
    }
    let slope = covariance / spread;
    let residuals = readings.iter().map(|(t, r)| (r.altitude - z_mean - slope * (t - t_mean)).powi(2)).sum::<f64>();
    (slope, (residuals / (n - 2.0) / spread).sqrt())
}

impl MavlinkDriver {
    /// Hovers at `reference`'s heading and altitude for `seconds`, flying back towards `home`
    /// (world x, y); the readings meanwhile.
    #[allow(clippy::too_many_arguments)]
    fn hold_over(&mut self, controller: &mut MotionController, reference: &Reference, home: [f64; 2], seconds: f64, abort: &AtomicBool, fence: &Aabb, step: &str) -> Result<Vec<(f64, SensorReadings)>, IdentifyError> {
        let until = Instant::now() + Duration::from_secs_f64(seconds);
        let mut readings = Vec::new();
        while Instant::now() < until {
            let position = self.link.shared().telemetry.position_ned.map(|p| ubnav_core::frames::ned_to_world(p, self.readout.origin));
            let toward = position.map_or([0.0; 3], |p| {
                let v = [HOLD_GAIN * (home[0] - p[0]), HOLD_GAIN * (home[1] - p[1]), 0.0];
                let scale = (HOLD_SPEED / v[0].hypot(v[1])).min(1.0);
                ubnav_core::frames::world_to_body([v[0] * scale, v[1] * scale, 0.0], reference.heading)
            });
            let back = Reference { forward_velocity: toward[0], lateral_velocity: toward[1], ..*reference };
            readings.extend(self.fly_logged(controller, &back, 0.1, abort, fence, step, Instant::now())?);
        }
        Ok(readings)
    }

    /// Holds over `home` ([`Self::hold_over`]: a vehicle told to stand still drifts) in windows
    /// of `REST_WINDOW` until it is at rest ([`at_rest`]), for at most `REST_TIMEOUT`; whether
    /// it came to rest.
    #[allow(clippy::too_many_arguments)]
    fn come_to_rest(&mut self, controller: &mut MotionController, reference: &Reference, home: [f64; 2], abort: &AtomicBool, fence: &Aabb, step: &str) -> Result<bool, IdentifyError> {
        let until = Instant::now() + Duration::from_secs_f64(REST_TIMEOUT);
        while Instant::now() < until {
            if at_rest(&self.hold_over(controller, reference, home, REST_WINDOW, abort, fence, step)?) {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Flies `reference` under the motion control module for `seconds`, as a mission's command
    /// would be, and returns the readings of every control period with their time (s since
    /// `epoch`); stops (and the caller lands) when the operator aborts, the link is
    /// lost or the estimated position leaves `fence`.
    #[allow(clippy::too_many_arguments)]
    fn fly_logged(&mut self, controller: &mut MotionController, reference: &Reference, seconds: f64, abort: &AtomicBool, fence: &Aabb, step: &str, epoch: Instant) -> Result<Vec<(f64, SensorReadings)>, IdentifyError> {
        let dt = 1.0 / self.control.rate;
        let start = Instant::now();
        let mut log = Vec::new();
        let mut next = start;
        while start.elapsed().as_secs_f64() < seconds {
            self.interruption(abort).map_err(|end| {
                IdentifyError::Interrupted(match end {
                    TakeoffEnd::LinkLost(why) => why,
                    _ => "the operator aborted".to_owned(),
                })
            })?;
            let readings = self.readings();
            if let Some(p) = self.link.shared().telemetry.position_ned.map(|p| ubnav_core::frames::ned_to_world(p, self.readout.origin))
                && !fence.contains(p)
            {
                return Err(IdentifyError::OutOfRegion { step: step.to_owned(), position: format!("({:.2}, {:.2}, {:.2})", p[0], p[1], p[2]) });
            }
            let measured = Measured { forward_velocity: readings.forward_velocity, lateral_velocity: readings.lateral_velocity, heading: readings.heading, altitude: readings.altitude };
            let command = controller.command(reference, &measured, dt);
            let at = epoch.elapsed().as_secs_f64();
            self.send(&command).map_err(|e| MavlinkError::Io(e.to_string()))?;
            log.push((at, readings));
            // A period that ran late (a loaded machine) is followed by the next one period
            // later, not at once: a burst would log the same telemetry twice.
            next += Duration::from_secs_f64(dt);
            match next.checked_duration_since(Instant::now()) {
                Some(wait) => std::thread::sleep(wait),
                None => {
                    next = Instant::now() + Duration::from_secs_f64(dt);
                    std::thread::sleep(Duration::from_secs_f64(dt));
                }
            }
        }
        Ok(log)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ubnav_core::scenario::builtin;

    fn readings(t: f64, forward: f64, heading: f64) -> (f64, SensorReadings) {
        (t, SensorReadings { forward_velocity: forward, heading, altitude: 0.7, ..SensorReadings::default() })
    }

    #[test]
    fn rest_is_a_mean_velocity_below_three_centimetres_a_second() {
        let noisy: Vec<_> = (0..50).map(|i| readings(i as f64 * 0.01, if i % 2 == 0 { 0.05 } else { -0.05 }, 1.0)).collect();
        assert!(at_rest(&noisy), "noise about zero is rest");
        let slowing: Vec<_> = (0..50).map(|i| readings(i as f64 * 0.01, 0.1 - 0.001 * i as f64, 1.0)).collect();
        assert!(!at_rest(&slowing), "still slowing from 0.1 m/s");
        let sideways = [(0.0, SensorReadings { lateral_velocity: 0.04, ..SensorReadings::default() })];
        assert!(!at_rest(&sideways));
        assert!(!at_rest(&[]), "nothing read is no rest");
    }

    #[test]
    fn rest_needs_the_altitude_settled_too() {
        // Level velocities; 0.5 s of altitude at 100 Hz about a trend, with alternating noise.
        let climbing = |rate: f64, noise: f64| -> Vec<_> {
            (0..50).map(|i| {
                let t = i as f64 * 0.01;
                (t, SensorReadings { altitude: 0.7 + rate * t + if i % 2 == 0 { noise } else { -noise }, ..SensorReadings::default() })
            }).collect()
        };
        assert!(at_rest(&climbing(0.0, 0.01)));
        assert!(at_rest(&climbing(0.02, 0.01)));
        assert!(!at_rest(&climbing(0.08, 0.01)), "still climbing at 8 cm/s");
        assert!(!at_rest(&climbing(-0.08, 0.01)), "still sinking");
        // A rangefinder's 1 mm tells 4 cm/s apart; a barometer's 10 cm cannot, and is not held up.
        assert!(!at_rest(&climbing(0.04, 0.001)));
        assert!(at_rest(&climbing(0.04, 0.1)));
        let (rate, standard_error) = altitude_rate(&climbing(0.05, 0.01));
        assert!((rate - 0.05).abs() < 0.01 && standard_error > 0.005 && standard_error < 0.02, "{rate} ± {standard_error}");
        assert_eq!(altitude_rate(&climbing(0.05, 0.01)[..2]), (0.0, 0.0));
    }

    #[test]
    fn a_step_log_joins_the_hover_and_the_step_on_one_clock() {
        let step = Step { name: "forward", which: Loop::Velocity, forward: 0.6, lateral: 0.0, change: 0.0 };
        let hover = Reference { heading: 1.0, altitude: 0.7, ..Reference::default() };
        let during = Reference { forward_velocity: 0.6, ..hover };
        let log = step_log(&step, &hover, &during, &[readings(0.0, 0.0, 1.0), readings(0.5, 0.01, 1.0)], &[readings(0.51, 0.02, 1.0), readings(0.9, 0.3, 1.0)]);
        let rows: Vec<(f64, f64, f64)> = log.iter().map(|s| (s.time, s.reference, s.measured)).collect();
        assert_eq!(rows, vec![(0.0, 0.0, 0.0), (0.5, 0.0, 0.01), (0.51, 0.6, 0.02), (0.9, 0.6, 0.3)]);
        // The step is found at the reference change.
        assert_eq!(identify::response_from_log(&log, 0.39, 0.39).unwrap(), vec![0.0, (0.3 - 0.01) / (0.6 - 0.01)]);
    }

    #[test]
    fn a_turn_through_south_stays_continuous() {
        // Heading 170° turned 30° left: the readings wrap to −160°, the log reads 200°.
        let step = Step { name: "turn_left", which: Loop::Heading, forward: 0.0, lateral: 0.0, change: 30f64.to_radians() };
        let hover = Reference { heading: 170f64.to_radians(), ..Reference::default() };
        let during = Reference { heading: 200f64.to_radians(), ..hover };
        let log = step_log(&step, &hover, &during, &[readings(0.0, 0.0, 170f64.to_radians())], &[readings(0.0, 0.0, (-160f64).to_radians())]);
        assert!((log[1].measured.to_degrees() - 200.0).abs() < 1e-9, "{}", log[1].measured.to_degrees());
    }

    #[test]
    fn the_noise_is_the_spread_of_the_hover_readings() {
        let quiet: Vec<(f64, SensorReadings)> = (0..4).map(|i| (i as f64, SensorReadings { forward_velocity: [0.1, -0.1, 0.1, -0.1][i], lateral_velocity: [0.1, -0.1, 0.1, -0.1][i], heading: 1.0 + [0.01, -0.01, 0.01, -0.01][i], altitude: 0.7 + [0.02, -0.02, 0.02, -0.02][i], ..SensorReadings::default() })).collect();
        let noise = hover_noise(&quiet);
        // The sample standard deviation of ±a, four samples: a · √(4/3).
        let k = (4.0f64 / 3.0).sqrt();
        assert!((noise.velocity_sd - 0.1 * k).abs() < 1e-12 && (noise.altitude_sd - 0.02 * k).abs() < 1e-12, "{noise:?}");
        assert!((noise.heading_sd_deg - 0.01f64.to_degrees() * k).abs() < 1e-9 && noise.samples == 4, "{noise:?}");
    }

    #[test]
    fn the_turns_are_flown_only_when_an_action_turns() {
        let mut sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        let sizes = StepSizes::of(&sc).unwrap();
        let names = |turns| steps(&sizes, turns).iter().map(|s| s.name).collect::<Vec<_>>();
        assert!(!actions_turn(&sc), "Table 1's actions all fly the start's heading");
        assert_eq!(names(false), ["forward", "backward", "left", "right", "climb", "descend"]);
        sc.actions.list[0].heading_deg = 120.0;
        assert!(actions_turn(&sc));
        assert_eq!(names(true), ["forward", "backward", "left", "right", "turn_left", "turn_right", "climb", "descend"]);
    }

    #[test]
    fn later_rounds_fly_the_same_steps_under_their_round_number() {
        let sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        let flown = rounds(&StepSizes::of(&sc).unwrap(), false, 2);
        let labels: Vec<&str> = flown.iter().map(|(label, _)| label.as_str()).collect();
        assert_eq!(labels, ["forward", "backward", "left", "right", "climb", "descend", "forward-2", "backward-2", "left-2", "right-2", "climb-2", "descend-2"]);
        assert!(flown[..6].iter().zip(&flown[6..]).all(|((_, a), (_, b))| a.name == b.name && a.forward == b.forward && a.lateral == b.lateral && a.change == b.change));
    }

    #[test]
    fn repeats_outside_one_to_ten_are_refused_before_connecting() {
        let sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        for repeats in [0, MAX_REPEATS + 1] {
            let e = identify_vehicle("udp:127.0.0.1:9", &sc, repeats, &AtomicBool::new(false)).unwrap_err();
            assert_eq!(e, Failed { error: IdentifyError::Repeats(repeats as i64), logs: Vec::new() });
            assert!(e.to_string().contains("1 to 10"), "{e}");
        }
        assert_eq!(checked_repeats(-1).unwrap_err().to_string(), "repeats must be 1 to 10 rounds of the manoeuvres, not -1");
        assert_eq!(checked_repeats(3), Ok(3));
    }

    #[test]
    fn the_manoeuvres_must_fit_the_region() {
        let mut sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        check_room(&sc, &StepSizes::of(&sc).unwrap()).unwrap();
        sc.uav.start = [0.5, 0.55, 0.7];
        let e = check_room(&sc, &StepSizes::of(&sc).unwrap()).unwrap_err();
        assert!(e.to_string().contains("beyond region"), "{e}");
    }
}
