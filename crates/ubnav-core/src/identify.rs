//! System identification of the closed loops (paper Section 5.3): measure the normalised step
//! response of each controlled state, from the built-in simulator or from a flight log, and
//! sample it as the `[step_response]` tables the POMDP transition uses.

use std::sync::Arc;

use crate::control::{Measured, MotionController};
use crate::models::uav::UavModel;
use crate::scenario::{Scenario, StepResponse};
use crate::vehicle::sim::SimVehicle;
use crate::vehicle::{DriverError, Reference, VehicleDriver};

/// The loop a step is applied to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Loop {
    Velocity,
    Heading,
    Altitude,
}

impl Loop {
    pub fn parse(name: &str) -> Result<Self, String> {
        match name {
            "velocity" => Ok(Loop::Velocity),
            "heading" => Ok(Loop::Heading),
            "altitude" => Ok(Loop::Altitude),
            other => Err(format!("loop must be velocity, heading or altitude, got `{other}`")),
        }
    }
}

/// One sample of a flight log: time (s), the loop's reference and its measured state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogSample {
    pub time: f64,
    pub reference: f64,
    pub measured: f64,
}

/// The normalised response `(y(t) − y₀) / (r₁ − y₀)` after the first reference change of the
/// log, sampled every `dt` from the change for `duration` (linear interpolation). Errors name
/// what is missing (no step, a log too short) or wrong (a value that is not a finite number).
pub fn response_from_log(log: &[LogSample], dt: f64, duration: f64) -> Result<Vec<f64>, String> {
    if log.len() < 2 {
        return Err("the log needs at least two samples".into());
    }
    finite_log(log)?;
    if let Some(w) = log.windows(2).find(|w| !(w[1].time > w[0].time)) {
        return Err(format!("times must increase: {} then {}", w[0].time, w[1].time));
    }
    let start = log.windows(2).position(|w| (w[1].reference - w[0].reference).abs() > 1e-9).ok_or("the reference never changes: no step to identify")? + 1;
    let (t0, y0, r1) = (log[start].time, log[start - 1].measured, log[start].reference);
    if (r1 - y0).abs() < 1e-9 {
        return Err("the step is zero: the new reference equals the measured state".into());
    }
    let n = (duration / dt).round() as usize;
    if log.last().map(|s| s.time).unwrap_or(t0) < t0 + duration - 1e-9 {
        return Err(format!("the log ends before {duration} s after the step at {t0} s"));
    }
    let at = |t: f64| -> f64 {
        let i = log.partition_point(|s| s.time <= t).clamp(1, log.len() - 1);
        let (a, b) = (log[i - 1], log[i]);
        let w = ((t - a.time) / (b.time - a.time)).clamp(0.0, 1.0);
        a.measured + w * (b.measured - a.measured)
    };
    let mut table: Vec<f64> = (0..=n).map(|k| (at(t0 + k as f64 * dt) - y0) / (r1 - y0)).collect();
    table[0] = 0.0;
    Ok(table)
}

/// Every value of the log is a finite number: a NaN passes every comparison below unnoticed
/// and turns the table into NaNs. The error names the row (from 1, not counting a header) and
/// the column.
fn finite_log(log: &[LogSample]) -> Result<(), String> {
    for (i, s) in log.iter().enumerate() {
        for (column, v) in [("time", s.time), ("reference", s.reference), ("measured", s.measured)] {
            if !v.is_finite() {
                return Err(format!("row {} (not counting the header): {column} is {v}, not a finite number", i + 1));
            }
        }
    }
    Ok(())
}

/// A step of `size` on `which` flown by the built-in simulator under the motion controller,
/// without disturbances or sensor noise, logged at the runtime rate for `duration` after the
/// step (plus a second before it, the reference held `from` off the hover: a velocity's
/// reversal steps from a flight).
pub fn simulate_step(scenario: &Scenario, which: Loop, from: f64, size: f64, duration: f64) -> Result<Vec<LogSample>, DriverError> {
    let mut quiet = scenario.clone();
    quiet.vehicle.disturbance_sd = 0.0;
    quiet.sensors = crate::scenario::Sensors::perfect();
    // An empty hall around the start, so that no obstacle or wall ends the experiment.
    quiet.obstacles.clear();
    let start = quiet.uav.start;
    quiet.region.min = [start[0] - 50.0, start[1] - 50.0, 0.0];
    quiet.region.max = [start[0] + 50.0, start[1] + 50.0, start[2] + 50.0];
    let model = Arc::new(UavModel::with_target(&quiet, [start[0], start[1] - 40.0, 0.0]).expect("the target lies in the hall"));
    let heading = quiet.uav.heading_deg.to_radians();
    let mut vehicle = SimVehicle::new(&quiet, model, start, heading, [start[0], start[1] - 40.0, 0.0], 0);
    let mut controller = MotionController::new(&quiet.control);
    let dt = 1.0 / quiet.runtime.rate;
    let mut reference = Reference { forward_velocity: 0.0, lateral_velocity: 0.0, heading, altitude: start[2] };
    shift(&mut reference, which, from);
    let mut readings = vehicle.tick(dt)?;
    let mut log = Vec::new();
    let pre = (1.0 / dt).round() as usize;
    let total = pre + (duration / dt).round() as usize + 1;
    for k in 0..total {
        if k == pre {
            shift(&mut reference, which, size);
        }
        let m = Measured { forward_velocity: readings.forward_velocity, lateral_velocity: readings.lateral_velocity, heading: readings.heading, altitude: readings.altitude };
        let (r, y) = match which {
            Loop::Velocity => (reference.forward_velocity, m.forward_velocity),
            Loop::Heading => (reference.heading, m.heading),
            Loop::Altitude => (reference.altitude, m.altitude),
        };
        log.push(LogSample { time: k as f64 * dt, reference: r, measured: y });
        vehicle.send(&controller.command(&reference, &m, dt))?;
        readings = vehicle.tick(dt)?;
    }
    Ok(log)
}

/// `reference` with `which`'s value moved by `by`.
fn shift(reference: &mut Reference, which: Loop, by: f64) {
    match which {
        Loop::Velocity => reference.forward_velocity += by,
        Loop::Heading => reference.heading += by,
        Loop::Altitude => reference.altitude += by,
    }
}

/// The sizes of the identification steps, Table 1's: the largest forward and lateral speeds
/// of the actions, a 30° turn and the largest climb (m/s, m/s, rad, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepSizes {
    pub forward: f64,
    pub lateral: f64,
    pub heading: f64,
    pub climb: f64,
}

impl StepSizes {
    pub fn of(scenario: &Scenario) -> Result<Self, String> {
        let actions = &scenario.actions.list;
        let largest = |f: fn(&crate::scenario::ActionSpec) -> f64| actions.iter().map(f).fold(0.0, |a: f64, b| if b.abs() > a.abs() { b } else { a });
        let sizes = Self { forward: largest(|a| a.forward).abs(), lateral: largest(|a| a.lateral).abs(), heading: 30f64.to_radians(), climb: largest(|a| a.climb).abs() };
        for (which, size) in [(Loop::Velocity, sizes.forward), (Loop::Altitude, sizes.climb)] {
            if size == 0.0 {
                return Err(format!("no action moves the {which:?} loop: nothing to identify"));
            }
        }
        Ok(sizes)
    }
}

/// The four tables of the scenario's vehicle and controllers, on the scenario's `dt`: steps of
/// Table 1's sizes (the largest forward speed, a 30° turn, the largest climb) and the reversal
/// from the largest horizontal speed to its opposite.
pub fn identify_simulated(scenario: &Scenario) -> Result<StepResponse, String> {
    let dt = scenario.step_response.dt;
    let duration = scenario.actions.duration;
    let sizes = StepSizes::of(scenario)?;
    let table = |which: Loop, from: f64, size: f64| -> Result<Vec<f64>, String> {
        let log = simulate_step(scenario, which, from, size, duration).map_err(|e| e.to_string())?;
        response_from_log(&log, dt, duration)
    };
    let speed = sizes.forward.max(sizes.lateral);
    Ok(StepResponse {
        dt,
        velocity: table(Loop::Velocity, 0.0, sizes.forward)?,
        velocity_reversal: table(Loop::Velocity, speed, -2.0 * speed)?,
        heading: table(Loop::Heading, 0.0, sizes.heading)?,
        altitude: table(Loop::Altitude, 0.0, sizes.climb)?,
    })
}

/// The mean of several normalised responses of one loop (steps both ways, forward and
/// sideways), which must settle: the planner's model holds each action's response to have
/// reached its reference by the action's end (within 2%, as the scenario's validation demands).
pub fn mean_response(which: Loop, tables: &[Vec<f64>]) -> Result<Vec<f64>, String> {
    let n = tables.first().map(Vec::len).ok_or_else(|| format!("no {which:?} step was flown"))?;
    let mean: Vec<f64> = (0..n).map(|k| tables.iter().map(|t| t[k]).sum::<f64>() / tables.len() as f64).collect();
    let last = mean[n - 1];
    if (last - 1.0).abs() > 0.02 {
        let rounded: Vec<String> = mean.iter().map(|v| format!("{v:.3}")).collect();
        return Err(format!("the {which:?} response reaches {last:.3} of its step by the end of the action, not 1 ± 0.02 ([{}]): the vehicle does not settle within an action; make its loop faster (docs/vehicles.md)", rounded.join(", ")));
    }
    Ok(mean)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::builtin;

    #[test]
    fn a_first_order_log_gives_its_exponential() {
        // y(t) = 1 − e^(−t/τ) after a unit step at t = 0.5, τ = 0.2, sampled at 1 kHz.
        let log: Vec<LogSample> = (0..2000)
            .map(|i| {
                let t = i as f64 * 0.001;
                let after = (t - 0.5).max(0.0);
                LogSample { time: t, reference: if t >= 0.5 { 1.0 } else { 0.0 }, measured: 1.0 - (-after / 0.2).exp() }
            })
            .collect();
        let table = response_from_log(&log, 0.1, 1.0).unwrap();
        assert_eq!(table.len(), 11);
        for (k, v) in table.iter().enumerate() {
            let expected = 1.0 - (-(k as f64 * 0.1) / 0.2).exp();
            assert!((v - expected).abs() < 2e-3, "k = {k}: {v} vs {expected}");
        }
    }

    #[test]
    fn logs_without_a_step_or_too_short_are_errors() {
        let flat: Vec<LogSample> = (0..10).map(|i| LogSample { time: i as f64, reference: 1.0, measured: 0.0 }).collect();
        assert!(response_from_log(&flat, 0.1, 1.0).unwrap_err().contains("never changes"));
        let short = vec![LogSample { time: 0.0, reference: 0.0, measured: 0.0 }, LogSample { time: 0.1, reference: 1.0, measured: 0.0 }];
        assert!(response_from_log(&short, 0.1, 1.0).unwrap_err().contains("ends before"));
        let backwards = vec![LogSample { time: 1.0, reference: 0.0, measured: 0.0 }, LogSample { time: 0.5, reference: 1.0, measured: 0.0 }];
        assert!(response_from_log(&backwards, 0.1, 1.0).unwrap_err().contains("must increase"));
    }

    #[test]
    fn non_finite_values_are_errors_naming_row_and_column() {
        // A NaN measurement once passed and gave a table of NaNs.
        let mut log: Vec<LogSample> = (0..30).map(|i| LogSample { time: i as f64 * 0.1, reference: if i >= 5 { 1.0 } else { 0.0 }, measured: 0.0 }).collect();
        log[7].measured = f64::NAN;
        assert_eq!(response_from_log(&log, 0.1, 1.0).unwrap_err(), "row 8 (not counting the header): measured is NaN, not a finite number");
        log[7].measured = 0.5;
        log[2].reference = f64::INFINITY;
        assert!(response_from_log(&log, 0.1, 1.0).unwrap_err().starts_with("row 3 (not counting the header): reference is inf"));
    }

    #[test]
    fn responses_are_averaged_and_must_settle() {
        let a = vec![0.0, 0.4, 0.98];
        let b = vec![0.0, 0.6, 1.02];
        assert_eq!(mean_response(Loop::Velocity, &[a, b.clone()]).unwrap(), vec![0.0, 0.5, 1.0]);
        let slow = vec![0.0, 0.3, 0.9];
        let e = mean_response(Loop::Heading, &[slow, b]).unwrap_err();
        assert!(e.contains("Heading response reaches 0.960") && e.contains("[0.000, 0.450, 0.960]"), "{e}");
        assert!(mean_response(Loop::Altitude, &[]).unwrap_err().contains("no Altitude step"));
    }

    #[test]
    fn the_simulated_loops_settle_within_the_action() {
        let sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        let tables = identify_simulated(&sc).unwrap();
        for (name, t) in [("velocity", &tables.velocity), ("velocity_reversal", &tables.velocity_reversal), ("heading", &tables.heading), ("altitude", &tables.altitude)] {
            assert_eq!(t.len(), 11, "{name}");
            assert_eq!(t[0], 0.0);
            // Figure 2: steady state within 1 s — within 2% of the reference at the action's end.
            assert!((t[10] - 1.0).abs() < 0.02, "{name}: {t:?}");
            assert!(t.iter().all(|v| *v < 1.1), "{name} overshoots by less than 10%: {t:?}");
        }
        // A reversal from 0.6 m/s, a step of 1.2 m/s, meets the 12° tilt limit (2.1 m/s²): over
        // the action it flies more than 0.1 m short of the unit step's response.
        let lag: f64 = (0..10).map(|k| tables.velocity[k] + tables.velocity[k + 1] - tables.velocity_reversal[k] - tables.velocity_reversal[k + 1]).sum::<f64>() * 0.5 * 0.1 * 1.2;
        assert!(lag > 0.1, "{lag}: {:?} against {:?}", tables.velocity_reversal, tables.velocity);
        // The tables validate as a scenario's own.
        let mut identified = sc.clone();
        identified.step_response = tables;
        Scenario::from_toml(&identified.to_toml(), "identified").unwrap();
    }
}
