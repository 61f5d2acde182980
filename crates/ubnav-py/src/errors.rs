//! The one place where core errors become Python exceptions, keeping the core's message.
//!
//! One family: `ubnav.Error` is the base of every ubnav exception; `ubnav.ScenarioError` is also
//! a `ValueError` (bad input), `ubnav.ModelError` and `ubnav.VehicleError` are also
//! `RuntimeError`s. The classes are made at import with those two bases each (a class with two
//! bases is beyond `create_exception!`) and printed as `ubnav.…`.

use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use ubnav_core::{ModelError as CoreModelError, ScenarioError as CoreScenarioError};

static ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SCENARIO: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static MODEL: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static VEHICLE: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// The exception class `ubnav.{name}` with `bases` and `doc`.
fn class(py: Python<'_>, name: &str, bases: Vec<Bound<'_, PyType>>, doc: &str) -> PyResult<Py<PyType>> {
    let namespace = PyDict::new(py);
    namespace.set_item("__module__", "ubnav")?;
    namespace.set_item("__doc__", doc)?;
    let made = py.import("builtins")?.getattr("type")?.call1((name, PyTuple::new(py, bases)?, namespace))?;
    Ok(made.cast_into::<PyType>()?.unbind())
}

fn base(py: Python<'_>) -> PyResult<&Py<PyType>> {
    ERROR.get_or_try_init(py, || class(py, "Error", vec![py.get_type::<PyException>()], "The base of every ubnav exception."))
}

fn kind<'py>(py: Python<'py>, cell: &'static PyOnceLock<Py<PyType>>, name: &str, also: Bound<'py, PyType>, doc: &str) -> PyResult<Bound<'py, PyType>> {
    let base = base(py)?.bind(py).clone();
    Ok(cell.get_or_try_init(py, || class(py, name, vec![base, also], doc))?.bind(py).clone())
}

fn scenario_class(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    kind(py, &SCENARIO, "ScenarioError", py.get_type::<PyValueError>(), "A scenario file or text is invalid; the message names the source, the field and the problem.")
}

fn model_class(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    kind(py, &MODEL, "ModelError", py.get_type::<PyRuntimeError>(), "A model could not answer: invalid action, a failing Python callback, or an empty belief.")
}

fn vehicle_class(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    kind(py, &VEHICLE, "VehicleError", py.get_type::<PyRuntimeError>(), "A vehicle could not be flown: a bad connection string, no heartbeat, a denied command, a failed take-off.")
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", base(py)?.bind(py))?;
    m.add("ScenarioError", scenario_class(py)?)?;
    m.add("ModelError", model_class(py)?)?;
    m.add("VehicleError", vehicle_class(py)?)?;
    Ok(())
}

/// `message` raised as the class `make` gives.
fn raise(make: for<'py> fn(Python<'py>) -> PyResult<Bound<'py, PyType>>, message: String) -> PyErr {
    Python::attach(|py| match make(py) {
        Ok(ty) => PyErr::from_type(ty, message),
        Err(e) => e,
    })
}

/// `ubnav.ScenarioError`.
pub struct ScenarioError;

impl ScenarioError {
    pub fn new_err(message: impl Into<String>) -> PyErr {
        raise(scenario_class, message.into())
    }
}

/// `ubnav.ModelError`.
pub struct ModelError;

impl ModelError {
    pub fn new_err(message: impl Into<String>) -> PyErr {
        raise(model_class, message.into())
    }
}

/// `ubnav.VehicleError`.
pub struct VehicleError;

impl VehicleError {
    pub fn new_err(message: impl Into<String>) -> PyErr {
        raise(vehicle_class, message.into())
    }
}

pub fn scenario_error(e: CoreScenarioError) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

pub fn model_error(e: CoreModelError) -> PyErr {
    ModelError::new_err(e.to_string())
}
