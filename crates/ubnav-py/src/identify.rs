//! System identification from Python: the closed-loop step-response tables.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use ubnav_core::identify::{self, LogSample};

use crate::errors::VehicleError;
use crate::mission::interruptible;
use crate::scenario::PyScenario;
use crate::vehicle::PyMissionAbort;

/// The scenario's `[step_response]` tables measured on the built-in simulator with its
/// `[vehicle]` and `[control]` values: a dict with dt, velocity, velocity_reversal, heading and
/// altitude.
#[pyfunction]
pub fn identify_simulated(py: Python<'_>, scenario: &PyScenario) -> PyResult<Py<PyAny>> {
    let sc = &scenario.inner;
    let tables = py.detach(|| identify::identify_simulated(sc)).map_err(pyo3::exceptions::PyValueError::new_err)?;
    let d = PyDict::new(py);
    d.set_item("dt", tables.dt)?;
    d.set_item("velocity", tables.velocity)?;
    d.set_item("velocity_reversal", tables.velocity_reversal)?;
    d.set_item("heading", tables.heading)?;
    d.set_item("altitude", tables.altitude)?;
    Ok(d.into_any().unbind())
}

/// The normalised response after the first reference change of a log (time, reference,
/// measured; all the same length), sampled every `dt` for `duration` seconds.
#[pyfunction]
pub fn response_from_log(time: Vec<f64>, reference: Vec<f64>, measured: Vec<f64>, dt: f64, duration: f64) -> PyResult<Vec<f64>> {
    if time.len() != reference.len() || time.len() != measured.len() {
        return Err(pyo3::exceptions::PyValueError::new_err("time, reference and measured must have the same length"));
    }
    if !(dt > 0.0 && duration > 0.0) {
        return Err(pyo3::exceptions::PyValueError::new_err("dt and duration must be positive"));
    }
    let log: Vec<LogSample> = time.iter().zip(&reference).zip(&measured).map(|((t, r), m)| LogSample { time: *t, reference: *r, measured: *m }).collect();
    identify::response_from_log(&log, dt, duration).map_err(pyo3::exceptions::PyValueError::new_err)
}

/// Flies the step-response manoeuvres on the MAVLink vehicle at `connection` (take-off, a
/// hover, velocity steps forward, backward, left and right, a turn each way, a climb and a
/// descent, landing) and returns a dict: `step_response` (dt, velocity, velocity_reversal (the
/// velocity step's: no reversal is flown), heading, altitude; None
/// with the reason in `problem` when a loop does not settle within an action),
/// `noise` (velocity_sd, heading_sd_deg, altitude_sd, samples: the spread of the readings in
/// the hover), `heading_identified` (false when no action turns the vehicle: the heading table is
/// then the scenario's own, not flown), `unrested` (the steps begun before the vehicle was at
/// rest) and `logs` (each step's name to its [time, reference, measured] rows; the later rounds'
/// steps named `forward-2` and so on). `repeats` rounds of the manoeuvres are flown, each loop's
/// table the mean of all its steps (ValueError outside 1 to `MAX_IDENTIFY_REPEATS`). Ctrl-C (or
/// `abort.abort()`) lands the vehicle and raises KeyboardInterrupt; a failure raises
/// VehicleError. Either exception carries the logs of the steps flown before it as `logs`.
#[pyfunction]
#[pyo3(signature = (scenario, connection, *, repeats = 1, abort = None))]
pub fn identify_vehicle(py: Python<'_>, scenario: &PyScenario, connection: &str, repeats: i64, abort: Option<&PyMissionAbort>) -> PyResult<Py<PyAny>> {
    let flag = abort.map_or_else(|| Arc::new(AtomicBool::new(false)), |a| a.flag.clone());
    let sc = &scenario.inner;
    // Out of range (negative ones included) is the core's error, not an OverflowError.
    let rounds = ubnav_mavlink::checked_identify_repeats(repeats).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    let flown = interruptible(py, &flag, || ubnav_mavlink::identify_vehicle(connection, sc, rounds, &flag))?;
    let identified = match flown {
        Ok(identified) => identified,
        Err(failed) => {
            let err = match failed.error {
                _ if flag.load(Ordering::Relaxed) => pyo3::exceptions::PyKeyboardInterrupt::new_err("the manoeuvres were interrupted; the vehicle was told to land"),
                e => VehicleError::new_err(e.to_string()),
            };
            err.value(py).setattr("logs", logs_dict(py, &failed.logs)?)?;
            return Err(err);
        }
    };
    let d = PyDict::new(py);
    match &identified.step_response {
        Ok(sr) => {
            let tables = PyDict::new(py);
            tables.set_item("dt", sr.dt)?;
            tables.set_item("velocity", sr.velocity.clone())?;
            tables.set_item("velocity_reversal", sr.velocity_reversal.clone())?;
            tables.set_item("heading", sr.heading.clone())?;
            tables.set_item("altitude", sr.altitude.clone())?;
            d.set_item("step_response", tables)?;
        }
        Err(problem) => {
            d.set_item("step_response", py.None())?;
            d.set_item("problem", problem)?;
        }
    }
    let noise = PyDict::new(py);
    let n = &identified.noise;
    noise.set_item("velocity_sd", n.velocity_sd)?;
    noise.set_item("heading_sd_deg", n.heading_sd_deg)?;
    noise.set_item("altitude_sd", n.altitude_sd)?;
    noise.set_item("samples", n.samples)?;
    d.set_item("noise", noise)?;
    d.set_item("heading_identified", identified.heading_flown)?;
    d.set_item("unrested", identified.unrested.clone())?;
    d.set_item("logs", logs_dict(py, &identified.logs)?)?;
    Ok(d.into_any().unbind())
}

/// Each step's name to its [time, reference, measured] rows.
fn logs_dict<'py>(py: Python<'py>, logs: &ubnav_mavlink::StepLogs) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, log) in logs {
        d.set_item(name, log.iter().map(|s| [s.time, s.reference, s.measured]).collect::<Vec<_>>())?;
    }
    Ok(d)
}
