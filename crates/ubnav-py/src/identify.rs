//! System identification from Python: the closed-loop step-response tables.

use pyo3::prelude::*;
use ubnav_core::identify::{self, LogSample};

use crate::scenario::PyScenario;

/// The scenario's `[step_response]` tables measured on the built-in simulator with its
/// `[vehicle]` and `[control]` values: a dict with dt, velocity, heading and altitude.
#[pyfunction]
pub fn identify_simulated(py: Python<'_>, scenario: &PyScenario) -> PyResult<Py<PyAny>> {
    let sc = &scenario.inner;
    let tables = py.detach(|| identify::identify_simulated(sc)).map_err(pyo3::exceptions::PyValueError::new_err)?;
    let d = pyo3::types::PyDict::new(py);
    d.set_item("dt", tables.dt)?;
    d.set_item("velocity", tables.velocity)?;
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
